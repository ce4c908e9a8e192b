"""The decision problem every env, planner and training run poses, defined once.

A :class:`Problem` is the scenario, the time step ``dt``, the robots' speed limit
``v_max``, where the payload's trajectory comes from (a named one, or random ones of a
pace range) and where the robots start. The Gymnasium, vector and PettingZoo envs build
their config from it (:class:`cable_envs.envs.core.EnvConfig`), the planners their
``agents.Task``; its defaults (:data:`DEFAULTS`) are the only copy in the project.

The robots' move is kinematics: :mod:`cable_envs.model.moves` (compiled), with the step
limits :meth:`Problem.step_limits` gives it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import Scenario, load_scenario
from .trajectories import Pace, check_pace

__all__ = ["DEFAULTS", "Problem"]


@dataclass(frozen=True)
class Problem:
    """The decision problem (see the module docstring). Every field is validated.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A built-in scenario name, a scenario TOML path, or a loaded scenario.
    dt : float
        Time between two poses of the trajectory, s.
    v_max : float
        Maximum speed of every robot (a gantry's carriage, a mobile base in the plane), m/s;
        a robot's own ``v_max`` in the scenario file overrides it.
    trajectory : str or None
        A named trajectory; None draws a random one per episode (envs only).
    trajectory_length : int
        Poses of a random (or named) trajectory.
    payload_max_speed, payload_max_turn_rate, payload_tempo : float or (lo, hi)
        The random trajectories' pace: m/s, rad/s and a frequency multiplier; a range is
        drawn once per episode (:func:`cable_envs.trajectories.draw_pace`).
    hard_paths : float
        The share of random episodes on a path of the hard kind
        (:func:`cable_envs.trajectories.draw_hard`) instead.
    initial_positions : array or None
        The team's configuration at the first pose; None: the middle of every stroke.
    random_starts : float
        The share of episodes (envs only) that start instead from a configuration drawn
        uniformly in the robots' ranges (:meth:`draw_start`: the benchmark's starts of
        seed ``s > 0``). A reset given ``initial_positions`` starts there.
    """

    scenario: str | Path | Scenario = "paper"
    dt: float = 0.1
    v_max: float = 0.5
    trajectory: str | None = None
    trajectory_length: int = 100
    payload_max_speed: Pace = 0.2
    payload_max_turn_rate: Pace = 0.5
    payload_tempo: Pace = 1.0
    hard_paths: float = 0.0
    initial_positions: Any = None
    random_starts: float = 0.0

    def __post_init__(self) -> None:
        def bad(field: str, msg: str) -> ValueError:
            return ValueError(f"Problem: {field} {msg}")

        for name in ("dt", "v_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise bad(name, f"must be a positive number, got {v!r}")
        n = self.trajectory_length
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise bad("trajectory_length", f"must be an integer >= 2, got {n!r}")
        if self.trajectory is not None and not isinstance(self.trajectory, str):
            raise bad("trajectory", f"must be a trajectory name or None, got {self.trajectory!r} "
                      "(give poses per episode with reset(options={'trajectory': ...}))")
        for name in ("payload_max_speed", "payload_max_turn_rate", "payload_tempo"):
            try:
                object.__setattr__(self, name, check_pace(getattr(self, name), name))
            except ValueError as exc:
                raise ValueError(f"Problem: {exc}") from None
        h = self.hard_paths
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not 0.0 <= h <= 1.0:
            raise bad("hard_paths", f"must be a number in [0, 1], got {h!r}")
        r = self.random_starts
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0.0 <= r <= 1.0:
            raise bad("random_starts", f"must be a number in [0, 1], got {r!r}")
        if self.initial_positions is not None:
            try:
                start = self.check_start(self.initial_positions)
            except ValueError as exc:
                raise ValueError(f"Problem: {exc}") from None
            object.__setattr__(self, "initial_positions", start)

    # ------------------------------------------------------------ derived
    def load_scenario(self) -> Scenario:
        """The scenario object (loaded once per problem)."""
        s = self.__dict__.get("_scenario")
        if s is None:
            s = self.scenario if isinstance(self.scenario, Scenario) else load_scenario(self.scenario)
            object.__setattr__(self, "_scenario", s)
        return s

    def fingerprint(self) -> str:
        """The scenario's :meth:`~cable_envs.model.Scenario.fingerprint` (computed once)."""
        f = self.__dict__.get("_fingerprint")
        if f is None:
            f = self.load_scenario().fingerprint()
            object.__setattr__(self, "_fingerprint", f)
        return f

    def step_limits(self) -> NDArray[np.float64]:
        """The largest move of each decision variable per step, ``v_max * dt`` (its robot's
        own ``v_max`` where the scenario gives one; a mobile base's is a planar distance)."""
        return self.load_scenario().speed_limits(self.v_max) * self.dt

    def motion(self) -> tuple[NDArray, ...]:
        """The arguments of :func:`cable_envs.model.moves.team_toward` after ``q`` and the
        target: ``(vstep, lo, hi, planar, verts, nv)``."""
        s = self.load_scenario()
        return (self.step_limits(), *s.q_bounds, *s.motion_layout)

    def check_start(self, q: ArrayLike, what: str = "initial_positions") -> NDArray[np.float64]:
        """A start configuration, validated against the scenario's bounds."""
        return self.load_scenario().check_base(np.asarray(q, dtype=float).reshape(-1), what)

    def start(self) -> NDArray[np.float64]:
        """The configuration at the first pose: ``initial_positions``, or mid-stroke."""
        if self.initial_positions is None:
            return self.load_scenario().q_mid
        return np.array(self.initial_positions, dtype=float)

    def draw_start(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """A start drawn uniformly in the robots' ranges (their bounding box), then
        projected into a polygon region where a robot has one: the benchmark's starts of
        seed ``s > 0`` and the envs' ``random_starts``."""
        scen = self.load_scenario()
        lo, hi = scen.base_bounds
        return scen.project(lo + (hi - lo) * rng.random(len(lo)))

    def replace(self, **changes: Any) -> Problem:
        """A copy with some fields changed (validated again)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return Problem(**kw)


#: every default of the decision problem, by field name
DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(Problem)}
