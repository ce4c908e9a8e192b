"""One training run's state and files, whatever its kind.

A :class:`Run` owns the run folder (``policy.zip`` best on the validation trajectories,
``final.zip``, ``checkpoint.zip`` for ``--resume``, ``config.toml`` resolved, ``eval.csv``,
``logs/`` with SB3's CSV and TensorBoard logs; every file written atomically), the SB3
models and their observation normalisers, the periodic evaluation and checkpoints, and
resuming. What depends on the run's kind is its :class:`training.runs.runners.Runner`.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import math
import time
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from cable_envs.io import write_csv
from training.base.algos import algo_class, build_model
from training.base.config import TrainConfig
from training.base.parallel import SerialExecutor
from training.base.policy_file import (
    in_memory_bundle,
    load_checkpoint,
    planner_from_file,
    save_bundle,
    save_checkpoint,
)
from training.protocol.eval_sets import evaluate, make_eval_tasks
from training.runs.runners import RUNNERS, Runner
from training.stop import STOP

__all__ = ["EVAL_COLUMNS", "Run"]

#: ``score``: what the run picks its best policy by (the mean TF, or a loaded scenario's
#: mean clipped margin: :func:`training.protocol.eval_sets.evaluate`)
EVAL_COLUMNS = ["timesteps", "wall_s", "mean_tf", "closure_fraction", "min_tf", "score"]


class _Progress:
    """One progress bar over the whole run (across the independent learners' turns)."""
    def __init__(self, total: int, start: int, enabled: bool, desc: str) -> None:
        self.bar, self.total, self.desc = None, total, desc
        self.enabled, self._next = enabled, 0.1
        if enabled and importlib.util.find_spec("tqdm") is not None:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, initial=start, desc=desc, unit="step",
                            dynamic_ncols=True, smoothing=0.1)

    def set(self, n: int, **postfix: Any) -> None:
        if self.bar is not None:
            self.bar.update(n - self.bar.n)
            if postfix:
                self.bar.set_postfix(postfix, refresh=False)
        elif self.enabled and n >= self._next * self.total:  # no tqdm: a line every 10%
            print(f"{self.desc}: {n:,}/{self.total:,} steps "
                  + " ".join(f"{k}={v}" for k, v in postfix.items()), flush=True)
            self._next = (int(10 * n / self.total) + 1) / 10

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def make_callback(run: Run):
    """The SB3 callback of a run: progress, periodic evaluation and checkpoints."""
    from stable_baselines3.common.callbacks import BaseCallback

    class RunCallback(BaseCallback):
        """Progress, periodic evaluation and checkpoints, counted in run timesteps."""
        def _on_step(self) -> bool:
            run.on_step()
            return not STOP.requested

    return RunCallback()


class Run:
    """One training run in ``run_dir`` (see the module docstring).

    Parameters
    ----------
    cfg : TrainConfig
        The resolved config.
    run_dir : str or Path
        The run folder (created).
    progress : bool
        A progress bar (tqdm where installed, else a line every 10%).
    log : callable
        Where messages go.
    """

    def __init__(self, cfg: TrainConfig, run_dir: str | Path, progress: bool = True,
                 log=print, executor=None) -> None:

        self.cfg, self.run = cfg, Path(run_dir)
        #: where the parallel parts run (:mod:`training.base.parallel`); serial by default
        self.executor = executor if executor is not None else SerialExecutor()
        self.eval_file = "eval.csv"  #: a soup's parallel fine-tune writes its own
        #: called as ``on_evaluate(timesteps, result)`` after each evaluation (a sweep's report)
        self.on_evaluate = None
        self.log_tag = ""  #: and logs to its own folder
        self.runner: Runner = RUNNERS[cfg.mode]
        self.progress_enabled, self.log = progress, log
        self.models: dict[str, Any] = {}
        self.vecnorms: dict[str, Any] = {}
        #: best_score: the best validation score so far (mean TF, or a loaded scenario's margin)
        self.state: dict[str, Any] = {"round": 0, "turn": 0, "best_score": -math.inf}
        self.eval_rows: list[list] = []
        self.t_offset = 0  #: timesteps done before the current models (a soup's fine-tunes)
        self.save_best = True  #: write policy.zip at each new best (a soup writes its average)
        self.checkpoints = True  #: write checkpoint.zip periodically
        self.evaluate_first = False  #: eval.csv's first row: the warm start before RL
        self.tasks = self._eval_tasks(cfg)
        self._warned_tb = False
        self.t0 = time.perf_counter()
        self.bar = _Progress(0, 0, False, "")

    @staticmethod
    def _eval_tasks(cfg: TrainConfig) -> list:
        """The validation tasks: every [eval] trajectory on the scenario, or on each
        validation team of a [teams] run."""
        teams = cfg.team_names("validation")
        if not teams:
            return make_eval_tasks(cfg.eval.trajectories, cfg.env_config.problem)
        return [t for team in teams
                for t in make_eval_tasks(cfg.eval.trajectories, cfg.for_team(team).env_config.problem)]

    # ------------------------------------------------------------ building
    def keys(self) -> list[str]:
        return self.runner.keys(self.cfg)

    def vec_env(self, key: str, cfg: TrainConfig | None = None):
        """Model ``key``'s env, wrapped in ``VecNormalize`` where the config normalises."""
        from stable_baselines3.common.vec_env import VecNormalize

        c = cfg or self.cfg
        venv = self.runner.raw_env(c, key, self)
        if c.normalize.obs:
            gamma = float(c.algo_kwargs.get("gamma", 0.99))
            venv = VecNormalize(venv, norm_obs=True, norm_reward=False,
                                clip_obs=c.normalize.clip_obs, gamma=gamma)
        return venv

    def other_action(self, agent: str, obs: np.ndarray) -> np.ndarray:
        """Independent learners: the current (stochastic) action of ``agent``'s policy."""
        vn = self.vecnorms.get(agent)
        x = vn.normalize_obs(obs) if vn is not None else obs
        return self.models[agent].predict(x, deterministic=False)[0]

    def build_models(self, seed_offset: int = 0) -> None:
        """Fresh models, one per key; independent learners get seeds ``seed + i``."""
        keys = self.keys()
        for i, key in enumerate(keys):
            venv = self.vec_env(key)
            shift = seed_offset + (i if len(keys) > 1 else 0)
            model_cfg = self.cfg if shift == 0 else replace(self.cfg, seed=self.cfg.seed + shift)
            self.models[key] = build_model(model_cfg, venv, None)
            self.vecnorms[key] = venv if self.cfg.normalize.obs else None

    def logger(self, key: str):
        from stable_baselines3.common.logger import configure

        if self.log_tag:
            folder = self.run / "logs" / f"{key}_{self.log_tag}"
        else:  # a resumed run logs to a new segment
            seg = len(list((self.run / "logs").glob(f"{key}_[0-9]*"))) if (self.run / "logs").exists() else 0
            folder = self.run / "logs" / f"{key}_{seg}"
        if importlib.util.find_spec("tensorboard") is None:
            if not self._warned_tb:
                self.log("tensorboard is not installed: CSV logs only (pip install tensorboard)")
                self._warned_tb = True
            return configure(str(folder), ["csv"])
        return configure(str(folder), ["csv", "tensorboard"])

    def set_loggers(self) -> None:
        for key, model in self.models.items():
            model.set_logger(self.logger(key))

    def resume(self, ckpt: Path) -> None:
        """The models, normalisers, replay buffers, state and eval rows of a checkpoint."""
        bundle, vns, rbs, state = load_checkpoint(ckpt)
        if bundle.meta["algo"] != self.cfg.algo or bundle.meta["mode"] != self.cfg.mode:
            raise ValueError(f"--resume: {ckpt} is a {bundle.meta['algo']}/{bundle.meta['mode']} "
                             f"run, the config asks for {self.cfg.algo}/{self.cfg.mode}")
        cls = algo_class(self.cfg.algo)
        with zipfile.ZipFile(ckpt) as z:
            for key in self.keys():
                raw = self.vec_env(key)
                env = raw
                if key in vns:
                    vns[key].set_venv(raw.venv if hasattr(raw, "venv") else raw)
                    env = vns[key]
                self.models[key] = cls.load(io.BytesIO(z.read(f"model_{key}.zip")), env=env,
                                            device="cpu")
                self.vecnorms[key] = vns.get(key)
                if key in rbs:
                    self.models[key].replay_buffer = rbs[key]
        self.state.update(state)
        if "best_mean_tf" in self.state:  # a checkpoint written before the objective could be the margin
            self.state["best_score"] = self.state.pop("best_mean_tf")
        self.load_eval_rows()
        self.log(f"resumed {self.cfg.name} at {self.timesteps():,} timesteps from {ckpt}")

    def load_eval_rows(self) -> None:
        ev = self.run / "eval.csv"
        if ev.exists():
            self.eval_rows = [r for r in csv.reader(ev.read_text().splitlines())][1:]

    # ------------------------------------------------------------ running
    def timesteps(self) -> int:
        return self.t_offset + int(sum(m.num_timesteps for m in self.models.values()))

    def on_step(self) -> None:
        t = self.timesteps()
        c = self.cfg
        if t >= self.state.get("next_eval", c.eval.every):
            self.evaluate()
            self.state["next_eval"] = (t // c.eval.every + 1) * c.eval.every
        if self.checkpoints and t >= self.state.get("next_ckpt", c.checkpoint.every):
            self.checkpoint()
            self.state["next_ckpt"] = (t // c.checkpoint.every + 1) * c.checkpoint.every
        self.bar.set(min(t, self.bar.total), best=f"{self.state['best_score']:.3f}")

    def evaluate(self) -> dict[str, float]:
        """The current policy on the validation tasks: a row of ``eval.csv``, the loggers,
        and ``policy.zip`` at a new best."""
        t = self.timesteps()
        bundle = in_memory_bundle(self.cfg, self.models, self.vecnorms, t)
        res = evaluate(planner_from_file(bundle, self.cfg.name), self.tasks)
        self.eval_rows.append([t, round(self.wall_seconds(), 2), res["mean_tf"],
                               res["closure_fraction"], res["min_tf"], res["score"]])
        write_csv(self.run / self.eval_file, EVAL_COLUMNS, self.eval_rows)
        for model in self.models.values():
            model.logger.record("eval/mean_tf", res["mean_tf"])
            model.logger.record("eval/closure_fraction", res["closure_fraction"])
        if res["score"] > self.state["best_score"]:
            self.state["best_score"] = res["score"]
            if self.save_best:
                save_bundle(self.run / "policy.zip", self.cfg, self.models, self.vecnorms, t,
                            {"validation": res})
        if self.on_evaluate is not None:  # last: a sweep's scheduler may stop the run here
            self.on_evaluate(t, res)
        return res

    def _score_name(self) -> str:
        return "mean TF" if self.tasks[0].objective == "tf" else "mean margin"

    def wall_seconds(self) -> float:
        """Wall time of the run so far, the earlier segments of a resumed run included."""
        return self.state.get("wall_s", 0.0) + time.perf_counter() - self.t0

    def checkpoint(self) -> None:
        self.state["wall_s"] = self.wall_seconds()
        self.t0 = time.perf_counter()  # wall_s now holds the time up to here
        save_checkpoint(self.run / "checkpoint.zip", self.cfg, self.models, self.vecnorms,
                        self.timesteps(), dict(self.state))

    def start_progress(self, total: int, desc: str) -> None:
        self.bar = _Progress(total, self.timesteps(), self.progress_enabled, desc)

    def train(self) -> Path:
        """RL from the current models to the total timesteps (the runner's loop), then
        ``final.zip``, a last checkpoint; returns ``policy.zip``."""
        c = self.cfg
        self.t0 = time.perf_counter()
        self.start_progress(c.total_timesteps, f"{c.name} ({c.algo}, {c.mode})")
        if self.evaluate_first:
            self.evaluate()
        STOP.listening = True
        try:
            self.runner.learn(self, make_callback(self))
        finally:
            STOP.listening = False
            self.bar.close()
        if STOP.requested:
            raise KeyboardInterrupt  # train() saves the checkpoint and says how to resume
        t = self.timesteps()
        final = self.evaluate()
        save_bundle(self.run / "final.zip", c, self.models, self.vecnorms, t, {"validation": final})
        self.checkpoint()
        self.log(f"{c.name}: {t:,} timesteps in {self.wall_seconds():.0f} s; "
                 f"validation {self._score_name()} {final['score']:.4f} "
                 f"(best {self.state['best_score']:.4f}); "
                 f"wrote {self.run / 'policy.zip'}")
        return self.run / "policy.zip"
