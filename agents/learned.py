"""Trained policies as planners: loading a saved run and acting from observations.

A saved policy is one zip file (written by ``training``) holding ``meta.json`` (algorithm,
mode, agents, environment options, project version, the full training config), the SB3
model(s) and the observation normalisation statistics. :class:`LearnedPlanner` drives
the policy through its own environment (the Gymnasium env, or the PettingZoo env for the
decentralised modes) so it sees exactly the observations it was trained on, and the
environment enforces the velocity limit.

Decisions run through :class:`NumpyPolicy`, the deterministic actor copied out of the
torch network: the same actions as ``model.predict(obs, deterministic=True)`` without
torch. Its forward pass is one compiled call (:mod:`agents.actor_kernel`, about a
microsecond per decision instead of hundreds through torch and tens through numpy).
"""

from __future__ import annotations

import io
import json
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .actor_kernel import PackedMLP
from .base import Plan, Planner
from .task import Task

__all__ = ["BUNDLE_FORMAT", "LearnedPlanner", "NumpyPolicy", "PolicyBundle", "PolicyFileError",
           "load_bundle"]

BUNDLE_FORMAT = 1


class PolicyFileError(ValueError):
    """A missing, corrupt or incompatible policy file; the message names it."""


class NumpyPolicy:
    """The deterministic action of an SB3 PPO, SAC or TD3 actor, without torch.

    Calling it runs the compiled float32 kernel (:class:`agents.actor_kernel.PackedMLP`);
    :meth:`reference` is the same network in float64 numpy, to check the kernel against.
    """

    def __init__(self, layers: list[tuple[str, Any]], squash: bool,
                 obs_mean: NDArray | None = None, obs_var: NDArray | None = None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        self.layers, self.squash = layers, squash
        self.obs_mean, self.obs_var = obs_mean, obs_var
        self.clip_obs, self.epsilon = clip_obs, epsilon
        self.packed = self._pack()

    def _pack(self) -> PackedMLP:
        weights, biases, acts = [], [], []
        for kind, p in self.layers:
            if kind == "linear":
                weights.append(p[0])
                biases.append(p[1])
                acts.append("none")
            elif not acts or acts[-1] != "none":
                raise TypeError(f"NumpyPolicy: a {kind} layer must follow a linear layer")
            else:
                acts[-1] = kind
        if not weights:
            raise TypeError("NumpyPolicy: the actor has no linear layer")
        return PackedMLP(weights, biases, acts, self.squash, self.obs_mean, self.obs_var,
                         self.clip_obs, self.epsilon)

    @classmethod
    def from_model(cls, model, obs_norm: dict | None = None) -> NumpyPolicy:
        import torch.nn as nn

        pol = model.policy
        name = type(model).__name__
        if name == "PPO":
            mods, squash = [*pol.mlp_extractor.policy_net, pol.action_net], False
        elif name == "SAC":
            mods, squash = [*pol.actor.latent_pi, pol.actor.mu], True
        elif name == "TD3":
            mods, squash = list(pol.actor.mu), False  # its last layer is a Tanh already
        else:
            raise TypeError(f"NumpyPolicy: unsupported model {name}")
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
        return cls(layers, squash, norm.get("mean"), norm.get("var"), norm.get("clip_obs", 10.0),
                   norm.get("epsilon", 1e-8))

    def normalize(self, obs: NDArray) -> NDArray:
        if self.obs_mean is None:
            return obs
        z = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs)

    def __call__(self, obs: NDArray) -> NDArray[np.float32]:
        """Actions ``(N, a)`` in ``[-1, 1]`` for raw observations ``(N, d)``."""
        return self.packed(obs)

    def reference(self, obs: NDArray) -> NDArray[np.float64]:
        """:meth:`__call__` in float64 numpy, layer by layer."""
        x = self.normalize(np.asarray(obs, dtype=np.float64))
        for kind, p in self.layers:
            if kind == "linear":
                x = x @ p[0] + p[1]
            elif kind == "tanh":
                x = np.tanh(x)
            else:
                x = np.maximum(x, 0.0)
        if self.squash:
            x = np.tanh(x)
        return np.clip(x, -1.0, 1.0)

    def to_npz(self) -> bytes:
        """The actor as an ``.npz`` (what a policy file stores for inference)."""
        arrays: dict[str, Any] = {"kinds": np.array([k for k, _ in self.layers]),
                                  "squash": np.array(self.squash),
                                  "clip_obs": np.array(self.clip_obs),
                                  "epsilon": np.array(self.epsilon)}
        for i, (kind, p) in enumerate(self.layers):
            if kind == "linear":
                arrays[f"W{i}"], arrays[f"b{i}"] = p
        if self.obs_mean is not None:
            arrays["obs_mean"], arrays["obs_var"] = self.obs_mean, self.obs_var
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_npz(cls, data: bytes) -> NumpyPolicy:
        with np.load(io.BytesIO(data), allow_pickle=False) as d:
            layers = [(str(k), (d[f"W{i}"], d[f"b{i}"]) if k == "linear" else None)
                      for i, k in enumerate(d["kinds"])]
            norm = ("obs_mean" in d.files)
            return cls(layers, bool(d["squash"]), d["obs_mean"] if norm else None,
                       d["obs_var"] if norm else None, float(d["clip_obs"]), float(d["epsilon"]))


@dataclass
class PolicyBundle:
    """What a policy file holds: ``meta`` and one numpy actor per model key (``"shared"``
    for the single-agent and parameter-shared modes, else one per agent). The SB3 models
    themselves (for fine-tuning, or to compare with) load on demand: :meth:`sb3_models`."""

    path: Path
    meta: dict
    actors: dict[str, NumpyPolicy]

    @property
    def mode(self) -> str:
        return self.meta["mode"]

    def sb3_models(self) -> dict[str, Any]:
        """The SB3 models in the file (needs stable-baselines3 and torch)."""
        from training.algos import algo_class

        cls = algo_class(self.meta["algo"])
        try:
            with zipfile.ZipFile(self.path) as z:
                return {k: cls.load(io.BytesIO(z.read(f"model_{k}.zip")), device="cpu")
                        for k in self.meta["models"]}
        except (zipfile.BadZipFile, KeyError, ValueError, OSError) as exc:
            raise PolicyFileError(f"policy file {self.path}: cannot load its SB3 models: "
                                  f"{type(exc).__name__}: {exc}") from None


def load_bundle(path: str | Path) -> PolicyBundle:
    """Read a policy file; a missing, corrupt or foreign file is a :class:`PolicyFileError`.
    Needs numpy only (no torch)."""
    path = Path(path)
    if not path.exists():
        raise PolicyFileError(f"policy file {path} does not exist (train it with "
                              "'cable-envs train' or 'cable-envs benchmark --retrain')")
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if "meta.json" not in names:
                raise PolicyFileError(f"policy file {path} is not a cable-envs policy "
                                      "(no meta.json inside)")
            meta = json.loads(z.read("meta.json"))
            if meta.get("format") != BUNDLE_FORMAT:
                raise PolicyFileError(f"policy file {path} has format {meta.get('format')!r}; "
                                      f"this version reads format {BUNDLE_FORMAT}")
            actors = {k: NumpyPolicy.from_npz(z.read(f"actor_{k}.npz")) for k in meta["models"]}
    except PolicyFileError:
        raise
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, EOFError) as exc:
        raise PolicyFileError(f"policy file {path} is corrupt or incomplete: "
                              f"{type(exc).__name__}: {exc}") from None
    return PolicyBundle(path, meta, actors)


class LearnedPlanner(Planner):
    """A trained policy behind the :class:`Planner` interface.

    ``source`` is a policy file path or a loaded :class:`PolicyBundle`. The policy acts
    deterministically. Single-agent policies see the Gymnasium env's observation;
    decentralised ones (``shared``, ``independent``) each see their own gantry's local
    observation from the PettingZoo env.
    """

    def __init__(self, source: str | Path | PolicyBundle, name: str | None = None) -> None:
        self.bundle = source if isinstance(source, PolicyBundle) else load_bundle(source)
        self.name = name or self.bundle.meta.get("name", self.bundle.path.stem)
        self._policies = self.bundle.actors

    def _env_kwargs(self, task: Task) -> dict:
        kw = dict(self.bundle.meta.get("env", {}))
        kw.update(scenario=task.scenario, dt=task.dt, v_max=task.v_max, trajectory=None)
        return kw

    def reset(self, task: Task) -> None:
        super().reset(task)
        options = {"trajectory": task.trajectory, "initial_positions": task.l1_start}
        if self.bundle.mode == "single":
            from cable_envs.envs import GantryTransportEnv

            self.env = GantryTransportEnv(**self._env_kwargs(task))
            self._obs, _ = self.env.reset(seed=0, options=options)
        else:
            from cable_envs.multi import gantry_v0

            self.env = gantry_v0.parallel_env(obs_mode="local", **self._env_kwargs(task))
            self._obs, _ = self.env.reset(seed=0, options=options)
        self._t = 0
        self._decisions: list[float] = []
        for actor in self._policies.values():  # compile the kernel now, not in a timed decision
            actor(np.zeros((1, actor.packed.obs_dim), np.float32))

    def plan(self, task: Task) -> Plan:
        """As :meth:`Planner.plan`, but ``decision_seconds`` times the policy's forward pass
        only (all gantries together), not the environment step that executes it."""
        plan = super().plan(task)
        plan.decision_seconds = np.asarray(self._decisions)
        return plan

    def act(self, t: int, l1: NDArray[np.float64]) -> NDArray[np.float64]:
        core = self.env.core  # both envs it builds expose their GantryCore
        if t != self._t or not np.allclose(core.l1[0], l1, atol=1e-9):
            raise RuntimeError(f"{self.name}: a learned policy must be driven step by step from "
                               "its own reset (it keeps its environment's state)")
        if self.bundle.mode == "single":
            act = self._policies["shared"].packed  # the kernel itself: one call frame less
            t0 = time.perf_counter()
            a = act(self._obs[None])[0]
            self._decisions.append(time.perf_counter() - t0)
            self._obs, *_ = self.env.step(a)
        else:
            agents = self.env.possible_agents
            t0 = time.perf_counter()
            if self.bundle.mode == "shared":
                acts = self._policies["shared"].packed(np.stack([self._obs[a] for a in agents]))
            else:
                acts = np.stack([self._policies[a].packed(self._obs[a][None])[0] for a in agents])
            self._decisions.append(time.perf_counter() - t0)
            self._obs, *_ = self.env.step({a: acts[i] for i, a in enumerate(agents)})
        self._t += 1
        return core.l1[0].copy()
