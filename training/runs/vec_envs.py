"""SB3 ``VecEnv`` adapters for the three training modes.

- ``single``: the batched Gymnasium env (:class:`cable_envs.envs.sb3.SB3VecEnv`).
- ``shared``: :class:`cable_envs.multi.sb3.SB3ParallelVecEnv` (here ``ParallelEnvVecEnv``)
  turns ``n`` team copies (one compiled batch) into ``n * agents`` SB3 sub-envs, one per
  (copy, agent), so one policy (parameter sharing) acts for every robot.
- ``independent``: :class:`AgentViewVecEnv` shows one agent's side of the same copies;
  the other agents act with their own (current) policies.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from cable_envs.multi.sb3 import SB3ParallelVecEnv, TeamCopies, make_parallel_envs

__all__ = ["AgentViewVecEnv", "ParallelEnvVecEnv", "make_parallel_envs"]


#: the parameter-shared adapter is public: :mod:`cable_envs.multi.sb3`
ParallelEnvVecEnv = SB3ParallelVecEnv


class AgentViewVecEnv(VecEnv):
    """``agent``'s side of ``n`` team copies; ``others(agent_j, obs (n, d)) -> (n, 1)``
    gives the other agents' actions (their current policies)."""

    def __init__(self, envs, agent: str,
                 others: Callable[[str, np.ndarray], np.ndarray]) -> None:
        self.team = TeamCopies(envs)
        self.agent, self.others = agent, others
        e = self.team.layout
        super().__init__(self.team.n, e.observation_space(agent), e.action_space(agent))
        self._actions = None

    def seed(self, seed: int | None = None):
        self.team._seed = seed
        return [seed] * self.num_envs

    def reset(self) -> np.ndarray:
        self.team.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self.team.obs_of(self.agent)

    def step_async(self, actions: np.ndarray) -> None:
        n, m = self.team.n, self.team.m
        full = np.zeros((n, m, max(self.team.sizes)))
        for i, a in enumerate(self.team.agents):
            k = self.team.sizes[i]
            if a == self.agent:
                full[:, i, :k] = np.asarray(actions, dtype=np.float64).reshape(n, k)
            else:
                full[:, i, :k] = np.asarray(self.others(a, self.team.obs_of(a))).reshape(n, k)
        self._actions = full

    def step_wait(self):
        rewards, dones, truncs, terminal, episodes = self.team.step(self._actions)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for c in np.flatnonzero(dones):
            infos[c] = {"terminal_observation": terminal[c][self.agent],
                        "TimeLimit.truncated": bool(truncs[c]), "episode": dict(episodes[c])}
        return self.team.obs_of(self.agent), rewards, dones, infos

    close = ParallelEnvVecEnv.close
    get_attr = ParallelEnvVecEnv.get_attr
    set_attr = ParallelEnvVecEnv.set_attr
    env_method = ParallelEnvVecEnv.env_method
    env_is_wrapped = ParallelEnvVecEnv.env_is_wrapped
