"""``cable-envs sweep``: a Ray Tune experiment over a config's settings x seeds.

For example::

    cable-envs sweep --config ppo_bc --param algo_kwargs.learning_rate=1e-4,3e-4 --seeds 0-9
    cable-envs sweep --config ppo --param policy.log_std_init=-1,-0.5 --scheduler asha
    cable-envs sweep --config ppo --seeds 0-3 --address auto     # an existing cluster

Each trial is a normal run folder (``<out>/trials/<trial>/``: ``policy.zip``, logs,
``checkpoint.zip``; ``cable-envs train --config <out>/trials/<trial>/config.toml --resume
--out <out>/trials/<trial>`` continues one), and running the same sweep again resumes every
unfinished trial. Trials report the validation mean TF of each evaluation (the config's
``[eval] trajectories``, validation sets only, never the benchmark), so ``--scheduler asha``
stops the weak ones early. ``results.md`` / ``results.csv`` list every trial; the best is
the one with the highest validation mean TF.

It runs on a local Ray with the machine's cores by default (``--num-cpus``), or on an
existing cluster with ``--address``: start one with ``ray start --head`` on the head node
and ``ray start --address=<head>:6379`` on each other node. The run folders must be on a
file system every node sees (``--out``).
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path
from typing import Any

from cable_envs.io import atomic_write_text, write_csv
from training.base.config import TrainConfig, dump_config, load_config, tomllib
from training.base.parallel import ray_init
from training.base.policy_file import load_bundle
from training.runs.train import train

__all__ = ["add_parser", "parse_param", "parse_seeds", "sweep", "trial_configs"]

RESULT_COLUMNS = ["trial", "seed", "params", "val_mean_tf", "val_closure", "timesteps", "run_dir"]


def parse_seeds(text: str) -> list[int]:
    """``"0-9"`` -> 0..9; ``"0,3,7"``; ``"4"``."""
    out: list[int] = []
    try:
        for part in str(text).split(","):
            if "-" in part.strip()[1:]:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                out += range(lo, hi + 1)
            else:
                out.append(int(part))
    except ValueError:
        raise ValueError(f"--seeds: give integers, ranges or both, as 0-9 or 0,3,7; got {text!r}") from None
    if any(s < 0 for s in out) or len(set(out)) != len(out):
        raise ValueError(f"--seeds: seeds must be distinct and >= 0, got {text!r}")
    return out


def _value(text: str) -> Any:
    """A TOML scalar (1e-4, 3, true, "x" or a bare word), or a TOML list ``[64, 64]``."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_param(text: str) -> tuple[str, list[Any]]:
    """``"algo_kwargs.learning_rate=1e-4,3e-4"`` -> ``("algo_kwargs.learning_rate", [1e-4, 3e-4])``.
    A list value is given whole, ``policy.net_arch=[64,64];[128,128]`` (``;`` separates)."""
    if "=" not in text:
        raise ValueError(f"--param: give key=value1,value2,..., got {text!r}")
    key, vals = text.split("=", 1)
    parts = vals.split(";") if ";" in vals or vals.strip().startswith("[") else vals.split(",")
    values = [_value(v.strip()) for v in parts if v.strip()]
    if not key.strip() or not values:
        raise ValueError(f"--param: give key=value1,value2,..., got {text!r}")
    return key.strip(), values


def _apply(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ValueError(f"--param {key}: {p} is not a table of the config")
    node[parts[-1]] = value


def trial_configs(config: str | Path, params: list[tuple[str, list[Any]]], seeds: list[int],
                  **overrides: Any) -> list[tuple[str, dict, TrainConfig]]:
    """Every trial of the grid ``params x seeds``: ``(name, {param: value}, config)``,
    each config validated (an unknown key or a bad value names the ``--param``)."""
    base = load_config(config, **overrides)
    data = tomllib.loads(dump_config(base))
    trials = []
    names = [k for k, _ in params]
    for i, combo in enumerate(itertools.product(*[v for _, v in params], seeds)):
        *values, seed = combo
        d = json.loads(json.dumps(data))
        for k, v in zip(names, values):
            _apply(d, k, v)
        d["seed"] = seed
        d["name"] = f"{base.name}_t{i:03d}"
        try:
            cfg = load_config(d)
        except ValueError as exc:
            raise ValueError(f"--param {dict(zip(names, values))}: {exc}") from None
        trials.append((d["name"], dict(zip(names, values)), cfg))
    return trials


def _trainable(config: dict) -> None:
    """One trial (a Ray Tune function trainable): train the config into its run folder,
    resuming it if it exists, reporting the validation mean TF of each evaluation."""
    from ray import tune

    spec = config["spec"]
    cfg = load_config(spec["config"])
    run = Path(spec["run_dir"])
    resume = (run / "checkpoint.zip").exists()

    def report(t: int, res: dict) -> None:
        tune.report({"val_mean_tf": res["mean_tf"], "val_closure": res["closure_fraction"],
                     "timesteps": t})

    train(cfg, run, resume=resume, progress=False, log=lambda *a: None, on_evaluate=report)


def sweep(config: str | Path, params: list[tuple[str, list[Any]]], seeds: list[int],
          out: str | Path | None = None, scheduler: str = "fifo", address: str | None = None,
          num_cpus: int | None = None, log=print, **overrides: Any) -> Path:
    """Run the sweep (see the module docstring); returns ``results.md``."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    trials = trial_configs(config, params, seeds, **overrides)
    name = trials[0][2].name.rsplit("_t", 1)[0]
    out = Path(out or Path("results/sweeps") / name).resolve()
    specs = []
    for tname, values, cfg in trials:
        run = out / "trials" / tname
        path = run / "trial.toml"  # what the trial trains (its run writes config.toml too)
        if not path.exists():
            atomic_write_text(path, dump_config(cfg))
        specs.append({"trial": tname, "config": str(path), "run_dir": str(run),
                      "params": json.dumps(values), "seed": cfg.seed})
    log(f"sweep {name}: {len(specs)} trials ({len(seeds)} seeds x "
        f"{len(specs) // max(1, len(seeds))} settings) into {out}")
    ray_init(address, num_cpus)
    total = trials[0][2].total_timesteps
    if scheduler == "asha":
        sched = ASHAScheduler(time_attr="timesteps", max_t=total,
                              grace_period=max(1, total // 4), reduction_factor=2)
    elif scheduler == "fifo":
        sched = FIFOScheduler()
    else:
        raise ValueError(f"--scheduler must be fifo or asha, got {scheduler!r}")
    tuner = tune.Tuner(
        tune.with_resources(_trainable, {"cpu": 1}),
        param_space={"spec": tune.grid_search(specs)},
        tune_config=tune.TuneConfig(metric="val_mean_tf", mode="max", scheduler=sched),
        run_config=tune.RunConfig(name=name, storage_path=str(out / "ray"), verbose=0),
    )
    grid = tuner.fit()
    rows = []
    for spec in specs:
        run = Path(spec["run_dir"])
        res = {"mean_tf": float("nan"), "closure_fraction": float("nan")}
        t = 0
        for f in ("policy.zip", "checkpoint.zip"):
            if (run / f).exists():
                meta = load_bundle(run / f).meta
                res = meta.get("validation", meta.get("state", {}).get("validation", res)) or res
                t = max(t, int(meta.get("timesteps", 0)))
                if f == "policy.zip":
                    break
        rows.append([spec["trial"], spec["seed"], spec["params"], res["mean_tf"],
                     res.get("closure_fraction", float("nan")), t, str(run)])
    errors = [r for r in grid if r.error is not None]
    ranked = sorted(rows, key=lambda r: -r[3] if r[3] == r[3] else float("inf"))
    write_csv(out / "results.csv", RESULT_COLUMNS, ranked)
    lines = [f"# sweep `{name}`", "", f"{len(rows)} trials; scheduler {scheduler}; chosen on the "
             "validation mean TF of each trial's best policy (`[eval] trajectories`; validation "
             "sets only).", "", "| trial | seed | params | validation mean TF | closure | "
             "timesteps |", "|---|---|---|---|---|---|"]
    for r in ranked:
        best = " **(best)**" if r is ranked[0] else ""
        lines.append(f"| {r[0]}{best} | {r[1]} | `{r[2]}` | {r[3]:.4f} | {r[4]:.1%} | {r[5]:,} |")
    if errors:
        lines += ["", f"{len(errors)} trial(s) failed: " + "; ".join(str(e.error)[:200] for e in errors)]
    md = atomic_write_text(out / "results.md", "\n".join(lines) + "\n")
    log("\n".join(lines))
    log(f"best: {ranked[0][0]} ({ranked[0][6]}/policy.zip); wrote {md}")
    return md


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("sweep", help="a Ray Tune sweep over config settings x seeds")
    p.add_argument("--config", required=True, help="a TOML file or a shipped config's name")
    p.add_argument("--param", action="append", default=[],
                   help="key=v1,v2,... (dotted keys: algo_kwargs.learning_rate); repeatable")
    p.add_argument("--seeds", default="0", help="seeds: 0-9, or 0,3,7 (default 0)")
    p.add_argument("--scheduler", default="fifo", choices=["fifo", "asha"],
                   help="asha stops weak trials early (on their validation mean TF)")
    p.add_argument("--address", default=None, help="an existing Ray cluster ('auto' or host:port)")
    p.add_argument("--num-cpus", type=int, default=None, help="a local Ray's CPUs (default: all)")
    p.add_argument("--out", default=None, help="sweep folder (default results/sweeps/<name>)")
    p.add_argument("--total-timesteps", type=int, default=None, help="override the config")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    params = [parse_param(t) for t in args.param]
    sweep(args.config, params, parse_seeds(args.seeds), args.out, args.scheduler, args.address,
          args.num_cpus, total_timesteps=args.total_timesteps)
    return 0
