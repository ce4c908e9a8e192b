"""Stable-Baselines3 on the PettingZoo env with parameter sharing, with no glue.

:class:`SB3ParallelVecEnv` turns ``n`` copies of a PettingZoo parallel env into
``n * agents`` SB3 sub-envs, one per (copy, agent), so that one SB3 policy acts for every
agent on its own observation (parameter sharing). It is SuperSuit's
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

from .transport_v0 import pad

__all__ = ["SB3ParallelVecEnv", "TeamCopies", "make_parallel_envs", "pad"]


def make_parallel_envs(n: int, env_kwargs: dict, obs_mode: str = "local") -> list:
    """``n`` copies of ``transport_v0.parallel_env(obs_mode=obs_mode, **env_kwargs)`` (any
    team; for a gantry team the same env as ``gantry_v0``)."""
    from . import transport_v0

    return [transport_v0.parallel_env(obs_mode=obs_mode, **env_kwargs) for _ in range(n)]


class TeamCopies:
    """``n`` parallel envs stepped together; every agent of a copy ends at the same step.

    Keeps each copy's episode return and length for the episode statistics."""

    def __init__(self, envs: list) -> None:
        if not envs:
            raise ValueError("TeamCopies: needs at least one env")
        self.envs = envs
        self.agents = list(envs[0].possible_agents)
        self.m = len(self.agents)
        #: each agent's action size (a team action row holds the longest)
        self.sizes = [int(envs[0].action_space(a).shape[0]) for a in self.agents]
        self._seed: int | None = None
        self.obs: list = [None] * len(envs)
        self.ret = np.zeros(len(envs))
        self.length = np.zeros(len(envs), dtype=np.int64)
        self.t0 = time.perf_counter()

    def reset(self) -> None:
        for c, e in enumerate(self.envs):
            seed = None if self._seed is None else self._seed + c
            self.obs[c], _ = e.reset(seed=seed)
        self._seed = None
        self.ret[:] = 0.0
        self.length[:] = 0

    def step(self, actions: np.ndarray):
        """``actions (copies, m, k)`` (agent ``i`` takes its first ``sizes[i]``): per-copy
        rewards, done and truncated flags, the terminal observations and the finished
        episodes' statistics."""
        n = len(self.envs)
        rewards, dones, truncs = np.zeros(n, np.float32), np.zeros(n, bool), np.zeros(n, bool)
        terminal: list[dict | None] = [None] * n
        episodes: list[dict | None] = [None] * n
        a0 = self.agents[0]
        for c, e in enumerate(self.envs):
            obs, r, term, trunc, _ = e.step({a: actions[c, i, : self.sizes[i]]
                                             for i, a in enumerate(self.agents)})
            rewards[c] = r[a0]
            self.ret[c] += r[a0]
            self.length[c] += 1
            if not e.agents:  # episode over: SB3 resets within the step
                dones[c] = True
                truncs[c] = bool(trunc[a0]) and not bool(term[a0])
                terminal[c] = obs
                episodes[c] = {"r": float(self.ret[c]), "l": int(self.length[c]),
                               "t": round(time.perf_counter() - self.t0, 6)}
                self.ret[c], self.length[c] = 0.0, 0
                obs, _ = e.reset()
            self.obs[c] = obs
        return rewards, dones, truncs, terminal, episodes

    def obs_of(self, agent: str) -> np.ndarray:
        return np.stack([o[agent] for o in self.obs])


class SB3ParallelVecEnv(VecEnv):
    """One SB3 sub-env per (copy, agent) of PettingZoo parallel envs (see the module docs).

    Parameters
    ----------
    envs : list of ParallelEnv
        Copies of one env. Agents with other spaces share one policy through padding
        (see the module docs).
    """

    def __init__(self, envs: list) -> None:
        from gymnasium import spaces

        self.team = TeamCopies(envs)
        e = envs[0]
        obs = [e.observation_space(a) for a in self.team.agents]
        self.obs_dim, self.act_dim = e.padded_sizes
        low = np.min([pad(o.low, self.obs_dim) for o in obs], axis=0)
        high = np.max([pad(o.high, self.obs_dim) for o in obs], axis=0)
        obs_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, (self.act_dim,), np.float32)
        super().__init__(len(envs) * self.team.m, obs_space, act_space)
        self._actions = None

    @classmethod
    def make(cls, num_copies: int = 8, obs_mode: str = "local", **env_kwargs: Any) -> SB3ParallelVecEnv:
        """``num_copies`` copies of ``gantry_v0.parallel_env(obs_mode=..., **env_kwargs)``."""
        if isinstance(num_copies, bool) or not isinstance(num_copies, int) or num_copies < 1:
            raise ValueError(f"num_copies must be a positive integer, got {num_copies!r}")
        return cls(make_parallel_envs(num_copies, env_kwargs, obs_mode))

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Seeds for the next ``reset()`` (SB3 calls this through ``PPO(seed=...)``)."""
        self.team._seed = seed
        return [None if seed is None else seed + c // self.team.m for c in range(self.num_envs)]

    def _flat_obs(self) -> np.ndarray:
        return np.stack([pad(o[a], self.obs_dim) for o in self.team.obs for a in self.team.agents])

    def reset(self) -> np.ndarray:
        self.team.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._flat_obs()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float64).reshape(len(self.team.envs),
                                                                      self.team.m, -1)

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
        for e in self.team.envs:
            e.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.team.envs[0], attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        for e in self.team.envs:
            setattr(e, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.team.envs[0], method_name)(*args, **kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
