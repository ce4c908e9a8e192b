"""The policy-file format: reading policy files, writing them and checkpoints atomically
(a crash never leaves half a file).

A policy file is one zip holding ``meta.json`` (algorithm, mode, agents, environment
options, project version, the full training config), the SB3 model(s) (``model_<key>.zip``),
a torch-free copy of each actor (``actor_<key>.npz``, what the benchmark runs) and the
observation normalisation statistics. :func:`load_bundle` needs numpy only.
"""

from __future__ import annotations

import inspect
import io
import json
import pickle
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cable_envs
from agents.learned import LearnedPlanner, NumpyPolicy
from cable_envs.envs.config import EnvConfig
from cable_envs.envs.observations import DEPRECATED_PARTS
from cable_envs.io import atomic_write_bytes
from training.base.algos import _RESERVED, actor_of, algo_class
from training.base.config import MULTI_AGENT_ENV_KEYS, TrainConfig, dump_config
from training.base.errors import PolicyFileError
from training.base.paths import POLICY_DIR

__all__ = ["BUNDLE_FORMAT", "POLICY_DIR", "PolicyBundle", "PolicyFileError", "effective_algo_kwargs",
           "in_memory_bundle", "load_bundle", "load_checkpoint", "planner_from_file", "save_bundle",
           "save_checkpoint"]

BUNDLE_FORMAT = 1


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

    @property
    def env_config(self) -> EnvConfig:
        """The env options it was trained with, resolved (once)."""
        cfg = self.__dict__.get("_env_config")
        if cfg is None:
            env = {k: v for k, v in self.meta.get("env", {}).items()
                   if k not in MULTI_AGENT_ENV_KEYS}  # the multi-agent env's own options
            cfg = self.__dict__["_env_config"] = EnvConfig.from_kwargs(env)
        return cfg

    def sb3_models(self) -> dict[str, Any]:
        """The SB3 models in the file (needs stable-baselines3 and torch)."""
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
    _rename_parts(meta.get("env", {}))
    return PolicyBundle(path, meta, actors)


def _rename_parts(env: dict) -> None:
    """A file written before an observation part was renamed ("gantries" is now "q")
    names it by its new name: the file is not the user's to edit, so no warning."""
    inc = env.get("obs_include")
    if isinstance(inc, (list, tuple)):
        env["obs_include"] = [DEPRECATED_PARTS.get(p, p) for p in inc]



def planner_from_file(source: str | Path | PolicyBundle, name: str | None = None) -> LearnedPlanner:
    """The policy in a file (or a loaded bundle) as an :class:`agents.learned.LearnedPlanner`."""
    bundle = source if isinstance(source, PolicyBundle) else load_bundle(source)
    return LearnedPlanner(bundle.actors, bundle.mode, bundle.meta.get("env", {}),
                          name or bundle.meta.get("name", bundle.path.stem))



def effective_algo_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Every keyword argument of the SB3 class as the run used it: the config's values and
    SB3's defaults for the rest (so a saved run names every hyperparameter)."""
    out: dict[str, Any] = {}
    for name, p in inspect.signature(algo_class(cfg.algo).__init__).parameters.items():
        if name == "self" or name in _RESERVED or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        v = cfg.algo_kwargs.get(name, p.default)
        out[name] = v if isinstance(v, (int, float, str, bool, type(None))) else repr(v)
    return out


def _meta(cfg: TrainConfig, models: dict, timesteps: int, extra: dict | None = None,
          vecnorms: dict | None = None) -> dict:
    # how many observations the normalisation statistics hold: a fine-tune started from the
    # file (init_from) weighs its new observations against exactly these
    counts = {k: float(v.obs_rms.count) for k, v in (vecnorms or {}).items() if v is not None}
    try:  # what the scenario is, whatever it was called (the benchmark matches on it)
        fingerprint = None if cfg.teams.train else cfg.env_config.problem.fingerprint()
    except ValueError:
        fingerprint = None
    if cfg.teams.train:  # one policy for any planar team (the benchmark runs it on each)
        extra = {"teams": {"family": cfg.teams.families, "train": list(cfg.teams.train),
                           "validation": list(cfg.teams.validation)}, **(extra or {})}
    return {"format": BUNDLE_FORMAT, "name": cfg.name, "algo": cfg.algo, "mode": cfg.mode,
            "scenario_fingerprint": fingerprint,
            "obs_count": counts, "models": list(models), "timesteps": int(timesteps), "env": dict(cfg.env),
            "project_version": cable_envs.__version__, "config_toml": dump_config(cfg),
            "algo_kwargs_effective": effective_algo_kwargs(cfg),
            "saved": time.strftime("%Y-%m-%dT%H:%M:%S"), **(extra or {})}


def _model_bytes(model) -> bytes:
    buf = io.BytesIO()
    model.save(buf)
    return buf.getvalue()


def _write_models(z: zipfile.ZipFile, models: dict, vecnorms: dict) -> None:
    for key, model in models.items():
        z.writestr(f"model_{key}.zip", _model_bytes(model))
        z.writestr(f"actor_{key}.npz", actor_of(model, obs_norm_stats(vecnorms.get(key)))
                   .to_npz())


def obs_norm_stats(vn) -> dict | None:
    """VecNormalize's observation statistics as a policy file stores them (None: none)."""
    if vn is None:
        return None
    return {"mean": vn.obs_rms.mean.copy(), "var": vn.obs_rms.var.copy(),
            "clip_obs": float(vn.clip_obs), "epsilon": float(vn.epsilon)}


def save_bundle(path: str | Path, cfg: TrainConfig, models: dict, vecnorms: dict,
                timesteps: int, extra: dict | None = None) -> Path:
    """A policy file: models, normalisation statistics, config and version, one zip."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("meta.json", json.dumps(_meta(cfg, models, timesteps, extra, vecnorms),
                                           indent=2))
        _write_models(z, models, vecnorms)
        z.writestr("config.toml", dump_config(cfg))
    return atomic_write_bytes(path, buf.getvalue())


def in_memory_bundle(cfg: TrainConfig, models: dict, vecnorms: dict, timesteps: int) -> PolicyBundle:
    """The bundle the current models would be saved as, without touching the disk."""
    actors = {k: actor_of(m, obs_norm_stats(vecnorms.get(k))) for k, m in models.items()}
    return PolicyBundle(Path(f"<{cfg.name}>"), _meta(cfg, models, timesteps), actors)


def save_checkpoint(path: str | Path, cfg: TrainConfig, models: dict, vecnorms: dict,
                    timesteps: int, state: dict[str, Any]) -> Path:
    """Everything ``--resume`` needs: the bundle plus the full VecNormalize objects, the
    replay buffers (off-policy, if configured) and the trainer's ``state``."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("meta.json", json.dumps(_meta(cfg, models, timesteps, {"state": state},
                                                 vecnorms), indent=2))
        _write_models(z, models, vecnorms)
        for key, vn in vecnorms.items():
            if vn is not None:
                z.writestr(f"vecnormalize_{key}.pkl", pickle.dumps(vn))
        if cfg.checkpoint.replay_buffer:
            for key, model in models.items():
                if getattr(model, "replay_buffer", None) is not None:
                    rb = io.BytesIO()
                    pickle.dump(model.replay_buffer, rb)
                    z.writestr(f"replay_{key}.pkl", rb.getvalue())
    return atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | Path) -> tuple[PolicyBundle, dict, dict, dict]:
    """``(bundle, vecnormalize objects, replay buffers, state)`` of a checkpoint."""
    bundle = load_bundle(path)
    vns, rbs = {}, {}
    try:
        with zipfile.ZipFile(path) as z:
            for key in bundle.meta["models"]:
                if f"vecnormalize_{key}.pkl" in z.namelist():
                    vns[key] = pickle.loads(z.read(f"vecnormalize_{key}.pkl"))
                if f"replay_{key}.pkl" in z.namelist():
                    rbs[key] = pickle.loads(z.read(f"replay_{key}.pkl"))
    except (zipfile.BadZipFile, pickle.UnpicklingError, EOFError, KeyError) as exc:
        raise PolicyFileError(f"checkpoint {path} is corrupt: {exc}") from None
    return bundle, vns, rbs, bundle.meta.get("state", {})
