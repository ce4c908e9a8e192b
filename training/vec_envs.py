"""SB3 ``VecEnv`` adapters for the three training modes.

- ``single``: the batched Gymnasium env (:class:`cable_envs.envs.sb3.SB3VecEnv`).
- ``shared``: :class:`ParallelEnvVecEnv` turns ``n`` copies of a PettingZoo parallel env
  into ``n * agents`` SB3 sub-envs, one per (copy, agent), so one policy (parameter
  sharing) acts for every gantry on its own local observation. It is SuperSuit's
  ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` in one small class, with the
  ``seed()`` SB3 needs for ``PPO(seed=...)``.
- ``independent``: :class:`AgentViewVecEnv` shows one agent's side of the same copies;
  the other agents act with their own (current) policies.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

__all__ = ["AgentViewVecEnv", "ParallelEnvVecEnv", "make_parallel_envs"]


def make_parallel_envs(n: int, env_kwargs: dict) -> list:
    from cable_envs.multi import gantry_v0

    return [gantry_v0.parallel_env(obs_mode="local", **env_kwargs) for _ in range(n)]


class _TeamCopies:
    """``n`` parallel envs stepped together; every agent terminates at the same step."""

    def __init__(self, envs: list) -> None:
        self.envs = envs
        self.agents = list(envs[0].possible_agents)
        self.m = len(self.agents)
        self._seed: int | None = None
        self.obs = [None] * len(envs)

    def reset(self) -> None:
        for c, e in enumerate(self.envs):
            seed = None if self._seed is None else self._seed + c
            self.obs[c], _ = e.reset(seed=seed)
        self._seed = None

    def step(self, actions: np.ndarray):
        """``actions (copies, m, 1)``: per-copy rewards, done flags and terminal obs."""
        n = len(self.envs)
        rewards, dones = np.zeros(n, np.float32), np.zeros(n, bool)
        terminal: list[dict | None] = [None] * n
        for c, e in enumerate(self.envs):
            obs, r, term, trunc, _ = e.step({a: actions[c, i] for i, a in enumerate(self.agents)})
            rewards[c] = r[self.agents[0]]
            if not e.agents:  # episode over: SB3 resets within the step
                dones[c] = True
                terminal[c] = obs
                obs, _ = e.reset()
            self.obs[c] = obs
        return rewards, dones, terminal

    def obs_of(self, agent: str) -> np.ndarray:
        return np.stack([o[agent] for o in self.obs])


class ParallelEnvVecEnv(VecEnv):
    """One SB3 sub-env per (copy, agent): parameter-shared training on a PettingZoo env."""

    def __init__(self, envs: list) -> None:
        self.team = _TeamCopies(envs)
        e = envs[0]
        a0 = self.team.agents[0]
        super().__init__(len(envs) * self.team.m, e.observation_space(a0), e.action_space(a0))
        self._actions = None

    def seed(self, seed: int | None = None):
        self.team._seed = seed
        return [seed] * self.num_envs

    def _flat_obs(self) -> np.ndarray:
        return np.stack([o[a] for o in self.team.obs for a in self.team.agents])

    def reset(self) -> np.ndarray:
        self.team.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._flat_obs()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float64).reshape(len(self.team.envs),
                                                                      self.team.m, -1)

    def step_wait(self):
        rewards, dones, terminal = self.team.step(self._actions)
        m = self.team.m
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for c in np.flatnonzero(dones):
            for i, a in enumerate(self.team.agents):
                infos[c * m + i] = {"terminal_observation": terminal[c][a],
                                    "TimeLimit.truncated": False}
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


class AgentViewVecEnv(VecEnv):
    """``agent``'s side of ``n`` team copies; ``others(agent_j, obs (n, d)) -> (n, 1)``
    gives the other agents' actions (their current policies)."""

    def __init__(self, envs: list, agent: str,
                 others: Callable[[str, np.ndarray], np.ndarray]) -> None:
        self.team = _TeamCopies(envs)
        self.agent, self.others = agent, others
        e = envs[0]
        super().__init__(len(envs), e.observation_space(agent), e.action_space(agent))
        self._actions = None

    def seed(self, seed: int | None = None):
        self.team._seed = seed
        return [seed] * self.num_envs

    def reset(self) -> np.ndarray:
        self.team.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self.team.obs_of(self.agent)

    def step_async(self, actions: np.ndarray) -> None:
        n, m = len(self.team.envs), self.team.m
        full = np.empty((n, m, 1))
        for i, a in enumerate(self.team.agents):
            if a == self.agent:
                full[:, i] = np.asarray(actions, dtype=np.float64).reshape(n, 1)
            else:
                full[:, i] = np.asarray(self.others(a, self.team.obs_of(a))).reshape(n, 1)
        self._actions = full

    def step_wait(self):
        rewards, dones, terminal = self.team.step(self._actions)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for c in np.flatnonzero(dones):
            infos[c] = {"terminal_observation": terminal[c][self.agent],
                        "TimeLimit.truncated": False}
        return self.team.obs_of(self.agent), rewards, dones, infos

    close = ParallelEnvVecEnv.close
    get_attr = ParallelEnvVecEnv.get_attr
    set_attr = ParallelEnvVecEnv.set_attr
    env_method = ParallelEnvVecEnv.env_method
    env_is_wrapped = ParallelEnvVecEnv.env_is_wrapped
