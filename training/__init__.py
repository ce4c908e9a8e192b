"""Training and benchmarking: SB3 policies on the cable-envs environments.

The package is four jobs, each a subpackage, importing downward only (an import-linter
contract in ``pyproject.toml``)::

    sweeps/      Ray Tune sweeps over settings x seeds; the scaling study
    runs/        one training run: the run, its runners, warm start, soup, ``cable-envs train``
    evaluation/  the benchmark (``cable-envs benchmark``) and ``cable-envs compare``
    base/        configs, algorithms, policy files, executors, errors
    protocol/    the protocol: seed ranges and constants (seeds.py), the held-out family,
                 the evaluation sets
    stop.py      the stop signal a run listens for

``runs`` and ``evaluation`` are independent of each other: ``--retrain`` (training, then
the benchmark) is composed by the command line.
"""
