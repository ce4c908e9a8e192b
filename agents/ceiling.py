"""The velocity-free ceiling: the best TF at each pose with no speed limit.

A velocity-limited method picks one configuration per pose, each within ``v_max * dt`` of
the last; with no limit each pose could have its own best configuration. So the mean of
the per-pose best TF bounds every method's mean TF from above (the start, pose 0, is not
decided and not counted, as in :func:`agents.metrics.path_metrics`).

The per-pose best is found by search: a lattice of ``n`` points per axis over the whole box
of configurations (one batched TF call per pose), then the pattern search of
:mod:`agents.search` from the best lattice point (with more than four variables, also
from the neighbouring poses' bests, forward and back, as the best moves continuously
along a path). It runs at
lattices of increasing ``n`` (``levels``) and reports each level's mean: the search has
converged when the last levels agree (``converged``: within ``tol``). Each level's per-pose
value is the best found so far (a finer lattice can only add candidates), so the sequence
never falls. With more than four variables the lattices are coarse (5 points per axis for
eight) and can stay apart; the last level's sweeps are then repeated until one gains less
than ``tol / 2`` (each repeat is listed in ``levels`` again), so ``converged`` there says
the search is stationary, a weaker statement than lattices that agree.

A TF with more cables costs more (its kernel visits C(cables, wrench dimension) subsets:
20 for ``paper6``'s six planar cables, against 4 for four): the lattice budget is divided
by that ratio, down to 5 points per axis at the least, and the searches then also climb
from the lattice's next-best points. On ``paper6`` (T = 20) that ran 4-5x faster and
found as much or more (0.6643 against 0.6625 on ``fast_eight``, 0.6017 against 0.6009 on
``sprint_eight``, 0.8273 against 0.8269 on ``figure_eight``). Other methods' plans
(``starts``; the benchmark passes every method's) are candidates at every pose, so the
ceiling is at least each of them, pose by pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import comb

import numpy as np
from numpy.typing import NDArray

from .search import lattice_points, maximise_in_box
from .task import Task

__all__ = ["CEILING_LEVELS", "MAX_CANDIDATES", "TOP_STARTS", "Ceiling", "velocity_free_ceiling"]

#: lattice points per axis of the successive searches
CEILING_LEVELS = (7, 13, 19, 25)
#: candidates a pose and lattice, at most, where a TF costs what four planar cables' does;
#: with more cables it costs about C(cables, wrench dimension) / 4 times more (the subsets
#: its kernel visits), and the budget is divided by that
MAX_CANDIDATES = 4e5
#: where that makes the lattice coarser, the searches also climb from this many more of the
#: lattice's best points (the best basin may not hold its best point), if a climb's own
#: 2-point lattice is small (up to 8 variables)
TOP_STARTS = 3


@dataclass
class Ceiling:
    """The per-pose best TF ``(T,)`` (pose 0: the start's own TF), each level's mean over
    poses ``1..T-1``, and whether the last two agree within ``tol``."""

    tf: NDArray[np.float64]
    level_means: list[float]
    levels: tuple[int, ...]
    converged: bool

    @property
    def mean_tf(self) -> float:
        return float(self.tf[1:].mean())


def velocity_free_ceiling(task: Task, levels: tuple[int, ...] = CEILING_LEVELS,
                          tol: float = 2e-3, starts: Sequence[NDArray] = ()) -> Ceiling:
    """The ceiling of ``task`` (see the module docstring). ``starts``: plans ``(T, m)`` of
    other methods, whose configurations are candidates at every pose too (so the ceiling
    is at least each of them, pose by pose, by construction)."""
    lo, hi = task.bounds
    T = task.T
    # at most MAX_CANDIDATES a pose and lattice, in four-cable TFs: fewer points per axis
    # for more variables (paper6, six cables: 8 to 6 points, the search from more starts)
    # (never below 5 points: on gantry8, 8 variables, 3 points lost 0.7% of the ceiling)
    sc = task.scenario
    cost = max(1.0, comb(sc.num_cables, sc.wrench_dim) / 4)
    full = max(2, int(np.floor(MAX_CANDIDATES ** (1 / len(lo)))))
    cap = max(min(full, 5), int(np.floor((MAX_CANDIDATES / cost) ** (1 / len(lo)))))
    tops = TOP_STARTS if cap < full and len(lo) <= 8 else 0
    levels = tuple(dict.fromkeys(min(n, cap) for n in levels))
    if len(levels) < 2:  # many variables: two lattices still, so convergence can show
        levels = tuple(range(max(2, cap - 2), cap + 1))
    if len(levels) < 2:  # 16 variables and up: the 2-point lattice, swept twice
        levels = (levels[0], levels[0])
    best = np.full(T, -1.0)
    best[0] = float(task.score(0, task.q_start[None])[0])
    arg = np.tile(task.q_start, (T, 1))
    plans = [np.asarray(q, dtype=float) for q in starts]
    for q in plans:
        if q.shape != (T, len(lo)):
            raise ValueError(f"velocity_free_ceiling: a start plan must have shape "
                             f"({T}, {len(lo)}), got {q.shape}")
    for t in range(1, T):
        if plans:
            cand = np.stack([q[t] for q in plans])
            vals = task.score(t, cand)
            k = int(np.argmax(vals))
            if vals[k] > best[t]:
                best[t], arg[t] = float(vals[k]), cand[k]
    means = []
    many = len(lo) > 4 or not task.box_moves  # (a mobile base: a narrow, long region)
    for n in levels:
        cand = lattice_points(lo, hi, n)
        for t in range(1, T):
            vals = task.score(t, cand)
            k = int(np.argmax(vals))
            x0 = cand[k] if vals[k] > best[t] else arg[t]

            def f(c, t=t):
                return task.score(t, c)

            x, v, _ = maximise_in_box(f, lo, hi, x0=x0, per_axis=2, tol=1e-5)
            if v > best[t]:
                best[t], arg[t] = v, x
            if many:  # a coarse lattice in many variables: climb from the last pose's best too
                x, v, _ = maximise_in_box(f, lo, hi, x0=arg[t - 1], per_axis=2, tol=1e-5)
                if v > best[t]:
                    best[t], arg[t] = v, x
            if tops:  # and from the lattice's next best points (other basins)
                for j in np.argsort(vals)[::-1][1:1 + tops]:
                    x, v, _ = maximise_in_box(f, lo, hi, x0=cand[j], per_axis=2, tol=1e-5)
                    if v > best[t]:
                        best[t], arg[t] = v, x
        if many:  # and back along the path, from the next pose's best
            for t in range(T - 2, 0, -1):
                x, v, _ = maximise_in_box(lambda c, t=t: task.score(t, c), lo, hi, x0=arg[t + 1],
                                          per_axis=2, tol=1e-5)
                if v > best[t]:
                    best[t], arg[t] = v, x
        means.append(float(best[1:].mean()))
    done = list(levels)
    while many and len(done) < len(levels) + 6 and abs(means[-1] - means[-2]) > tol / 2:
        # a coarse lattice in many variables leaves the levels apart: more sweeps from the
        # neighbours' bests at the last level, until one gains less than tol / 2
        for t in list(range(1, T)) + list(range(T - 2, 0, -1)):
            for x0 in (arg[t - 1], arg[min(t + 1, T - 1)]):
                x, v, _ = maximise_in_box(lambda c, t=t: task.score(t, c), lo, hi, x0=x0,
                                          per_axis=2, tol=1e-5)
                if v > best[t]:
                    best[t], arg[t] = v, x
        means.append(float(best[1:].mean()))
        done.append(done[-1])
    converged = len(means) >= 2 and abs(means[-1] - means[-2]) <= tol
    return Ceiling(best, means, tuple(done), converged)
