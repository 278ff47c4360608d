"""The RLlib glue: policies from weights and checkpoints, the run's AlgorithmConfig, and the callbacks and
env wrapper that start episodes from C."""
