"""Training the shipped configs again (``cable-envs benchmark --retrain``): the benchmark
then scores the fresh policies; ``ship`` replaces the shipped ones."""

from __future__ import annotations

import time
from pathlib import Path

from cable_envs.io import atomic_write_bytes
from training.base.config import load_config
from training.base.policy_file import POLICY_DIR, load_bundle
from training.runs.train import train

__all__ = ["SHIPPED_CONFIGS", "retrain"]

#: configs whose policies ship in POLICY_DIR (``--retrain`` trains these, in this order: a
#: teacher before the student distilled from it)
SHIPPED_CONFIGS = ("ppo", "ppo_bc", "sac", "td3", "teachers/ma_shared", "ma_shared",
                   "ma_shared_bc", "teachers/ma_independent", "ma_independent")


def retrain(names=SHIPPED_CONFIGS, runs: Path = Path("results/runs"), ship: bool = False,
            log=print) -> dict[str, Path]:
    """Train the shipped configs (into ``runs/<name>``); ``ship`` copies the policies into
    :data:`POLICY_DIR`. A student distils from its teacher as trained here, where the teacher
    is among ``names``. Returns ``{name: policy file}`` for the benchmark's policies (the
    teachers, in sub-folders, are not among them)."""

    out, fresh = {}, {}
    for k, name in enumerate(names, 1):
        t0 = time.perf_counter()
        log(f"[retrain {k}/{len(names)}] {name}")
        cfg = load_config(name)
        if cfg.pretrain.teacher in fresh:
            cfg.pretrain.teacher = str(fresh[cfg.pretrain.teacher])
        path = fresh[name] = train(cfg, runs / name)
        if "/" not in name:
            out[load_bundle(path).meta["name"]] = path
        log(f"  {name}: trained in {time.perf_counter() - t0:.0f} s")
        if ship:
            atomic_write_bytes(POLICY_DIR / f"{name}.zip", path.read_bytes())
    return out
