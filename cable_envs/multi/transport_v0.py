"""``transport_v0``: one PettingZoo agent per movable robot of any team, a shared team
reward (the TF).

====================  ====================================================================
Import                ``from cable_envs.multi import transport_v0``
Actions               Continuous
Parallel API          Yes
Manual Control        No
Agents                ``<kind>_<n>`` per movable robot, ``n`` counting robots of that kind
                      (``mixed``: ``['gantry_0', 'mobile_0', 'gantry_1']``; a fixed winch is
                      part of the world)
Action Shape          its robot's variables: a gantry or an arm ``(1,)``, a mobile base
                      ``(2,)`` (``action_space(agent)``)
Action Values         ``[-1, 1]`` (the target in its range; 0 its middle)
Observation Shape     local: pose, path, own coordinates, own cable, agent id; global:
                      the single-agent env's observation
Observation Values    finite bounds per element (``observation_space(agent)``)
State Shape           the single-agent env's observation (``state_space``)
State Values          finite bounds per element
====================  ====================================================================

The dynamics, trajectories and seeding are those of ``cable_envs/CableTransport-v0``
(the same compiled core), so for the same seed and actions both give identical rewards.
``gantry_v0`` is this env's gantry-only case.

Observation modes:

``"global"``
    Every agent sees the single-agent env's full observation.
``"local"``
    What one robot could sense: the payload pose and path ahead, its own coordinates
    (a gantry's carriage, a mobile base's ``x`` and ``y``, an arm's angle, scaled to
    [-1, 1]), its own
    cable angle and length, and a one-hot agent id (so one shared policy can tell the
    robots apart). The optional parts of ``obs_include`` add, where named: ``"probe"``,
    the team's TF at the next pose and its change when this robot alone moves;
    ``"ahead"``, the team's TF at the poses ahead. ``neighbours=k`` adds the cables
    (world angle and length) of the ``k`` robots whose winches are nearest its own with
    every robot mid-range (a fixed neighbourhood; two numbers per neighbour whatever its
    kind, which with the pose say where its winch is).

Robustness: ``failure_prob`` (an env option) makes one robot per episode, with that
probability, lock its winch from a random step on (``info["failed"]`` says whose).

``max_cycles`` truncates an episode after that many steps (default: the trajectory).
Use :func:`parallel_env` for the Parallel API, :func:`env` for AEC, and :func:`vector_env`
for ``num_envs`` teams as one compiled batch (agents grouped by robot kind; MARL
libraries' vectorised form: :mod:`cable_envs.multi.batched`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec, wrappers

from ..envs.core import (
    OBS_PARTS,
    OPTIONAL_OBS_PARTS,
    PROBE_RADII,
    EnvConfig,
    TransportCore,
    check_gantry_team,
)
from ..envs.describe import DESCRIPTION_BOUND, MAX_COORDS, description_names, robot_descriptions
from ..envs.parts import copy_finite, observation
from ..envs.transport import check_action
from ..model.kernels import CLOSED
from .batched import TransportBatchEnv

__all__ = ["TransportParallelEnv", "agent_names", "env", "pad", "parallel_env", "raw_env", "vector_env"]

OBS_MODES = ("global", "local")


def pad(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` zero-padded on its last axis to length ``n`` (float32 stays float32)."""
    x = np.asarray(x)
    if x.shape[-1] == n:
        return x
    out = np.zeros((*x.shape[:-1], n), dtype=x.dtype)
    out[..., : x.shape[-1]] = x
    return out


def agent_names(scenario) -> list[str]:
    """PettingZoo's ``<kind>_<n>`` names of the scenario's movable robots, in robot order
    (``n`` counts robots of that kind; fixed winches are not agents)."""
    count: dict[str, int] = {}
    names = []
    for r in scenario.movable_robots:
        names.append(f"{r.kind}_{count.get(r.kind, 0)}")
        count[r.kind] = count.get(r.kind, 0) + 1
    return names


class TransportParallelEnv(ParallelEnv):
    """Parallel cable transport, one agent per movable robot (see the module docs)."""

    metadata = {"render_modes": ["human", "rgb_array"], "name": "transport_v0",
                "render_fps": 10, "is_parallelizable": True}
    _gantry_only = False

    def __init__(self, obs_mode: str = "local", max_cycles: int | None = None,
                 render_mode: str | None = None, neighbours: int = 0, describe: bool = False,
                 **config: Any) -> None:
        self._name = self.metadata["name"]
        if not isinstance(describe, (bool, np.bool_)):
            raise ValueError(f"{self._name}: describe must be True or False, got {describe!r}")
        if describe and obs_mode != "local":
            raise ValueError(f"{self._name}: describe applies to obs_mode='local' (it replaces "
                             "the local observation's one-hot agent id)")
        self.describe = bool(describe)
        if isinstance(neighbours, bool) or not isinstance(neighbours, (int, np.integer)) or neighbours < 0:
            raise ValueError(f"{self._name}: neighbours must be an integer >= 0, got {neighbours!r}")
        if neighbours and obs_mode != "local":
            raise ValueError(f"{self._name}: neighbours applies to obs_mode='local' (a global "
                             "observation sees every robot already)")
        self.neighbours = int(neighbours)
        if obs_mode not in OBS_MODES:
            raise ValueError(f"{self._name}: obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"{self._name}: render_mode must be one of "
                             f"{self.metadata['render_modes']} or None, got {render_mode!r}")
        if max_cycles is not None and (isinstance(max_cycles, bool) or not isinstance(
                max_cycles, (int, np.integer)) or max_cycles < 1):
            raise ValueError(f"{self._name}: max_cycles must be a positive integer, got {max_cycles!r}")
        self.config = EnvConfig.from_kwargs(config, self._name)
        if self._gantry_only:
            check_gantry_team(self.config, self._name, "cable_envs.multi.transport_v0")
        self.core = TransportCore(self.config, 1)
        self.obs_mode, self.max_cycles, self.render_mode = obs_mode, max_cycles, render_mode
        # PettingZoo's <kind>_<n> names: one policy per kind can be shared (TorchRL groups
        # agents by that prefix); the scenario's robot names stay in the observation names
        scen = self.core.scenario
        self.possible_agents = agent_names(scen)
        self.agents: list[str] = []
        # each agent's robot: its coordinates in q and its cable
        self._robots = [(j, sl) for j, sl in enumerate(scen.robot_slices) if sl.stop > sl.start]
        #: each agent's coordinates in the team's configuration ``q`` (and in a team action)
        self.agent_slices = {a: sl for a, (_, sl) in zip(self.possible_agents, self._robots)}
        # (agent, its slice of q, a buffer of its action's shape) for the step
        self._act_rows = [(a, sl, np.empty(sl.stop - sl.start))
                          for a, (_, sl) in zip(self.possible_agents, self._robots)]
        m = len(self.possible_agents)
        lo, hi = self.core.feature_bounds()
        names = self.core.feature_names()
        if obs_mode == "global":
            idx = [self.core.obs_index] * m
        else:
            idx = self._local_index()
        # the constant block after the features: the one-hot agent id, or (describe) the
        # robot's description of itself and its team (cable_envs.envs.describe)
        if self.describe:
            self._tail = robot_descriptions(scen, self.config.v_max)
            tail_names, tail_lo, tail_hi = description_names(), -DESCRIPTION_BOUND, DESCRIPTION_BOUND
        else:
            self._tail = np.eye(m, dtype=np.float32) if obs_mode == "local" else np.zeros((m, 0), np.float32)
            tail_names, tail_lo, tail_hi = [f"is_{b.name}" for b in scen.movable_robots], 0.0, 1.0
        self._obs_spaces = {}
        self.observation_names = {}
        for i, a in enumerate(self.possible_agents):
            extra = self._tail.shape[1]
            gap = idx[i] < 0  # a padded column (describe): always 0
            low = np.where(gap, 0.0, lo[idx[i]])
            high = np.where(gap, 0.0, hi[idx[i]])
            low = np.concatenate([low, np.full(extra, tail_lo)]).astype(np.float32)
            high = np.concatenate([high, np.full(extra, tail_hi)]).astype(np.float32)
            self._obs_spaces[a] = spaces.Box(low, high, dtype=np.float32)
            self.observation_names[a] = [names[j] if j >= 0 else "pad" for j in idx[i]] + (
                tail_names if extra else [])
            idx[i] = np.where(gap, 0, idx[i])  # read any column: the bounds clip it to 0
        self._index = idx
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, (sl.stop - sl.start,), np.float32)
                            for a, (_, sl) in zip(self.possible_agents, self._robots)}
        #: (longest observation, longest action): what one policy shared by every agent
        #: pads to (:func:`pad`; :class:`cable_envs.multi.sb3.SB3ParallelVecEnv`)
        self.padded_sizes = (max(sp.shape[0] for sp in self._obs_spaces.values()),
                             MAX_COORDS if self.describe else
                             max(sp.shape[0] for sp in self._act_spaces.values()))
        self._build_gather()
        #: PettingZoo's dicts of every agent's spaces (MARL libraries read these)
        self.observation_spaces = dict(self._obs_spaces)
        self.action_spaces = dict(self._act_spaces)
        lo_s, hi_s = lo[self.core.obs_index], hi[self.core.obs_index]
        #: the global state for centralised critics: the single-agent env's observation
        self.state_space = spaces.Box(lo_s.astype(np.float32), hi_s.astype(np.float32),
                                      dtype=np.float32)
        self._rng, _ = seeding.np_random(None)
        self._renderer = None
        self._cycles = 0
        self._has_reset = False

    def _local_index(self) -> list[np.ndarray]:
        """Per agent, the core features a local observation holds (see the module docs)."""
        core, inc = self.core, self.config.obs_include
        dropped = [p for p in OBS_PARTS if p not in inc]
        if dropped:
            raise ValueError(f"{self._name}: a local observation always holds the pose, the path "
                             f"and the agent's own gantry and cable, so obs_include can only add "
                             f"{list(OPTIONAL_OBS_PARTS)} to {list(OBS_PARTS)}; it leaves out "
                             f"{dropped}")
        m, d, c = core.m, core.d, core.pose_dim * (1 + core.K)
        # a cable's columns: its angle (in space its unit direction, 3 numbers), its length
        per = 3 if core.spatial else 1
        out = []
        near = self._nearest()
        for r, (j, sl) in enumerate(self._robots):
            own = list(range(sl.start, sl.stop))
            # describe: every robot's coordinates padded to MAX_COORDS (-1: a padded column)
            gaps = [-1] * (MAX_COORDS - len(own)) if self.describe else []
            # its neighbours' cables (angle or direction, length) whatever their kind
            cables = [j] + [self._robots[o][0] for o in near[r]]
            parts = [np.arange(c), [c + i for i in own] + gaps
                     + [c + d + per * jj + e for jj in cables for e in range(per)]
                     + [c + d + per * m + jj for jj in cables]]
            if core.probe_col >= 0:  # its base, then this robot's +r and -r per radius
                parts.append([core.probe_col] + [core.probe_col + 1 + 2 * (r * d + i) + s
                                                 if i >= 0 else -1
                                                 for r in range(len(PROBE_RADII))
                                                 for i in own + gaps for s in (0, 1)])
            if core.ahead_col >= 0:
                parts.append(np.arange(core.ahead_col, core.ahead_col + len(core.ahead_steps)))
            for _, cols in core.user_parts:  # a registered part is the team's: seen whole
                parts.append(np.arange(cols.start, cols.stop))
            out.append(np.concatenate([np.asarray(p, dtype=np.int64) for p in parts]))
        return out

    def _nearest(self) -> list[list[int]]:
        """Each agent's ``neighbours`` nearest other agents (indices), by the distance
        between their winches with every robot in the middle of its range: a fixed
        neighbourhood, so each element of an observation keeps its meaning."""
        s = self.core.scenario
        w = s.winch_positions(s.q_mid)
        movable = [j for j, _ in self._robots]
        out = []
        for j in movable:
            d = [(float(np.linalg.norm(w[o] - w[j])), k) for k, o in enumerate(movable) if o != j]
            out.append([k for _, k in sorted(d)[: self.neighbours]])
        return out

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    @property
    def scenario(self):
        return self.core.scenario

    def state(self) -> np.ndarray:
        """The global observation (for centralised critics), within :attr:`state_space`."""
        sp = self.state_space
        return observation(self.core.features, 0, self.core.obs_index, sp.low, sp.high)

    def _build_gather(self) -> None:
        """Every agent's observation as one row of one gather: agent ``i``'s row reads its
        core features, then its constant tail, then zeros up to the longest observation.
        The source is ``[features, every tail, 0]``, so one fancy index, one cast and one
        clip make every observation (agent by agent, they cost 30 us each)."""
        m, n_feat = len(self.possible_agents), self.core.features.shape[1]
        width, extra = self.padded_sizes[0], self._tail.shape[1]
        zero = n_feat + m * extra  # the source's last entry
        gather = np.full((m, width), zero, dtype=np.intp)
        low = np.zeros((m, width), np.float32)
        high = np.zeros((m, width), np.float32)
        self._widths = []
        for i, a in enumerate(self.possible_agents):
            c = len(self._index[i])
            gather[i, :c] = self._index[i]
            gather[i, c:c + extra] = n_feat + i * extra + np.arange(extra)
            sp = self._obs_spaces[a]
            low[i, : c + extra], high[i, : c + extra] = sp.low, sp.high
            self._widths.append(c + extra)
        self._gather, self._obs_low, self._obs_high = gather, low, high
        self._source = np.zeros(zero + 1)
        self._source[n_feat:zero] = self._tail.ravel()

    def _observations(self) -> dict[str, np.ndarray]:
        src = self._source
        src[: self.core.features.shape[1]] = self.core.features[0]
        batch = src[self._gather].astype(np.float32)
        np.clip(batch, self._obs_low, self._obs_high, out=batch)
        #: every agent's last observation, one row each, zero-padded to the longest (what
        #: one policy shared by every agent reads in one call); a new array every step
        self.observation_batch = batch
        return {a: batch[i, :w] for i, (a, w) in enumerate(zip(self.possible_agents, self._widths))}

    def _infos(self) -> dict[str, dict[str, Any]]:
        c = self.core
        tf, closed, k = c.tf.item(0), c.status.item(0) == CLOSED, c.k.item(0)
        loaded, failing = c.loaded, c.failure_prob > 0
        q, tensions, lengths, angles = c.q[0], c.tensions[0], c.lengths[0], c.angles[0]
        out = {}
        for a, (j, sl) in zip(self.possible_agents, self._robots):
            info = out[a] = {"tf": tf, "closed": closed, "tension": tensions.item(j),
                             "cable_length": lengths.item(j), "cable_angle": angles.item(j),
                             "q": q[sl].copy(), "step": k}
            if loaded:
                info.update(feasible=bool(c.feasible[0]), margin=float(c.margin[0]),
                            cable_tension=float(c.cable_tensions[0, j]))
            if failing:  # this agent's robot has stopped (its winch locked)
                info["failed"] = bool(c.failed()[0] and self._robots[c.failed_robot[0]][0] == j)
            if sl.stop - sl.start == 1:
                info["gantry_position"] = q.item(sl.start)
        return out

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng, _ = seeding.np_random(seed)
        # an unknown option is an error, as in the Gymnasium env; PettingZoo's own api tests
        # pass the probe {"options": 1} and require reset to accept it: that key is ignored
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"{self._name}: reset options must be a dict, got {type(options).__name__}")
        opts = {k: v for k, v in (options or {}).items() if k != "options"}
        self.core.reset_one(self._rng, opts)
        self.agents = list(self.possible_agents)
        self._has_reset = True
        self._cycles = 0
        return self._observations(), self._infos()

    def step(self, actions: dict[str, Any]):
        if not self._has_reset:
            raise RuntimeError(f"{self._name}: call reset() before step()")
        if not self.agents:
            raise RuntimeError(f"{self._name}: step() after the episode ended; call reset()")
        if not isinstance(actions, dict):
            raise TypeError(f"{self._name}: step() takes a dict of agent name to action "
                            f"{{{self.possible_agents[0]!r}: ...}}, got {type(actions).__name__}")
        unknown = sorted(set(actions) - set(self.possible_agents), key=str)
        if unknown:
            raise ValueError(f"{self._name}: unknown agent(s) {unknown}; agents: {self.possible_agents}")
        missing = [a for a in self.agents if a not in actions or actions[a] is None]
        if missing:
            raise ValueError(f"{self._name}: no action for agent(s) {missing}")
        a = np.empty((1, self.core.d))
        for name, sl, row in self._act_rows:
            x = actions[name]
            # the common case (a float array of the right shape) in one compiled call
            if not (type(x) is np.ndarray and x.shape == row.shape and x.dtype.char in "fd"
                    and copy_finite(x, row)):
                row[:] = check_action(x, row.shape, f"action of agent {name!r}")
            a[0, sl] = row
        terminated = bool(self.core.step(a)[0])
        self._cycles += 1
        truncated = (not terminated and self.max_cycles is not None
                     and self._cycles >= self.max_cycles)
        r = self.core.reward.item(0)
        obs, infos = self._observations(), self._infos()
        rewards = {n: r for n in self.agents}
        terms = {n: terminated for n in self.agents}
        truncs = {n: truncated for n in self.agents}
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from ..envs.rendering import Renderer

            self._renderer = Renderer(self.core.scenario, self.render_mode)
        return self._renderer.draw_env(self.core)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def vector_env(num_envs: int = 16, **kwargs: Any):
    """``num_envs`` teams as one compiled batch, agents grouped by robot kind
    (:class:`cable_envs.multi.batched.TransportBatchEnv`; keyword arguments as in
    :class:`TransportParallelEnv`, and ``autoreset``)."""
    return TransportBatchEnv(TransportParallelEnv, num_envs, **kwargs)


def parallel_env(**kwargs: Any) -> TransportParallelEnv:
    """The Parallel API environment (keyword arguments as in :class:`TransportParallelEnv`)."""
    return TransportParallelEnv(**kwargs)


def raw_env(**kwargs: Any):
    """The AEC environment without wrappers (``parallel_to_aec`` of :func:`parallel_env`)."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC environment with PettingZoo's order-enforcing wrapper."""
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
