"""Batched dynamics shared by the single, vector and multi-agent environments.

:class:`GantryCore` holds ``N`` environments as arrays and steps them in one compiled
call, so the Gymnasium env (``N = 1``), the ``VectorEnv`` and the PettingZoo env give the
same numbers for the same seeds and actions by construction.

Dynamics (DESIGN.md): the payload follows its trajectory; each carriage moves towards its
target by at most ``v_max * dt`` and stays within its stroke; the reward is the TF of the
new configuration (``closure_reward``, default -1, outside wrench closure) minus optional
penalties ``motion_penalty * sum|dl1|`` and ``accel_penalty * sum|dl1 - dl1_prev|``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numba as nb
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..model import Scenario, load_scenario
from ..model.kernels import CLOSED, DEGENERATE, closure4_of_columns, closure_core, rail_map
from ..trajectories import (
    N_PARAMS,
    Pace,
    check_pace,
    draw_hard,
    draw_pace,
    make_trajectory,
    random_batch,
    random_smooth_params,
    resolve_trajectory,
    validate_trajectory,
)

__all__ = ["AHEAD_STEPS", "OBS_PARTS", "OPTIONAL_OBS_PARTS", "PROBE_RADII", "RESET_OPTIONS", "EnvConfig",
           "GantryCore"]

OBS_PARTS = ("pose", "path", "gantries", "cables", "tf")
#: observation parts a user may add to ``obs_include``; not in the default observation
OPTIONAL_OBS_PARTS = ("probe", "ahead")
#: the probe's radii, as fractions of one step's maximum motion ``v_max * dt``
PROBE_RADII = (1.0, 0.25)
#: the "ahead" part's default lookahead (``ahead_steps``): TF of the current carriages
#: this many poses on
AHEAD_STEPS = (5, 10, 15, 20)
RESET_OPTIONS = ("trajectory", "initial_positions")
ACTION_MODES = ("position", "velocity")


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the decision problem (the ``make`` keyword arguments)."""

    scenario: str = "paper"
    trajectory: str | None = None  #: a named trajectory; None: random from the seed
    trajectory_length: int = 100  #: poses per random (or named) trajectory
    dt: float = 0.1
    v_max: float = 0.5  #: maximum gantry velocity, m/s
    horizon: int = 5  #: K: poses of the path ahead in the observation
    action_mode: str = "position"
    obs_include: tuple[str, ...] = OBS_PARTS
    closure_reward: float = -1.0
    motion_penalty: float = 0.0
    accel_penalty: float = 0.0
    #: random trajectories: each a number, or a [lo, hi] range drawn once per episode
    #: (one shared draw, see :func:`cable_envs.trajectories.draw_pace`)
    payload_max_speed: Pace = 0.2
    payload_max_turn_rate: Pace = 0.5
    payload_tempo: Pace = 1.0  #: frequency multiplier of the random paths
    #: the share of random episodes on a path of the hard kind instead
    #: (:func:`cable_envs.trajectories.draw_hard`: fast figure-eights and waypoints of their
    #: own lengths, sized for the paper's arena), on which a myopic policy loses closure
    hard_paths: float = 0.0
    #: the "ahead" observation part: poses ahead at which it evaluates the current carriages
    ahead_steps: tuple[int, ...] = AHEAD_STEPS

    @classmethod
    def from_kwargs(cls, kwargs: dict, who: str = "GantryTransport") -> EnvConfig:
        """The config from ``make`` keyword arguments; an unknown one is a ValueError."""
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise ValueError(f"{who}: unknown option: {exc}") from None

    def __post_init__(self) -> None:
        def bad(field: str, msg: str) -> ValueError:
            return ValueError(f"GantryTransport: {field} {msg}")

        if self.action_mode not in ACTION_MODES:
            raise bad("action_mode", f"must be one of {ACTION_MODES}, got {self.action_mode!r}")
        obs = tuple(self.obs_include)
        known = OBS_PARTS + OPTIONAL_OBS_PARTS
        unknown = [o for o in obs if o not in known]
        if unknown or not obs:
            raise bad("obs_include", f"must be a non-empty subset of {known}, got {obs!r}")
        object.__setattr__(self, "obs_include", obs)
        for name in ("payload_max_speed", "payload_max_turn_rate", "payload_tempo"):
            try:
                object.__setattr__(self, name, check_pace(getattr(self, name), name))
            except ValueError as exc:
                raise ValueError(f"GantryTransport: {exc}") from None
        for name in ("dt", "v_max"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise bad(name, f"must be a positive number, got {v!r}")
        for name, least in (("horizon", 0), ("trajectory_length", 2)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
                raise bad(name, f"must be an integer >= {least}, got {v!r}")
        steps = self.ahead_steps
        if (not isinstance(steps, (list, tuple)) or not steps
                or not all(isinstance(h, (int, np.integer)) and not isinstance(h, bool) and h >= 1
                           for h in steps)):
            raise bad("ahead_steps", f"must be a non-empty list of integers >= 1, got {steps!r}")
        object.__setattr__(self, "ahead_steps", tuple(int(h) for h in steps))
        h = self.hard_paths
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not 0.0 <= h <= 1.0:
            raise bad("hard_paths", f"must be a number in [0, 1], got {h!r}")
        for name in ("closure_reward", "motion_penalty", "accel_penalty"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v)):
                raise bad(name, f"must be a finite number, got {v!r}")


@nb.njit(cache=True)
def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@nb.njit(cache=True)
def _closure(P, f):
    """``(TF, status)`` of pulling map columns ``P`` (3, m), tensions into ``f``: the
    4-cable closed form where it applies, the general solver otherwise."""
    if P.shape[1] == 4:
        return closure4_of_columns(P, f)
    return closure_core(P, False, f)


@nb.njit(cache=True)
def _evaluate(idx, traj, k, l1, origin, direction, attach, inv_lc, tf, status, tensions,
              lengths, angles):
    m = l1.shape[1]
    P = np.empty((3, m))
    for i in idx:
        pose = traj[i, k[i]]
        if rail_map(pose, l1[i], origin, direction, attach, inv_lc, P, lengths[i], angles[i]):
            tf[i] = -1.0
            status[i] = DEGENERATE
            tensions[i, :] = 0.0
        else:
            tf[i], status[i] = _closure(P, tensions[i])


@nb.njit(cache=True)
def _move(action, velocity_mode, vstep, lo, hi, l1, dl_prev, motion, accel):
    """Carriages towards their targets (or at commanded velocity) within limits."""
    N, m = l1.shape
    for i in range(N):
        mo = 0.0
        ac = 0.0
        for j in range(m):
            a = min(max(action[i, j], -1.0), 1.0)
            if velocity_mode:
                d = a * vstep[j]
            else:
                target = lo[j] + 0.5 * (a + 1.0) * (hi[j] - lo[j])
                d = min(max(target - l1[i, j], -vstep[j]), vstep[j])
            new = min(max(l1[i, j] + d, lo[j]), hi[j])
            d = new - l1[i, j]
            mo += abs(d)
            ac += abs(d - dl_prev[i, j])
            dl_prev[i, j] = d
            l1[i, j] = new
        motion[i] = mo
        accel[i] = ac


@nb.njit(cache=True)
def _features(traj, t_len, k, l1, lo, hi, lengths, angles, tf, K, out):
    """Full observation features per env (see GantryCore.feature_names)."""
    N, m = l1.shape
    for i in range(N):
        c = 0
        ki = k[i]
        x, y, phi = traj[i, ki, 0], traj[i, ki, 1], traj[i, ki, 2]
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = _wrap(phi)
        c = 3
        for h in range(1, K + 1):
            kk = min(ki + h, t_len[i] - 1)
            out[i, c] = traj[i, kk, 0] - x
            out[i, c + 1] = traj[i, kk, 1] - y
            out[i, c + 2] = _wrap(traj[i, kk, 2] - phi)
            c += 3
        for j in range(m):
            out[i, c + j] = 2.0 * (l1[i, j] - lo[j]) / (hi[j] - lo[j]) - 1.0
            out[i, c + m + j] = angles[i, j]
            out[i, c + 2 * m + j] = lengths[i, j]
        out[i, c + 3 * m] = tf[i]


@nb.njit(cache=True)
def _tf_at(pose, l1, origin, direction, attach, inv_lc, P, f, lengths, angles):
    """TF of one configuration (-1 outside closure or degenerate); scratch arrays given."""
    if rail_map(pose, l1, origin, direction, attach, inv_lc, P, lengths, angles):
        return -1.0
    t, st = _closure(P, f)
    return t if st == CLOSED else -1.0


@nb.njit(cache=True)
def _probe(traj, t_len, k, l1, lo, hi, vstep, radii, origin, direction, attach, inv_lc, col,
           out):
    """The "probe" observation part into ``out[:, col:]``: TF at the next pose for the
    current configuration, then for each radius and each carriage ``j`` the change of that
    TF when ``j`` moves by ``+r`` and by ``-r`` (within its stroke).

    It shows the policy the local shape of the TF landscape it is about to move on, which
    positions and cable angles describe only implicitly (the optimum is a sharp ridge)."""
    N, m = l1.shape
    P = np.empty((3, m))
    f = np.empty(m)
    lengths = np.empty(m)
    angles = np.empty(m)
    q = np.empty(m)
    for i in range(N):
        pose = traj[i, min(k[i] + 1, t_len[i] - 1)]
        base = _tf_at(pose, l1[i], origin, direction, attach, inv_lc, P, f, lengths, angles)
        out[i, col] = base
        c = col + 1
        for r in radii:
            for j in range(m):
                for sgn in (1.0, -1.0):
                    q[:] = l1[i]
                    q[j] = min(max(l1[i, j] + sgn * r * vstep[j], lo[j]), hi[j])
                    out[i, c] = _tf_at(pose, q, origin, direction, attach, inv_lc, P, f,
                                       lengths, angles) - base
                    c += 1


@nb.njit(cache=True)
def _ahead(traj, t_len, k, l1, steps, origin, direction, attach, inv_lc, col, out):
    """The "ahead" observation part into ``out[:, col:]``: TF of the current carriages at
    the poses ``steps`` ahead (the last pose past the end).

    A full-stroke move takes 1 / (v_max dt) steps (20 at the defaults), so a closure loss
    that only an early move avoids shows up here while there is still time to move."""
    N, m = l1.shape
    P = np.empty((3, m))
    f = np.empty(m)
    lengths = np.empty(m)
    angles = np.empty(m)
    for i in range(N):
        for c in range(steps.shape[0]):
            pose = traj[i, min(k[i] + steps[c], t_len[i] - 1)]
            out[i, col + c] = _tf_at(pose, l1[i], origin, direction, attach, inv_lc, P, f,
                                     lengths, angles)


@nb.njit(cache=True)
def _step(action, velocity_mode, vstep, lo, hi, l1, dl_prev, motion, accel, k, t_len, traj,
          origin, direction, attach, inv_lc, tf, status, tensions, lengths, angles, K, features,
          closure_reward, motion_penalty, accel_penalty, reward, idx, radii, probe_col,
          ahead_steps, ahead_col):
    """One fused step of every env (one compiled call: the dispatch cost is per call)."""
    _move(action, velocity_mode, vstep, lo, hi, l1, dl_prev, motion, accel)
    for i in range(k.shape[0]):
        k[i] = min(k[i] + 1, t_len[i] - 1)
    _evaluate(idx, traj, k, l1, origin, direction, attach, inv_lc, tf, status, tensions,
              lengths, angles)
    _features(traj, t_len, k, l1, lo, hi, lengths, angles, tf, K, features)
    if probe_col >= 0:
        _probe(traj, t_len, k, l1, lo, hi, vstep, radii, origin, direction, attach, inv_lc,
               probe_col, features)
    if ahead_col >= 0:
        _ahead(traj, t_len, k, l1, ahead_steps, origin, direction, attach, inv_lc, ahead_col,
               features)
    for i in range(k.shape[0]):
        r = tf[i] if status[i] == CLOSED else closure_reward
        reward[i] = r - motion_penalty * motion[i] - accel_penalty * accel[i]


class GantryCore:
    """``N`` gantry-transport environments as arrays (gantry-only scenarios)."""

    def __init__(self, config: EnvConfig, num_envs: int = 1,
                 initial_positions: NDArray | None = None) -> None:
        self.config = config
        scen = config.scenario
        self.scenario: Scenario = scen if isinstance(scen, Scenario) else load_scenario(scen)
        if not self.scenario.is_gantry_only:
            raise ValueError("GantryTransport needs a scenario whose agents are all gantries, got "
                             f"{[a.kind for a in self.scenario.robots]}")
        s = self.scenario
        self.N, self.m, self.K = int(num_envs), s.num_agents, config.horizon
        self.lo, self.hi = s.base_bounds
        self.origin, self.direction = s.rail_frames
        self.attach, self.inv_lc = s.attachments, s.inverse_length_scale
        self.vstep = np.full(self.m, config.v_max * config.dt)
        if initial_positions is None:
            self.l1_init = s.mid_base()
        else:
            self.l1_init = s.check_base(np.asarray(initial_positions, dtype=float).reshape(-1),
                                        "initial_positions")
        self.named = None
        if config.trajectory is not None:
            self.named = validate_trajectory(
                make_trajectory(config.trajectory, config.trajectory_length), s.arena)
        self.t_max = config.trajectory_length
        self.traj = np.zeros((self.N, self.t_max, 3))
        self.t_len = np.full(self.N, self.t_max, dtype=np.int64)
        self.k = np.zeros(self.N, dtype=np.int64)
        self.l1 = np.tile(self.l1_init, (self.N, 1))
        self.dl_prev = np.zeros((self.N, self.m))
        self.tf = np.full(self.N, -1.0)
        self.status = np.zeros(self.N, dtype=np.int8)
        self.tensions = np.zeros((self.N, self.m))
        self.lengths = np.zeros((self.N, self.m))
        self.angles = np.zeros((self.N, self.m))
        self.motion = np.zeros(self.N)
        self.accel = np.zeros(self.N)
        self.reward = np.zeros(self.N)
        self.n_features = 3 + 3 * self.K + 3 * self.m + 1
        # the probe costs 1 + 4 m TF evaluations a step: computed only when observed
        self.radii = np.array(PROBE_RADII)
        self.probe_col = self.n_features if "probe" in config.obs_include else -1
        if self.probe_col >= 0:
            self.n_features += 1 + 2 * len(PROBE_RADII) * self.m
        self.ahead_steps = np.array(config.ahead_steps, dtype=np.int64)
        self.ahead_col = self.n_features if "ahead" in config.obs_include else -1
        if self.ahead_col >= 0:
            self.n_features += len(self.ahead_steps)
        self.features = np.zeros((self.N, self.n_features))
        self.obs_index = self._obs_index(config.obs_include)
        full = np.array_equal(self.obs_index, np.arange(self.n_features))
        self.obs_select = slice(None) if full else self.obs_index  # a slice avoids a gather
        self._all = np.arange(self.N)

    # -------------------------------------------------------------- layout
    def feature_names(self) -> list[str]:
        names = ["x", "y", "phi"]
        for h in range(1, self.K + 1):
            names += [f"path{h}_dx", f"path{h}_dy", f"path{h}_dphi"]
        agents = self.scenario.robot_names
        names += [f"l1_{a}" for a in agents] + [f"cable_angle_{a}" for a in agents]
        names += [f"cable_length_{a}" for a in agents] + ["tf"]
        if self.probe_col >= 0:
            names.append("probe_tf_next")
            for r in PROBE_RADII:
                names += [f"probe_d{s}{r:g}_{a}" for a in agents for s in ("+", "-")]
        if self.ahead_col >= 0:
            names += [f"ahead_tf{h}" for h in self.ahead_steps]
        return names

    def _obs_index(self, parts) -> NDArray[np.int64]:
        groups = {"pose": range(0, 3), "path": range(3, 3 + 3 * self.K)}
        c = 3 + 3 * self.K
        groups["gantries"] = range(c, c + self.m)
        groups["cables"] = range(c + self.m, c + 3 * self.m)
        groups["tf"] = range(c + 3 * self.m, c + 3 * self.m + 1)
        end = self.ahead_col if self.ahead_col >= 0 else self.n_features
        groups["probe"] = range(self.probe_col, end) if self.probe_col >= 0 else ()
        groups["ahead"] = range(self.ahead_col, self.n_features) if self.ahead_col >= 0 else ()
        return np.array([i for p in OBS_PARTS + OPTIONAL_OBS_PARTS if p in parts
                         for i in groups[p]], dtype=np.int64)

    def feature_bounds(self) -> tuple[NDArray, NDArray]:
        xmin, xmax, ymin, ymax = self.scenario.arena
        w, h = xmax - xmin, ymax - ymin
        rails = np.vstack([self.origin, self.origin + self.hi[:, None] * self.direction])
        pts = np.vstack([rails, [[xmin, ymin], [xmax, ymax]]])
        span = np.ptp(pts, axis=0)
        max_len = float(np.hypot(*span) + np.abs(self.attach).max() * 2)
        lo = [xmin, ymin, -np.pi] + [-w, -h, -np.pi] * self.K
        hi = [xmax, ymax, np.pi] + [w, h, np.pi] * self.K
        lo += [-1.0] * self.m + [-np.pi] * self.m + [0.0] * self.m + [-1.0]
        hi += [1.0] * self.m + [np.pi] * self.m + [max_len] * self.m + [1.0]
        if self.probe_col >= 0:
            n = 2 * len(PROBE_RADII) * self.m
            lo += [-1.0] + [-2.0] * n
            hi += [1.0] + [2.0] * n
        if self.ahead_col >= 0:
            lo += [-1.0] * len(self.ahead_steps)
            hi += [1.0] * len(self.ahead_steps)
        return np.array(lo), np.array(hi)

    # ---------------------------------------------------------- episodes
    def draw_trajectories(self, rngs: list[np.random.Generator]) -> NDArray | list[NDArray]:
        """One random trajectory per generator (seeded per environment): a ``(n, T, 3)``
        array, or with ``hard_paths`` a list (the hard paths have their own lengths)."""
        c = self.config
        params = np.array([random_smooth_params(r) for r in rngs]).reshape(len(rngs), N_PARAMS)
        pace = np.array([draw_pace(r, c.payload_max_speed, c.payload_max_turn_rate,
                                   c.payload_tempo) for r in rngs]).reshape(len(rngs), 3)
        smooth = random_batch(params, self.t_max, c.dt, self.scenario.arena, pace[:, 0],
                              pace[:, 1], tempo=pace[:, 2])
        if c.hard_paths == 0.0:
            return smooth
        out = list(smooth)
        for i, r in enumerate(rngs):
            if r.random() < c.hard_paths:
                out[i] = validate_trajectory(draw_hard(r), self.scenario.arena,
                                             "a hard_paths path")
        return out

    def reset(self, idx: NDArray, trajectories: list[NDArray] | NDArray) -> None:
        """Start episodes in envs ``idx`` on the given (validated) trajectories."""
        if isinstance(trajectories, np.ndarray) and trajectories.shape[1] <= self.traj.shape[1]:
            T = trajectories.shape[1]
            self.traj[idx, :T] = trajectories
            self.t_len[idx] = T
            trajectories = []
        for i, tr in zip(idx, trajectories):
            T = len(tr)
            if T > self.traj.shape[1]:
                grown = np.zeros((self.N, T, 3))
                grown[:, : self.traj.shape[1]] = self.traj
                self.traj = grown
            self.traj[i, :T] = tr
            self.t_len[i] = T
        self.k[idx] = 0
        self.l1[idx] = self.l1_init
        self.dl_prev[idx] = 0.0
        self.motion[idx] = 0.0
        self.accel[idx] = 0.0
        self.reward[idx] = 0.0
        self._evaluate(np.asarray(idx, dtype=np.int64))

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

    def apply_options(self, options: dict | None, strict: bool = True) -> NDArray | None:
        """Apply ``reset`` options; returns the given trajectory (validated) or None.

        An unknown option is a ValueError, or only a warning with ``strict=False``.
        """
        options = options or {}
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            msg = f"reset: unknown option(s) {unknown}; known: {list(RESET_OPTIONS)}"
            if strict:
                raise ValueError(msg)
            warnings.warn(f"{msg} (ignored)", stacklevel=3)
        if "initial_positions" in options:
            self.l1_init = self.scenario.check_base(
                np.asarray(options["initial_positions"], dtype=float).reshape(-1),
                "initial_positions")
        if options.get("trajectory") is not None:
            return resolve_trajectory(options["trajectory"], self.scenario.arena)
        return None

    def reset_one(self, rng: np.random.Generator, options: dict | None,
                  strict: bool = True) -> None:
        """Reset env 0 (the single and multi-agent envs): the option's trajectory, else the
        configured named one, else a random one drawn from ``rng``."""
        traj = self.apply_options(options, strict)
        if traj is None:
            traj = self.named if self.named is not None else self.draw_trajectories([rng])[0]
        self.reset(np.array([0]), [traj])

    def _evaluate(self, idx: NDArray) -> None:
        _evaluate(idx, self.traj, self.k, self.l1, self.origin, self.direction, self.attach,
                  self.inv_lc, self.tf, self.status, self.tensions, self.lengths, self.angles)
        _features(self.traj, self.t_len, self.k, self.l1, self.lo, self.hi, self.lengths,
                  self.angles, self.tf, self.K, self.features)
        if self.probe_col >= 0:
            _probe(self.traj, self.t_len, self.k, self.l1, self.lo, self.hi, self.vstep,
                   self.radii, self.origin, self.direction, self.attach, self.inv_lc,
                   self.probe_col, self.features)
        if self.ahead_col >= 0:
            _ahead(self.traj, self.t_len, self.k, self.l1, self.ahead_steps, self.origin,
                   self.direction, self.attach, self.inv_lc, self.ahead_col, self.features)

    def step(self, actions: NDArray) -> NDArray[np.bool_]:
        """Advance every env one step; returns ``terminated`` (end of trajectory)."""
        c = self.config
        _step(actions, c.action_mode == "velocity", self.vstep, self.lo, self.hi, self.l1,
              self.dl_prev, self.motion, self.accel, self.k, self.t_len, self.traj, self.origin,
              self.direction, self.attach, self.inv_lc, self.tf, self.status, self.tensions,
              self.lengths, self.angles, self.K, self.features, float(c.closure_reward),
              float(c.motion_penalty), float(c.accel_penalty), self.reward, self._all,
              self.radii, self.probe_col, self.ahead_steps, self.ahead_col)
        return self.k >= self.t_len - 1
