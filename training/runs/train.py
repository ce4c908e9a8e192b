"""``cable-envs train --config training/configs/<name>.toml``: one training run.

A run composes three pieces: the run's state and files (:class:`training.runs.run.Run`), the
runner of its kind (:mod:`training.runs.runners`: ``single``, ``shared``, ``independent``), and
around them an optional warm start (:mod:`training.runs.warm_start`: ``[pretrain] init_from`` or
behaviour cloning with DAgger) and an optional soup of RL fine-tunes (``[soup]``,
:class:`training.runs.soup.SoupRun`).

A run folder holds ``policy.zip`` (best on the validation trajectories), ``final.zip``,
``checkpoint.zip`` (for ``--resume``), ``config.toml`` (resolved), ``eval.csv``, and
``logs/`` (SB3's CSV and TensorBoard logs). Every file is written atomically. A soup run
keeps ``clone.zip`` and ``soup_<i>.zip`` instead of ``checkpoint.zip``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cable_envs.io import atomic_write_text
from training.base.config import TrainConfig, dump_config, load_config
from training.base.parallel import make_executor
from training.runs.run import Run
from training.runs.soup import SoupRun
from training.runs.warm_start import warm_start
from training.stop import STOP

__all__ = ["RUN_FILES", "Trainer", "TrainingInterrupted", "train"]


class Trainer(Run):
    """A :class:`training.runs.run.Run` with its warm start and soup composed: :meth:`setup`
    builds (or resumes) the models, :meth:`train` runs RL and returns ``policy.zip``."""

    def __init__(self, cfg: TrainConfig, run_dir: str | Path, progress: bool = True,
                 log=print, executor=None) -> None:
        super().__init__(cfg, run_dir, progress, log, executor)
        self.soup = SoupRun(self) if self.souping else None

    @property
    def souping(self) -> bool:
        """Whether the run averages fine-tunes (``[soup]``)."""
        return self.cfg.soup.runs > 1 or self.cfg.soup.clone_weight > 0

    def setup(self, resume: bool) -> None:
        import torch

        torch.set_num_threads(self.cfg.torch_threads)
        self.run.mkdir(parents=True, exist_ok=True)
        if self.soup is not None:
            self.soup.setup(resume)
        elif resume:
            ckpt = self.run / "checkpoint.zip"
            if not ckpt.exists():
                raise ValueError(f"--resume: no checkpoint at {ckpt}")
            self.resume(ckpt)
            self.set_loggers()
        else:
            self.build_models()
            warm_start(self)
            self.set_loggers()
        atomic_write_text(self.run / "config.toml", dump_config(self.cfg))

    def train(self) -> Path:
        return self.soup.train() if self.soup is not None else super().train()


class TrainingInterrupted(Exception):
    """Ctrl-C (SIGINT) or SIGTERM during a run; what it had written is kept and resumable."""
    def __init__(self, run_dir: Path, timesteps: int) -> None:
        super().__init__(f"interrupted at {timesteps:,} timesteps")
        self.run_dir, self.timesteps = run_dir, timesteps


#: the files of a run; a folder holding one is a run that only --resume may continue
RUN_FILES = ("checkpoint.zip", "clone.zip", "policy.zip")


def train(config: str | Path | TrainConfig, run_dir: str | Path | None = None,
          resume: bool = False, progress: bool = True, log=print, executor=None,
          on_evaluate=None, **overrides: Any) -> Path:
    """Train a config; returns the path of the run's ``policy.zip``.

    A run folder that already holds a run is an error unless ``resume`` (nothing a user
    trained is overwritten). An interrupt (Ctrl-C) saves a checkpoint and raises
    :class:`TrainingInterrupted`."""
    cfg = config if isinstance(config, TrainConfig) else load_config(config, **overrides)
    run = Path(run_dir or Path("results/runs") / cfg.name)
    held = [f for f in RUN_FILES if (run / f).exists()]
    if held and not resume:
        raise ValueError(f"run folder {run} already holds a run ({', '.join(held)}): continue it "
                         "with --resume, or train into another folder with --out")
    trainer = Trainer(cfg, run, progress, log, executor)
    trainer.on_evaluate = on_evaluate
    trainer.setup(resume)
    try:
        return trainer.train()
    except KeyboardInterrupt:
        t = trainer.timesteps() if trainer.models else 0
        if trainer.soup is None and trainer.models:
            trainer.checkpoint()  # atomic: the last complete state stays readable
        raise TrainingInterrupted(run, t) from None


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("train", help="train an SB3 policy from a config file")
    p.add_argument("--config", required=True,
                   help="a TOML file, or the name of a shipped config in training/configs/")
    p.add_argument("--out", default=None, help="run folder (default results/runs/<name>)")
    p.add_argument("--resume", action="store_true", help="continue from the run's checkpoint")
    p.add_argument("--total-timesteps", type=int, default=None,
                   help="override the config (per fine-tune in a [soup] run)")
    p.add_argument("--seed", type=int, default=None, help="override the config")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--ray", action="store_true",
                   help="the expert's demonstrations, refined DAgger rounds' optimisations and a "
                   "soup's fine-tunes as Ray tasks (local Ray)")
    p.add_argument("--address", default=None,
                   help="with --ray: an existing Ray cluster ('auto' or host:port)")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    """``cable-envs train``: an interrupt (Ctrl-C or SIGTERM) keeps a resumable checkpoint,
    says how to resume and exits 130."""
    import signal
    import sys

    STOP.requested = False
    previous = {sig: signal.signal(sig, STOP.handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:

        executor = make_executor(args.ray, args.address)
        train(args.config, args.out, args.resume, not args.no_progress, executor=executor,
              total_timesteps=args.total_timesteps, seed=args.seed)
    except TrainingInterrupted as exc:
        again = f"cable-envs train --config {args.config} --resume" + (
            f" --out {args.out}" if args.out else "")
        print(f"\ncable-envs train: {exc}; the run in {exc.run_dir} is kept. Resume with:\n"
              f"  {again}", file=sys.stderr)
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
