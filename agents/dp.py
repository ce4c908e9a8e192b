"""The global optimum on a lattice, by dynamic programming over the whole trajectory."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from .base import Planner
from .grid import StrokeGrid
from .lattice import refine_repeatedly, solve_lattice_dp
from .task import Task

__all__ = ["DPPlanner"]


class DPPlanner(Planner):
    """Maximises the sum of TF over the whole trajectory (the total reward) on a
    :class:`StrokeGrid` of ``points`` per stroke: no method restricted to that grid can do
    better, so its value (``info["grid_value"]``) is the grid's upper bound.

    ``refine`` times, the path is then re-optimised on a lattice twice as fine within a
    tube of +-4 cells around it (:func:`agents.lattice.refine_in_tube`), which can only
    raise the value: continuous methods are not held to the coarse grid, and the refined
    optimum keeps the DP an upper bound for them in practice (not a proof: a better path
    could lie outside the tube).

    ``info`` after :meth:`reset`: ``value`` (the optimal sum), ``evaluations``,
    ``configs_per_s`` (through the model's batched TF) and ``seconds``.
    """

    name = "dp"
    plans_ahead = True

    def __init__(self, points: int = 41, refine: int = 2, memory_mb: float = 1024.0) -> None:
        if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or refine < 0:
            raise ValueError(f"DPPlanner: refine must be an integer >= 0, got {refine!r}")
        self.points, self.refine, self.memory_mb = points, int(refine), memory_mb
        self.info: dict = {}

    def reset(self, task: Task) -> None:
        super().reset(task)
        t0 = time.perf_counter()
        grid = StrokeGrid.for_task(task, self.points)
        sol = solve_lattice_dp(task.tf, list(grid.axes), grid.start, grid.radius, task.T - 1,
                               self.memory_mb)
        l1, value, evals = refine_repeatedly(task.tf, grid.positions(sol.path), grid.spacing,
                                             task.vstep, *task.bounds, self.refine)
        self._l1 = l1
        self.grid = grid
        self.info = {"grid_value": sol.value, "value": sol.value if value is None else value,
                     "evaluations": sol.evaluations + evals,
                     "configs_per_s": sol.evaluations / max(sol.tf_seconds, 1e-12),
                     "seconds": time.perf_counter() - t0, "grid_shape": grid.shape}

    def act(self, t: int, l1: NDArray[np.float64]) -> NDArray[np.float64]:
        # replay the optimal plan; if a driver put the gantries elsewhere, head for it
        return self.task.toward(l1, self._l1[t + 1])
