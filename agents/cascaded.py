"""The paper's cascaded optimisation (section IV.D), with its two recoveries."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .base import Planner
from .search import maximise_in_box
from .task import Task

__all__ = ["RECOVERIES", "CascadedPlanner"]

RECOVERIES = ("explore", "global", "none")


class CascadedPlanner(Planner):
    """Outer: the team configurations for the next pose, within the strokes and ``v_max * dt``
    of the current ones; inner: their TF (the model's closed form or LP). One step ahead.

    The outer optimiser is :func:`agents.search.maximise_in_box` (a batched lattice then
    a compass search): TF is non-smooth and flat (-1) outside closure, so gradient methods
    such as the SQP the paper's MATLAB toolbox offers stall or wander; the pattern search is
    deterministic and needs only batched TF values.

    When no configuration in reach is in wrench closure the paper offers two recoveries:

    - ``"explore"`` (default): exploratory moves. Search boxes of growing radius
      ``k v_max dt`` (``k = 2, 4, 8, ...``) around the current positions at the pose ``k``
      steps ahead, and head for the first closed configuration found at the velocity
      limit; if none is found within the strokes, fall back to the global search.
    - ``"global"``: a global search over the whole stroke box for the best configuration
      at the next pose, then move toward it at the velocity limit.
    - ``"none"``: stay put until closure comes back into reach.
    """

    name = "cascaded"

    def __init__(self, recovery: str = "explore", per_axis: int = 5, tol: float = 1e-4) -> None:
        if recovery not in RECOVERIES:
            raise ValueError(f"CascadedPlanner: recovery must be one of {RECOVERIES}, "
                             f"got {recovery!r}")
        self.recovery, self.per_axis, self.tol = recovery, per_axis, tol
        self.info: dict = {}

    def reset(self, task: Task) -> None:
        super().reset(task)
        self._target: NDArray | None = None
        self.info = {"recovery_steps": 0, "evaluations": 0}

    def _search(self, t: int, lo: NDArray, hi: NDArray, x0: NDArray | None, per_axis: int):
        x, v, n = maximise_in_box(lambda c: self.task.score(t, c), lo, hi, x0, per_axis, self.tol)
        self.info["evaluations"] += n
        return x, v

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        task = self.task
        lo, hi = task.reachable_box(q)
        x, v = self._search(t + 1, lo, hi, q, self.per_axis)
        if v > -1.0 or self.recovery == "none":
            self._target = None
            return x
        self.info["recovery_steps"] += 1
        if self._target is None:
            self._target = self._recovery_target(t, q)
        if self._target is None:
            return q  # no closed configuration anywhere at the next pose: wait
        return task.toward(q, self._target)

    def _recovery_target(self, t: int, q: NDArray) -> NDArray | None:
        task = self.task
        s_lo, s_hi = task.bounds
        if self.recovery == "explore":
            k = 2
            while True:
                lo, hi = task.reachable_box(q, k)
                x, v = self._search(min(t + k, task.T - 1), lo, hi, None, self.per_axis)
                if v > -1.0:
                    return x
                if np.all(lo <= s_lo) and np.all(hi >= s_hi):
                    break  # the whole stroke box was searched: go global at the next pose
                k *= 2
        x, v = self._search(t + 1, s_lo, s_hi, None, 9)
        return x if v > -1.0 else None
