"""Continuous trajectory optimisation of a whole plan, in every robot's reachable set.

:func:`optimise_plan` is **projected gradient ascent** on the plan's total objective
``sum_t score(t, q_t)`` (TF by default) over the configurations ``q_1 .. q_{T-1}`` (the
start ``q_0`` is kept). The objective is separable over poses; only the motion limits
couple consecutive ones. Each iteration:

1. the gradient of every pose's score by central finite differences, all poses and
   coordinates in one batched call of the model (``2 m (T - 1)`` configurations);
2. a step of length ``alpha`` (metres, along the gradient scaled to a largest component of
   1), doubled after an accepted step and halved after a rejected one;
3. the projection onto the feasible plans. The feasible set is the intersection of three
   convex sets with closed-form projections: the moves at even steps within the speed
   limit, the moves at odd steps, and the positions inside the strokes and regions. A
   gantry's move is ``|dq| <= v_max dt``; a **mobile base's is its planar distance** (the
   disc, not the box inscribed in it, which the lattice planners search). Dykstra's
   alternating projections bring the step close to the Euclidean projection; one forward
   pass of the environments' own move (:func:`cable_envs.model.moves.team_toward`) then
   makes it exactly feasible;
4. the step is kept only if the total rises, so the value never falls and every plan kept
   is feasible (the start plan is projected the same way first).

Why not SQP: the TF is piecewise smooth (the max-min LP's optimal vertex set switches
along the path), so a quadratic model is poor across the kinks, and a plan has ``m (T -
1)`` variables (472 for eight variables on 60 poses): a dense QP per iteration costs more
than the thousands of batched TF evaluations a gradient step needs. It is a local method:
it is started from the other planners' plans (:class:`TrajOptPlanner`) and keeps the best.
"""

from __future__ import annotations

import time

import numba as nb
import numpy as np
from numpy.typing import NDArray

from cable_envs.model.moves import team_toward
from cable_envs.model.regions import project_planar

from .base import Planner
from .metrics import velocity_violations
from .task import Task

__all__ = ["TRAJOPT_RIVALS", "TrajOptPlanner", "optimise_plan", "project_plan"]

#: the planners whose plans the optimiser starts from (the DP's only where its grid fits)
TRAJOPT_RIVALS = ("dp", "cascaded", "receding", "greedy", "best_static", "static")
#: Dykstra rounds per projection (12 against 40: 5.81 against 5.93 summed mean TF on ten
#: starts, docs/experiments.md; 0, the forward pass alone: 4.68)
DYKSTRA_ROUNDS = 40


@nb.njit(cache=True)
def _project_moves(y, z, parity, vstep, planar):
    """``z``: the Euclidean projection of plan ``y (T, m)`` onto the plans whose moves ``t ->
    t + 1`` with ``t % 2 == parity`` are within the limits, ``y[0]`` fixed. Each pair keeps
    its midpoint and its difference is clipped (a scalar coordinate to ``[-v, v]``, a mobile
    base's planar move to the disc of radius ``v``); the pair with ``y[0]`` moves ``y[1]``."""
    T, m = y.shape
    z[:] = y
    for t in range(parity, T - 1, 2):
        for j in range(m):
            r = planar[j]
            if r == -2:  # a mobile base's y: done with its x
                continue
            w = 1 if r == -1 else 2
            n2 = 0.0
            for k in range(w):
                d = y[t + 1, j + k] - y[t, j + k]
                n2 += d * d
            v = vstep[j]
            if n2 <= v * v:
                continue
            s = v / np.sqrt(n2)
            for k in range(w):
                a, b = y[t, j + k], y[t + 1, j + k]
                d = (b - a) * s
                if t == 0:
                    z[1, j + k] = a + d
                else:
                    mid = 0.5 * (a + b)
                    z[t, j + k], z[t + 1, j + k] = mid - 0.5 * d, mid + 0.5 * d


@nb.njit(cache=True)
def _project_positions(y, z, lo, hi, planar, verts, nv):
    """``z``: ``y`` with rows ``1..T-1`` in the bounds and each mobile base in its region."""
    T, m = y.shape
    z[0] = y[0]
    for t in range(1, T):
        for j in range(m):
            r = planar[j]
            if r == -1:
                z[t, j] = min(max(y[t, j], lo[j]), hi[j])
            elif r >= 0:
                z[t, j], z[t, j + 1] = project_planar(y[t, j], y[t, j + 1], lo[j], hi[j],
                                                      lo[j + 1], hi[j + 1], verts[r], nv[r])


@nb.njit(cache=True)
def _dykstra(x, rounds, vstep, lo, hi, planar, verts, nv):
    """``rounds`` of Dykstra's alternating projections of ``x`` (in place) onto the even
    moves, the odd moves and the positions: it tends to the nearest feasible plan."""
    incr = np.zeros((3,) + x.shape)
    y = np.empty_like(x)
    z = np.empty_like(x)
    for _ in range(rounds):
        for i in range(3):
            y[:] = x + incr[i]
            if i < 2:
                _project_moves(y, z, i, vstep, planar)
            else:
                _project_positions(y, z, lo, hi, planar, verts, nv)
            incr[i] = y - z
            x[:] = z


def project_plan(task: Task, q: NDArray, dykstra: int = DYKSTRA_ROUNDS) -> NDArray[np.float64]:
    """A feasible plan near ``q (T, m)`` (``q[0]`` kept): ``dykstra`` rounds of Dykstra's
    projections onto the three sets of the module docstring, then the forward pass of the
    environments' move toward each pose, which is exactly feasible (the velocity check of
    :func:`agents.metrics.velocity_violations` finds nothing)."""
    vstep, lo, hi, planar, verts, nv = task.problem.motion()
    x = np.array(q, dtype=float)
    _dykstra(x, int(dykstra), vstep, lo, hi, planar, verts, nv)
    # the forward pass: move from each pose toward the next as the envs do
    pos = np.ascontiguousarray(x[:1].copy())
    dq = np.empty_like(pos)
    out = np.empty_like(x)
    out[0] = x[0]
    for t in range(1, len(x)):
        team_toward(pos, np.ascontiguousarray(x[t:t + 1]), vstep, lo, hi, planar, verts, nv, dq)
        out[t] = pos[0]
    return out


def _scores(task: Task, poses: NDArray, q: NDArray) -> NDArray[np.float64]:
    """The objective of configurations ``q (N, m)`` at pose indices ``poses (N,)``."""
    q = task.admissible(q)
    traj = task.trajectory[poses]
    if task.objective == "tf":
        return task.scenario.tension_factor(traj, q)
    mg = task.scenario.capacity_margin(traj, q, task.wrench[poses])
    return np.clip(mg / task.force_scale, -1.0, 1.0)


def optimise_plan(task: Task, plan: NDArray, iterations: int = 300, tol: float = 1e-6
                  ) -> tuple[NDArray[np.float64], float, dict]:
    """``(plan, its value, info)`` after projected gradient ascent from ``plan (T, m)``
    (the module docstring); the value is the sum of the objective over poses ``1 .. T-1``.
    It stops after ``iterations``, where no step raises the total, or after five steps in a
    row that each gain less than ``tol`` per pose.
    ``info``: ``iterations``, ``accepted`` steps, ``evaluations``, ``start_value``."""
    T, m = task.T, task.m
    lo, hi = task.bounds
    scale = float(np.max(hi - lo))
    delta = 1e-6 * scale
    q = np.array(plan, dtype=float)
    if velocity_violations(task, q):  # a feasible start is kept as it is, bit for bit
        q = project_plan(task, q)
    poses = np.arange(1, T)
    cur = _scores(task, poses, q[1:])
    value = float(cur.sum())
    info = {"start_value": value, "iterations": 0, "accepted": 0, "evaluations": T - 1}
    # every pose's 2m probes as one batch: pose index, coordinate, sign
    pp = np.repeat(poses, 2 * m)
    eye = np.kron(np.ones(T - 1), np.concatenate([np.eye(m), -np.eye(m)]).T).T * delta
    alpha = 0.5 * float(task.vstep.min())
    alpha_min = 1e-7 * scale
    stalled = 0
    for it in range(iterations):
        info["iterations"] = it + 1
        probes = np.repeat(q[1:], 2 * m, axis=0) + eye
        f = _scores(task, pp, probes).reshape(T - 1, 2, m)
        grad = (f[:, 0] - f[:, 1]) / (2 * delta)
        info["evaluations"] += len(probes)
        g_max = float(np.abs(grad).max())
        if g_max == 0.0:  # flat everywhere (no closure anywhere near): nothing to follow
            break
        while alpha >= alpha_min:
            trial = q.copy()
            trial[1:] += alpha * grad / g_max
            trial = project_plan(task, trial)
            s = _scores(task, poses, trial[1:])
            info["evaluations"] += T - 1
            new = float(s.sum())
            if new > value + 1e-12:
                gain = new - value
                q, cur, value = trial, s, new
                info["accepted"] += 1
                alpha *= 2.0
                break
            alpha *= 0.5
        else:
            break  # no step of any length raises the total: a (local) maximum
        stalled = stalled + 1 if gain < tol * (T - 1) else 0
        if stalled >= 5:
            break
    return q, value, info


class TrajOptPlanner(Planner):
    """The best plan found: :func:`optimise_plan` from the best ``starts`` plans of the
    other planners (``rivals``, default :data:`TRAJOPT_RIVALS`; the DP only where its grid
    fits) and of any method offered (:meth:`offer`: the benchmark offers every method's
    plan, the policies' too), keeping the best result. Its plan is feasible in the whole
    reachable set (a mobile base's disc) and at least as good as every start, by
    construction; it is not a proven optimum (the velocity-free ceiling bounds it).

    ``info`` after :meth:`reset`: ``value``, ``from`` (the start it grew from),
    ``start_values``, ``evaluations``, ``seconds`` (the starts' planning included) and
    ``optimiser_seconds_per_pose`` (the optimiser's own time over the ``T - 1`` poses).
    """

    name = "trajopt"
    plans_ahead = True

    def __init__(self, rivals: tuple[str, ...] = TRAJOPT_RIVALS, starts: int = 3,
                 iterations: int = 300, points: int = 31) -> None:
        from . import PLANNERS

        unknown = [r for r in rivals if r not in PLANNERS or r == self.name]
        if unknown:
            raise ValueError(f"TrajOptPlanner: rivals must be other planners "
                             f"{sorted(set(PLANNERS) - {self.name})}, got {unknown}")
        for what, v in (("starts", starts), ("iterations", iterations)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"TrajOptPlanner: {what} must be an integer >= 1, got {v!r}")
        self.rivals, self.starts, self.iterations = tuple(rivals), int(starts), int(iterations)
        self.points = points
        self.info: dict = {}
        self._offered: dict[int, dict[str, NDArray]] = {}

    def offer(self, task: Task, plans: dict[str, NDArray]) -> None:
        """Plans for ``task`` made elsewhere: the next :meth:`reset` on it starts from them
        (a rival's instead of planning it again)."""
        self._offered[id(task)] = {k: np.asarray(v, dtype=float) for k, v in plans.items()}

    def reset(self, task: Task) -> None:
        super().reset(task)
        from . import make_planner_on_grid
        from .dp import dp_refusal
        from .polish import plan_value

        t0 = time.perf_counter()
        offered = self._offered.pop(id(task), {})
        starts: dict[str, NDArray] = {}
        for name in self.rivals:  # the DP last: it takes the best of the others' plans
            if name in offered:
                starts[name] = offered[name]
            elif name != "dp":
                starts[name] = make_planner_on_grid(name, self.points).plan(task).q
        if "dp" in self.rivals and "dp" not in offered and dp_refusal(task, self.points) is None:
            # its rivals are this planner's (the default: the DP's own), offered as made, so
            # a cheap set of starts never runs a costly planner inside the DP
            from .dp import DPPlanner

            dp = DPPlanner(points=self.points, rivals=tuple(r for r in self.rivals if r != "dp"))
            dp.offer(task, dict(starts))
            starts = {"dp": dp.plan(task).q, **starts}
        for name, plan in offered.items():
            if name not in starts and plan.shape == (task.T, task.m):
                starts[name] = plan
        values = {k: plan_value(task, p) for k, p in starts.items()}
        order = sorted(starts, key=lambda k: -values[k])[: self.starts]
        best, best_value, best_from, evals = None, -np.inf, None, 0
        t1 = time.perf_counter()
        for name in order:
            q, v, info = optimise_plan(task, starts[name], self.iterations)
            evals += info["evaluations"]
            if v > best_value:
                best, best_value, best_from = q, v, name
        now = time.perf_counter()
        self._q = best
        # the optimiser's own time per pose (the issue's figure), apart from the starts'
        self.info = {"value": best_value, "from": best_from, "start_values": values,
                     "evaluations": evals, "seconds": now - t0,
                     "optimiser_seconds_per_pose": (now - t1) / max(task.T - 1, 1)}

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        # replay the plan; if a driver put the robots elsewhere, head for it
        return self.task.toward(q, self._q[t + 1])
