"""Distillation: a small actor learns a trained policy's actions (``[pretrain] teacher``).

The teacher may also be centralised where the student is decentralised: it acts on the
team's observation (the parallel env's ``state()``, the single-agent env's observation)
and each robot's student learns its own share of that action from its own observation.

A large actor can score well and still decide too slowly (issue 27: a decision of every
shipped policy >= 100x cheaper than a cascaded one; a 256 x 256 actor for four robots is
20-30x). Distillation keeps what the large one learned and gives it a small network: the
teacher is a policy file, and the student is this run's fresh model (its ``[policy]``
sizes), fitted by :func:`training.runs.imitation.pretrain_policy` to the teacher's
deterministic action on every state it is shown.

The teacher is a state-feedback expert, so DAgger (Ross et al., 2011) needs no planner and
no plan cache: in round 0 the teacher drives the demonstration paths (``[pretrain]
demos``, ``hard_demos``, ``family_demos``: the same seed streams as cloning a planner), in
each later round (``dagger_rounds``) the student drives them and the teacher labels every
state the student visits, whatever the mode (single, shared or independent).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cable_envs.multi.transport_v0 import pad
from training.base.algos import actor_of
from training.base.paths import resolve_policy_file
from training.base.policy_file import PolicyBundle, load_bundle, obs_norm_stats
from training.runs.imitation import _demo_env, _demo_paths, pretrain_policy

__all__ = ["check_same_observation", "distil", "teacher_rollouts"]


def check_same_observation(bundle: PolicyBundle, cfg, path: Path, what: str) -> None:
    """A policy file must read and write what this config's env does: its mode's kind
    (one team observation or each robot's own), ``obs_include``, ``horizon``,
    ``action_mode`` (and ``ahead_steps`` where the path ahead is seen)."""
    theirs, ours = bundle.env_config, cfg.env_config
    centralised_teacher = what == "pretrain.teacher" and bundle.mode == "single"
    if (bundle.mode == "single") != (cfg.mode == "single") and not centralised_teacher:
        raise ValueError(f"{what}: {path} is a {bundle.mode!r} policy and the config trains "
                         f"mode {cfg.mode!r}: a single-agent policy sees the team's "
                         "observation, a decentralised one each robot's own")
    keys = ("obs_include", "horizon", "action_mode") + (
        ("ahead_steps",) if "ahead" in ours.obs_include else ())
    for k in keys:
        if getattr(theirs, k) != getattr(ours, k):
            raise ValueError(f"{what}: {path} was trained with env {k} = "
                             f"{getattr(theirs, k)!r}, the config has {getattr(ours, k)!r}")
    if bundle.mode == "single":  # it sees the team's observation: its own config's
        return
    for k in ("describe", "neighbours"):  # what a local observation holds beyond the core
        if bool(bundle.meta.get("env", {}).get(k)) != bool(cfg.env.get(k)):
            raise ValueError(f"{what}: {path} was trained with env {k} = "
                             f"{bundle.meta.get('env', {}).get(k)!r}, the config has "
                             f"{cfg.env.get(k)!r}")


def _teacher_actions(bundle: PolicyBundle, env, obs) -> dict[str, np.ndarray] | np.ndarray:
    """The teacher's deterministic action: one array (single) or each agent's."""
    actors = bundle.actors
    if bundle.mode == "single" and not isinstance(obs, dict):
        return actors["shared"].packed(obs[None])[0]
    agents = env.possible_agents
    if bundle.mode == "single":  # a centralised teacher: the team's observation, split
        state = env.state()
        kernel = actors["shared"].packed
        if state.shape != (kernel.obs_dim,):
            raise ValueError(f"pretrain.teacher: {bundle.path} observes {kernel.obs_dim} "
                             f"values, this env's team observation {state.shape[0]}")
        team = kernel(state[None])[0]
        return {a: np.asarray(team[sl], np.float32) for a, sl in env.agent_slices.items()}
    if bundle.mode == "shared":
        kernel = actors["shared"].packed
        batch = np.stack([pad(obs[a], kernel.obs_dim) for a in agents])
        acts = kernel(batch)
    else:
        if len(actors) != len(agents):
            raise ValueError(f"pretrain.teacher: {bundle.path} has {len(actors)} actors, the "
                             f"env has {len(agents)} agents")
        acts = [actor.packed(obs[a][None])[0] for actor, a in zip(actors.values(), agents)]
    return {a: np.asarray(acts[i][: env.action_space(a).shape[0]], np.float32)
            for i, a in enumerate(agents)}


def _student_actions(cfg, kernels: dict, env, obs) -> dict[str, np.ndarray] | np.ndarray:
    """The student's deterministic action (its compiled actor copy), in the env's shapes."""
    if cfg.mode == "single":
        return kernels["shared"](obs[None])[0]
    agents = env.possible_agents
    if cfg.mode == "shared":
        n_obs = env.padded_sizes[0]
        acts = kernels["shared"](np.stack([pad(obs[a], n_obs) for a in agents]))
    else:
        acts = [kernels[a](obs[a][None])[0] for a in agents]
    return {a: acts[i][: env.action_space(a).shape[0]] for i, a in enumerate(agents)}


def teacher_rollouts(cfg, bundle: PolicyBundle, paths: list, student: dict | None = None
                     ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{model key: (observations, teacher actions)}`` along ``paths`` (``(label, seed,
    trajectory)`` as :func:`training.runs.imitation._demo_paths` gives them).

    The teacher drives (``student=None``), or the student does (``{model key: compiled
    actor}``) and the teacher only labels. Observations are raw (the student's normaliser
    takes them in); shared students see them padded, as :mod:`cable_envs.multi.sb3` pads."""
    env = _demo_env(cfg)
    data: dict[str, tuple[list, list]] = {}
    single = cfg.mode == "single"
    if not single:
        n_obs, n_act = env.padded_sizes
    for _, seed, traj in paths:
        obs, _ = env.reset(seed=seed, options={"trajectory": traj})
        for _t in range(len(traj) - 1):
            label = _teacher_actions(bundle, env, obs)
            if single:
                data.setdefault("shared", ([], []))[0].append(obs)
                data["shared"][1].append(label)
            else:
                for a in env.possible_agents:
                    o, act = obs[a], label[a]
                    if cfg.mode == "shared":
                        o, act = pad(o, n_obs), pad(act, n_act)
                    key = "shared" if cfg.mode == "shared" else a
                    data.setdefault(key, ([], []))[0].append(o)
                    data[key][1].append(act)
            act = label if student is None else _student_actions(cfg, student, env, obs)
            obs, *_ = env.step(act)
    return {k: (np.asarray(o, np.float32), np.asarray(a, np.float32))
            for k, (o, a) in data.items()}


def _episodes(cfg) -> list[tuple]:
    """``(config, paths)`` for each team the run trains on (one, or a share of the seed
    streams for each drawn team, as cloning a planner deals them)."""
    teams = cfg.team_names("train")
    if not teams:
        return [(cfg, _demo_paths(cfg, _demo_env(cfg).core))]
    out = []
    for i, team in enumerate(teams):
        c = cfg.for_team(team)
        out.append((c, _demo_paths(c, _demo_env(c).core, share=(i, len(teams)))))
    return out


def _gather(episodes, bundle, student=None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for c, paths in episodes:
        for key, (o, a) in teacher_rollouts(c, bundle, paths, student).items():
            old = out.get(key)
            out[key] = (o, a) if old is None else (np.concatenate([old[0], o]),
                                                   np.concatenate([old[1], a]))
    return out


def distil(run) -> None:
    """Fit the run's fresh models to ``[pretrain] teacher``'s actions: the teacher's own
    rollouts, then ``dagger_rounds`` rounds on the student's (logged: the action MSE on the
    student's new states before each refit, the measure of what DAgger adds)."""
    cfg, p = run.cfg, run.cfg.pretrain
    path = resolve_policy_file(p.teacher)
    bundle = load_bundle(path)
    check_same_observation(bundle, cfg, path, "pretrain.teacher")
    episodes = _episodes(cfg)
    n_paths = sum(len(paths) for _, paths in episodes)
    run.log(f"{cfg.name}: distilling {path} ({bundle.meta.get('name')}, {bundle.mode}, "
            f"{'x'.join(map(str, next(iter(bundle.actors.values())).packed.dims[1:-1]))}) "
            f"on {n_paths} paths")
    data = _gather(episodes, bundle)
    for key, (obs, act) in data.items():
        run.log(f"  teacher's rollouts: {len(obs)} states for {key}")
        run.state.setdefault("pretrain_mse", {})[key] = pretrain_policy(
            run.models[key], run.vecnorms[key], obs, act, cfg, run.log)
    for r in range(p.dagger_rounds):
        kernels = {k: actor_of(m, obs_norm_stats(run.vecnorms[k])).packed
                   for k, m in run.models.items()}
        new = _gather(episodes, bundle, kernels)
        for key, (new_obs, new_act) in new.items():
            own = _predict(kernels[key], new_obs)
            gap = float(np.mean((own - new_act) ** 2))
            obs, act = (np.concatenate([data[key][0], new_obs]),
                        np.concatenate([data[key][1], new_act]))
            data[key] = (obs, act)
            run.log(f"  DAgger round {r + 1}/{p.dagger_rounds} ({key}): {len(new_obs)} states "
                    f"of its own (action MSE there before refitting {gap:.5f}), {len(obs)} in all")
            run.state["pretrain_mse"][key] = pretrain_policy(
                run.models[key], run.vecnorms[key], obs, act, cfg, run.log, new_obs)
    run.evaluate_first = True


def _predict(kernel, obs: np.ndarray) -> np.ndarray:
    """The compiled actor on many observations (its output width: the labels' padded one)."""
    return kernel(np.ascontiguousarray(obs, np.float32))
