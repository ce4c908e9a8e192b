"""Lattice of team configurations shared by the DP optimum and the greedy baseline."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .lattice import cells_per_step
from .task import Task

__all__ = ["StrokeGrid", "min_points"]


def min_points(task: Task) -> int:
    """The fewest grid points on the longest axis with which every robot can move one cell
    in a step (the common spacing at most every axis's :attr:`Task.box_vstep`)."""
    lo, hi = task.bounds
    return int(np.ceil((hi - lo).max() / task.box_vstep.min() - 1e-9)) + 1


@dataclass(frozen=True)
class StrokeGrid:
    """``points`` on the longest axis (a stroke, or a side of a region's box): one spacing
    ``h = longest / (points - 1)`` on every axis, shifted so that the task's start is a
    lattice point; a move may change each index by ``radius`` at most, ``radius =
    floor(box_vstep / h)``, so the velocity bound holds exactly on the grid. (For the
    paper's four 1 m strokes: ``points`` per stroke. One spacing keeps a short axis, such
    as a mobile base's 0.2 m strip, from taking as many points as a long one.)

    ``points`` is a minimum: where a stroke is so long (or ``v_max dt`` so short) that a
    step could not move one cell, the grid takes the fewest points that let it
    (:func:`min_points`), so a user's scenario with longer strokes plans on the default.

    ``disc=True`` (the DP): a mobile base's two axes reach the lattice disc of radius
    ``vstep / h`` cells (:attr:`discs`, see :mod:`agents.lattice`) instead of the box."""

    axes: tuple[NDArray[np.float64], ...]
    start: NDArray[np.int64]
    radius: NDArray[np.int64]
    spacing: NDArray[np.float64]
    #: ``{x axis: radius in cells}`` of the mobile bases that move in their disc
    discs: dict = field(default_factory=dict)

    @classmethod
    def for_task(cls, task: Task, points: int = 41, disc: bool = False) -> StrokeGrid:
        if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
            raise ValueError(f"grid points must be an integer >= 2, got {points!r}")
        lo, hi = task.bounds
        points = max(int(points), min_points(task))
        h = np.full(len(lo), (hi - lo).max() / (points - 1))
        radius = cells_per_step(task.box_vstep, h)
        axes, start = [], []
        for j in range(task.m):
            s = task.q_start[j]
            k_lo = int(np.floor((s - lo[j]) / h[j] + 1e-9))
            k_hi = int(np.floor((hi[j] - s) / h[j] + 1e-9))
            axes.append(np.clip(s + h[j] * np.arange(-k_lo, k_hi + 1), lo[j], hi[j]))
            start.append(k_lo)
        discs = {j: float(task.vstep[j] / h[j]) for j in task.disc_axes} if disc else {}
        return cls(tuple(axes), np.array(start, dtype=np.int64), radius, h, discs)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    def positions(self, index: NDArray) -> NDArray[np.float64]:
        """Team configurations of lattice indices ``(..., m)``."""
        index = np.asarray(index)
        return np.stack([self.axes[j][index[..., j]] for j in range(len(self.axes))], axis=-1)
