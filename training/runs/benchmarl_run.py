"""Train a BenchMARL algorithm (MAPPO, IPPO, MASAC) on a cable-transport task and ship it
as a project policy file.

    python -m training.runs.benchmarl_run --algorithm mappo --task paper --frames 60000 \\
        --set normalize_obs=true --cells 64 64 --name ma_mappo --out training/policies/ma_mappo.zip

BenchMARL's own :class:`benchmarl.experiment.Experiment` runs the training (its YAML
defaults for the algorithm, the MLP models and the experiment, with the overrides below);
the task is :class:`cable_envs.multi.benchmarl_task.CableTransportTask`, i.e. the batched
multi-agent env. The trained actors are copied out of torch
(:func:`cable_envs.multi.benchmarl_task.actor_layers`) into the project's policy-file format:
``mode = "shared"`` for one group (every robot the same actor), ``"independent"`` for
several groups (each robot its group's actor), so ``cable-envs benchmark`` runs them as it
runs the SB3 policies, without torch. The file is scored on the validation sets of
:mod:`training.protocol.eval_sets` (never the held-out ones) and written atomically.

Needs ``benchmarl`` (``pip install -e ".[benchmarl]"`` in a virtual environment of its own:
BenchMARL pins its own torchrl).
"""

from __future__ import annotations

import argparse
import io
import json
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

import cable_envs
from agents.learned import NumpyPolicy
from cable_envs.io import atomic_write_bytes
from training.base.policy_file import BUNDLE_FORMAT, PolicyBundle, planner_from_file
from training.protocol.eval_sets import evaluate, make_eval_tasks

__all__ = ["ALGORITHMS", "VALIDATION", "export_bundle", "make_experiment", "train"]

ALGORITHMS = ("mappo", "ippo", "masac")
#: the validation sets a shipped run reports (as the SB3 configs' ``[eval]`` does)
VALIDATION = [f"validation:{k}" for k in range(4)] + [f"validation_fast:{k}" for k in range(2)]


def make_experiment(algorithm: str, task: str, *, frames: int, seed: int = 0,
                    frames_per_batch: int = 6000, n_envs: int = 60, minibatch_size: int = 400,
                    minibatch_iters: int = 45, lr: float | None = None,
                    cells: tuple[int, ...] = (256, 256), folder: str | Path | None = None,
                    task_config: dict | None = None):
    """A BenchMARL ``Experiment`` on ``cable_envs/<task>`` with BenchMARL's defaults but
    these: ``frames`` team steps in all, ``frames_per_batch`` per iteration from ``n_envs``
    batched teams (off-policy algorithms use the same numbers for their collection), no
    wandb, no rendering and no evaluation of its own (the project scores on its validation
    sets instead). Raises ``ValueError`` naming a bad argument."""
    from benchmarl.algorithms import IppoConfig, MappoConfig, MasacConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig

    from cable_envs.multi.benchmarl_task import CableTransportTask

    algos = {"mappo": MappoConfig, "ippo": IppoConfig, "masac": MasacConfig}
    if algorithm not in algos:
        raise ValueError(f"benchmarl_run: algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
    names = [t.name.lower() for t in CableTransportTask]
    if task not in names:
        raise ValueError(f"benchmarl_run: task must be one of {names}, got {task!r}")
    for name, value in (("frames", frames), ("frames_per_batch", frames_per_batch),
                        ("n_envs", n_envs), ("minibatch_size", minibatch_size),
                        ("minibatch_iters", minibatch_iters)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"benchmarl_run: {name} must be a positive integer, got {value!r}")
    if frames_per_batch % n_envs:
        raise ValueError(f"benchmarl_run: frames_per_batch ({frames_per_batch}) must be a "
                         f"multiple of n_envs ({n_envs})")
    enum = CableTransportTask[task.upper()]
    task_obj = enum.get_task(task_config) if task_config is not None else enum.get_from_yaml()
    cfg = ExperimentConfig.get_from_yaml()
    cfg.max_n_frames = int(frames)
    cfg.max_n_iters = None
    cfg.on_policy_collected_frames_per_batch = cfg.off_policy_collected_frames_per_batch = \
        int(frames_per_batch)
    cfg.on_policy_n_envs_per_worker = cfg.off_policy_n_envs_per_worker = int(n_envs)
    cfg.on_policy_minibatch_size = int(minibatch_size)
    cfg.on_policy_n_minibatch_iters = int(minibatch_iters)
    if lr is not None:
        cfg.lr = float(lr)
    cfg.evaluation = False
    cfg.render = False
    cfg.loggers = ["csv"]
    cfg.create_json = False
    cfg.checkpoint_interval = 0
    cfg.save_folder = str(folder if folder is not None else tempfile.mkdtemp(prefix="benchmarl_"))
    model = MlpConfig.get_from_yaml()
    model.num_cells = list(cells)
    return Experiment(task=task_obj, algorithm_config=algos[algorithm].get_from_yaml(),
                      model_config=model, critic_model_config=model, seed=int(seed), config=cfg)


def _actors(experiment) -> tuple[str, dict[str, NumpyPolicy]]:
    """The mode and the numpy actors (keyed as the policy-file format wants)."""
    from cable_envs.multi.benchmarl_task import actor_layers

    groups = experiment.group_map
    task = experiment.task
    # the task's fixed observation statistics become the actor's normalisation
    stats = task.observation_stats() if task.config.get("normalize_obs", False) else {}
    per_group = {}
    for g in groups:
        n_act = experiment.action_spec[g, "action"].shape[-1]
        layers = actor_layers(experiment.algorithm.get_policy_for_loss(g), g, n_act)
        mean, std = stats.get((g, "observation"), (None, None))
        per_group[g] = NumpyPolicy(layers, squash=True, obs_mean=mean,
                                   obs_var=None if std is None else std ** 2 - 1e-8,
                                   clip_obs=1e9, epsilon=1e-8)
    if len(groups) == 1:
        return "shared", {"shared": per_group[next(iter(groups))]}
    # one actor per robot, in the team's agent order (transport_v0's possible_agents)
    from cable_envs.multi import transport_v0

    agents = transport_v0.parallel_env(**task.env_options()).possible_agents
    group_of = {a: g for g, names in groups.items() for a in names}
    return "independent", {a: per_group[group_of[a]] for a in agents}


def export_bundle(experiment, name: str, algorithm: str, wall_s: float,
                  path: str | Path | None = None) -> PolicyBundle:
    """The trained experiment as a policy bundle (written atomically to ``path``, if given),
    with its validation scores in ``meta["validation"]``."""
    env = experiment.task.env_options()
    # a policy file's robots see their local observation (LearnedPlanner's): refuse others
    if env.pop("obs_mode", "local") != "local" or env.pop("neighbours", 0):
        raise ValueError("export_bundle: a policy file holds actors of local observations; "
                         "train with obs_mode='local' and neighbours=0 to ship one")
    env.pop("max_cycles", None)
    mode, actors = _actors(experiment)
    from cable_envs.envs.config import EnvConfig

    fingerprint = EnvConfig.from_kwargs(dict(env)).problem.fingerprint()
    meta: dict[str, Any] = {
        "format": BUNDLE_FORMAT, "name": name, "algo": algorithm, "mode": mode,
        "trainer": "benchmarl", "scenario_fingerprint": fingerprint, "obs_count": {},
        "models": list(actors), "timesteps": int(experiment.total_frames), "env": env,
        "project_version": cable_envs.__version__, "wall_s": float(wall_s),
        "seed": int(experiment.seed), "saved": time.strftime("%Y-%m-%dT%H:%M:%S")}
    bundle = PolicyBundle(Path(f"<{name}>"), meta, actors)
    meta["validation"] = evaluate(planner_from_file(bundle), make_eval_tasks(VALIDATION, env))
    if path is not None:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("meta.json", json.dumps(meta, indent=2))
            for key, actor in actors.items():
                z.writestr(f"actor_{key}.npz", actor.to_npz())
        bundle.path = atomic_write_bytes(path, buf.getvalue())
    return bundle


def train(algorithm: str, task: str, frames: int, *, name: str | None = None,
          out: str | Path | None = None, **kwargs: Any) -> PolicyBundle:
    """Run BenchMARL's experiment and export it (:func:`make_experiment`'s arguments)."""
    experiment = make_experiment(algorithm, task, frames=frames, **kwargs)
    t0 = time.perf_counter()
    experiment.run()
    wall = time.perf_counter() - t0
    return export_bundle(experiment, name or f"{task}_{algorithm}", algorithm, wall, out)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m training.runs.benchmarl_run",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--algorithm", default="mappo", choices=ALGORITHMS)
    p.add_argument("--task", default="paper")
    p.add_argument("--frames", type=int, default=600_000, help="team steps in all")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frames-per-batch", type=int, default=6000)
    p.add_argument("--n-envs", type=int, default=60)
    p.add_argument("--minibatch-size", type=int, default=400)
    p.add_argument("--minibatch-iters", type=int, default=45)
    p.add_argument("--lr", type=float, default=None, help="BenchMARL's default if unset")
    p.add_argument("--cells", type=int, nargs="+", default=[256, 256],
                   help="hidden layer sizes of the actor and the critic MLPs")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="task options over the task's YAML (values in YAML: normalize_obs=true)")
    p.add_argument("--name", default=None,
                   help="the policy's name in tables (default <task>_<algorithm>)")
    p.add_argument("--out", default=None, help="policy file to write")
    a = p.parse_args(argv)
    task_config = None
    if a.set:
        import yaml

        from cable_envs.multi.benchmarl_task import CableTransportTask

        task_config = dict(CableTransportTask[a.task.upper()].get_from_yaml().config)
        for item in a.set:
            key, sep, value = item.partition("=")
            if not sep:
                p.error(f"--set takes KEY=VALUE, got {item!r}")
            task_config[key] = yaml.safe_load(value)
    bundle = train(a.algorithm, a.task, a.frames, name=a.name, out=a.out, seed=a.seed,
                   task_config=task_config,
                   frames_per_batch=a.frames_per_batch, n_envs=a.n_envs,
                   minibatch_size=a.minibatch_size, minibatch_iters=a.minibatch_iters, lr=a.lr,
                   cells=tuple(a.cells))
    v = bundle.meta["validation"]
    print(f"{bundle.meta['name']}: {bundle.meta['timesteps']:,} team steps in "
          f"{bundle.meta['wall_s']:.0f} s; validation mean TF {v['mean_tf']:.3f}, closure "
          f"{v['closure_fraction']:.1%}" + (f"; wrote {bundle.path}" if a.out else ""))


if __name__ == "__main__":
    main()
