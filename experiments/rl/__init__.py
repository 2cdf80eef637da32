"""The learned policies against the planners, on the Gymnasium environment: ``rl_compare``
runs every policy on the same episodes; ``rl_ppo`` (PPO) and ``rl_graspmap`` (a learned
grasp-quality map) train with the optional ``[rl]`` extra. Maintained and tested. Index:
``experiments/README.md``."""
