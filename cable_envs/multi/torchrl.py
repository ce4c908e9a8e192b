"""TorchRL: :class:`TorchTransportEnv`, an ``EnvBase`` over the batched multi-agent env.

``TorchTransportEnv(num_envs=1024, scenario="mixed")`` has ``batch_size = [num_envs]`` and a
``group_map`` by robot kind (``{"gantry": ["gantry_0", "gantry_1"], "mobile": ["mobile_0"]}``,
as TorchRL's VMAS envs group agents). Its tensordicts hold, per group, ``(group,
"observation")`` ``(num_envs, n, obs_dim)``, ``(group, "action")`` ``(num_envs, n,
act_dim)`` in [-1, 1] and ``(group, "reward")`` ``(num_envs, n, 1)``; at the root
``"state"`` (the global state for centralised critics) and ``"done"``, ``"terminated"``,
``"truncated"`` ``(num_envs, 1)``. Partial resets follow TorchRL's ``"_reset"`` mask: only
the masked envs start over. The stepping is one compiled batch
(:class:`cable_envs.multi.batched.TransportBatchEnv`); no ``ParallelEnv`` is needed.

Needs ``torchrl`` (an optional extra).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from .transport_v0 import vector_env

__all__ = ["TorchTransportEnv"]


def _bounded(box, shape: tuple[int, ...]) -> Bounded:
    low = torch.as_tensor(np.broadcast_to(box.low, shape).copy())
    high = torch.as_tensor(np.broadcast_to(box.high, shape).copy())
    return Bounded(low=low, high=high, shape=torch.Size(shape), dtype=torch.float32)


class TorchTransportEnv(EnvBase):
    """``num_envs`` cable-transport teams as one TorchRL env (see the module)."""

    def __init__(self, num_envs: int = 16, device: str | torch.device = "cpu", **env_kwargs: Any):
        self.batch = vector_env(num_envs, autoreset=False, **env_kwargs)
        super().__init__(batch_size=torch.Size([self.batch.num_envs]), device=device)
        b, N = self.batch, self.batch.num_envs
        self.group_map = {g: list(names) for g, names in b.groups.items()}
        obs, act, rew = Composite(shape=(N,)), Composite(shape=(N,)), Composite(shape=(N,))
        for g, names in b.groups.items():
            n = len(names)
            osp, asp = b.observation_spaces[g], b.action_spaces[g]
            obs[g] = Composite({"observation": _bounded(osp, (N, *osp.shape))}, shape=(N, n))
            act[g] = Composite({"action": _bounded(asp, (N, *asp.shape))}, shape=(N, n))
            rew[g] = Composite({"reward": Unbounded(shape=(N, n, 1), dtype=torch.float32)},
                               shape=(N, n))
        obs["state"] = _bounded(b.state_space, (N, *b.state_space.shape))
        self.observation_spec = obs
        self.action_spec = act
        self.reward_spec = rew
        self.done_spec = Composite(
            {k: Categorical(2, shape=(N, 1), dtype=torch.bool)
             for k in ("done", "terminated", "truncated")}, shape=(N,))
        self._seed: int | None = None

    # TorchRL's EnvBase interface ------------------------------------------------
    def _observation_td(self, obs: dict[str, np.ndarray]) -> dict[str, Any]:
        out: dict[str, Any] = {g: TensorDict({"observation": torch.as_tensor(o)},
                                             batch_size=o.shape[:2]) for g, o in obs.items()}
        out["state"] = torch.as_tensor(self.batch.state())
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        N = self.batch.num_envs
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(N).cpu().numpy().astype(bool)
        if mask is None or mask.all():
            obs, _ = self.batch.reset(seed=self._seed)
            self._seed = None
        else:
            obs, _ = self.batch.reset(options={"reset_mask": mask})
        false = torch.zeros((N, 1), dtype=torch.bool)
        return TensorDict({**self._observation_td(obs), "done": false, "terminated": false.clone(),
                           "truncated": false.clone()}, batch_size=self.batch_size,
                          device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = {g: tensordict.get((g, "action")).detach().cpu().numpy()
                   for g in self.group_map}
        obs, rew, term, trunc, _ = self.batch.step(actions)
        g0 = next(iter(self.group_map))
        terminated = torch.as_tensor(term[g0][:, :1])
        truncated = torch.as_tensor(trunc[g0][:, :1])
        out = self._observation_td(obs)
        for g, r in rew.items():
            out[g]["reward"] = torch.as_tensor(r, dtype=torch.float32).unsqueeze(-1)
        return TensorDict({**out, "done": terminated | truncated, "terminated": terminated,
                           "truncated": truncated}, batch_size=self.batch_size, device=self.device)

    def _set_seed(self, seed: int | None) -> int | None:
        """The next full reset seeds env ``i`` with ``seed + i``."""
        self._seed = None if seed is None else int(seed)
        return None if seed is None else int(seed) + self.batch.num_envs
