"""``cable-envs train --config training/configs/<name>.toml``.

Trains an SB3 policy in one of three modes (see :mod:`training.config`): ``single`` (a
centralised policy on the batched Gymnasium env), ``shared`` (one parameter-shared policy
acting for each gantry on its local observation, on the PettingZoo env) and
``independent`` (one policy per gantry; the learners train in turns, ``rounds`` times,
each against the others' current policies).

A run folder holds ``policy.zip`` (best on the validation trajectories), ``final.zip``,
``checkpoint.zip`` (for ``--resume``), ``config.toml`` (resolved), ``eval.csv``, and
``logs/`` (SB3's CSV and TensorBoard logs). Every file is written atomically.

With ``[soup] runs > 1`` (or a ``clone_weight``) the warm-started policy is kept as
``clone.zip``, each RL fine-tune of it as ``soup_<i>.zip``, and ``policy.zip`` and
``final.zip`` hold their weight average (:mod:`training.soup`); ``--resume`` keeps the
finished fine-tunes and starts the interrupted one again from the clone.
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import io
import math
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from cable_envs.io import atomic_write_text, write_csv

from .algos import algo_class, build_model
from .config import TrainConfig, dump_config, load_config
from .evaluation import evaluate, make_eval_tasks
from .policy_file import (
    in_memory_bundle,
    load_bundle,
    load_checkpoint,
    planner_from_file,
    save_bundle,
    save_checkpoint,
)

__all__ = ["Trainer", "train"]

EVAL_COLUMNS = ["timesteps", "wall_s", "mean_tf", "closure_fraction", "min_tf"]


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


def _callback(trainer: Trainer):
    from stable_baselines3.common.callbacks import BaseCallback

    class RunCallback(BaseCallback):
        """Progress, periodic evaluation and checkpoints, counted in run timesteps."""

        def _on_step(self) -> bool:
            trainer.on_step()
            return True

        def _on_rollout_end(self) -> None:
            trainer.on_rollout_end(self.model)

    return RunCallback()


#: the names of a PPO policy's actor parameters (the rest is the critic's)
ACTOR_PARAMETERS = ("mlp_extractor.policy_net", "action_net", "log_std")


class Trainer:
    """One training run in ``run_dir`` (see the module docstring)."""

    def __init__(self, cfg: TrainConfig, run_dir: str | Path, progress: bool = True,
                 log=print) -> None:
        self.cfg, self.run = cfg, Path(run_dir)
        self.progress_enabled, self.log = progress, log
        self.models: dict[str, Any] = {}
        self.vecnorms: dict[str, Any] = {}
        self.state: dict[str, Any] = {"round": 0, "turn": 0, "best_mean_tf": -math.inf}
        self.eval_rows: list[list] = []
        self.kept_cloning: dict[int, Any] = {}  #: id(model) -> KeptCloning ([pretrain] bc_steps)
        self._t_offset = 0  #: timesteps of the soup's finished fine-tunes
        self._clone = None  #: clone.zip's statistics and model bytes, read once
        self.tasks = make_eval_tasks(cfg.eval.trajectories, cfg.env)

    # ------------------------------------------------------------ building
    def _vec_env(self, agent: str | None):
        from stable_baselines3.common.vec_env import VecNormalize

        c = self.cfg
        if c.mode == "single":
            from cable_envs.envs.sb3 import SB3VecEnv

            venv = SB3VecEnv(c.n_envs, **c.env)
        else:
            from .vec_envs import AgentViewVecEnv, ParallelEnvVecEnv, make_parallel_envs

            envs = make_parallel_envs(c.n_envs, c.env)
            venv = (ParallelEnvVecEnv(envs) if agent is None
                    else AgentViewVecEnv(envs, agent, self._other_action))
        if c.normalize.obs:
            gamma = float(c.algo_kwargs.get("gamma", 0.99))
            venv = VecNormalize(venv, norm_obs=True, norm_reward=False,
                                clip_obs=c.normalize.clip_obs, gamma=gamma)
        return venv

    def _other_action(self, agent: str, obs: np.ndarray) -> np.ndarray:
        vn = self.vecnorms.get(agent)
        x = vn.normalize_obs(obs) if vn is not None else obs
        return self.models[agent].predict(x, deterministic=False)[0]

    def _keys(self) -> list[str]:
        if self.cfg.mode != "independent":
            return ["shared"]
        from cable_envs.multi import gantry_v0

        return list(gantry_v0.parallel_env(**self.cfg.env).possible_agents)

    def _logger(self, key: str):
        from stable_baselines3.common.logger import configure

        seg = len(list((self.run / "logs").glob(f"{key}_*"))) if (self.run / "logs").exists() else 0
        folder = self.run / "logs" / f"{key}_{seg}"  # a resumed run logs to a new segment
        if importlib.util.find_spec("tensorboard") is None:
            if not getattr(self, "_warned_tb", False):
                self.log("tensorboard is not installed: CSV logs only (pip install tensorboard)")
                self._warned_tb = True
            return configure(str(folder), ["csv"])
        return configure(str(folder), ["csv", "tensorboard"])

    def setup(self, resume: bool) -> None:
        import torch

        torch.set_num_threads(self.cfg.torch_threads)
        self.run.mkdir(parents=True, exist_ok=True)
        ckpt = self.run / ("clone.zip" if self.souping else "checkpoint.zip")
        if resume and not ckpt.exists():
            raise ValueError(f"--resume: no checkpoint at {ckpt}")
        keys = self._keys()
        if resume and self.souping:
            self._load_eval_rows()
            done = sum((self.run / f"soup_{i}.zip").exists() for i in range(self.cfg.soup.runs))
            self.log(f"resumed {self.cfg.name}: {done} of {self.cfg.soup.runs} fine-tunes done")
        elif resume:
            self._resume(ckpt, keys)
            if self.cfg.pretrain.bc_steps:
                # checkpoints do not hold the (large) demonstration set: gather it again
                from .imitation import collect_demos

                self.log("  cloning kept during RL: gathering the demonstrations again "
                         "(a checkpoint does not keep them, nor the DAgger states)")
                self._keep_cloning(collect_demos(self.cfg, self.log))
        else:
            for i, key in enumerate(keys):
                venv = self._vec_env(None if key == "shared" else key)
                model_cfg = self.cfg
                if len(keys) > 1:  # independent learners: distinct seeds
                    model_cfg = TrainConfig(**{**self.cfg.__dict__, "seed": self.cfg.seed + i})
                self.models[key] = build_model(model_cfg, venv, None)
                self.vecnorms[key] = venv if self.cfg.normalize.obs else None
            if self.cfg.pretrain.init_from:
                self._init_from(Path(self.cfg.pretrain.init_from))
            if self.cfg.pretrain.demos > 0:
                self._pretrain()
            if self.souping:  # every fine-tune starts from this, exactly (counts included)
                save_checkpoint(self.run / "clone.zip", self.cfg, self.models, self.vecnorms,
                                0, dict(self.state))
                self._clone = None  # _start_from_clone reads the new file
        for key, model in self.models.items():
            model.set_logger(self._logger(key))
        atomic_write_text(self.run / "config.toml", dump_config(self.cfg))

    @property
    def souping(self) -> bool:
        """Whether the run averages fine-tunes (``[soup]``)."""
        return self.cfg.soup.runs > 1 or self.cfg.soup.clone_weight > 0

    def _init_from(self, path: Path) -> None:
        """Load a policy file's SB3 weights and observation statistics into the fresh
        models; a file of another algorithm, mode or observation is an error naming it."""
        bundle = load_bundle(path)
        meta = bundle.meta
        if (meta["algo"], meta["mode"]) != (self.cfg.algo, self.cfg.mode):
            raise ValueError(f"pretrain.init_from: {path} is a {meta['algo']}/{meta['mode']} "
                             f"policy, the config trains {self.cfg.algo}/{self.cfg.mode}")
        if sorted(meta["models"]) != sorted(self.models):
            raise ValueError(f"pretrain.init_from: {path} holds models {meta['models']}, "
                             f"the config trains {sorted(self.models)}")
        from cable_envs.envs.core import EnvConfig

        theirs, ours = EnvConfig.from_kwargs(dict(meta["env"])), EnvConfig.from_kwargs(dict(self.cfg.env))
        # what the network reads and writes (ahead_steps only where the "ahead" part is seen)
        keys = ("obs_include", "horizon", "action_mode") + (
            ("ahead_steps",) if "ahead" in ours.obs_include else ())
        for k in keys:
            if getattr(theirs, k) != getattr(ours, k):
                raise ValueError(f"pretrain.init_from: {path} was trained with env {k} = "
                                 f"{getattr(theirs, k)!r}, the config has {getattr(ours, k)!r}")
        with zipfile.ZipFile(path) as z:
            for key, model in self.models.items():
                want = model.observation_space.shape
                got = (bundle.actors[key].packed.obs_dim,)
                if got != want:
                    raise ValueError(f"pretrain.init_from: {path} observes {got}, this env "
                                     f"{want} (a different [env] observation)")
                model.set_parameters(io.BytesIO(z.read(f"model_{key}.zip")), exact_match=True,
                                     device="cpu")
                if hasattr(model.policy, "log_std"):  # PPO: exploration is this run's setting
                    import torch

                    with torch.no_grad():
                        model.policy.log_std.fill_(self.cfg.policy.log_std_init)
                vn, actor = self.vecnorms[key], bundle.actors[key]
                if vn is not None and actor.obs_mean is not None:
                    vn.obs_rms.mean = np.asarray(actor.obs_mean, np.float64).copy()
                    vn.obs_rms.var = np.asarray(actor.obs_var, np.float64).copy()
                    # files from before obs_count: a count that lets the stats move slowly
                    vn.obs_rms.count = float(meta.get("obs_count", {}).get(
                        key, max(meta.get("timesteps", 0), 10_000)))
        self.log(f"{self.cfg.name}: starting from {path} ({meta.get('name')}, "
                 f"{meta.get('timesteps', 0):,} timesteps)")
        self._evaluate_first = True

    def _pretrain(self) -> None:
        from .imitation import collect_demos, dagger_round, pretrain_policy

        p = self.cfg.pretrain
        self.log(f"{self.cfg.name}: behaviour cloning from {p.demos} {p.expert} demonstrations")
        plans: list = []
        demos = collect_demos(self.cfg, self.log, plans)
        for key, (obs, act) in demos.items():
            loss = pretrain_policy(self.models[key], self.vecnorms[key], obs, act, self.cfg,
                                   self.log)
            self.state.setdefault("pretrain_mse", {})[key] = loss
        if p.dagger_rounds:
            model, vecnorm = self.models["shared"], self.vecnorms["shared"]
            obs, act = demos["shared"]
            for r in range(p.dagger_rounds):
                new_obs, new_act, own = dagger_round(self.cfg, model, vecnorm, plans)
                gap = float(np.mean((new_act - own) ** 2))
                obs, act = np.concatenate([obs, new_obs]), np.concatenate([act, new_act])
                self.log(f"  DAgger round {r + 1}/{p.dagger_rounds}: {len(new_obs)} states "
                         f"of its own (action MSE there before refitting {gap:.5f}), "
                         f"{len(obs)} in all")
                loss = pretrain_policy(model, vecnorm, obs, act, self.cfg, self.log, new_obs)
            self.state["pretrain_mse"]["shared"] = loss
            demos["shared"] = (obs, act)
        if p.bc_steps:
            self._keep_cloning(demos)
        self._evaluate_first = True  # eval.csv's first row: the cloned policy before RL

    def _keep_cloning(self, demos: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        from .imitation import KeptCloning

        for key, (obs, act) in demos.items():
            self.kept_cloning[id(self.models[key])] = KeptCloning(
                self.models[key], self.vecnorms[key], obs, act, self.cfg)
        n = sum(len(k.obs) for k in self.kept_cloning.values())
        self.log(f"  cloning kept during RL: {self.cfg.pretrain.bc_steps} batches after each "
                 f"rollout, on {n} states")

    def _resume(self, ckpt: Path, keys: list[str]) -> None:
        bundle, vns, rbs, state = load_checkpoint(ckpt)
        if bundle.meta["algo"] != self.cfg.algo or bundle.meta["mode"] != self.cfg.mode:
            raise ValueError(f"--resume: {ckpt} is a {bundle.meta['algo']}/{bundle.meta['mode']} "
                             f"run, the config asks for {self.cfg.algo}/{self.cfg.mode}")
        cls = algo_class(self.cfg.algo)
        with zipfile.ZipFile(ckpt) as z:
            for key in keys:
                raw = self._vec_env(None if key == "shared" else key)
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
        self._load_eval_rows()
        self.log(f"resumed {self.cfg.name} at {self.timesteps():,} timesteps from {ckpt}")

    def _load_eval_rows(self) -> None:
        ev = self.run / "eval.csv"
        if ev.exists():
            self.eval_rows = [r for r in csv.reader(ev.read_text().splitlines())][1:]

    # ------------------------------------------------------------ running
    def timesteps(self) -> int:
        return self._t_offset + int(sum(m.num_timesteps for m in self.models.values()))

    def on_step(self) -> None:
        t = self.timesteps()
        c = self.cfg
        if c.pretrain.critic_warmup:
            self._train_actor(t >= c.pretrain.critic_warmup)
        if t >= self.state.get("next_eval", c.eval.every):
            self.evaluate()
            self.state["next_eval"] = (t // c.eval.every + 1) * c.eval.every
        if not self.souping and t >= self.state.get("next_ckpt", c.checkpoint.every):
            self.checkpoint()
            self.state["next_ckpt"] = (t // c.checkpoint.every + 1) * c.checkpoint.every
        self.bar.set(min(t, self.bar.total), best=f"{self.state['best_mean_tf']:.3f}")

    def on_rollout_end(self, model) -> None:
        kept = self.kept_cloning.get(id(model))
        if kept is not None:
            model.logger.record("train/kept_cloning_mse", kept.step())

    def _train_actor(self, on: bool) -> None:
        """PPO: let the actor (and its action std) learn, or freeze it so that only the
        critic learns (``[pretrain] critic_warmup``: a cloned actor meets a fresh critic,
        whose first advantages are noise)."""
        if getattr(self, "_actor_on", None) is on:
            return
        self._actor_on = on
        for model in self.models.values():
            for name, q in model.policy.named_parameters():
                if name.startswith(ACTOR_PARAMETERS):
                    q.requires_grad_(on)

    def evaluate(self) -> dict[str, float]:
        t = self.timesteps()
        bundle = in_memory_bundle(self.cfg, self.models, self.vecnorms, t)
        res = evaluate(planner_from_file(bundle, self.cfg.name), self.tasks)
        self.eval_rows.append([t, round(time.perf_counter() - self.t0, 2), res["mean_tf"],
                               res["closure_fraction"], res["min_tf"]])
        write_csv(self.run / "eval.csv", EVAL_COLUMNS, self.eval_rows)
        for model in self.models.values():
            model.logger.record("eval/mean_tf", res["mean_tf"])
            model.logger.record("eval/closure_fraction", res["closure_fraction"])
        if res["mean_tf"] > self.state["best_mean_tf"]:
            self.state["best_mean_tf"] = res["mean_tf"]
            if not self.souping:  # a soup's policy is the average, written at the end
                save_bundle(self.run / "policy.zip", self.cfg, self.models, self.vecnorms, t,
                            {"validation": res})
        return res

    def checkpoint(self) -> None:
        save_checkpoint(self.run / "checkpoint.zip", self.cfg, self.models, self.vecnorms,
                        self.timesteps(), dict(self.state))

    def train(self) -> Path:
        c = self.cfg
        self.t0 = time.perf_counter()
        if self.souping:
            return self._train_soup()
        self.bar = _Progress(c.total_timesteps, self.timesteps(), self.progress_enabled,
                             f"{c.name} ({c.algo}, {c.mode})")
        cb = _callback(self)
        if getattr(self, "_evaluate_first", False):
            self.evaluate()
        try:
            if c.mode != "independent":
                model = self.models["shared"]
                left = c.total_timesteps - model.num_timesteps
                if left > 0:
                    model.learn(left, callback=cb, reset_num_timesteps=False, progress_bar=False)
            else:
                keys = list(self.models)
                per_turn = math.ceil(c.total_timesteps / (c.rounds * len(keys)))
                # turns of total / (rounds * learners) steps until the total is reached
                while self.timesteps() < c.total_timesteps:
                    key = keys[self.state["turn"]]
                    self.models[key].learn(per_turn, callback=cb, reset_num_timesteps=False,
                                           progress_bar=False)
                    self.state["turn"] += 1
                    if self.state["turn"] == len(keys):
                        self.state["turn"], self.state["round"] = 0, self.state["round"] + 1
                    self.checkpoint()
        finally:
            self.bar.close()
        t = self.timesteps()
        final = self.evaluate()
        save_bundle(self.run / "final.zip", self.cfg, self.models, self.vecnorms, t,
                    {"validation": final})
        self.checkpoint()
        self.log(f"{c.name}: {t:,} timesteps in {time.perf_counter() - self.t0:.0f} s; "
                 f"validation mean TF {final['mean_tf']:.4f} (best {self.state['best_mean_tf']:.4f}); "
                 f"wrote {self.run / 'policy.zip'}")
        return self.run / "policy.zip"

    # ------------------------------------------------------------ soup
    def _start_from_clone(self, i: int) -> None:
        """Fresh models seeded ``seed + i`` holding ``clone.zip``'s weights and its exact
        observation statistics."""
        import copy

        if self._clone is None:  # read once: each fine-tune starts here
            clone = self.run / "clone.zip"
            _, vns, _, _ = load_checkpoint(clone)
            with zipfile.ZipFile(clone) as z:
                self._clone = (vns, {key: z.read(f"model_{key}.zip") for key in self._keys()})
        vns, model_bytes = self._clone
        seed_cfg = TrainConfig(**{**self.cfg.__dict__, "seed": self.cfg.seed + i})
        for key in self._keys():
            venv = self._vec_env(None)
            model = build_model(seed_cfg, venv, None)
            model.set_parameters(io.BytesIO(model_bytes[key]), exact_match=True, device="cpu")
            if key in vns:
                venv.obs_rms = copy.deepcopy(vns[key].obs_rms)
            model.set_logger(self._logger(key))
            self.models[key] = model
            self.vecnorms[key] = venv if self.cfg.normalize.obs else None
        self._actor_on = None  # critic_warmup starts over with each fine-tune

    def _ingredient(self) -> tuple[dict, dict]:
        """The current models' ``(state dicts, observation statistics)`` by key."""
        import copy

        return ({k: copy.deepcopy(m.policy.state_dict()) for k, m in self.models.items()},
                {k: copy.deepcopy(v.obs_rms) for k, v in self.vecnorms.items() if v is not None})

    def _soup_key(self) -> str:
        """What a fine-tune depends on: the config but its ``[soup]`` table (more runs or
        another clone weight reuse the finished fine-tunes)."""
        from .config import SoupConfig

        return dump_config(TrainConfig(**{**self.cfg.__dict__, "soup": SoupConfig()}))

    def _train_soup(self) -> Path:
        from .soup import average_obs_stats, average_state_dicts, soup_weights

        c, so = self.cfg, self.cfg.soup
        total = so.runs * c.total_timesteps
        self.bar = _Progress(total, 0, self.progress_enabled, f"{c.name} ({c.algo}, soup of {so.runs})")
        cb = _callback(self)
        self._start_from_clone(0)
        parts = [self._ingredient()]
        if getattr(self, "_evaluate_first", False):
            self.evaluate()
        try:
            for i in range(so.runs):
                path = self.run / f"soup_{i}.zip"
                self._t_offset = i * c.total_timesteps
                if path.exists():  # finished before a --resume
                    b, vns, _, _ = load_checkpoint(path)
                    if b.meta.get("state", {}).get("soup_key") != self._soup_key():
                        raise ValueError(f"--resume: {path} is a fine-tune of another config "
                                         "(only [soup] may change between resumes); delete it "
                                         "to train it again")
                    self.models = b.sb3_models()
                    parts.append(({k: m.policy.state_dict() for k, m in self.models.items()},
                                  {k: v.obs_rms for k, v in vns.items()}))
                    self.bar.set(self._t_offset + c.total_timesteps)
                    continue
                self._start_from_clone(i)
                self.state["next_eval"] = self._t_offset + c.eval.every
                self.log(f"{c.name}: fine-tune {i + 1}/{so.runs} (seed {c.seed + i})")
                model = self.models["shared"]
                model.learn(c.total_timesteps, callback=cb, reset_num_timesteps=True,
                            progress_bar=False)
                parts.append(self._ingredient())
                self._t_offset = (i + 1) * c.total_timesteps - model.num_timesteps
                save_checkpoint(path, c, self.models, self.vecnorms, self.timesteps(),
                                {"soup_part": i, "soup_key": self._soup_key()})
        finally:
            self.bar.close()
        weights = soup_weights(so.runs, so.clone_weight)
        self._start_from_clone(0)  # the soup goes into fresh models of the same shape
        for key, model in self.models.items():
            model.policy.load_state_dict(average_state_dicts([p[0][key] for p in parts], weights))
            vn = self.vecnorms[key]
            if vn is not None:
                vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = average_obs_stats(
                    [p[1][key] for p in parts], weights)
        self._t_offset = total
        final = self.evaluate()
        info = {"validation": final, "soup": {"runs": so.runs, "weights": weights}}
        for name in ("policy.zip", "final.zip"):
            save_bundle(self.run / name, c, self.models, self.vecnorms, total, info)
        self.checkpoint()
        self.log(f"{c.name}: a soup of {so.runs} fine-tunes of {c.total_timesteps:,} timesteps "
                 f"(clone weight {so.clone_weight:g}) in {time.perf_counter() - self.t0:.0f} s; "
                 f"validation mean TF {final['mean_tf']:.4f}; wrote {self.run / 'policy.zip'}")
        return self.run / "policy.zip"


def train(config: str | Path | TrainConfig, run_dir: str | Path | None = None,
          resume: bool = False, progress: bool = True, log=print, **overrides: Any) -> Path:
    """Train a config; returns the path of the run's ``policy.zip``."""
    cfg = config if isinstance(config, TrainConfig) else load_config(config, **overrides)
    trainer = Trainer(cfg, run_dir or Path("results/runs") / cfg.name, progress, log)
    trainer.setup(resume)
    return trainer.train()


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
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    train(args.config, args.out, args.resume, not args.no_progress,
          total_timesteps=args.total_timesteps, seed=args.seed)
    return 0
