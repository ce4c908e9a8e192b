"""The one timing helper of the speed tables (``cable-envs speed``)."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["best_of"]


def best_of(fn: Callable[[], object], repeats: int = 5) -> float:
    """The shortest wall time of ``repeats`` calls of ``fn`` (seconds): on a shared machine
    the best run is the one least disturbed."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
