"""Per-trajectory figures of merit of a plan (the benchmark's columns)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from .task import VELOCITY_TOL, Task

__all__ = ["Metrics", "path_metrics", "velocity_violations"]


@dataclass(frozen=True)
class Metrics:
    """What every method reports for one trajectory.

    TF figures are over the ``T - 1`` decided configurations (poses ``1 .. T-1``, the
    environments' rewards), ``-1`` where there is no wrench closure.
    """

    mean_tf: float
    min_tf: float
    final_tf: float
    closure_fraction: float  #: share of decided steps in wrench closure
    steps_to_closure: int | None  #: first pose index in closure (0: the start); None: never
    total_motion: float  #: sum over coordinates and steps of |dq|
    peak_speed: float  #: largest |dq| / dt of any coordinate
    velocity_violations: int  #: (step, robot) pairs over v_max * dt or off a stroke or region
    ms_per_decision: float  #: wall time per decision (a plan-ahead method: total / (T-1))

    def as_dict(self) -> dict:
        return asdict(self)


def velocity_violations(task: Task, q: NDArray) -> int:
    """Count moves faster than ``v_max`` and positions off the strokes in a plan."""
    lo, hi = task.bounds
    d = np.abs(np.diff(q, axis=0))
    planar = task.scenario.motion_layout[0]
    for j in np.flatnonzero(planar >= 0):  # a mobile base: its planar speed
        d[:, j] = np.hypot(d[:, j], d[:, j + 1])
        d[:, j + 1] = 0.0
    fast = int((d > task.vstep + VELOCITY_TOL).sum())
    off = int(((q < lo - VELOCITY_TOL) | (q > hi + VELOCITY_TOL)).sum())
    if task.has_polygons:  # off a polygon region
        off += int((np.abs(task.admissible(q) - q) > VELOCITY_TOL).any(axis=-1).sum())
    return fast + off


def path_metrics(task: Task, q: NDArray, decision_seconds: NDArray | float
                 ) -> tuple[Metrics, NDArray[np.float64]]:
    """Metrics of positions ``q (T, m)`` along ``task``, and the TF at every pose ``(T,)``."""
    q = np.asarray(q, dtype=float)
    if q.shape != (task.T, task.m):
        raise ValueError(f"a plan must have shape (T, m) = {(task.T, task.m)}, got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("a plan has non-finite values of q")
    tf = task.scenario.tension_factor(task.trajectory, task.admissible(q))
    decided = tf[1:]
    closed = np.flatnonzero(tf > 0)
    d = np.abs(np.diff(q, axis=0))
    secs = np.asarray(decision_seconds, dtype=float)
    ms = 1e3 * (float(secs.mean()) if secs.ndim else float(secs) / max(task.T - 1, 1))
    return Metrics(
        mean_tf=float(decided.mean()),
        min_tf=float(decided.min()),
        final_tf=float(tf[-1]),
        closure_fraction=float((decided > 0).mean()),
        steps_to_closure=int(closed[0]) if len(closed) else None,
        total_motion=float(d.sum()),
        peak_speed=float(d.max() / task.dt) if d.size else 0.0,
        velocity_violations=velocity_violations(task, q),
        ms_per_decision=ms,
    ), tf
