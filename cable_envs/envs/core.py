"""The env core: ``N`` environments as arrays, stepped by named parts.

:class:`TransportCore` is the one core behind the Gymnasium envs (``N = 1``), the
``VectorEnv`` and the PettingZoo envs, for any team of robots (gantries, mobile bases,
fixed winches), so all of them give the same numbers for the same seeds and actions by
construction. A step is, in order (docs/design.md):

1. **move** the team (:func:`cable_envs.envs.parts.team_move`, which moves each robot by
   :func:`cable_envs.model.moves.team_toward`): at most its step limit, within its range or
   region;
2. **advance** the payload to its next pose;
3. **evaluate** the new configuration there: closure, TF, tensions, cable geometry;
4. **observe**: the observation parts (:mod:`cable_envs.envs.observations`: pose, path,
   q, cables, tf; optional probe, ahead; a user's registered parts);
5. **reward**: ``sum(weight * term)`` over the named terms of ``reward_weights``
   (:mod:`cable_envs.envs.rewards`).

Parts 1-4 are compiled (:mod:`cable_envs.envs.parts`); part 5 runs the registered terms.
"""

from __future__ import annotations

import warnings

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..model import feasibility
from ..spatial_trajectories import SPATIAL_N_PARAMS, draw_hard_spatial, random_batch_spatial
from ..trajectories import (
    N_PARAMS,
    draw_hard,
    draw_pace,
    make_trajectory,
    random_batch,
    random_smooth_params,
    resolve_trajectory,
    validate_trajectory,
)
from . import parts, parts_spatial
from .config import AHEAD_STEPS, RESET_OPTIONS, EnvConfig
from .observations import OBS_PARTS, OBSERVATION_PARTS, OPTIONAL_OBS_PARTS, PROBE_RADII
from .rewards import REWARD_TERMS

__all__ = ["AHEAD_STEPS", "OBS_PARTS", "OPTIONAL_OBS_PARTS", "PROBE_RADII", "RESET_OPTIONS", "EnvConfig",
           "TransportCore", "check_gantry_team", "coordinate_names"]


def check_gantry_team(config: EnvConfig, env: str, instead: str) -> None:
    """A ValueError naming ``instead`` unless every robot of ``config``'s scenario is a
    gantry (what the gantry-only envs serve)."""
    s = config.problem.load_scenario()
    if not s.is_gantry_only:
        raise ValueError(f"{env} needs a scenario whose robots are all gantries, got "
                         f"{[a.kind for a in s.robots]}: use {instead}")


def coordinate_names(scenario) -> list[str]:
    """A name for each coordinate of ``q``, ``<variable>_<robot>``: ``l1_A`` for gantry A's
    travel, ``x_B`` and ``y_B`` for mobile base B's position, ``theta_E`` for arm E's angle
    (each kind's ``variables``)."""
    return [f"{v}_{a.name}" for a in scenario.robots for v in a.variables]


class TransportCore:
    """``N`` cable-transport environments as arrays, for any team of robots."""

    def __init__(self, config: EnvConfig, num_envs: int = 1) -> None:
        self.config = config
        self.problem = config.problem
        s = self.scenario = self.problem.load_scenario()
        if s.dof == 0:
            raise ValueError(f"scenario {s.name!r} has no robot that moves (only fixed "
                             "winches): there is nothing to decide")
        self.N, self.m, self.K = int(num_envs), s.num_agents, config.horizon
        self.d = s.dof
        #: a spatial payload (poses and wrenches of 6): the spatial kernels
        self.spatial = s.pose_dim == 6
        self.pose_dim, self.wrench_dim = s.pose_dim, s.wrench_dim
        self.lo, self.hi = s.q_bounds
        self.wmap = s.winch_map
        self.rails = s.rail_frames  # a gantry team: the evaluation takes the rail kernel
        self.attach, self.inv_lc = s.attachments, s.inverse_length_scale
        self.vstep = self.problem.step_limits()
        self.planar, self.verts, self.nv = s.motion_layout
        self.q_default = self.problem.start()  #: the start of an episode with no option
        self.named = None
        if config.trajectory is not None:
            self.named = validate_trajectory(
                make_trajectory(config.trajectory, config.trajectory_length), s.arena)
        self.t_max = config.trajectory_length
        self.traj = np.zeros((self.N, self.t_max, self.pose_dim))
        self.t_len = np.full(self.N, self.t_max, dtype=np.int64)
        self.k = np.zeros(self.N, dtype=np.int64)
        self.done = np.zeros(self.N, dtype=bool)
        self.q = np.tile(self.q_default, (self.N, 1))
        self.q_start = self.q.copy()  #: each env's configuration at its episode's first pose
        self.dq = np.zeros((self.N, self.d))
        self._target = np.zeros((self.N, self.d))
        self.dq_prev = np.zeros((self.N, self.d))
        self.tf = np.full(self.N, -1.0)
        self.tf_reward = np.full(self.N, -1.0)
        self.status = np.zeros(self.N, dtype=np.int8)
        self.tensions = np.zeros((self.N, self.m))
        self.lengths = np.zeros((self.N, self.m))
        self.angles = np.zeros((self.N, self.m))
        #: a spatial team's cable directions, winch to payload (N, m, 3)
        self.directions = np.zeros((self.N, self.m, 3))
        self.motion = np.zeros(self.N)
        self.accel = np.zeros(self.N)
        self.reward = np.zeros(self.N)
        self.closure_reward = float(config.closure_reward)
        # (term function, weight) in the config's order; the sum is taken in that order
        self.reward_terms = [(REWARD_TERMS[n].fn, w) for n, w in config.reward_weights.items()]
        self.radii = np.array(PROBE_RADII)
        self.ahead_steps = np.array(config.ahead_steps, dtype=np.int64)
        # the feature columns: every default part (the features kernel writes them), then
        # each optional part that is observed, in the registry's order
        self.columns: dict[str, range] = {}
        c = 0
        for name, part in OBSERVATION_PARTS.items():
            if part.default or name in config.obs_include:
                self.columns[name] = range(c, c + part.size(self))
                c += part.size(self)
        self.n_features = c
        self.probe_col = self.columns["probe"].start if "probe" in self.columns else -1
        self.ahead_col = self.columns["ahead"].start if "ahead" in self.columns else -1
        #: a user's parts: (compute, its columns), run after the compiled ones
        self.user_parts = [(OBSERVATION_PARTS[n].compute, self.columns[n]) for n in self.columns
                           if OBSERVATION_PARTS[n].compute is not None]
        self.features = np.zeros((self.N, self.n_features))
        self.obs_index = self._obs_index(config.obs_include)
        self._all = np.arange(self.N)
        self._velocity = config.action_mode == "velocity"
        # loads: the wrench each pose of each env's path requires, and what the cables can do
        loads = s.loads
        self.loaded = loads.is_loaded
        self.fmin, self.fmax = s.tension_limits
        finite = self.fmax[np.isfinite(self.fmax)]
        #: the force scale of the margin reward and the wrench observation (N)
        self.force_scale = float(finite.max()) if finite.size else 1.0
        self.wrench = np.zeros((self.N, self.t_max, self.wrench_dim))
        self.feasible = np.ones(self.N, dtype=bool)
        self.margin = np.full(self.N, np.inf)
        self.cable_tensions = np.zeros((self.N, self.m))
        self.margin_reward = np.ones(self.N)
        self._feas = np.ones(self.N, dtype=np.int8)
        self._poses = np.zeros((self.N, self.pose_dim))
        self._w = np.zeros((self.N, self.wrench_dim))
        self._q_loads = self.q if self.d else np.zeros((self.N, 1))  # the kernels read q[k]
        self._four = self.m == 4 and bool(np.all(np.isfinite(self.fmax)))
        self._undecided = (self.m > 4 or self.spatial) and not np.all(np.isfinite(self.fmax))
        self._terminate_infeasible = config.infeasible == "terminate"
        # robot failures: from step fail_at[i] (-1: none) env i's coordinates fail_mask[i]
        # stay where they are
        self.failure_prob = float(config.failure_prob)
        self.fail_at = np.full(self.N, -1, dtype=np.int64)
        self.fail_mask = np.zeros((self.N, self.d), dtype=bool)
        self.failed_robot = np.full(self.N, -1, dtype=np.int64)  #: index in movable_robots
        self._movable_slices = [sl for sl in s.robot_slices if sl.stop > sl.start]
        self._any_failure = False

    @property
    def q_init(self) -> NDArray[np.float64]:
        """Env 0's configuration at the first pose of its episode."""
        return self.q_start[0]

    # -------------------------------------------------------------- layout
    def feature_names(self) -> list[str]:
        """The name of every feature column (each part's names, in column order)."""
        return [n for name in self.columns for n in OBSERVATION_PARTS[name].names(self)]

    def _obs_index(self, parts) -> NDArray[np.int64]:
        return np.array([i for name in self.columns if name in parts for i in self.columns[name]],
                        dtype=np.int64)

    def feature_bounds(self) -> tuple[NDArray, NDArray]:
        """Every feature column's ``(low, high)``."""
        lo, hi = [], []
        for name in self.columns:
            a, b = OBSERVATION_PARTS[name].bounds(self)
            lo += a
            hi += b
        return np.array(lo), np.array(hi)

    # ---------------------------------------------------------- episodes
    def draw_trajectories(self, rngs: list[np.random.Generator]) -> NDArray | list[NDArray]:
        """One random trajectory per generator (seeded per environment): a ``(n, T, pose_dim)``
        array, or with ``hard_paths`` a list (the hard paths have their own lengths)."""
        c = self.config
        if self.spatial:
            params = np.array([r.random(SPATIAL_N_PARAMS) for r in rngs]).reshape(
                len(rngs), SPATIAL_N_PARAMS)
        else:
            params = np.array([random_smooth_params(r) for r in rngs]).reshape(len(rngs), N_PARAMS)
        pace = np.array([draw_pace(r, c.payload_max_speed, c.payload_max_turn_rate,
                                   c.payload_tempo) for r in rngs]).reshape(len(rngs), 3)
        batch = random_batch_spatial if self.spatial else random_batch
        smooth = batch(params, self.t_max, c.dt, self.scenario.arena, pace[:, 0], pace[:, 1],
                       tempo=pace[:, 2])
        if c.hard_paths == 0.0:
            return smooth
        out = list(smooth)
        hard = draw_hard_spatial if self.spatial else draw_hard
        for i, r in enumerate(rngs):
            if r.random() < c.hard_paths:
                out[i] = validate_trajectory(hard(r), self.scenario.arena, "a hard_paths path")
        return out

    def reset(self, idx: NDArray, trajectories: list[NDArray] | NDArray,
              start: NDArray | None = None, rngs: list | None = None) -> None:
        """Start episodes in envs ``idx`` on the given (validated) trajectories, from
        ``start`` (validated; default: the problem's start). ``rngs`` (one per env of
        ``idx``) draw the ``random_starts`` and the robot failures of ``failure_prob`` (none
        without them)."""
        if isinstance(trajectories, np.ndarray) and trajectories.shape[1] <= self.traj.shape[1]:
            T = trajectories.shape[1]
            self.traj[idx, :T] = trajectories
            self.t_len[idx] = T
            trajectories = []
        for i, tr in zip(idx, trajectories):
            T = len(tr)
            if T > self.traj.shape[1]:
                grown = np.zeros((self.N, T, self.pose_dim))
                grown[:, : self.traj.shape[1]] = self.traj
                self.traj = grown
            self.traj[i, :T] = tr
            self.t_len[i] = T
        self.k[idx] = 0
        if self.wrench.shape[1] < self.traj.shape[1]:  # a longer path: room for its wrenches
            grown = np.zeros((self.N, self.traj.shape[1], self.wrench_dim))
            grown[:, : self.wrench.shape[1]] = self.wrench
            self.wrench = grown
        if self.loaded:
            for i in np.asarray(idx).reshape(-1):
                T = int(self.t_len[i])
                self.wrench[i, :T] = self.scenario.loads.required_wrench(self.traj[i, :T],
                                                                         self.config.dt)
        self.q_start[idx] = self.q_default if start is None else start
        if start is None and rngs is not None and self.config.random_starts > 0.0:
            # no draw at all without it: the generators' streams are what they were
            for i, r in zip(np.asarray(idx).reshape(-1), rngs):
                if r.random() < self.config.random_starts:
                    self.q_start[i] = self.problem.draw_start(r)
        self._draw_failures(np.asarray(idx).reshape(-1), rngs)
        self.q[idx] = self.q_start[idx]
        self.dq_prev[idx] = 0.0
        self.motion[idx] = 0.0
        self.accel[idx] = 0.0
        self.reward[idx] = 0.0
        idx = np.asarray(idx, dtype=np.int64)
        self._evaluate(idx)
        self._observe()

    def observation_box(self) -> spaces.Box:
        """The observation space of the parts in ``config.obs_include``."""
        lo, hi = self.feature_bounds()
        idx = self.obs_index
        return spaces.Box(lo[idx].astype(np.float32), hi[idx].astype(np.float32),
                          dtype=np.float32)

    def observation_names(self) -> list[str]:
        """Name of each element of :meth:`observation_box`."""
        names = self.feature_names()
        return [names[i] for i in self.obs_index]

    def parse_options(self, options: dict | None, strict: bool = True
                      ) -> tuple[NDArray | None, NDArray | None]:
        """``reset`` options as ``(trajectory, start)``, each validated or None. They apply
        to that reset only. An unknown option is a ValueError, or with ``strict=False`` a
        warning."""
        options = options or {}
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            msg = f"reset: unknown option(s) {unknown}; known: {list(RESET_OPTIONS)}"
            if strict:
                raise ValueError(msg)
            warnings.warn(f"{msg} (ignored)", stacklevel=3)
        start = None
        if options.get("initial_positions") is not None:
            start = self.problem.check_start(options["initial_positions"])
        traj = None
        if options.get("trajectory") is not None:
            traj = resolve_trajectory(options["trajectory"], self.scenario.arena)
        return traj, start

    def reset_one(self, rng: np.random.Generator, options: dict | None,
                  strict: bool = True) -> None:
        """Reset env 0 (the single and multi-agent envs): the option's trajectory, else the
        configured named one, else a random one drawn from ``rng``."""
        traj, start = self.parse_options(options, strict)
        if traj is None:
            traj = self.named if self.named is not None else self.draw_trajectories([rng])[0]
        self.reset(np.array([0]), [traj], start, [rng])

    def _draw_failures(self, idx: NDArray, rngs: list | None) -> None:
        self.fail_at[idx] = -1
        self.fail_mask[idx] = False
        self.failed_robot[idx] = -1
        if self.failure_prob <= 0.0 or rngs is None:
            return  # no draw at all: the generators' streams are what they were
        for i, rng in zip(idx, rngs):
            if rng.random() < self.failure_prob:
                r = int(rng.integers(len(self._movable_slices)))
                self.fail_at[i] = int(rng.integers(0, max(int(self.t_len[i]) - 1, 1)))
                self.fail_mask[i, self._movable_slices[r]] = True
                self.failed_robot[i] = r
        self._any_failure = bool((self.fail_at >= 0).any())

    def failed(self) -> NDArray[np.bool_]:
        """Whether each env's failed robot has stopped by now ``(N,)``."""
        return (self.fail_at >= 0) & (self.k > self.fail_at)

    def _lock_failed(self, q_before: NDArray, dq_prev_before: NDArray) -> None:
        """Undo the move of every failed robot (its winch is locked) and its motion terms."""
        locked = (self.fail_at >= 0) & (self.k >= self.fail_at)
        if not locked.any():
            return
        rows = np.flatnonzero(locked)
        m = self.fail_mask[rows]
        q, dq = self.q[rows], self.dq[rows]
        q[m] = q_before[rows][m]
        dq[m] = 0.0
        self.q[rows], self.dq[rows] = q, dq
        self.motion[rows] = np.abs(dq).sum(axis=1)
        self.accel[rows] = np.abs(dq - dq_prev_before[rows]).sum(axis=1)
        self.dq_prev[rows] = dq

    def poses(self) -> NDArray[np.float64]:
        """Every env's current payload pose ``(N, pose_dim)`` (what the step was scored at)."""
        return parts.current_poses(self.traj, self.k)

    # ------------------------------------------------------------- the step
    def _evaluate(self, idx: NDArray) -> None:
        if self.spatial:
            parts_spatial.evaluate(idx, self.traj, self.k, self.q, self.wmap, self.attach,
                                   self.inv_lc, self.tf, self.status, self.tensions,
                                   self.lengths, self.angles, self.directions,
                                   self.closure_reward, self.tf_reward)
        elif self.rails is not None:
            parts.evaluate_rails(idx, self.traj, self.k, self.q, *self.rails, self.attach,
                                 self.inv_lc, self.tf, self.status, self.tensions, self.lengths,
                                 self.angles, self.closure_reward, self.tf_reward)
        else:
            parts.evaluate(idx, self.traj, self.k, self.q, self.wmap, self.attach,
                           self.inv_lc, self.tf, self.status, self.tensions, self.lengths,
                           self.angles, self.closure_reward, self.tf_reward)
        if self.loaded:
            self._evaluate_loads()

    def _evaluate_loads(self) -> None:
        """Feasibility, capacity margin and the tensions in N of every env's configuration
        for the wrench its current pose requires (:func:`parts.evaluate_loads`); an
        undecided row (more than four cables, an unbounded limit) by an LP."""
        if self.spatial:
            if self._undecided:  # an unbounded limit: no zonotope, an LP per env
                for i in range(self.N):
                    self._poses[i], self._w[i] = self.traj[i, self.k[i]], self.wrench[i, self.k[i]]
                    sol = self.scenario._lp_tensions(self._poses[i], self.q[i], self._w[i])
                    self.feasible[i] = sol is not None
                    self.cable_tensions[i] = 0.0 if sol is None else sol
                self.margin[:], self.margin_reward[:] = np.inf, 1.0
                return
            parts_spatial.evaluate_loads(self.traj, self.k, self.wrench, self._q_loads,
                                         self.wmap, self.attach, self.inv_lc, self.fmin,
                                         self.fmax, self.force_scale, self._feas, self.margin,
                                         self.cable_tensions, self.feasible, self.margin_reward)
            return
        parts.evaluate_loads(self.traj, self.k, self.wrench, self._q_loads, self.wmap,
                             self.attach, self.inv_lc, self.fmin, self.fmax, self._four,
                             self.force_scale, self._poses, self._w, self._feas, self.margin,
                             self.cable_tensions, self.feasible, self.margin_reward)
        if self._undecided:
            for i in np.flatnonzero(self._feas == feasibility.FEAS_UNKNOWN):
                ok = self.scenario._lp_tensions(self._poses[i], self.q[i], self._w[i]) is not None
                self._feas[i], self.feasible[i] = ok, ok

    def _observe(self) -> None:
        if self.spatial:
            self._observe_spatial()
            return
        parts.features(self.traj, self.t_len, self.k, self.q, self.lo, self.hi, self.lengths,
                       self.angles, self.tf, self.K, self.features)
        if self.probe_col >= 0:
            parts.probe(self.traj, self.t_len, self.k, self.q, self.lo, self.hi, self.vstep,
                        self.radii, self.wmap, self.attach, self.inv_lc, self.probe_col,
                        self.features)
        if self.ahead_col >= 0:
            parts.ahead(self.traj, self.t_len, self.k, self.q, self.ahead_steps, self.wmap,
                        self.attach, self.inv_lc, self.ahead_col, self.features)
        if self.user_parts:
            for compute, cols in self.user_parts:
                self.features[:, cols.start:cols.stop] = compute(self)

    def _observe_spatial(self) -> None:
        parts_spatial.features(self.traj, self.t_len, self.k, self.q, self.lo, self.hi,
                               self.lengths, self.directions, self.tf, self.K, self.features)
        if self.probe_col >= 0:
            parts_spatial.probe(self.traj, self.t_len, self.k, self.q, self.lo, self.hi,
                                self.vstep, self.radii, self.wmap, self.attach, self.inv_lc,
                                self.probe_col, self.features)
        if self.ahead_col >= 0:
            parts_spatial.ahead(self.traj, self.t_len, self.k, self.q, self.ahead_steps,
                                self.wmap, self.attach, self.inv_lc, self.ahead_col,
                                self.features)
        for compute, cols in self.user_parts:
            self.features[:, cols.start:cols.stop] = compute(self)

    def _reward(self) -> None:
        (fn, w), *rest = self.reward_terms
        np.multiply(fn(self), w, out=self.reward)
        for fn, w in rest:
            self.reward += w * fn(self)

    def step(self, actions: NDArray) -> NDArray[np.bool_]:
        """Advance every env one step (move, advance, evaluate, observe, reward); returns
        ``terminated`` (the end of the trajectory)."""
        failing = self._any_failure  # False unless failure_prob > 0 drew a failure
        if failing:
            q_before, dq_prev_before = self.q.copy(), self.dq_prev.copy()
        if self.rails is not None:
            parts.team_move_gantries(actions, self._velocity, self.vstep, self.lo, self.hi,
                                     self.q, self._target, self.dq, self.dq_prev, self.motion,
                                     self.accel)
        else:
            parts.team_move(actions, self._velocity, self.vstep, self.lo, self.hi, self.planar,
                            self.verts, self.nv, self.q, self._target, self.dq, self.dq_prev,
                            self.motion, self.accel)
        if failing:
            self._lock_failed(q_before, dq_prev_before)
        parts.advance(self.k, self.t_len, self.done)
        self._evaluate(self._all)
        self._observe()
        self._reward()
        if self._terminate_infeasible:  # the load drops: the episode ends here
            return self.done | ~self.feasible
        return self.done.copy()

