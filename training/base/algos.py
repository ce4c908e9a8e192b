"""The SB3 algorithms a config can name: one registry that config validation, model
building, policy-file loading, the actor export and behaviour cloning all read.

Adding an algorithm is one :class:`Algorithm` entry in :data:`ALGORITHMS`: where its
class lives, which modules make its deterministic actor, and how to read its mean action.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from training.base.errors import ConfigError

__all__ = ["ALGORITHMS", "ALGO_NAMES", "Algorithm", "actor_of", "algo_class", "algorithm_of",
           "build_model", "check_algo_kwargs", "get_algorithm", "mean_action"]

#: keyword arguments the trainer sets itself (a config may not)
_RESERVED = {"policy", "env", "seed", "verbose", "tensorboard_log", "policy_kwargs", "device",
             "_init_setup_model"}


def _gaussian_actor(pol) -> tuple[list, bool]:
    """PPO and A2C: the mean of the Gaussian is the policy net, then the action net."""
    return [*pol.mlp_extractor.policy_net, pol.action_net], False


def _gaussian_mean(model, obs):
    return model.policy.get_distribution(obs).distribution.mean


@dataclass(frozen=True)
class Algorithm:
    """One SB3 algorithm as the project uses it.

    Attributes
    ----------
    name : str
        What a config's ``algo`` says.
    class_path : str
        ``"module:Class"`` of the SB3 class (imported on use: SB3 and torch stay optional).
    actor_modules : callable
        ``policy -> (torch modules in order, squash)``: the deterministic actor, what a
        policy file's numpy actor copies (``squash``: a tanh on the output, as SAC's).
    mean_action : callable
        ``(model, obs tensor) -> action tensor``: the deterministic action with gradients,
        what behaviour cloning fits.
    critic_key : str
        The critic's key in SB3's ``net_arch`` dict (``vf`` on-policy, ``qf`` off-policy),
        used where the actor has its own ``actor_arch``.
    gaussian : bool
        Whether the policy has a state-independent ``log_std`` (``log_std_init`` applies).
    multi_agent : bool
        Whether the decentralised modes may train it (on-policy: no replay buffer per agent).
    """
    name: str
    class_path: str
    actor_modules: Callable[[Any], tuple[list, bool]]
    mean_action: Callable[[Any, Any], Any]
    critic_key: str
    gaussian: bool
    multi_agent: bool

    def load_class(self) -> type:
        module, cls = self.class_path.split(":")
        try:
            return getattr(importlib.import_module(module), cls)
        except ImportError as exc:
            raise ImportError(f"algorithm {self.name!r} needs {module.split('.')[0]} "
                              f"(pip install -e '.[train]'): {exc}") from None


ALGORITHMS: dict[str, Algorithm] = {a.name: a for a in (
    Algorithm("ppo", "stable_baselines3:PPO", _gaussian_actor, _gaussian_mean, "vf", True, True),
    Algorithm("a2c", "stable_baselines3:A2C", _gaussian_actor, _gaussian_mean, "vf", True, True),
    Algorithm("sac", "stable_baselines3:SAC",
              lambda pol: ([*pol.actor.latent_pi, pol.actor.mu], True),
              lambda model, obs: model.policy.actor(obs, deterministic=True), "qf", False, False),
    Algorithm("td3", "stable_baselines3:TD3",
              lambda pol: (list(pol.actor.mu), False),  # its last layer is a Tanh already
              lambda model, obs: model.policy.actor(obs), "qf", False, False),
)}
ALGO_NAMES = tuple(ALGORITHMS)


def get_algorithm(name: str) -> Algorithm:
    """The registry entry for ``name``; an unknown one is a ValueError listing the known."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {list(ALGORITHMS)}")
    return ALGORITHMS[name]


def algo_class(name: str) -> type:
    """The SB3 class of an algorithm name."""
    return get_algorithm(name).load_class()


def algorithm_of(model) -> Algorithm:
    """The registry entry of an SB3 model (by its class)."""
    for a in ALGORITHMS.values():
        if a.class_path.endswith(f":{type(model).__name__}"):
            return a
    raise TypeError(f"unsupported model {type(model).__name__}; known: {list(ALGORITHMS)}")


#: ranges of the hyperparameters SB3 itself does not check before it fails deep inside
#: (name: (low, high, low inclusive, high inclusive))
_RANGES = {"learning_rate": (0.0, None, False, False), "gamma": (0.0, 1.0, False, True),
           "gae_lambda": (0.0, 1.0, True, True), "clip_range": (0.0, None, False, False),
           "tau": (0.0, 1.0, False, True), "vf_coef": (0.0, None, True, False),
           "max_grad_norm": (0.0, None, False, False), "n_steps": (1, None, True, False),
           "batch_size": (1, None, True, False), "n_epochs": (1, None, True, False),
           "buffer_size": (1, None, True, False), "learning_starts": (0, None, True, False),
           "gradient_steps": (-1, None, True, False), "policy_delay": (1, None, True, False),
           "target_policy_noise": (0.0, None, True, False),
           "target_noise_clip": (0.0, None, True, False)}


def _check_value(algo: str, key: str, value: Any, default: Any, where: str) -> None:
    def bad(msg: str) -> ConfigError:
        return ConfigError(f"{where}: [algo_kwargs] {key} {msg}, got {value!r}")

    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("must be true or false")
    elif isinstance(default, int) and key != "train_freq":
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise bad(f"must be an integer ({algo.upper()}'s default is {default!r})")
    elif isinstance(default, float) and not number:
        raise bad(f"must be a number ({algo.upper()}'s default is {default!r})")
    elif isinstance(default, str) and not (isinstance(value, str) or number):
        raise bad(f"must be a string or a number ({algo.upper()}'s default is {default!r})")
    if key in _RANGES and number:
        lo, hi, lo_in, hi_in = _RANGES[key]
        if (lo is not None and (value < lo or (value == lo and not lo_in))) or (
                hi is not None and (value > hi or (value == hi and not hi_in))):
            span = (("[" if lo_in else "(") + f"{lo}, " + (f"{hi}" if hi is not None else "inf")
                    + ("]" if hi_in and hi is not None else ")"))
            raise bad(f"must be in {span}")


def check_algo_kwargs(algo: str, kwargs: dict[str, Any], where: str = "config") -> None:
    """Every key of ``[algo_kwargs]`` must be an argument of the SB3 class, of the type of
    its default and within its range (what SB3 would otherwise fail on deep inside)."""
    sig = inspect.signature(algo_class(algo).__init__).parameters
    params = set(sig) - {"self"}
    bad = sorted(set(kwargs) - (params - _RESERVED))
    if bad:
        raise ConfigError(f"{where}: [algo_kwargs]: {bad} not accepted by {algo.upper()} "
                          f"(set by the trainer: {sorted(_RESERVED & params)}; "
                          f"accepted: {sorted(params - _RESERVED)})")
    for key, value in kwargs.items():
        _check_value(algo, key, value, sig[key].default, where)


def build_model(cfg, env, tensorboard_log: str | None):
    """A fresh SB3 model for ``cfg`` on ``env``."""
    import torch.nn as nn

    algo = get_algorithm(cfg.algo)
    act = {"tanh": nn.Tanh, "relu": nn.ReLU}[cfg.policy.activation]
    arch: Any = list(cfg.policy.net_arch)
    if cfg.policy.actor_arch:
        arch = {"pi": list(cfg.policy.actor_arch), algo.critic_key: arch}
    policy_kwargs = {"net_arch": arch, "activation_fn": act}
    if algo.gaussian:
        policy_kwargs["log_std_init"] = cfg.policy.log_std_init
    return algo.load_class()("MlpPolicy", env, seed=cfg.seed, verbose=0,
                             tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs,
                             device="cpu", **cfg.algo_kwargs)


def actor_of(model, obs_norm: dict | None = None):
    """The model's deterministic actor as a torch-free :class:`agents.learned.NumpyPolicy`
    (``obs_norm``: the observation statistics it normalises with, or None)."""
    import torch.nn as nn

    from agents.learned import NumpyPolicy

    mods, squash = algorithm_of(model).actor_modules(model.policy)
    layers: list[tuple[str, Any]] = []
    for m in mods:
        if isinstance(m, nn.Linear):
            layers.append(("linear", (m.weight.detach().cpu().numpy().T.astype(np.float64),
                                      m.bias.detach().cpu().numpy().astype(np.float64))))
        elif isinstance(m, (nn.Tanh, nn.ReLU)):
            layers.append((type(m).__name__.lower(), None))
        elif not isinstance(m, (nn.Identity, nn.Flatten)):
            raise TypeError(f"NumpyPolicy: unsupported layer {m}")
    norm = obs_norm or {}
    return NumpyPolicy(layers, squash, norm.get("mean"), norm.get("var"),
                       norm.get("clip_obs", 10.0), norm.get("epsilon", 1e-8))


def mean_action(model, obs):
    """The model's deterministic action on an observation tensor, with gradients."""
    return algorithm_of(model).mean_action(model, obs)
