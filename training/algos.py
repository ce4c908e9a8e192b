"""The SB3 algorithms a config can name, and building one from a config."""

from __future__ import annotations

import inspect
from typing import Any

__all__ = ["ALGO_CLASSES", "algo_class", "build_model", "check_algo_kwargs"]

#: keyword arguments the trainer sets itself (a config may not)
_RESERVED = {"policy", "env", "seed", "verbose", "tensorboard_log", "policy_kwargs", "device",
             "_init_setup_model"}


def algo_class(algo: str):
    from stable_baselines3 import PPO, SAC, TD3

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    if algo not in classes:
        raise ValueError(f"unknown algorithm {algo!r}; known: {list(classes)}")
    return classes[algo]


ALGO_CLASSES = ("ppo", "sac", "td3")


def check_algo_kwargs(algo: str, kwargs: dict[str, Any], where: str = "config") -> None:
    """Every key of ``[algo_kwargs]`` must be an argument of the SB3 class."""
    from .config import ConfigError

    params = set(inspect.signature(algo_class(algo).__init__).parameters) - {"self"}
    bad = sorted(set(kwargs) - (params - _RESERVED))
    if bad:
        raise ConfigError(f"{where}: [algo_kwargs]: {bad} not accepted by {algo.upper()} "
                          f"(set by the trainer: {sorted(_RESERVED & params)}; "
                          f"accepted: {sorted(params - _RESERVED)})")


def build_model(cfg, env, tensorboard_log: str | None):
    """A fresh SB3 model for ``cfg`` on ``env``."""
    import torch.nn as nn

    cls = algo_class(cfg.algo)
    act = {"tanh": nn.Tanh, "relu": nn.ReLU}[cfg.policy.activation]
    arch: Any = list(cfg.policy.net_arch)
    if cfg.policy.actor_arch:
        critic = "vf" if cfg.algo == "ppo" else "qf"
        arch = {"pi": list(cfg.policy.actor_arch), critic: arch}
    policy_kwargs = {"net_arch": arch, "activation_fn": act}
    if cfg.algo == "ppo":
        policy_kwargs["log_std_init"] = cfg.policy.log_std_init
    return cls("MlpPolicy", env, seed=cfg.seed, verbose=0, tensorboard_log=tensorboard_log,
               policy_kwargs=policy_kwargs, device="cpu", **cfg.algo_kwargs)
