"""Greedy baseline: the best neighbouring lattice configuration one step ahead."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .base import Planner
from .grid import StrokeGrid
from .lattice import neighbour_offsets
from .search import MAX_LATTICE, SOBOL_POINTS, sobol_points
from .task import Task

__all__ = ["GreedyPlanner"]


class GreedyPlanner(Planner):
    """At each step, the reachable configuration on the DP's grid with the highest TF at
    the next pose (ties: the smaller move). Myopic by construction.

    A team whose grid neighbourhood would exceed :data:`agents.search.MAX_LATTICE`
    configurations (``3^16`` for eight masts) takes instead the best of a seeded Sobol
    sample of :data:`agents.search.SOBOL_POINTS` configurations in its reachable box (and
    staying put)."""

    name = "greedy"

    def __init__(self, points: int = 41) -> None:
        self.points = points

    def reset(self, task: Task) -> None:
        super().reset(task)
        self.grid = StrokeGrid.for_task(task, self.points)
        self._sampled = float(np.prod(2.0 * self.grid.radius + 1)) > MAX_LATTICE
        if self._sampled:
            return
        self._offsets = neighbour_offsets(self.grid.radius)
        self._index = self.grid.start.copy()

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._sampled:
            lo, hi = self.task.reachable_box(q)
            pos = self.task.admissible(np.vstack([q, sobol_points(lo, hi, SOBOL_POINTS, seed=t)]))
            return pos[int(np.argmax(self.task.score(t + 1, pos)))]
        g = self.grid
        if not np.allclose(g.positions(self._index), q, atol=1e-9):
            # driven from off the grid: continue from the nearest grid point in reach
            self._index = np.array([int(np.argmin(np.abs(a - x))) for a, x in zip(g.axes, q)])
        cand = self._index + self._offsets
        ok = np.all((cand >= 0) & (cand < np.array(g.shape)), axis=1)
        cand = cand[ok]
        pos = g.positions(cand)
        lo, hi = self.task.reachable_box(q)
        ok = np.all((pos >= lo - 1e-9) & (pos <= hi + 1e-9), axis=1)
        cand, pos = cand[ok], pos[ok]
        best = int(np.argmax(self.task.score(t + 1, pos)))
        self._index = cand[best]
        return pos[best]
