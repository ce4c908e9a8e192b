"""Training and benchmarking: SB3 policies on the cable-envs environments.

- :mod:`training.config`: TOML configs (every hyperparameter named).
- :mod:`training.train`: ``cable-envs train`` (single, parameter-shared, independent).
- :mod:`training.benchmark`: ``cable-envs benchmark`` (planners vs policies vs the DP optimum).
"""
