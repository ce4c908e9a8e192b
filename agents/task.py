"""The planning problem: one scenario, one payload trajectory, the robots' limits.

A :class:`Task` is what every planner, the environments' drivers and the benchmark share,
so a method is always compared with another on the same poses, start and limits.
Semantics are the environments' (docs/design.md): the configuration at pose 0 is the start
(``initial_positions``, default mid-stroke); at each step ``t -> t + 1`` a planner picks the
team's configuration ``q`` for pose ``t + 1`` (every gantry within ``v_max * dt`` of its
current position and within its stroke; every mobile base within ``v_max * dt`` in the
plane and within its region); that configuration's TF is the step's reward.

The one-step planners (greedy, cascaded) search boxes of configurations. For a gantry team
the reachable set *is* a box; a mobile base's is a disc, so they search the largest box
inside it (:attr:`Task.box_vstep`: ``v_max dt / sqrt(2)`` per axis), which keeps every plan
feasible at the price of slower straight moves. The planners that plan ahead (the DP, the
receding horizon and the trajectory optimiser) plan in the disc (:attr:`Task.disc_axes`).
Candidates outside a polygon region are evaluated, and returned, at their nearest point
inside it (:meth:`Task.admissible`): the projection never lengthens a move, so a feasible
plan stays feasible.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cable_envs.model import Scenario, load_scenario
from cable_envs.model.moves import team_toward
from cable_envs.problem import DEFAULTS, Problem
from cable_envs.trajectories import is_trajectory_file, make_trajectory, resolve_trajectory

__all__ = ["OBJECTIVES", "VELOCITY_TOL", "Task", "default_objective", "make_task"]

#: what a planner may maximise (:attr:`Task.objective`)
OBJECTIVES = ("tf", "margin")



def default_objective(scenario: Scenario) -> str:
    """What a scenario's planners and evaluations maximise by default: ``"margin"`` for a
    loaded scenario with finite tension limits (what it must hold), else ``"tf"``."""
    loaded = scenario.loads.is_loaded and bool(np.all(np.isfinite(scenario.tension_limits[1])))
    return "margin" if loaded else "tf"


#: slack on the velocity bound when checking a plan (float rounding, not a real move)
VELOCITY_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Task:
    """One planning problem. Use :func:`make_task` to build one from names or files."""

    scenario: Scenario
    trajectory: NDArray[np.float64]  #: ``(T, pose_dim)`` payload poses
    dt: float = DEFAULTS["dt"]
    v_max: float = DEFAULTS["v_max"]
    initial_positions: NDArray[np.float64] | None = None  #: default mid-stroke
    name: str = "custom"
    #: what the planners maximise: "tf" (the paper's), or "margin" (the capacity margin
    #: over the force scale, clipped to [-1, 1]: the envs' reward for a loaded scenario;
    #: its sign is feasibility, so it is feasibility first, then margin)
    objective: str = "tf"
    q_start: NDArray[np.float64] = field(init=False, repr=False)
    problem: Problem = field(init=False, repr=False)  #: the problem this task is one case of

    def __post_init__(self) -> None:
        s = self.scenario
        if s.dof == 0:
            raise ValueError(f"Task: scenario {s.name!r} has no robot that moves (only fixed "
                             "winches): there is nothing to plan")
        try:
            problem = Problem(s, self.dt, self.v_max, initial_positions=self.initial_positions)
        except ValueError as exc:
            raise ValueError(str(exc).replace("Problem:", "Task:", 1)) from None
        object.__setattr__(self, "problem", problem)
        traj = resolve_trajectory(self.trajectory, s.arena)
        object.__setattr__(self, "trajectory", traj)
        object.__setattr__(self, "q_start", problem.start())
        self._check_objective()

    def _check_objective(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"Task: objective must be one of {OBJECTIVES}, got {self.objective!r}")
        if self.objective == "margin" and not np.all(np.isfinite(self.scenario.tension_limits[1])):
            raise ValueError(f"Task: objective 'margin' needs finite tension limits; scenario "
                             f"{self.scenario.name!r} gives none (tension = [f_min, f_max])")

    @classmethod
    def of(cls, problem: Problem, trajectory: ArrayLike, name: str = "custom",
           start: ArrayLike | None = None, objective: str = "tf") -> Task:
        """The task of ``problem`` along ``trajectory`` (its scenario, limits and start, or
        ``start`` instead): the problem is passed down, not built again."""
        if start is not None:
            problem = problem.replace(initial_positions=start)
        s = problem.load_scenario()
        if s.dof == 0:
            raise ValueError(f"Task: scenario {s.name!r} has no robot that moves (only fixed "
                             "winches): there is nothing to plan")
        self = cls.__new__(cls)
        for k, v in (("scenario", s), ("trajectory", resolve_trajectory(trajectory, s.arena)),
                     ("dt", problem.dt), ("v_max", problem.v_max),
                     ("initial_positions", problem.initial_positions), ("name", name),
                     ("problem", problem), ("q_start", problem.start()),
                     ("objective", objective)):
            object.__setattr__(self, k, v)
        self._check_objective()
        return self

    @property
    def T(self) -> int:
        """Number of poses (``T - 1`` decisions)."""
        return len(self.trajectory)

    @property
    def m(self) -> int:
        """Length of the team's configuration ``q`` (the number of gantries of a gantry
        team; a mobile base counts 2, a fixed winch 0)."""
        return self.scenario.dof

    @property
    def vstep(self) -> NDArray[np.float64]:
        """Largest move per step of each coordinate, ``v_max * dt`` (a mobile base's is its
        planar distance)."""
        return self.problem.step_limits()

    @property
    def box_vstep(self) -> NDArray[np.float64]:
        """Per-axis limits of the largest box of moves inside the reachable set: ``vstep``
        for a gantry, ``vstep / sqrt(2)`` for each axis of a mobile base (see the module
        docstring). What the box-searching planners use."""
        planar = self.scenario.motion_layout[0]
        v = self.vstep
        return np.where(planar == -1, v, v / np.sqrt(2.0))

    @property
    def disc_axes(self) -> tuple[int, ...]:
        """The x coordinate of each mobile base (its y follows): the axis pairs whose move
        is limited in the plane, to the disc of radius :attr:`vstep`."""
        planar = self.scenario.motion_layout[0]
        return tuple(int(j) for j in np.flatnonzero(planar >= 0))

    @property
    def box_moves(self) -> bool:
        """Whether every coordinate moves on its own (a gantry team): the reachable set is
        then exactly the box of :attr:`vstep`."""
        return bool(np.all(self.scenario.motion_layout[0] == -1))

    @property
    def has_polygons(self) -> bool:
        """Whether a mobile base's region is a polygon (candidates need projecting)."""
        return self.scenario.has_polygons

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.scenario.base_bounds

    def admissible(self, q: ArrayLike) -> NDArray[np.float64]:
        """Configurations ``(..., m)`` clipped to the bounds and projected into the mobile
        bases' regions (the identity inside them)."""
        return self.scenario.project(q)

    def reachable_box(self, q: ArrayLike, steps: int = 1) -> tuple[NDArray, NDArray]:
        """A box of configurations reachable from ``q`` in ``steps`` steps (all of them for
        a gantry team; see :attr:`box_vstep`), clipped to the bounds."""
        lo, hi = self.bounds
        q = np.asarray(q, dtype=float)
        v = self.box_vstep
        return np.maximum(lo, q - steps * v), np.minimum(hi, q + steps * v)

    def toward(self, q: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
        """One step from ``q`` toward ``target`` at the velocity limit: the envs' move
        (:func:`cable_envs.model.moves.team_toward`)."""
        q = np.array(q, dtype=float).reshape(1, self.m)
        target = np.ascontiguousarray(np.asarray(target, dtype=float).reshape(1, self.m))
        team_toward(q, target, *self.problem.motion(), np.empty_like(q))
        return q[0]

    @property
    def wrench(self) -> NDArray[np.float64]:
        """The wrench ``(T, wrench_dim)`` every pose requires (:meth:`Scenario.required_wrench`)."""
        w = self.__dict__.get("_wrench")
        if w is None:
            w = self.scenario.required_wrench(self.trajectory, self.dt)
            object.__setattr__(self, "_wrench", w)
        return w

    @property
    def force_scale(self) -> float:
        """The largest finite tension limit (N): the margin objective's unit."""
        fmax = self.scenario.tension_limits[1]
        finite = fmax[np.isfinite(fmax)]
        return float(finite.max()) if finite.size else 1.0

    def score(self, t: int, q: ArrayLike) -> NDArray[np.float64]:
        """The objective of candidate configurations ``q (N, m)`` at pose ``t``: their TF,
        or their capacity margin over :attr:`force_scale` clipped to [-1, 1] (see
        :attr:`objective`). What every planner maximises."""
        if self.objective == "tf":
            return self.tf(t, q)
        cand = np.ascontiguousarray(np.asarray(q, dtype=float).reshape(-1, self.m))
        if self.has_polygons:
            cand = self.admissible(cand)
        mg = self.scenario.capacity_margin(self.trajectory[t][None], cand, self.wrench[t])
        return np.clip(mg / self.force_scale, -1.0, 1.0)

    def path_score(self, q: ArrayLike) -> NDArray[np.float64]:
        """The objective at every pose ``(T,)`` of a plan ``q (T, m)``."""
        q = self.admissible(np.asarray(q, dtype=float))
        if self.objective == "tf":
            return self.scenario.tension_factor(self.trajectory, q)
        mg = self.scenario.capacity_margin(self.trajectory, q, self.wrench)
        return np.clip(mg / self.force_scale, -1.0, 1.0)

    def tf(self, t: int, q: ArrayLike) -> NDArray[np.float64]:
        """TF of candidate configurations ``q (N, m)`` at pose ``t`` (-1 outside closure;
        a candidate outside a polygon region is scored at :meth:`admissible`'s point)."""
        cand = np.ascontiguousarray(np.asarray(q, dtype=float).reshape(-1, self.m))
        if self.has_polygons:
            cand = self.admissible(cand)
        return self.scenario.tension_factor(self.trajectory[t][None], cand)


def make_task(trajectory: str | Path | ArrayLike = "paper",
              scenario: str | Path | Scenario = DEFAULTS["scenario"],
              T: int | None = None, dt: float = DEFAULTS["dt"], v_max: float = DEFAULTS["v_max"],
              initial_positions: ArrayLike | None = None, name: str | None = None,
              objective: str = "tf") -> Task:
    """A :class:`Task` from a named trajectory (with ``T`` poses if given), a ``.npy``/``.csv``
    file of poses or an array, and a built-in scenario name or a scenario TOML path."""
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if isinstance(trajectory, str) and not is_trajectory_file(trajectory):
        label = name or trajectory
        trajectory = make_trajectory(trajectory, T)
    else:
        label = name or (Path(trajectory).stem if isinstance(trajectory, (str, Path)) else "custom")
        if T is not None:
            raise ValueError("make_task: T applies to named trajectories only")
    return Task(scen, trajectory, dt, v_max, initial_positions, label, objective)
