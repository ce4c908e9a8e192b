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
import io
import zipfile
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from training.base.algos import build_model
from training.base.config import SoupConfig, dump_config, load_config, tomllib
from training.base.parallel import progress_log
from training.base.policy_file import (
    PolicyFileError,
    load_bundle,
    load_checkpoint,
    save_bundle,
    save_checkpoint,
)
from training.runs.run import Run, make_callback
from training.runs.warm_start import warm_start
from training.stop import STOP

__all__ = ["SoupRun", "add_parser", "average_obs_stats", "average_state_dicts", "soup_files",
           "soup_key", "soup_weights"]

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

    if len(sources) < 2:
        raise ValueError(f"soup: needs at least two policy files, got {len(sources)}")
    w = np.ones(len(sources)) if weights is None else np.asarray(weights, dtype=float)
    if len(w) != len(sources) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ValueError(f"soup: needs one weight >= 0 per file ({len(sources)}), not all 0; "
                         f"got {None if weights is None else list(weights)}")
    w = w / w.sum()
    bundles = [load_bundle(p) for p in sources]
    first = bundles[0].meta
    env0 = bundles[0].env_config
    for path, b in zip(sources[1:], bundles[1:]):
        m = b.meta
        if (m["algo"], m["mode"], sorted(m["models"])) != (first["algo"], first["mode"],
                                                             sorted(first["models"])):
            raise ValueError(f"soup: {path} is a {m['algo']}/{m['mode']} policy of models "
                             f"{m['models']}, {sources[0]} a {first['algo']}/{first['mode']} "
                             f"one of {first['models']}")
        env = b.env_config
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
    try:
        path = soup_files(args.out, args.sources, args.weights)
    except PolicyFileError as exc:
        raise ValueError(str(exc)) from None
    print(f"wrote {path}: the average of {len(args.sources)} policy files")
    return 0


# ------------------------------------------------------------ a soup run
def soup_key(cfg) -> str:
    """What a fine-tune depends on: the config but its ``[soup]`` runs and clone weight
    (more runs or another clone weight reuse the finished fine-tunes; another ``env`` does
    not)."""
    return dump_config(replace(cfg, soup=SoupConfig(env=dict(cfg.soup.env))))


class SoupRun:
    """``[soup]`` composed around a :class:`training.runs.run.Run`: the warm start is kept as
    ``clone.zip``, each RL fine-tune of it (seeds ``seed + i``) as ``soup_<i>.zip``, and
    ``policy.zip`` / ``final.zip`` hold their weight average with the clone at
    ``clone_weight``. ``--resume`` keeps the finished fine-tunes."""

    def __init__(self, run) -> None:
        self.run = run
        run.save_best = False  # the soup's policy is the average, written at the end
        run.checkpoints = False
        self._clone: tuple | None = None  #: clone.zip's statistics and model bytes, read once

    def setup(self, resume: bool) -> None:
        run = self.run
        clone = run.run / "clone.zip"
        if resume:
            if not clone.exists():
                raise ValueError(f"--resume: no checkpoint at {clone}")
            run.load_eval_rows()
            done = sum((run.run / f"soup_{i}.zip").exists() for i in range(run.cfg.soup.runs))
            if done:  # the wall time goes on from the last finished fine-tune
                last = max(i for i in range(run.cfg.soup.runs) if (run.run / f"soup_{i}.zip").exists())
                meta = load_bundle(run.run / f"soup_{last}.zip").meta
                run.state["wall_s"] = float(meta.get("state", {}).get("wall_s", 0.0))
            run.log(f"resumed {run.cfg.name}: {done} of {run.cfg.soup.runs} fine-tunes done")
            return
        run.build_models()
        warm_start(run)
        # every fine-tune starts from this, exactly (counts included)
        save_checkpoint(clone, run.cfg, run.models, run.vecnorms, 0, dict(run.state))
        run.set_loggers()

    def _start_from_clone(self, i: int) -> None:
        """Fresh models seeded ``seed + i`` holding ``clone.zip``'s weights and its exact
        observation statistics."""
        import copy

        run = self.run
        if self._clone is None:  # read once: each fine-tune starts here
            clone = run.run / "clone.zip"
            _, vns, _, _ = load_checkpoint(clone)
            with zipfile.ZipFile(clone) as z:
                self._clone = (vns, {key: z.read(f"model_{key}.zip") for key in run.keys()})
        vns, model_bytes = self._clone
        seed_cfg = replace(run.cfg, seed=run.cfg.seed + i)
        # the fine-tunes' env: [env] with [soup] env over it
        env_cfg = replace(run.cfg, env={**run.cfg.env, **run.cfg.soup.env}) \
            if run.cfg.soup.env else None
        for key in run.keys():
            venv = run.vec_env(key, env_cfg)
            model = build_model(seed_cfg, venv, None)
            model.set_parameters(io.BytesIO(model_bytes[key]), exact_match=True, device="cpu")
            if key in vns:
                venv.obs_rms = copy.deepcopy(vns[key].obs_rms)
            model.set_logger(run.logger(key))
            run.models[key] = model
            run.vecnorms[key] = venv if run.cfg.normalize.obs else None

    def _ingredient(self) -> tuple[dict, dict]:
        """The current models' ``(state dicts, observation statistics)`` by key."""
        import copy

        run = self.run
        return ({k: copy.deepcopy(m.policy.state_dict()) for k, m in run.models.items()},
                {k: copy.deepcopy(v.obs_rms) for k, v in run.vecnorms.items() if v is not None})

    def _fine_tune(self, i: int, callback) -> None:
        """Fine-tune ``i``: fresh models from the clone seeded ``seed + i``, RL for the run's
        timesteps, then ``soup_<i>.zip`` (not written if a stop was asked for: --resume
        trains it again). The serial loop and a task both run this."""
        run, c = self.run, self.run.cfg
        run.t_offset = i * c.total_timesteps
        self._start_from_clone(i)
        run.state["next_eval"] = run.t_offset + c.eval.every
        model = run.models["shared"]
        model.learn(c.total_timesteps, callback=callback, reset_num_timesteps=True,
                    progress_bar=False)
        if STOP.requested:
            raise KeyboardInterrupt
        run.t_offset = (i + 1) * c.total_timesteps - model.num_timesteps
        save_checkpoint(run.run / f"soup_{i}.zip", c, run.models, run.vecnorms, run.timesteps(),
                        {"soup_part": i, "soup_key": soup_key(c), "wall_s": run.wall_seconds()})

    def fine_tune(self, i: int) -> None:
        """Fine-tune ``i`` as a task does: its evaluation rows go to ``eval_soup_<i>.csv``
        and its logs to ``logs/shared_soup<i>`` (tasks run side by side)."""
        self.run.eval_file, self.run.log_tag = f"eval_soup_{i}.csv", f"soup{i}"
        self._fine_tune(i, make_callback(self.run))

    def _parallel_fine_tunes(self) -> None:
        """The unfinished fine-tunes as tasks of the run's executor; their eval rows join
        ``eval.csv`` in fine-tune order, as a serial run writes them."""
        import csv

        run, so = self.run, self.run.cfg.soup
        todo = [i for i in range(so.runs) if not (run.run / f"soup_{i}.zip").exists()]
        if not todo:
            return
        run.log(f"{run.cfg.name}: {len(todo)} fine-tunes as {run.executor.name} tasks")
        run.executor.map(fine_tune_task, [(run.cfg, str(run.run), i) for i in todo],
                         progress_log(run.log, "fine-tunes", len(todo), steps=len(todo),
                                      label=lambda k: f"soup_{todo[k]}"))
        for i in todo:
            rows = run.run / f"eval_soup_{i}.csv"
            if rows.exists():
                run.eval_rows += [r for r in csv.reader(rows.read_text().splitlines())][1:]
        run.eval_rows.sort(key=lambda r: float(r[0]))

    def train(self) -> Path:
        import time

        run = self.run
        c, so = run.cfg, run.cfg.soup
        run.t0 = time.perf_counter()
        total = so.runs * c.total_timesteps
        run.t_offset = 0
        run.start_progress(total, f"{c.name} ({c.algo}, soup of {so.runs})")
        cb = make_callback(run)
        self._start_from_clone(0)
        parts = [self._ingredient()]
        if run.evaluate_first:
            run.evaluate()
        if run.executor.name != "serial":  # then the loop below finds every soup_<i>.zip
            self._parallel_fine_tunes()
        key = soup_key(c)
        STOP.listening = True
        try:
            for i in range(so.runs):
                path = run.run / f"soup_{i}.zip"
                run.t_offset = i * c.total_timesteps
                if path.exists():  # finished before a --resume
                    b, vns, _, _ = load_checkpoint(path)
                    if b.meta.get("state", {}).get("soup_key") != key:
                        raise ValueError(f"--resume: {path} is a fine-tune of another config "
                                         "(only [soup] may change between resumes); delete it "
                                         "to train it again")
                    run.models = b.sb3_models()
                    parts.append(({k: m.policy.state_dict() for k, m in run.models.items()},
                                  {k: v.obs_rms for k, v in vns.items()}))
                    run.bar.set(run.t_offset + c.total_timesteps)
                    continue
                run.log(f"{c.name}: fine-tune {i + 1}/{so.runs} (seed {c.seed + i})")
                self._fine_tune(i, cb)
                parts.append(self._ingredient())
        finally:
            STOP.listening = False
            run.bar.close()
        weights = soup_weights(so.runs, so.clone_weight)
        self._start_from_clone(0)  # the soup goes into fresh models of the same shape
        for k, model in run.models.items():
            model.policy.load_state_dict(average_state_dicts([p[0][k] for p in parts], weights))
            vn = run.vecnorms[k]
            if vn is not None:
                vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = average_obs_stats(
                    [p[1][k] for p in parts], weights)
        run.t_offset = total
        final = run.evaluate()
        info = {"validation": final, "soup": {"runs": so.runs, "weights": weights}}
        for name in ("policy.zip", "final.zip"):
            save_bundle(run.run / name, c, run.models, run.vecnorms, total, info)
        run.checkpoint()
        run.log(f"{c.name}: a soup of {so.runs} fine-tunes of {c.total_timesteps:,} timesteps "
                f"(clone weight {so.clone_weight:g}) in {run.wall_seconds():.0f} s; "
                f"validation mean TF {final['mean_tf']:.4f}; wrote {run.run / 'policy.zip'}")
        return run.run / "policy.zip"


def fine_tune_task(job: tuple) -> None:
    """A Ray task: fine-tune ``i`` of the soup run in ``run_dir`` (``job = (cfg, run_dir,
    i)``), from its ``clone.zip``, into ``soup_<i>.zip``. A pure function of the job."""
    import torch

    cfg, run_dir, i = job
    torch.set_num_threads(cfg.torch_threads)
    SoupRun(Run(cfg, run_dir, progress=False, log=lambda *a: None)).fine_tune(i)
