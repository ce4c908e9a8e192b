"""Running the embarrassingly parallel parts on Ray, or in this process.

An executor maps a function over items and returns the results in order: the DP expert's
demonstrations (:func:`training.runs.imitation.collect_demos`), the benchmark's cases
(:func:`training.evaluation.benchmark.run_benchmark`) and a soup's fine-tunes
(:class:`training.runs.soup.SoupRun`). :class:`SerialExecutor` runs them here, one after another;
:class:`RayExecutor` as Ray tasks on a local Ray (the machine's cores) or an existing
cluster (``address="auto"`` or ``"host:port"``; ``ray start --head`` starts one, ``ray start
--address=...`` joins it). The results are the same either way: every task is a pure
function of its item (a test compares).

Ray is optional: ``pip install -e ".[ray]"``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["Executor", "RayExecutor", "SerialExecutor", "make_executor"]


class Executor:
    """Maps a function over items (see the module docstring)."""
    name = "serial"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
        raise NotImplementedError


class SerialExecutor(Executor):
    """In this process, in order."""
    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
        return [fn(x) for x in items]


def ray_init(address: str | None = None, num_cpus: int | None = None) -> None:
    """Connect to a Ray cluster (``address``) or start a local one (``num_cpus``, default
    the machine's cores); a no-op when this process is connected already. Workers run
    their numba kernels on one thread each (the cores go to the tasks)."""
    try:
        import ray
    except ImportError:
        raise ImportError("Ray is not installed: pip install -e '.[ray]'") from None
    if ray.is_initialized():
        return
    env = {"env_vars": {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}}
    if address:
        ray.init(address=address, runtime_env=env, log_to_driver=False)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False, runtime_env=env, log_to_driver=False)


class RayExecutor(Executor):
    """As Ray tasks, one CPU each, on a local Ray or an existing cluster."""
    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        ray_init(address, num_cpus)

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
        import ray

        if not items:
            return []
        task = ray.remote(num_cpus=1)(fn)
        return ray.get([task.remote(x) for x in items])


def make_executor(use_ray: bool = False, address: str | None = None,
                  num_cpus: int | None = None) -> Executor:
    """A :class:`RayExecutor` if asked (``use_ray`` or an ``address``), else serial."""
    if use_ray or address:
        return RayExecutor(address, num_cpus)
    return SerialExecutor()


def cpu_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
