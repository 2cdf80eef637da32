"""towelsim's experiments: ``bench`` (the maintained benchmarks and tools, ``towelsim bench
NAME``), ``rl`` (the learned policies against the planners) and ``studies`` (one-off
investigations, their questions answered). ``experiments/README.md`` is the index; the
committed results are in ``experiments/results/``."""
