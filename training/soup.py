"""``[soup]``: several RL fine-tunes of one warm start, averaged into one policy.

PPO fine-tuning of a cloned policy varies a lot from seed to seed (validation mean TF
0.678 to 0.698 over five seeds of ``ppo_bc``), and choosing the best seed on validation
paths spends those paths. Fine-tunes of one start stay in one basin of the loss, so the
average of their weights (a "model soup", Wortsman et al., 2022) is itself a good
policy, and it scores like the best seed without choosing one. The warm start itself may
take a share of the average (WiSE-FT, Wortsman et al., 2022): cloning is the most precise
on slow paths, RL gains on the hard ones.

The average has the architecture of each ingredient, so a decision costs what one
policy's does. ``cable-envs soup OUT.zip A.zip B.zip ... [--weights ...]`` averages policy
files offline (e.g. a run's ``clone.zip`` and ``soup_<i>.zip``, or fine-tunes of one start
made with ``init_from``), to try weights without training again.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = ["add_parser", "average_obs_stats", "average_state_dicts", "soup_files",
           "soup_weights"]

#: what a policy reads and writes: files that differ here cannot be averaged
_OBS_KEYS = ("obs_include", "horizon", "action_mode", "ahead_steps")


def soup_weights(runs: int, clone_weight: float) -> list[float]:
    """The weights of ``[clone, fine-tune 0, ..., fine-tune runs-1]`` in the average."""
    return [float(clone_weight)] + [(1.0 - float(clone_weight)) / runs] * runs


def average_state_dicts(dicts: Sequence[dict[str, Any]], weights: Sequence[float]
                        ) -> dict[str, Any]:
    """The weighted average of torch state dicts of one architecture (non-float entries,
    e.g. counters, are taken from the first)."""
    import torch

    if len(dicts) != len(weights) or not dicts:
        raise ValueError(f"soup: {len(dicts)} models and {len(weights)} weights")
    w = np.asarray(weights, dtype=float)
    if np.any(w < 0) or not np.isclose(w.sum(), 1.0):
        raise ValueError(f"soup: the weights must be >= 0 and sum to 1, got {list(weights)}")
    keys = list(dicts[0])
    for d in dicts[1:]:
        if list(d) != keys or any(d[k].shape != dicts[0][k].shape for k in keys):
            raise ValueError("soup: the models differ in architecture")
    out = {}
    for k in keys:
        if dicts[0][k].dtype.is_floating_point:
            out[k] = sum(float(wi) * d[k].detach().to(torch.float64) for wi, d in zip(w, dicts)
                         ).to(dicts[0][k].dtype)
        else:
            out[k] = dicts[0][k].clone()
    return out


def average_obs_stats(stats: Sequence[Any], weights: Sequence[float]) -> tuple[np.ndarray, np.ndarray, float]:
    """``(mean, var, count)`` of SB3 ``RunningMeanStd`` objects averaged with ``weights``
    (each ingredient's actor was trained against its own statistics; they differ little,
    all starting from the warm start's)."""
    w = np.asarray(weights, dtype=float)
    mean = sum(wi * np.asarray(s.mean, float) for wi, s in zip(w, stats))
    var = sum(wi * np.asarray(s.var, float) for wi, s in zip(w, stats))
    return mean, var, float(max(s.count for s in stats))


def soup_files(out: str | Path, sources: Sequence[str | Path],
               weights: Sequence[float] | None = None) -> Path:
    """Write the weighted average of policy files ``sources`` to ``out`` (a policy file of
    the first one's config, with ``meta["soup"]`` naming the sources and weights).

    The files must share algorithm, mode, observation and architecture; ``weights``
    (default equal) are normalised to sum to 1.
    """
    from cable_envs.envs.core import EnvConfig

    from .config import load_config, tomllib
    from .policy_file import load_bundle, save_bundle

    if len(sources) < 2:
        raise ValueError(f"soup: needs at least two policy files, got {len(sources)}")
    w = np.ones(len(sources)) if weights is None else np.asarray(weights, dtype=float)
    if len(w) != len(sources) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ValueError(f"soup: needs one weight >= 0 per file ({len(sources)}), not all 0; "
                         f"got {None if weights is None else list(weights)}")
    w = w / w.sum()
    bundles = [load_bundle(p) for p in sources]
    first = bundles[0].meta
    env0 = EnvConfig.from_kwargs(dict(first["env"]))
    for path, b in zip(sources[1:], bundles[1:]):
        m = b.meta
        if (m["algo"], m["mode"], sorted(m["models"])) != (first["algo"], first["mode"],
                                                             sorted(first["models"])):
            raise ValueError(f"soup: {path} is a {m['algo']}/{m['mode']} policy of models "
                             f"{m['models']}, {sources[0]} a {first['algo']}/{first['mode']} "
                             f"one of {first['models']}")
        env = EnvConfig.from_kwargs(dict(m["env"]))
        for k in _OBS_KEYS:
            if getattr(env, k) != getattr(env0, k):
                raise ValueError(f"soup: {path} has env {k} = {getattr(env, k)!r}, "
                                 f"{sources[0]} {getattr(env0, k)!r}")
    models = [b.sb3_models() for b in bundles]
    vecnorms: dict[str, Any] = {}
    for key, target in models[0].items():
        try:
            avg = average_state_dicts([m[key].policy.state_dict() for m in models], w)
        except ValueError as exc:
            raise ValueError(f"{exc} (model {key!r} of {list(map(str, sources))})") from None
        target.policy.load_state_dict(avg)
        actors = [b.actors[key] for b in bundles]
        if actors[0].obs_mean is not None:
            stats = [SimpleNamespace(mean=a.obs_mean, var=a.obs_var,
                                     count=b.meta.get("obs_count", {}).get(key, 0.0))
                     for a, b in zip(actors, bundles)]
            mean, var, count = average_obs_stats(stats, w)
            vecnorms[key] = SimpleNamespace(obs_rms=SimpleNamespace(mean=mean, var=var, count=count),
                                            clip_obs=actors[0].clip_obs, epsilon=actors[0].epsilon)
    cfg = load_config(tomllib.loads(first["config_toml"]))
    info = {"soup": {"sources": [str(p) for p in sources], "weights": [float(x) for x in w]}}
    return save_bundle(out, cfg, models[0], vecnorms,
                       max(int(b.meta.get("timesteps", 0)) for b in bundles), info)


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("soup", help="average policy files (fine-tunes of one start) into one")
    p.add_argument("out", help="the policy file to write")
    p.add_argument("sources", nargs="+", help="policy files of one algorithm, mode and observation")
    p.add_argument("--weights", nargs="+", type=float, default=None,
                   help="one per source (normalised to sum to 1); default: equal")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    from .policy_file import PolicyFileError

    try:
        path = soup_files(args.out, args.sources, args.weights)
    except PolicyFileError as exc:
        raise ValueError(str(exc)) from None
    print(f"wrote {path}: the average of {len(args.sources)} policy files")
    return 0
