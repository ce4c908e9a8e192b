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
import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["Executor", "RayExecutor", "SerialExecutor", "make_executor", "progress_log"]

#: ``done(i, finished)``: item ``i``'s result has arrived, the ``finished``-th to do so
Done = Callable[[int, int], None]


class Executor:
    """Maps a function over items (see the module docstring)."""
    name = "serial"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            done: Done | None = None) -> list[Any]:
        """``[fn(x) for x in items]``, in the items' order; ``done(i, finished)`` is called
        as each result arrives (in the order they finish), to report progress."""
        raise NotImplementedError


class SerialExecutor(Executor):
    """In this process, in order."""
    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            done: Done | None = None) -> list[Any]:
        out = []
        for i, x in enumerate(items):
            out.append(fn(x))
            if done is not None:
                done(i, i + 1)
        return out


def progress_log(log: Callable[[str], Any], what: str, n: int, steps: int = 10,
                 label: Callable[[int], str] | None = None) -> Done:
    """A ``done`` callback for :meth:`Executor.map` that logs ``"  3/24 cases done (41 s)"``
    about ``steps`` times over ``n`` items (every item where ``n <= steps``), and at the
    last; ``label(i)`` names the item just finished (say, its trajectory)."""
    t0 = time.perf_counter()
    every = max(1, n // max(steps, 1))

    def done(i: int, finished: int) -> None:
        if finished % every == 0 or finished == n:
            name = f", last {label(i)}" if label is not None else ""
            log(f"  {finished}/{n} {what} done ({time.perf_counter() - t0:.0f} s{name})")
    return done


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

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            done: Done | None = None) -> list[Any]:
        import ray

        if not items:
            return []
        task = ray.remote(num_cpus=1)(fn)
        refs = [task.remote(x) for x in items]
        if done is None:
            return ray.get(refs)
        index = {ref: i for i, ref in enumerate(refs)}
        out: list[Any] = [None] * len(refs)
        pending, finished = list(refs), 0
        while pending:  # as they finish: a long map reports progress, not one silence
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                i = index[ref]
                out[i] = ray.get(ref)
                finished += 1
                done(i, finished)
        return out


def make_executor(use_ray: bool = False, address: str | None = None,
                  num_cpus: int | None = None) -> Executor:
    """A :class:`RayExecutor` if asked (``use_ray`` or an ``address``), else serial."""
    if use_ray or address:
        return RayExecutor(address, num_cpus)
    return SerialExecutor()


def cpu_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
