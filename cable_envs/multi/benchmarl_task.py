"""BenchMARL: the cable-transport teams as a BenchMARL task (MAPPO, IPPO, MASAC, ...).

The task class builds :class:`cable_envs.multi.torchrl.TorchTransportEnv` (the natively
batched multi-agent env behind TorchRL's ``EnvBase``), so BenchMARL's collectors step
``num_envs`` teams as one compiled batch, with agents grouped by robot kind and the
global state (each env's single-agent observation) for centralised critics::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig
    from cable_envs.multi.benchmarl_task import CableTransportTask

    Experiment(task=CableTransportTask.PAPER.get_from_yaml(),
               algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(),
               critic_model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

The tasks are ``PAPER`` and ``MIXED``; their YAML files (``benchmarl_conf/<task>.yaml``
beside this module) hold the env options of :func:`cable_envs.multi.transport_v0.vector_env`
(``scenario``, ``obs_mode``, ``neighbours``, reward weights, ...). ``get_task(config)``
takes the same options as a dict. :func:`register` adds the tasks to BenchMARL's
registry as ``cable_envs/paper`` and ``cable_envs/mixed``, for its hydra runner
(``benchmark/run.py task=cable_envs/paper``, with ``benchmarl_conf`` on hydra's search
path). :func:`actor_layers` copies a trained continuous policy out of torch, in the
layer format of :class:`agents.learned.NumpyPolicy`.

Needs ``benchmarl`` (an optional extra; it pins its own torchrl, so give it its own
virtual environment: ``.ci/run`` does).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase

from .torchrl import TorchTransportEnv

__all__ = ["CONF_DIR", "CableTransportClass", "CableTransportTask", "actor_layers", "register"]

#: the tasks' YAML files
CONF_DIR = Path(__file__).parent / "benchmarl_conf"
ENV_NAME = "cable_envs"


class CableTransportClass(TaskClass):
    """A BenchMARL task on the batched cable-transport env (continuous actions only: a
    robot's action is its velocity command, or its target, in ``[-1, 1]``)."""

    def env_options(self) -> dict[str, Any]:
        """The task's options for the env (all but the task's own, ``normalize_obs``)."""
        return {k: copy.deepcopy(v) for k, v in self.config.items() if k != "normalize_obs"}

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device: Any) -> Callable[[], EnvBase]:
        if not continuous_actions:
            raise ValueError(f"{ENV_NAME}/{self.name.lower()}: the robots' actions are "
                             "continuous; set prefer_continuous_actions=True or use an "
                             "algorithm with continuous actions")
        config = self.env_options()

        def make() -> EnvBase:
            env = TorchTransportEnv(num_envs=num_envs, device=device, **config)
            if seed is not None:
                env.set_seed(seed)
            return env

        return make

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        # an episode is the payload's trajectory (or max_cycles, if shorter)
        cfg = env.batch
        steps = cfg.config.trajectory_length - 1
        return min(steps, cfg.max_cycles) if cfg.max_cycles is not None else steps

    def has_render(self, env: EnvBase) -> bool:
        return False

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        del spec["state"]
        return spec

    def info_spec(self, env: EnvBase) -> Composite | None:
        return None

    def state_spec(self, env: EnvBase) -> Composite | None:
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    def get_env_transforms(self, env: EnvBase) -> list:
        """With ``normalize_obs: true``, every group's observation and the state are
        standardised by fixed statistics (:meth:`observation_stats`), as SB3's
        ``VecNormalize`` does for the shipped SB3 policies (the path's offsets are
        centimetres in features bounded by metres)."""
        if not self.config.get("normalize_obs", False):
            return []
        from torchrl.envs import ObservationNorm

        out = []
        for key, (loc, scale) in self.observation_stats().items():
            out.append(ObservationNorm(loc=torch.as_tensor(loc, dtype=torch.float32),
                                       scale=torch.as_tensor(scale, dtype=torch.float32),
                                       in_keys=[key], standard_normal=True))
        return out

    def observation_stats(self, envs: int = 64, seed: int = 0
                          ) -> dict[Any, tuple[np.ndarray, np.ndarray]]:
        """``{key: (mean, std)}`` of each group's observation (over its agents) and of the
        state, from ``envs`` teams under uniformly random actions for one episode
        (seeded; computed once per task)."""
        cached = self.__dict__.get("_obs_stats")
        if cached is not None:
            return cached
        from .transport_v0 import vector_env

        batch = vector_env(envs, autoreset=False, **self.env_options())
        rng = np.random.default_rng(seed)
        obs, _ = batch.reset(seed=seed)
        rows: dict[Any, list] = {(g, "observation"): [o] for g, o in obs.items()}
        rows["state"] = [batch.state()]
        for _ in range(batch.config.trajectory_length - 1):
            acts = {g: rng.uniform(-1, 1, (envs, *sp.shape)).astype(np.float32)
                    for g, sp in batch.action_spaces.items()}
            obs, _, term, trunc, _ = batch.step(acts)
            for g, o in obs.items():
                rows[g, "observation"].append(o)
            rows["state"].append(batch.state())
            if any(t.all() for t in term.values()) or any(t.all() for t in trunc.values()):
                break
        stats = {}
        for key, xs in rows.items():
            x = np.concatenate([a.reshape(-1, a.shape[-1]) for a in xs])
            stats[key] = (x.mean(axis=0), np.maximum(x.std(axis=0), 1e-6))
        self.__dict__["_obs_stats"] = stats
        return stats

    @staticmethod
    def env_name() -> str:
        return ENV_NAME


class CableTransportTask(Task):
    """The cable-transport tasks: the paper's four gantries, and the mixed team."""

    PAPER = None
    MIXED = None

    @staticmethod
    def associated_class() -> type[TaskClass]:
        return CableTransportClass

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with its options from ``path`` (default: the shipped
        ``benchmarl_conf/<task>.yaml``)."""
        file = Path(path) if path is not None else CONF_DIR / f"{self.name.lower()}.yaml"
        try:
            config = yaml.safe_load(file.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"{ENV_NAME}/{self.name.lower()}: cannot read task file {file}: "
                             f"{exc}") from None
        if config is None:
            config = {}
        if not isinstance(config, dict):
            raise ValueError(f"{ENV_NAME}/{self.name.lower()}: task file {file} must hold a "
                             f"mapping of env options, got {type(config).__name__}")
        return self.get_task(config=config)


def register() -> None:
    """Add the tasks to BenchMARL's registry (``cable_envs/paper``, ``cable_envs/mixed``)."""
    from benchmarl.environments import task_config_registry

    for task in CableTransportTask:
        task_config_registry[f"{ENV_NAME}/{task.name.lower()}"] = task


def actor_layers(policy: torch.nn.Module, group: str,
                 n_actions: int) -> list[tuple[str, tuple[np.ndarray, np.ndarray]] | tuple[str, None]]:
    """The deterministic actor of a trained BenchMARL policy with parameters shared
    within ``group``, as :class:`agents.learned.NumpyPolicy` layers.

    BenchMARL's continuous policies end in ``2 * n_actions`` outputs (the location and
    the scale of a tanh-normal); the deterministic action is ``tanh(location)`` for
    actions in ``[-1, 1]``, so the last layer keeps its first ``n_actions`` rows and the
    numpy actor squashes. Raises ``ValueError`` when the policy is not a shared MLP of
    linear, tanh and ReLU layers.
    """
    from torchrl.modules import MultiAgentMLP

    mlps = [m for m in policy.modules() if isinstance(m, MultiAgentMLP)]
    if len(mlps) != 1:
        raise ValueError(f"actor_layers: expected one MultiAgentMLP in the policy of group "
                         f"{group!r}, found {len(mlps)}")
    mlp = mlps[0]
    if not mlp.share_params or mlp.centralized:
        raise ValueError("actor_layers: the policy must share its parameters within its group "
                         "and act on each agent's own observation (share_policy_params=True)")
    layers: list[Any] = []
    with torch.no_grad():
        with mlp.params.to_module(mlp._empty_net):
            for module in mlp._empty_net.modules():
                if isinstance(module, torch.nn.Linear):
                    layers.append(("linear", (module.weight.detach().double().numpy().T.copy(),
                                              module.bias.detach().double().numpy().copy())))
                elif isinstance(module, torch.nn.Tanh):
                    layers.append(("tanh", None))
                elif isinstance(module, torch.nn.ReLU):
                    layers.append(("relu", None))
                elif len(list(module.children())) == 0:
                    raise ValueError(f"actor_layers: unsupported layer {type(module).__name__}")
    kind, (w, b) = layers[-1]
    if kind != "linear" or w.shape[1] != 2 * n_actions:
        raise ValueError(f"actor_layers: the policy's last layer must be linear with "
                         f"{2 * n_actions} outputs (location and scale), got {kind} {w.shape}")
    layers[-1] = ("linear", (w[:, :n_actions].copy(), b[:n_actions].copy()))
    return layers
