"""Receding-horizon optimisation (beyond the paper): plan H steps ahead, apply the first."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cable_envs.model.moves import team_toward

from .base import Planner
from .lattice import refine_repeatedly, solve_lattice_dp
from .search import SOBOL_POINTS, sobol_points
from .task import Task

__all__ = ["MAX_CONFIGS", "RecedingHorizonPlanner"]

#: the most configurations one decision may evaluate (the paper's default needs 313,749)
MAX_CONFIGS = 1_000_000


def _cost(H: int, sub: int, m: int) -> int:
    return sum((2 * h * sub + 1) ** m for h in range(1, H + 1))


class RecedingHorizonPlanner(Planner):
    """At each step, the best ``H``-step sequence of team configurations against the known
    path ahead (maximum sum of TF), of which the first move is applied.

    The ``H``-step problem is solved exactly on a local lattice centred on the current
    positions with spacing ``v_max dt / substeps``, so every move of up to ``substeps``
    lattice cells per axis respects the velocity limit (a mobile base's, of up to
    ``substeps`` cells in the plane: its lattice disc, not the box inside it); it is the global DP
    (:func:`agents.lattice.solve_lattice_dp`) restricted to ``H`` stages, evaluating
    ``sum_h (2 h substeps + 1)^m`` configurations per decision (313,000 for 4 gantries,
    H = 5, substeps = 2). The plan is then re-optimised ``refine`` times on a lattice
    twice as fine in a tube of +-2 cells around it, as the DP optimum is.

    A team with more decision variables (``(2 H substeps + 1)^m`` grows fast: 21^8 for
    four mobile bases) plans on what fits in :data:`MAX_CONFIGS` configurations per
    decision: ``substeps`` then ``horizon`` shrink (to 1 and 2 for eight variables).

    Where not even one stage fits (``3^m > MAX_CONFIGS``: 16 variables, eight masts), the
    plan is a straight drive: each of a seeded Sobol sample of targets in the box reachable
    in ``H`` steps (and staying put, and the last decision's target, so a plan can keep its
    course) is driven toward at the velocity limit for ``H`` steps, the best sum of TF wins
    and its first move is applied.
    """

    name = "receding"

    def __init__(self, horizon: int = 5, substeps: int = 2, refine: int = 3) -> None:
        for what, v, least in (("horizon", horizon, 1), ("substeps", substeps, 1),
                               ("refine", refine, 0)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
                raise ValueError(f"RecedingHorizonPlanner: {what} must be an integer >= "
                                 f"{least}, got {v!r}")
        self.horizon, self.substeps, self.refine = int(horizon), int(substeps), int(refine)
        self.info: dict = {}

    def reset(self, task: Task) -> None:
        super().reset(task)
        self.info = {"evaluations": 0}
        self._target: NDArray | None = None

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        task = self.task
        H, sub = self.horizon, self.substeps
        if _cost(1, 1, task.m) > MAX_CONFIGS:
            return self._drive(t, q, min(H, task.T - 1 - t))
        while _cost(H, sub, task.m) > MAX_CONFIGS and (sub > 1 or H > 1):
            sub, H = (sub - 1, H) if sub > 1 else (sub, H - 1)
        H = min(H, task.T - 1 - t)
        lo, hi = task.bounds
        # spacing v dt / substeps on every axis; a mobile base's moves are the lattice disc
        # of radius ``substeps`` cells (its whole speed disc), a gantry's the interval
        h = task.vstep / sub
        discs = {j: float(sub) for j in task.disc_axes}
        axes, start = [], []
        for j in range(task.m):
            k = np.arange(-H * sub, H * sub + 1)
            pts = q[j] + h[j] * k
            keep = (pts >= lo[j] - 1e-12) & (pts <= hi[j] + 1e-12)
            axes.append(np.clip(pts[keep], lo[j], hi[j]))
            start.append(int(np.flatnonzero(k[keep] == 0)[0]))
        stage = lambda s, c: task.score(t + s, c)  # noqa: E731
        sol = solve_lattice_dp(stage, axes, np.array(start), np.full(task.m, sub), H,
                               discs=discs)
        path = np.stack([axes[j][sol.path[:, j]] for j in range(task.m)], axis=1)
        # finer lattices in a tube around the plan
        path, _, evals = refine_repeatedly(stage, path, h, task.vstep, lo, hi, self.refine,
                                           half_cells=2, disc_axes=task.disc_axes)
        self.info["evaluations"] += sol.evaluations + evals
        return path[1]

    def _drive(self, t: int, q: NDArray[np.float64], H: int) -> NDArray[np.float64]:
        """The straight-drive plan for a team too large for a lattice (see the class)."""
        task = self.task
        lo, hi = task.reachable_box(q, H)
        keep = [q] if self._target is None else [q, np.clip(self._target, lo, hi)]
        targets = task.admissible(np.vstack([*keep, sobol_points(lo, hi, SOBOL_POINTS, seed=t)]))
        targets = np.ascontiguousarray(targets)
        pos = np.tile(q, (len(targets), 1))
        dq = np.empty_like(pos)
        motion = task.problem.motion()
        total = np.zeros(len(targets))
        first = None
        for h in range(1, H + 1):
            team_toward(pos, targets, *motion, dq)  # every row one step, in place
            total += task.score(t + h, pos)
            if first is None:
                first = pos.copy()
        self.info["evaluations"] += H * len(targets)
        best = int(np.argmax(total))
        self._target = targets[best]  # a candidate again next step: the plan keeps its course
        return first[best]
