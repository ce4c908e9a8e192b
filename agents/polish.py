"""Continuous refinement of a whole plan under the velocity and stroke limits.

:func:`polish_plan` is coordinate ascent over the poses: in turn, the configuration at pose
``t`` moves to the best point of the box its neighbours allow (within ``v_max * dt`` of
the configurations at ``t - 1`` and ``t + 1``, within the strokes), found by the batched
pattern search of :mod:`agents.search`. Each move raises the TF at ``t`` and changes no
other term, and the current point is always a candidate, so the plan's total never falls
and it stays feasible; sweeps repeat until one gains less than ``tol``. It is a local
method: it polishes a plan (the DP's, or the best of every planner's), it does not find a
new basin.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .search import maximise_in_box
from .task import Task

__all__ = ["plan_value", "polish_plan"]


def plan_value(task: Task, plan: NDArray) -> float:
    """The sum of the objective (TF by default) over poses ``1..T-1`` of a plan ``(T, m)``
    (what the DP maximises)."""
    return float(task.path_score(plan)[1:].sum())


def polish_plan(task: Task, plan: NDArray, sweeps: int = 8, tol: float = 1e-7,
                per_axis: int = 3) -> tuple[NDArray[np.float64], float, int]:
    """``(plan, its value, evaluations)`` after coordinate ascent from ``plan`` (see the
    module docstring). ``plan[0]`` (the start) is kept."""
    q = np.array(plan, dtype=float)
    lo, hi = task.bounds
    v = task.box_vstep
    T = task.T
    cur = task.path_score(q)
    evals = T
    for _ in range(sweeps):
        gain = 0.0
        for t in range(1, T):
            a, b = np.maximum(lo, q[t - 1] - v), np.minimum(hi, q[t - 1] + v)
            if t < T - 1:
                a, b = np.maximum(a, q[t + 1] - v), np.minimum(b, q[t + 1] + v)
            a, b = np.minimum(a, q[t]), np.maximum(b, q[t])  # rounding: q[t] stays inside

            def f(c, t=t):
                return task.score(t, c)

            x, val, n = maximise_in_box(f, a, b, x0=q[t], per_axis=per_axis, tol=1e-6)
            evals += n
            if val > cur[t] + 1e-12:
                gain += val - cur[t]
                q[t], cur[t] = x, val
        if gain <= tol:
            break
    return q, float(cur[1:].sum()), evals
