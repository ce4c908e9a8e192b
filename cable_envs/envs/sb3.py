"""Stable-Baselines3 ``VecEnv`` adapter for the natively batched environment.

SB3 resets finished sub-environments within the same step and hands the last
observation over in ``infos[i]["terminal_observation"]``; this adapter does exactly that
on top of :class:`CableTransportVectorEnv`'s compiled core, so SB3 trains on
thousands of environments without one Python env object per sub-environment. A finished
episode's statistics go in ``infos[i]["episode"] = {"r", "l", "t"}`` as SB3's ``Monitor``
writes them, so ``model.ep_info_buffer`` fills without a ``VecMonitor``.
Requires ``stable-baselines3`` (the ``train`` or ``test`` extra).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .gantry import check_action
from .vector import CableTransportVectorEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """``SB3VecEnv(num_envs, **make_kwargs)``: SB3's VecEnv API over the batched env."""

    def __init__(self, num_envs: int = 8, **kwargs: Any) -> None:
        self.venv = CableTransportVectorEnv(num_envs, **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None
        self._ret = np.zeros(num_envs)
        self._len = np.zeros(num_envs, dtype=np.int64)
        self._t0 = time.perf_counter()

    def seed(self, seed: int | None = None):
        """Seeds for the next ``reset()`` (SB3 calls this through ``PPO(seed=...)``)."""
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        self._ret[:] = 0.0
        self._len[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_action(actions, (self.num_envs, self.venv.core.d), "actions")

    def step_wait(self):
        core = self.venv.core
        terminated = core.step(self._actions)
        rewards = core.reward.astype(np.float32)
        obs = self.venv.observations()
        tf = core.tf.copy()
        infos: list[dict[str, Any]] = [{"tf": float(tf[i])} for i in range(self.num_envs)]
        self._ret += core.reward
        self._len += 1
        done = np.flatnonzero(terminated)
        t = round(time.perf_counter() - self._t0, 6)
        for i in done:
            infos[i]["terminal_observation"] = obs[i].copy()
            infos[i]["TimeLimit.truncated"] = False
            infos[i]["episode"] = {"r": float(self._ret[i]), "l": int(self._len[i]), "t": t}
        self._ret[done] = 0.0
        self._len[done] = 0
        if len(done):
            core.reset(done, self.venv.trajectories_for(done),
                       rngs=[self.venv._rngs[i] for i in done])
            obs[done] = self.venv.observations()[done]
        return obs, rewards, terminated.copy(), infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [self.venv.render()[0]]
