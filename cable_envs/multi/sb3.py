"""Stable-Baselines3 on the PettingZoo env with parameter sharing, with no glue.

:class:`SB3ParallelVecEnv` turns ``n`` copies of a team into ``n * agents`` SB3 sub-envs,
one per (copy, agent), so that one SB3 policy acts for every agent on its own observation
(parameter sharing). The copies step as one compiled batch
(:func:`cable_envs.multi.transport_v0.vector_env`: no Python loop over them), with the
numbers of ``n`` ``transport_v0`` parallel envs. It is SuperSuit's
``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` in one small class, plus what
SB3 needs from them:

* ``seed()``, so ``PPO(..., seed=...)`` works (copy ``c`` is seeded ``seed + c``);
* truncation (``max_cycles``) reaches SB3 as ``info["TimeLimit.truncated"] = True``, so its
  value bootstrap is right; the episode's end is ``done`` either way;
* episode statistics ``info["episode"] = {"r", "l", "t"}`` as SB3's ``Monitor`` writes them,
  so ``model.ep_info_buffer`` fills without a ``VecMonitor``;
* agents whose spaces differ (``transport_v0`` on a mixed team: a gantry acts with one
  number, a mobile base with two) share **one policy for every size**: observations are
  zero-padded to the longest and actions cut to each agent's own size (a gantry ignores
  the second output). The local observation's one-hot agent id tells the policy whose
  turn it is. One policy rather than one per kind, because every robot's data then
  trains the shared part of the task (reading the path and the team's TF).

>>> from stable_baselines3 import PPO
>>> from cable_envs.multi.sb3 import SB3ParallelVecEnv
>>> venv = SB3ParallelVecEnv.make(2, trajectory_length=12)   # 2 copies x 4 gantries
>>> model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0).learn(64)
>>> venv.num_envs, len(model.ep_info_buffer) > 0
(8, True)
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .batched import TransportBatchEnv
from .transport_v0 import pad

__all__ = ["SB3ParallelVecEnv", "SB3TeamsVecEnv", "TeamCopies", "make_parallel_envs", "pad"]


def make_parallel_envs(n: int, env_kwargs: dict, obs_mode: str = "local") -> TransportBatchEnv:
    """``n`` team copies of ``transport_v0`` (any team; for a gantry team the env of
    ``gantry_v0``) as one compiled batch (:func:`transport_v0.vector_env`)."""
    from . import transport_v0

    return transport_v0.vector_env(n, obs_mode=obs_mode, **env_kwargs)


class TeamCopies:
    """``n`` team copies stepped as one batch (:class:`~cable_envs.multi.batched.
    TransportBatchEnv`, no loop over copies); every agent of a copy ends at the same step.
    Keeps each copy's episode return and length for the episode statistics.

    ``envs``: the batch, or (as before the batch) a list of ``transport_v0`` parallel envs
    whose options and number it takes."""

    def __init__(self, envs: TransportBatchEnv | list) -> None:
        from . import transport_v0

        if isinstance(envs, list):
            if not envs:
                raise ValueError("TeamCopies: needs at least one env")
            e = envs[0]
            envs = transport_v0.vector_env(len(envs), obs_mode=e.obs_mode, max_cycles=e.max_cycles,
                                           neighbours=e.neighbours, **e.config.options())
        self.batch = envs
        self.layout = envs._layout  # one parallel env: the per-agent spaces and names
        self.n = envs.num_envs
        self.agents = list(envs.possible_agents)
        self.m = len(self.agents)
        #: each agent's action size (a team action row holds the longest)
        self.sizes = [int(self.layout.action_space(a).shape[0]) for a in self.agents]
        #: each agent's (group, row in the group)
        self._where = {a: (g, j) for g, names in envs.groups.items() for j, a in enumerate(names)}
        self._seed: int | None = None
        self.obs: dict[str, np.ndarray] = {}
        self.ret = np.zeros(self.n)
        self.length = np.zeros(self.n, dtype=np.int64)
        self.t0 = time.perf_counter()

    @property
    def envs(self) -> list:
        """The layout env, once per copy (what ``get_attr`` and ``env_method`` ask)."""
        return [self.layout] * self.n

    def reset(self) -> None:
        self.obs, _ = self.batch.reset(seed=self._seed)
        self._seed = None
        self.ret[:] = 0.0
        self.length[:] = 0

    def step(self, actions: np.ndarray):
        """``actions (copies, m, k)`` (agent ``i`` takes its first ``sizes[i]``): per-copy
        rewards, done and truncated flags, the terminal observations and the finished
        episodes' statistics."""
        acts = {}
        for g, names in self.batch.groups.items():
            i0 = [self.agents.index(a) for a in names]
            k = self.sizes[i0[0]]
            acts[g] = actions[:, i0, :k]
        obs, rew, term, trunc, info = self.batch.step(acts)
        g0 = next(iter(self.batch.groups))
        rewards = rew[g0][:, 0].astype(np.float32)
        dones = term[g0][:, 0] | trunc[g0][:, 0]
        truncs = trunc[g0][:, 0] & ~term[g0][:, 0]
        self.ret += rew[g0][:, 0]
        self.length += 1
        terminal: list[dict | None] = [None] * self.n
        episodes: list[dict | None] = [None] * self.n
        if dones.any():
            final = info["final_observation"]
            now = round(time.perf_counter() - self.t0, 6)
            for c in np.flatnonzero(dones):
                terminal[c] = {a: final[g][c, j] for a, (g, j) in self._where.items()}
                episodes[c] = {"r": float(self.ret[c]), "l": int(self.length[c]), "t": now}
            self.ret[dones], self.length[dones] = 0.0, 0
        self.obs = obs
        return rewards, dones, truncs, terminal, episodes

    def obs_of(self, agent: str) -> np.ndarray:
        """Every copy's observation of ``agent`` ``(copies, d)``."""
        g, j = self._where[agent]
        return np.ascontiguousarray(self.obs[g][:, j])  # contiguous, as a policy's input was

    def all_obs(self, width: int) -> np.ndarray:
        """Every (copy, agent) observation, zero-padded to ``width``: ``(copies * m, width)``."""
        out = np.zeros((self.n, self.m, width), np.float32)
        for i, a in enumerate(self.agents):
            o = self.obs_of(a)
            out[:, i, : o.shape[1]] = o
        return out.reshape(self.n * self.m, width)


class SB3ParallelVecEnv(VecEnv):
    """One SB3 sub-env per (copy, agent) of PettingZoo parallel envs (see the module docs).

    Parameters
    ----------
    envs : TransportBatchEnv or list of ParallelEnv
        The batch of team copies (or copies of one parallel env, whose options and number
        it takes). Agents with other spaces share one policy through padding (see the
        module docs).
    """

    def __init__(self, envs: TransportBatchEnv | list) -> None:
        from gymnasium import spaces

        self.team = TeamCopies(envs)
        e = self.team.layout
        obs = [e.observation_space(a) for a in self.team.agents]
        self.obs_dim, self.act_dim = e.padded_sizes
        low = np.min([pad(o.low, self.obs_dim) for o in obs], axis=0)
        high = np.max([pad(o.high, self.obs_dim) for o in obs], axis=0)
        obs_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, (self.act_dim,), np.float32)
        super().__init__(self.team.n * self.team.m, obs_space, act_space)
        self._actions = None

    @classmethod
    def make(cls, num_copies: int = 8, obs_mode: str = "local", **env_kwargs: Any) -> SB3ParallelVecEnv:
        """``num_copies`` copies of ``transport_v0`` (``obs_mode``, ``env_kwargs``) as one
        batch."""
        if isinstance(num_copies, bool) or not isinstance(num_copies, int) or num_copies < 1:
            raise ValueError(f"num_copies must be a positive integer, got {num_copies!r}")
        return cls(make_parallel_envs(num_copies, env_kwargs, obs_mode))

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Seeds for the next ``reset()`` (SB3 calls this through ``PPO(seed=...)``)."""
        self.team._seed = seed
        return [None if seed is None else seed + c // self.team.m for c in range(self.num_envs)]

    def _flat_obs(self) -> np.ndarray:
        return self.team.all_obs(self.obs_dim)

    def reset(self) -> np.ndarray:
        self.team.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._flat_obs()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float64).reshape(self.team.n, self.team.m, -1)

    def step_wait(self):
        rewards, dones, truncs, terminal, episodes = self.team.step(self._actions)
        m = self.team.m
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for c in np.flatnonzero(dones):
            for i, a in enumerate(self.team.agents):
                infos[c * m + i] = {"terminal_observation": pad(terminal[c][a], self.obs_dim),
                                    "TimeLimit.truncated": bool(truncs[c]),
                                    "episode": dict(episodes[c])}
        return self._flat_obs(), np.repeat(rewards, m), np.repeat(dones, m), infos

    def close(self) -> None:
        self.team.layout.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.team.layout, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.team.layout, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.team.layout, method_name)(*args, **kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


class SB3TeamsVecEnv(VecEnv):
    """Several teams' :class:`SB3ParallelVecEnv` side by side as one SB3 ``VecEnv``: one
    policy learns to act for every robot of every team (``transport_v0(describe=True)``
    gives every robot of any planar team an observation of one size).

    Parameters
    ----------
    envs : list of SB3ParallelVecEnv
        One per team; their observations and actions must have one size (padded sizes).
    """

    def __init__(self, envs: list[SB3ParallelVecEnv]) -> None:
        from gymnasium import spaces

        if not envs:
            raise ValueError("SB3TeamsVecEnv: needs at least one team")
        shapes = {(e.obs_dim, e.act_dim) for e in envs}
        if len(shapes) != 1:
            raise ValueError(f"SB3TeamsVecEnv: the teams' (observation, action) sizes differ: "
                             f"{sorted(shapes)}; build them with describe=True")
        self.envs = list(envs)
        low = np.min([e.observation_space.low for e in envs], axis=0)
        high = np.max([e.observation_space.high for e in envs], axis=0)
        obs_space = spaces.Box(low, high, dtype=np.float32)
        self._bounds = np.cumsum([0] + [e.num_envs for e in envs])
        super().__init__(int(self._bounds[-1]), obs_space, envs[0].action_space)
        self._actions = None

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Team ``i``'s copies are seeded from ``seed + 1000 * i`` (distinct paths per team)."""
        out: list[int | None] = []
        for i, e in enumerate(self.envs):
            out += e.seed(None if seed is None else seed + 1000 * i)
        return out

    def reset(self) -> np.ndarray:
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return np.concatenate([e.reset() for e in self.envs])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rew, done, infos = [], [], [], []
        for e, a, b in zip(self.envs, self._bounds[:-1], self._bounds[1:]):
            e.step_async(self._actions[a:b])
            o, r, d, i = e.step_wait()
            obs.append(o)
            rew.append(r)
            done.append(d)
            infos += i
        return np.concatenate(obs), np.concatenate(rew), np.concatenate(done), infos

    def close(self) -> None:
        for e in self.envs:
            e.close()

    def _split(self, indices):
        for i in self._get_indices(indices):
            k = int(np.searchsorted(self._bounds, i, side="right") - 1)
            yield self.envs[k], int(i - self._bounds[k])

    def get_attr(self, attr_name, indices=None):
        return [e.get_attr(attr_name, [j])[0] for e, j in self._split(indices)]

    def set_attr(self, attr_name, value, indices=None):
        for e in self.envs:
            e.set_attr(attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [e.env_method(method_name, *args, indices=[j], **kwargs)[0]
                for e, j in self._split(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
