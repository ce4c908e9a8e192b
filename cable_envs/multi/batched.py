"""``transport_v0.vector_env``: ``num_envs`` multi-agent teams stepped as one compiled
batch, agents grouped by robot kind (as VMAS and TorchRL's ``group_map`` do).

Every array has a leading ``num_envs`` axis and, per group, an agent axis in robot order:

==================  ====================================================================
observations        ``{group: (num_envs, n_agents, obs_dim) float32}``
actions             ``{group: (num_envs, n_agents, act_dim)}``, in [-1, 1] (clipped)
rewards             ``{group: (num_envs, n_agents) float64}``: the team's reward, shared
terminated          ``{group: (num_envs, n_agents) bool}``: the trajectory's end
truncated           ``{group: (num_envs, n_agents) bool}``: ``max_cycles`` steps
state               ``(num_envs, state_dim) float32``: the single-agent observation
==================  ====================================================================

Groups are the robot kinds (``gantry``, ``mobile``, ``arm``, ...), their agents
``<kind>_<n>`` as in :mod:`cable_envs.multi.transport_v0`, which this env equals step for
step: for the same seeds and actions, env ``i``'s observations and rewards are
``transport_v0``'s (``tests/test_batched.py``). Seeding is per env (``seed + i``, or a list);
``autoreset=True`` resets the envs that ended, and only those, in the same step (their
last observations in ``info["final_observation"]``, masked by ``info["_final"]``);
``reset(options={"reset_mask": mask})`` resets a subset (what TorchRL's partial resets do).
A bad action batch is refused naming the group and the env index, before any env moves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from ..envs.core import TransportCore
from ..envs.parts import group_observations
from ..envs.parts import observations as gather_observations
from ..envs.vector import reset_indices, seed_generators, trajectories_for

__all__ = ["TransportBatchEnv"]


class TransportBatchEnv:
    """``num_envs`` :mod:`~cable_envs.multi.transport_v0` teams as arrays (see the module)."""

    metadata = {"name": "transport_v0_batched"}

    def __init__(self, layout: type, num_envs: int = 16, obs_mode: str = "local",
                 max_cycles: int | None = None, autoreset: bool = True, **config: Any) -> None:
        """``layout``: the parallel env class whose per-agent layout (observation indexes,
        spaces, names) the batch shares, :class:`~cable_envs.multi.transport_v0.
        TransportParallelEnv` (made through :func:`~cable_envs.multi.transport_v0.vector_env`)."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"vector_env: num_envs must be a positive integer, got {num_envs!r}")
        # the per-agent layout (indexes, spaces, names) is the parallel env's, by construction
        self._layout = layout(obs_mode=obs_mode, max_cycles=max_cycles, **config)
        lay = self._layout
        self.config, self.obs_mode, self.max_cycles = lay.config, obs_mode, max_cycles
        self.num_envs = int(num_envs)
        self.autoreset = bool(autoreset)
        self.core = TransportCore(self.config, self.num_envs)
        self.possible_agents = list(lay.possible_agents)
        self.groups: dict[str, list[str]] = {}
        for a in self.possible_agents:
            self.groups.setdefault(a.rsplit("_", 1)[0], []).append(a)
        i_of = {a: i for i, a in enumerate(self.possible_agents)}
        self._group_rows = {g: [i_of[a] for a in names] for g, names in self.groups.items()}
        #: per group: the feature columns each agent observes ``(n, d)``, its bounds, the
        #: one-hot ids (local mode) and each agent's slice of the team's configuration
        self._index, self._lo, self._hi, self._ids, self._slices = {}, {}, {}, {}, {}
        self.observation_spaces: dict[str, spaces.Box] = {}
        self.action_spaces: dict[str, spaces.Box] = {}
        for g, rows in self._group_rows.items():
            self._index[g] = np.array([lay._index[i] for i in rows], dtype=np.int64)
            sp = [lay.observation_space(self.possible_agents[i]) for i in rows]
            self._lo[g] = np.stack([s.low for s in sp])
            self._hi[g] = np.stack([s.high for s in sp])
            self._ids[g] = np.ascontiguousarray(lay._tail[rows])
            self._slices[g] = [lay.agent_slices[self.possible_agents[i]] for i in rows]
            a_dim = self._slices[g][0].stop - self._slices[g][0].start
            self.observation_spaces[g] = spaces.Box(self._lo[g], self._hi[g], dtype=np.float32)
            self.action_spaces[g] = spaces.Box(-1.0, 1.0, (len(rows), a_dim), np.float32)
        self.state_space = lay.state_space
        self._state_lo, self._state_hi = lay.state_space.low, lay.state_space.high
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._cycles = np.zeros(self.num_envs, dtype=np.int64)
        self._action = np.zeros((self.num_envs, self.core.d))
        self._has_reset = False

    # ------------------------------------------------------------ arrays
    def observations(self) -> dict[str, np.ndarray]:
        """Every group's observations ``(num_envs, n, d)`` float32 (fresh arrays)."""
        f = self.core.features
        return {g: group_observations(f, idx, self._ids[g], self._lo[g], self._hi[g])
                for g, idx in self._index.items()}

    def state(self) -> np.ndarray:
        """The global state ``(num_envs, state_dim)``: each env's single-agent observation."""
        return gather_observations(self.core.features, self.core.obs_index, self._state_lo,
                                   self._state_hi)

    def _per_agent(self, v: np.ndarray) -> dict[str, np.ndarray]:
        return {g: np.repeat(v[:, None], len(rows), axis=1) for g, rows in self._group_rows.items()}

    # ------------------------------------------------------------ episodes
    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset every env (seeds ``seed + i``, or a list of ``num_envs``), or with
        ``options={"reset_mask": mask}`` the masked ones only."""
        options = dict(options or {})
        idx = reset_indices(options, self.num_envs, "vector_env.reset")
        if "env_ids" in options:
            ids = np.asarray(options.pop("env_ids"))
            bad = ids[(ids < 0) | (ids >= self.num_envs)] if ids.dtype.kind in "iu" else ids
            if ids.dtype.kind not in "iu" or len(bad):
                raise ValueError(f"vector_env.reset: env_ids must be integers in "
                                 f"0..{self.num_envs - 1}, got {bad.tolist()}")
            idx = np.unique(ids)
        seed_generators(self._rngs, seed, idx, "vector_env.reset")
        opts = {k: v for k, v in options.items() if k != "options"}
        fixed, start = self.core.parse_options(opts)
        self._restart(idx, fixed, start)
        self._has_reset = True
        return self.observations(), {}

    def _restart(self, idx: np.ndarray, fixed=None, start=None) -> None:
        trajs = trajectories_for(self.core, self._rngs, idx, fixed)
        self.core.reset(idx, trajs, start, [self._rngs[i] for i in idx])
        self._cycles[idx] = 0

    def _read_actions(self, actions: Any) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(f"vector_env.step takes a dict of group to action batch "
                            f"({list(self.groups)}), got {type(actions).__name__}")
        unknown = sorted(set(actions) - set(self.groups), key=str)
        if unknown:
            raise ValueError(f"vector_env.step: unknown group(s) {unknown}; groups: {list(self.groups)}")
        missing = [g for g in self.groups if g not in actions]
        if missing:
            raise ValueError(f"vector_env.step: no actions for group(s) {missing}")
        out = self._action
        for g, a in actions.items():
            want = (self.num_envs, *self.action_spaces[g].shape)
            x = np.asarray(a)
            if x.dtype.kind not in "fiu":
                raise ValueError(f"vector_env.step: group {g!r}: actions must be numbers, "
                                 f"got dtype {x.dtype}")
            if x.shape != want:
                raise ValueError(f"vector_env.step: group {g!r}: actions must have shape {want} "
                                 f"(num_envs, agents, action size), got {x.shape}")
            bad = ~np.isfinite(x)
            if bad.any():
                i, j = (int(v) for v in np.argwhere(bad)[0][:2])
                raise ValueError(f"vector_env.step: group {g!r}: env {i}, agent "
                                 f"{self.groups[g][j]!r} has a non-finite action {x[i, j].tolist()}")
        for g, a in actions.items():  # every batch checked: now write them
            x = np.asarray(a, dtype=float)
            for j, sl in enumerate(self._slices[g]):
                out[:, sl] = x[:, j]
        return out

    def step(self, actions: dict[str, Any]):
        """One step of every env; returns ``(observations, rewards, terminated, truncated,
        info)``, each a dict of group arrays (see the module)."""
        if not self._has_reset:
            raise RuntimeError("vector_env: call reset() before step()")
        a = self._read_actions(actions)
        terminated = self.core.step(a)
        self._cycles += 1
        truncated = ((self._cycles >= self.max_cycles) & ~terminated if self.max_cycles is not None
                     else np.zeros(self.num_envs, dtype=bool))
        reward = self.core.reward.copy()
        obs = self.observations()
        info: dict[str, Any] = {"tf": self.core.tf.copy(), "q": self.core.q.copy()}
        ended = terminated | truncated
        if self.autoreset and ended.any():
            idx = np.flatnonzero(ended)
            info["final_observation"] = obs
            info["_final"] = ended
            self._restart(idx)
            obs = self.observations()
        return (obs, self._per_agent(reward), self._per_agent(terminated),
                self._per_agent(truncated), info)
