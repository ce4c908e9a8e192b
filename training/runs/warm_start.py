"""Warm starts composed before RL: a policy file's weights (``[pretrain] init_from``),
behaviour cloning of an expert planner with DAgger rounds (``[pretrain] demos``), DAgger
rounds of a loaded policy on its own improved paths (``init_from`` with ``dagger_labels =
"refined"``), or distillation of a policy file's actions into this run's network (``[pretrain] teacher``).

Both act on a :class:`training.runs.run.Run` whose fresh models exist, and mark it to log the
warm-started policy as ``eval.csv``'s first row.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from training.base.paths import resolve_policy_file
from training.base.policy_file import load_bundle
from training.runs.distil import check_same_observation, distil
from training.runs.imitation import collect_demos, dagger_round, pretrain_policy

__all__ = ["clone_expert", "improve_own_paths", "init_from", "warm_start"]


def init_from(run, path: Path) -> None:
    """Load a policy file's SB3 weights and observation statistics into the run's fresh
    models; a file of another algorithm, mode or observation is an error naming it. The
    statistics stay as loaded during RL (a DAgger refit still updates them from its data)."""
    cfg = run.cfg
    bundle = load_bundle(path)
    meta = bundle.meta
    if (meta["algo"], meta["mode"]) != (cfg.algo, cfg.mode):
        raise ValueError(f"pretrain.init_from: {path} is a {meta['algo']}/{meta['mode']} "
                         f"policy, the config trains {cfg.algo}/{cfg.mode}")
    if sorted(meta["models"]) != sorted(run.models):
        raise ValueError(f"pretrain.init_from: {path} holds models {meta['models']}, "
                         f"the config trains {sorted(run.models)}")
    check_same_observation(bundle, cfg, path, "pretrain.init_from")
    with zipfile.ZipFile(path) as z:
        for key, model in run.models.items():
            want = model.observation_space.shape
            got = (bundle.actors[key].packed.obs_dim,)
            if got != want:
                raise ValueError(f"pretrain.init_from: {path} observes {got}, this env "
                                 f"{want} (a different [env] observation)")
            model.set_parameters(io.BytesIO(z.read(f"model_{key}.zip")), exact_match=True,
                                 device="cpu")
            if hasattr(model.policy, "log_std"):  # Gaussian: exploration is this run's setting
                import torch

                with torch.no_grad():
                    model.policy.log_std.fill_(cfg.policy.log_std_init)
            vn, actor = run.vecnorms[key], bundle.actors[key]
            if vn is not None and actor.obs_mean is not None:
                vn.obs_rms.mean = np.asarray(actor.obs_mean, np.float64).copy()
                vn.obs_rms.var = np.asarray(actor.obs_var, np.float64).copy()
                # files from before obs_count: a count that lets the stats move slowly
                vn.obs_rms.count = float(meta.get("obs_count", {}).get(
                    key, max(meta.get("timesteps", 0), 10_000)))
                # and kept through RL: the loaded actor was fit to them, so statistics that
                # moved with the fine-tune's states would shift its inputs (gantry8_ppo_bc,
                # its actor frozen: validation TF 0.242 -> 0.212 in 100k steps; kept: level)
                vn.training = False
    run.log(f"{cfg.name}: starting from {path} ({meta.get('name')}, "
            f"{meta.get('timesteps', 0):,} timesteps; its observation statistics kept)")
    run.evaluate_first = True


def clone_expert(run) -> None:
    """Behaviour cloning of ``[pretrain] expert`` on ``demos`` (+ ``hard_demos``, ``family_demos``)
    demonstrations, then ``dagger_rounds`` DAgger rounds (single mode)."""
    cfg, p = run.cfg, run.cfg.pretrain
    run.log(f"{cfg.name}: behaviour cloning from {p.demos} {p.expert} demonstrations")
    plans: list = []
    teams = cfg.team_names("train")
    if teams:  # the demonstrations dealt out over the teams, every team a share of each stream
        demos = {}
        for i, team in enumerate(teams):
            run.log(f"  team {team} ({i + 1}/{len(teams)})")
            got = collect_demos(cfg.for_team(team), run.log, plans, run.executor,
                                share=(i, len(teams)))
            for key, (obs, act) in got.items():
                old = demos.get(key)
                demos[key] = (obs, act) if old is None else (np.concatenate([old[0], obs]),
                                                             np.concatenate([old[1], act]))
    else:
        demos = collect_demos(cfg, run.log, plans, run.executor)
    for key, (obs, act) in demos.items():
        loss = pretrain_policy(run.models[key], run.vecnorms[key], obs, act, cfg, run.log)
        run.state.setdefault("pretrain_mse", {})[key] = loss
    if p.dagger_rounds:
        _dagger(run, plans, *demos["shared"])
    run.evaluate_first = True


def improve_own_paths(run) -> None:
    """``init_from`` with ``dagger_labels = "refined"``: the loaded policy's DAgger rounds
    on the demonstration paths, with no expert plan made. Each round it drives the paths,
    the trajectory optimiser improves each of its own paths, and it is refit on the moves
    toward them from the states it met (every round's, aggregated)."""
    from training.runs.imitation import demo_paths

    cfg = run.cfg
    paths = demo_paths(cfg)
    run.log(f"{cfg.name}: improving {cfg.pretrain.init_from} on {len(paths)} paths of its own, "
            "labelled by their optimised versions")
    _dagger(run, [(traj, None, None) for _, _, traj in paths], None, None)
    run.evaluate_first = True


def _dagger(run, plans: list, obs: np.ndarray | None, act: np.ndarray | None) -> None:
    """``dagger_rounds`` rounds on ``plans``, each refitting the policy on ``(obs, act)``
    (the demonstrations; none: the rounds' own data only) and every round's states."""
    cfg, p = run.cfg, run.cfg.pretrain
    model, vecnorm = run.models["shared"], run.vecnorms["shared"]
    for r in range(p.dagger_rounds):
        new_obs, new_act, own = dagger_round(cfg, model, vecnorm, plans, run.executor, run.log)
        gap = float(np.mean((new_act - own) ** 2))
        obs = new_obs if obs is None else np.concatenate([obs, new_obs])
        act = new_act if act is None else np.concatenate([act, new_act])
        run.log(f"  DAgger round {r + 1}/{p.dagger_rounds}: {len(new_obs)} states "
                f"of its own (action MSE there before refitting {gap:.5f}), "
                f"{len(obs)} in all")
        loss = pretrain_policy(model, vecnorm, obs, act, cfg, run.log, new_obs)
    run.state.setdefault("pretrain_mse", {})["shared"] = loss


def warm_start(run) -> None:
    """The config's warm start on the run's fresh models (none, a file, or cloning)."""
    p = run.cfg.pretrain
    if p.init_from:
        init_from(run, resolve_policy_file(p.init_from))
    if p.demos > 0 and p.teacher:
        distil(run)
    elif p.demos > 0 and p.init_from and p.dagger_labels == "refined":
        improve_own_paths(run)
    elif p.demos > 0:
        clone_expert(run)
