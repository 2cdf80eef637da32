"""Running tries and runs: the one spec and builder (``stack``), the one try
(``trial``, ``replan``), experiments as specs (``study``) run with a checkpoint per try
(``experiment``, ``checkpoint``), runs of many experiments (``campaign``, ``executors``,
``piles``, ``merge``), how a run was made (``run_info``) and its files (``runfiles``)."""
