"""The global optimum on a lattice, by dynamic programming over the whole trajectory."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from .base import Planner
from .grid import StrokeGrid
from .lattice import refine_repeatedly, solve_lattice_dp
from .metrics import velocity_violations
from .polish import plan_value, polish_plan
from .task import Task

#: the planners whose plans the DP also starts its polish from (it keeps the best)
RIVALS = ("cascaded", "receding", "greedy", "best_static", "static")

__all__ = ["RIVALS", "DPPlanner", "dp_refusal"]


def dp_refusal(task: Task, points: int = 41, memory_mb: float = 1024.0) -> str | None:
    """Why the DP would refuse ``task`` (its grid does not fit in ``memory_mb``), or None."""
    grid = StrokeGrid.for_task(task, points)
    states = int(np.prod(grid.shape, dtype=np.float64))
    # a few value arrays live at once (the DP's, its running maxima, the TF batch)
    need_mb = 4 * states * 8 / 2**20
    if need_mb <= max(memory_mb, 1.0) * 4:
        return None
    shrink = (memory_mb * 4 / need_mb) ** (1 / task.m)
    fit = max(2, int(np.floor(max(grid.shape) * shrink)))
    return (f"DP: a grid of {' x '.join(map(str, grid.shape))} = {states:.3g} states for "
            f"{task.m} decision variables needs about {need_mb / 1024:.3g} GB, more than its "
            f"memory_mb = {memory_mb:g} allows: use fewer points (about {fit} on the longest "
            "axis fit, if v_max * dt allows that spacing), or another planner; the "
            "velocity-free ceiling bounds every method on any team")


class DPPlanner(Planner):
    """Maximises the sum of TF over the whole trajectory (the total reward) on a
    :class:`StrokeGrid` of ``points`` per stroke: no method restricted to that grid can do
    better, so its value (``info["grid_value"]``) is the grid's upper bound.

    ``refine`` times, the path is then re-optimised on a lattice twice as fine within a
    tube of +-4 cells around it (:func:`agents.lattice.refine_in_tube`), which can only
    raise the value.

    A continuous method is not held to the lattice and can beat that plan, so the DP then
    takes the best of its plan and the plans of ``rivals`` (default :data:`RIVALS`: every
    other planner) and polishes it continuously under the velocity and stroke limits
    (:func:`agents.polish.polish_plan`, which never lowers a plan's value). Its plan is
    therefore at least as good as every other planner's on every task, by construction; it
    is the best plan found, **not a proven optimum** (the velocity-free ceiling bounds every
    method from above). ``rivals=None`` is the lattice DP alone (the training expert: fast,
    and the plans its demonstrations were cached with).

    ``info`` after :meth:`reset`: ``value`` (the plan's sum of TF), ``grid_value`` (the
    lattice optimum), ``polished_from`` (whose plan the polish started from),
    ``start_values``, ``evaluations``, ``configs_per_s`` (through the model's batched TF)
    and ``seconds``.
    """

    name = "dp"
    plans_ahead = True

    def __init__(self, points: int = 41, refine: int = 2, memory_mb: float = 1024.0,
                 rivals: tuple[str, ...] | None = RIVALS) -> None:
        if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or refine < 0:
            raise ValueError(f"DPPlanner: refine must be an integer >= 0, got {refine!r}")
        from . import PLANNERS

        unknown = [r for r in (rivals or ()) if r not in PLANNERS or r == "dp"]
        if unknown:
            raise ValueError(f"DPPlanner: rivals must be other planners {sorted(set(PLANNERS) - {'dp'})}, "
                             f"got {unknown}")
        self.points, self.refine, self.memory_mb = points, int(refine), memory_mb
        self.rivals = None if rivals is None else tuple(rivals)
        self.info: dict = {}
        self._offered: dict[int, dict[str, NDArray]] = {}

    def offer(self, task: Task, plans: dict[str, NDArray]) -> None:
        """Plans for ``task`` already made elsewhere (the benchmark runs every method
        anyway): the next :meth:`reset` on it takes the rivals' from here instead of
        planning them again (the same plans: planners are deterministic), and any other
        method's plan (a policy's) as one more start, so the DP's plan is at least as good
        as every method offered."""
        self._offered[id(task)] = {k: np.asarray(v, dtype=float) for k, v in plans.items()}

    def reset(self, task: Task) -> None:
        super().reset(task)
        t0 = time.perf_counter()
        why = dp_refusal(task, self.points, self.memory_mb)
        if why is not None:
            raise ValueError(why)
        # a mobile base moves in its whole speed disc on the lattice
        grid = StrokeGrid.for_task(task, self.points, disc=True)
        sol = solve_lattice_dp(task.score, list(grid.axes), grid.start, grid.radius, task.T - 1,
                               self.memory_mb, grid.discs)
        q, value, evals = refine_repeatedly(task.score, grid.positions(sol.path), grid.spacing,
                                            task.vstep, *task.bounds, self.refine,
                                            disc_axes=task.disc_axes)
        self.grid = grid
        self.info = {"grid_value": sol.value, "value": sol.value if value is None else value,
                     "evaluations": sol.evaluations + evals,
                     "configs_per_s": sol.evaluations / max(sol.tf_seconds, 1e-12),
                     "seconds": time.perf_counter() - t0, "grid_shape": grid.shape}
        self._q = q
        if self.rivals is None:  # the lattice DP alone (the training expert)
            return
        # the best of its own plan and every rival's, polished continuously: a plan no
        # other planner beats, and one no longer held to the lattice
        from . import make_planner_on_grid

        starts = {"dp": q}
        offered = self._offered.pop(id(task), {})
        for name in self.rivals:
            starts[name] = (offered[name] if name in offered
                            else make_planner_on_grid(name, self.points).plan(task).q)
        for name, plan in offered.items():  # other methods' plans (a benchmark's policies)
            if name not in starts and plan.shape == q.shape:
                starts[name] = plan
        values = {k: plan_value(task, p) for k, p in starts.items()}
        first = max(starts, key=lambda k: (values[k], k == "dp"))
        polished, total, n_polish = polish_plan(task, starts[first])
        if not task.box_moves and velocity_violations(task, polished):
            # a start off the planners' box (a policy moving a mobile base along the whole
            # disc) can lead the box-wise polish off the disc: keep the start as it was
            polished, total = starts[first], values[first]
        self._q = polished
        self.grid = grid
        self.info = {"grid_value": sol.value, "refined_value": sol.value if value is None else value,
                     "value": total, "polished_from": first, "start_values": values,
                     "evaluations": sol.evaluations + evals + n_polish,
                     "configs_per_s": sol.evaluations / max(sol.tf_seconds, 1e-12),
                     "seconds": time.perf_counter() - t0, "grid_shape": grid.shape}

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        # replay the optimal plan; if a driver put the gantries elsewhere, head for it
        return self.task.toward(q, self._q[t + 1])
