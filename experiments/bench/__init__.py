"""The maintained benchmarks (``towelsim bench NAME`` runs ``bench_NAME``) and the
maintained tools beside them (``fold_suite``, ``planner_regression``), all covered by
tests. Index: ``experiments/README.md``."""
