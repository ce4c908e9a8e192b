"""Lattice of gantry positions shared by the DP optimum and the greedy baseline."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .lattice import cells_per_step
from .task import Task

__all__ = ["StrokeGrid"]


@dataclass(frozen=True)
class StrokeGrid:
    """``points`` per stroke (spacing ``h = stroke / (points - 1)``), shifted so that the
    task's start is a lattice point; a move may change each index by ``radius`` at most,
    ``radius = floor(v_max dt / h)``, so the velocity bound holds exactly on the grid."""

    axes: tuple[NDArray[np.float64], ...]
    start: NDArray[np.int64]
    radius: NDArray[np.int64]
    spacing: NDArray[np.float64]

    @classmethod
    def for_task(cls, task: Task, points: int = 41) -> StrokeGrid:
        if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
            raise ValueError(f"grid points must be an integer >= 2, got {points!r}")
        lo, hi = task.bounds
        h = (hi - lo) / (points - 1)
        radius = cells_per_step(task.vstep, h)
        if (radius < 1).any():
            need = int(np.ceil(((hi - lo) / task.vstep).max())) + 1
            raise ValueError(f"a {points}-point grid has spacing {h.max():.4g} m, more than "
                             f"v_max * dt = {task.vstep[0]:.4g} m: the gantries could not move "
                             f"on it; use at least {need} points")
        axes, start = [], []
        for j in range(task.m):
            s = task.l1_start[j]
            k_lo = int(np.floor((s - lo[j]) / h[j] + 1e-9))
            k_hi = int(np.floor((hi[j] - s) / h[j] + 1e-9))
            axes.append(np.clip(s + h[j] * np.arange(-k_lo, k_hi + 1), lo[j], hi[j]))
            start.append(k_lo)
        return cls(tuple(axes), np.array(start, dtype=np.int64), radius, h)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    def positions(self, index: NDArray) -> NDArray[np.float64]:
        """Gantry positions of lattice indices ``(..., m)``."""
        index = np.asarray(index)
        return np.stack([self.axes[j][index[..., j]] for j in range(len(self.axes))], axis=-1)
