"""The planning problem: one scenario, one payload trajectory, the gantries' limits.

A :class:`Task` is what every planner, the environments' drivers and the benchmark share,
so a method is always compared with another on the same poses, start and limits.
Semantics are the environments' (DESIGN.md): the configuration at pose 0 is the start
(``initial_positions``, default mid-stroke); at each step ``t -> t + 1`` a planner picks the
gantry positions for pose ``t + 1``, each within ``v_max * dt`` of the current one and
within its stroke; that configuration's TF is the step's reward.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cable_envs.model import Scenario, load_scenario
from cable_envs.problem import DEFAULTS, Problem, move_toward
from cable_envs.trajectories import is_trajectory_file, make_trajectory, resolve_trajectory

__all__ = ["VELOCITY_TOL", "Task", "make_task"]

#: slack on the velocity bound when checking a plan (float rounding, not a real move)
VELOCITY_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Task:
    """One planning problem. Use :func:`make_task` to build one from names or files."""

    scenario: Scenario
    trajectory: NDArray[np.float64]  #: ``(T, 3)`` payload poses
    dt: float = DEFAULTS["dt"]
    v_max: float = DEFAULTS["v_max"]
    initial_positions: NDArray[np.float64] | None = None  #: default mid-stroke
    name: str = "custom"
    l1_start: NDArray[np.float64] = field(init=False, repr=False)
    problem: Problem = field(init=False, repr=False)  #: the problem this task is one case of

    def __post_init__(self) -> None:
        s = self.scenario
        if not s.is_gantry_only:
            raise ValueError("planners need a scenario whose robots are all gantries, got "
                             f"{[a.kind for a in s.robots]}")
        try:
            problem = Problem(s, self.dt, self.v_max, initial_positions=self.initial_positions)
        except ValueError as exc:
            raise ValueError(str(exc).replace("Problem:", "Task:", 1)) from None
        object.__setattr__(self, "problem", problem)
        traj = resolve_trajectory(self.trajectory, s.arena)
        object.__setattr__(self, "trajectory", traj)
        object.__setattr__(self, "l1_start", problem.start())

    @property
    def T(self) -> int:
        """Number of poses (``T - 1`` decisions)."""
        return len(self.trajectory)

    @property
    def m(self) -> int:
        return self.scenario.num_agents

    @property
    def vstep(self) -> NDArray[np.float64]:
        """Largest carriage move per step, ``v_max * dt`` for every gantry."""
        return self.problem.step_limits()

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.scenario.base_bounds

    def reachable_box(self, l1: ArrayLike, steps: int = 1) -> tuple[NDArray, NDArray]:
        """Positions reachable from ``l1`` in ``steps`` steps: a box, clipped to the strokes."""
        lo, hi = self.bounds
        l1 = np.asarray(l1, dtype=float)
        return np.maximum(lo, l1 - steps * self.vstep), np.minimum(hi, l1 + steps * self.vstep)

    def toward(self, l1: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
        """One step from ``l1`` toward ``target`` at the velocity limit (per axis)."""
        q = np.array(l1, dtype=float).reshape(1, self.m)
        lo, hi = self.bounds
        target = np.ascontiguousarray(np.asarray(target, dtype=float).reshape(1, self.m))
        move_toward(q, target, self.vstep, lo, hi, np.empty_like(q))  # the envs' move
        return q[0]

    def tf(self, t: int, l1: ArrayLike) -> NDArray[np.float64]:
        """TF of candidate positions ``l1 (N, m)`` at pose ``t`` (-1 outside closure)."""
        cand = np.ascontiguousarray(np.asarray(l1, dtype=float).reshape(-1, self.m))
        return self.scenario.tension_factor(self.trajectory[t][None], cand)


def make_task(trajectory: str | Path | ArrayLike = "paper",
              scenario: str | Path | Scenario = DEFAULTS["scenario"],
              T: int | None = None, dt: float = DEFAULTS["dt"], v_max: float = DEFAULTS["v_max"],
              initial_positions: ArrayLike | None = None, name: str | None = None) -> Task:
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
    return Task(scen, trajectory, dt, v_max, initial_positions, label)
