"""One-off studies: each answered a question, recorded in ``experiments/README.md`` (the
index: question, command, answer, result folder, whether it still runs) with its results in
``experiments/results/``. ``grasp_lab.md`` holds the notes of the grasp-model investigation.
Kept to rerun or extend, not maintained like ``bench``."""
