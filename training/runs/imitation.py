"""Behaviour-cloning warm start from a planner's demonstrations (``[pretrain]``).

Pure RL on TF plateaus below the optimisers within a CPU budget: TF's optimum is a sharp
ridge (it equalises the smallest and largest tension), which Gaussian exploration finds
slowly. With ``pretrain.demos > 0`` the trainer first fits the policy's mean action to the
DP optimum's (or another planner's) moves on that many random trajectories of its own
seed stream, then RL fine-tunes it. The expert's action at pose ``t`` is the action that
reaches its next positions, which the environment executes exactly.

``pretrain.dagger_rounds > 0`` adds DAgger (Ross et al., 2011): the cloned policy drives
the same trajectories itself, every state it visits is labelled with the move toward the
expert's positions at the next pose (as far as ``v_max`` allows), and the policy is refit
on everything gathered so far. Cloning alone only sees the expert's own states, so a small
error early on leads to states it was never shown; DAgger shows it those states.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.drive import action_for, task_of_core
from cable_envs.multi.transport_v0 import pad
from cable_envs.spatial_trajectories import SPATIAL_NAMED, draw_hard_spatial, random_smooth_spatial
from cable_envs.trajectories import (
    NAMED,
    make_trajectory,
    random_hard,
    random_smooth,
    validate_trajectory,
)
from training.base.algos import actor_of, mean_action
from training.base.config import expert_planner
from training.base.parallel import SerialExecutor, progress_log
from training.base.policy_file import obs_norm_stats
from training.protocol.heldout import family_path
from training.protocol.seeds import (
    DEFAULT_SPATIAL_TRAJECTORIES,
    DEFAULT_TRAJECTORIES,
    DEMO_SEED_BASE,
    FAMILY_DEMO_SEED_BASE,
    HARD_DEMO_SEED_BASE,
    MAX_DEMOS,
)
from training.protocol.spatial_family import spatial_family_path
from training.runs.plan_cache import PlanCache

__all__ = ["HARD_DEMO_MIN_RMS",
           "collect_demos", "dagger_round", "demo_paths",
           "hard_demo_seeds", "optimise_own_path", "pretrain_policy", "rms_distance"]

#: a hard demonstration path this close (RMS, metres) to a benchmark path is skipped
HARD_DEMO_MIN_RMS = 0.1
#: demonstrations planned remotely per batch (a progress line and a cache save after each)
REMOTE_BATCH = 40
#: a spatial arena's size over the planar one's (5 m against 0.8 m): the distance scales
SPATIAL_SCALE = 6.0


def _planner(cfg):
    """The expert (:func:`training.base.config.expert_planner`)."""
    return expert_planner(cfg.pretrain)


def demo_paths(cfg, share: tuple[int, int] = (0, 1)) -> list[tuple[str, int, np.ndarray]]:
    """Every demonstration path of ``cfg``'s ``[pretrain]`` streams, as ``(label, seed,
    trajectory)`` (no plan is made)."""
    return _demo_paths(cfg, _demo_env(cfg).core, share)


def _demo_paths(cfg, core, share: tuple[int, int] = (0, 1)) -> list[tuple[str, int, np.ndarray]]:
    """Every demonstration's ``(label, seed, trajectory)``: the random smooth stream, then
    the hard one (cheap to draw: planning them is the slow part). ``share = (i, n)``: the
    ``i``-th of ``n`` shares of both streams (every ``n``-th path; a [teams] run's team
    ``i`` of ``n``)."""
    p = cfg.pretrain
    T = core.config.trajectory_length
    out = []
    smooth = random_smooth_spatial if core.spatial else random_smooth
    i, n = share
    for k in range(i, p.demos, n):
        seed = DEMO_SEED_BASE + 10_000 * cfg.seed + k
        out.append(("", seed, smooth(seed, T, core.config.dt, core.scenario.arena,
                                     core.config.payload_max_speed,
                                     core.config.payload_max_turn_rate,
                                     tempo=core.config.payload_tempo)))
    for seed in hard_demo_seeds(cfg.seed, p.hard_demos, core.spatial)[i::n]:
        out.append(("hard ", seed, validate_trajectory(_hard_path(seed, core.spatial),
                                                      core.scenario.arena,
                                                      f"hard demonstration {seed}")))
    base = FAMILY_DEMO_SEED_BASE + 10_000 * cfg.seed
    for k in range(i, p.family_demos, n):  # path k of the family's kinds from seed base + k
        path = (spatial_family_path(k, base, core.scenario.arena, "family demonstration")
                if core.spatial else family_path(k, base, "family demonstration"))
        out.append(("family ", base + k, validate_trajectory(path, core.scenario.arena,
                                                             f"family demonstration {base + k}")))
    return out


def _hard_path(seed: int, spatial: bool) -> np.ndarray:
    """The hard stream's path of ``seed`` (a spatial one for a spatial payload)."""
    if spatial:
        return draw_hard_spatial(np.random.default_rng(seed), seed % 2 == 0)
    return random_hard(seed)


def _demo_env(cfg):
    from cable_envs.envs import CableTransportEnv
    from cable_envs.multi import transport_v0

    env_kw = dict(cfg.env)
    return (CableTransportEnv(**env_kw) if cfg.mode == "single"
            else transport_v0.parallel_env(obs_mode="local", **env_kw))


def plan_demo(job: tuple) -> tuple[dict, np.ndarray]:
    """One demonstration planned live: ``job`` is ``(cfg, seed, trajectory)``; returns its
    ``{model key: (observations, actions)}`` and the expert's executed positions ``(T, m)``.
    A pure function of the job (a Ray task, or run here)."""
    cfg, seed, traj = job
    plans: list = []
    data: dict = {}
    _demonstrate(cfg, _demo_env(cfg), _planner(cfg), None, seed, traj, None, data, plans)
    return data, plans[0][1]


def collect_demos(cfg, log=print, plans: list | None = None, executor=None,
                  share: tuple[int, int] = (0, 1)) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{model key: (observations, expert actions)}`` over ``cfg.pretrain.demos`` trajectories.

    With a list ``plans``, each demonstration's ``(trajectory, expert positions (T, m),
    None)`` is appended to it (what :func:`dagger_round` tracks). With an ``executor``
    (:mod:`training.base.parallel`), the plans not in the plan cache are made in parallel first
    (the cache, where configured, keeps them for every later run and trial), then every
    demonstration replays its plan: the same demonstrations as a serial run.
    """
    p = cfg.pretrain
    env = _demo_env(cfg)
    core = env.core
    data: dict[str, tuple[list, list]] = {}
    planner = _planner(cfg)
    cache = PlanCache(p.plan_cache, cfg) if p.plan_cache else None
    if cache is not None and cache.loaded:
        log(f"  plan cache {cache.path}: {cache.loaded} plans")
    paths = _demo_paths(cfg, core, share)
    ready: dict[int, tuple[dict, np.ndarray]] = {}  #: seed -> a demonstration planned remotely
    if executor is not None and executor.name != "serial":
        todo = [(seed, traj) for _, seed, traj in paths
                if cache is None or cache.get(seed) is None]
        if todo:
            log(f"  planning {len(todo)} demonstrations as {executor.name} tasks ({p.expert})")
            # in batches: progress is reported, and a stopped run keeps what was planned
            for k in range(0, len(todo), REMOTE_BATCH):
                part = todo[k:k + REMOTE_BATCH]
                results = executor.map(plan_demo, [(cfg, seed, traj) for seed, traj in part])
                for (seed, traj), (demo, track) in zip(part, results):
                    ready[seed] = (demo, track)
                    if cache is not None:
                        cache.put(seed, traj, track)
                if cache is not None:
                    cache.save()
                log(f"  planned {min(k + REMOTE_BATCH, len(todo))}/{len(todo)} as tasks")
    counts: dict[str, int] = {}
    for label, _, _ in paths:
        counts[label] = counts.get(label, 0) + 1
    done: dict[str, int] = {}
    for label, seed, traj in paths:
        if seed in ready:  # planned live by a task: exactly what planning here gives
            demo, track = ready[seed]
            for key, (o, a) in demo.items():
                data.setdefault(key, ([], []))[0].extend(o)
                data[key][1].extend(a)
            if plans is not None:
                plans.append((traj, track, None))
        else:
            cached = cache.get(seed) if cache is not None else None
            if cached is not None:
                traj = cached[0]
            _demonstrate(cfg, env, planner, cache, seed, traj, cached, data, plans)
        done[label] = done.get(label, 0) + 1
        n = counts[label]
        if done[label] % max(1, n // 5) == 0:
            if cache is not None:
                cache.save()  # planning is the slow part: keep it if the run stops here
            log(f"  {label}demonstrations: {done[label]}/{n} trajectories ({p.expert})")
    if cache is not None:
        cache.save()
    return {key: (np.asarray(o, dtype=np.float32), np.asarray(a, dtype=np.float32))
            for key, (o, a) in data.items()}


def hard_demo_seeds(run_seed: int, n: int, spatial: bool = False) -> list[int]:
    """The first ``n`` seeds of the hard stream whose :func:`random_hard` path stays clear
    of every named benchmark trajectory.

    ``random_hard`` draws paths of the kind of the benchmark's hard ones, so some of its
    draws nearly repeat one of them (one is 2 cm RMS from ``sprint_eight``). The benchmark
    must stay held out, so a path whose RMS distance (x, y, pose by pose over the common
    length) to any of them is under :data:`HARD_DEMO_MIN_RMS` is skipped."""
    if n == 0:  # no benchmark paths to build
        return []

    if spatial:  # the spatial benchmark's named paths (its arena is 5 m, not 0.8 m)
        named = [make_trajectory(t) for t in DEFAULT_SPATIAL_TRAJECTORIES if t in SPATIAL_NAMED]
        min_rms = HARD_DEMO_MIN_RMS * SPATIAL_SCALE
    else:
        named = [make_trajectory(t) for t in DEFAULT_TRAJECTORIES if t in NAMED]
        min_rms = HARD_DEMO_MIN_RMS
    seeds: list[int] = []
    for k in range(MAX_DEMOS):
        if len(seeds) == n:
            break
        seed = HARD_DEMO_SEED_BASE + 10_000 * run_seed + k
        if rms_distance(_hard_path(seed, spatial), named) >= min_rms:
            seeds.append(seed)
    if len(seeds) < n:
        raise ValueError(f"pretrain.hard_demos: only {len(seeds)} of the stream's {MAX_DEMOS} "
                         f"hard paths are clear of the benchmark's, asked for {n}")
    return seeds


def rms_distance(path: np.ndarray, others: list[np.ndarray]) -> float:
    """The smallest RMS distance in (x, y) between ``path`` and one of ``others``, pose by
    pose over their common length (inf if ``others`` is empty)."""
    best = np.inf
    for o in others:
        n = min(len(path), len(o))
        best = min(best, float(np.sqrt(np.mean(np.sum((path[:n, :2] - o[:n, :2]) ** 2, axis=1)))))
    return best


def _demonstrate(cfg, env, planner, cache, seed: int, traj: np.ndarray, cached,
                 data: dict, plans: list | None) -> None:
    """Drive ``env`` along ``traj`` with the expert's moves (planned now, or replayed from
    the ``cached`` plan), appending each agent's observations and moves to ``data``."""
    core, single = env.core, cfg.mode == "single"
    obs, _ = env.reset(seed=seed, options={"trajectory": traj})
    if cached is None:
        planner.reset(task_of_core(core))
    elif not np.allclose(core.q[0], cached[1][0], atol=1e-9):
        raise ValueError(f"plan cache {cache.path}: demonstration {seed} starts elsewhere "
                         "than this environment does; delete the cache to re-plan")
    track = [core.q[0].copy()]
    if not single:
        sl = env.agent_slices
        n_obs, n_act = env.padded_sizes  # one policy for every size: padded (multi.sb3)
    for t in range(len(traj) - 1):
        target = planner.act(t, core.q[0].copy()) if cached is None else cached[1][t + 1]
        a = action_for(core, target)
        if single:
            data.setdefault("shared", ([], []))[0].append(obs)
            data["shared"][1].append(a)
            obs, *_ = env.step(a)
        else:
            for ag in env.possible_agents:
                o, act = obs[ag], a[sl[ag]]
                if cfg.mode == "shared":
                    o, act = pad(o, n_obs), pad(act, n_act)
                key = "shared" if cfg.mode == "shared" else ag
                data.setdefault(key, ([], []))[0].append(o)
                data[key][1].append(act)
            obs, *_ = env.step({ag: a[sl[ag]] for ag in env.possible_agents})
        track.append(core.q[0].copy())
    if cache is not None and cached is None:
        cache.put(seed, traj, np.array(track))
    if plans is not None:
        plans.append((traj, np.array(track), None))


def dagger_round(cfg, model, vecnorm, plans: list, executor=None, log=None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The policy drives each ``(trajectory, expert positions, _)`` of ``plans``; returns
    the raw observations it met, for each the expert's move, and the policy's own action
    there.

    The expert's move heads for its planned positions at the next pose, or, with
    ``[pretrain] dagger_labels = "refined"``, for the next positions of the policy's own
    path after :func:`agents.trajopt.optimise_plan` has improved it: a plan that passes
    through the states the policy met, so its moves are ones an expert makes there. Those
    optimisations (the slow part: one a path) run on ``executor``
    (:mod:`training.base.parallel`; default here, one after another), with the same
    labels either way: each is a pure function of its path; ``log`` (a callable taking a
    line) hears their progress, about ten times a round.

    Single-agent runs only (the config check says so)."""
    from cable_envs.envs import CableTransportEnv

    env = CableTransportEnv(**dict(cfg.env))
    core = env.core
    refined = cfg.pretrain.dagger_labels == "refined"
    # the compiled copy of the actor (what the benchmark runs), ~50x faster than predict
    actor = actor_of(model, obs_norm_stats(vecnorm)).packed
    obs_all, act_all, own_all, driven = [], [], [], []
    for traj, track, _ in plans:
        # from where the plan starts: with [env] random_starts, half the plans start away
        # from the default start (a reset with seed 0 alone would start every rollout at
        # one draw, and label it with moves toward a plan that began elsewhere)
        start = {} if track is None else {"initial_positions": track[0]}  # None: no plan
        obs, _ = env.reset(seed=0, options={"trajectory": traj, **start})
        own, path = [], [core.q[0].copy()]
        for t in range(len(traj) - 1):
            obs_all.append(obs)
            if not refined:
                act_all.append(action_for(core, track[t + 1]))
            a = actor(obs[None])[0]
            own.append(a)
            obs, *_ = env.step(a)
            path.append(core.q[0].copy())
        own_all.extend(own)
        driven.append((traj, own, np.array(path)))
    if refined:
        executor = executor if executor is not None else SerialExecutor()
        env_kw = dict(cfg.env)
        done = progress_log(log, "own paths optimised", len(driven)) if log else None
        better = executor.map(optimise_own_path,
                              [(env_kw, traj, path) for traj, _, path in driven], done)
        for (traj, own, _), plan in zip(driven, better):
            act_all.extend(_labels_toward(env, traj, own, plan))
    return (np.asarray(obs_all, dtype=np.float32), np.asarray(act_all, dtype=np.float32),
            np.asarray(own_all, dtype=np.float32))


def optimise_own_path(job: tuple) -> np.ndarray:
    """``(env options, trajectory, path)`` -> the path after
    :func:`agents.trajopt.optimise_plan` improved it (its start kept): one task of a
    refined DAgger round, self-contained so that it runs anywhere."""
    from agents.trajopt import optimise_plan
    from cable_envs.envs import CableTransportEnv

    env_kw, traj, path = job
    env = CableTransportEnv(**env_kw)
    env.reset(seed=0, options={"trajectory": traj, "initial_positions": path[0]})
    better, _, _ = optimise_plan(task_of_core(env.core), path)
    return better


def _labels_toward(env, traj: np.ndarray, own: list, plan: np.ndarray) -> list:
    """The moves, from each state of the policy's path (driven by its actions ``own``),
    toward the next positions of ``plan``. The environment is deterministic: replaying
    ``own`` visits the same states again."""
    core = env.core
    env.reset(seed=0, options={"trajectory": traj, "initial_positions": plan[0]})
    labels = []
    for t, a in enumerate(own):
        labels.append(action_for(core, plan[t + 1]))
        env.step(a)
    return labels


def _actor_parameters(model) -> list[Any]:
    """What the cloning loss moves: the actor's weights (not the critic, nor PPO's std)."""
    return [q for n, q in model.policy.named_parameters()
            if not n.startswith(("value_net", "critic", "mlp_extractor.value_net", "log_std"))]


def pretrain_policy(model, vecnorm, obs: np.ndarray, actions: np.ndarray, cfg,
                    log=print, new_obs: np.ndarray | None = None) -> float:
    """Fit the policy's mean action to ``actions`` (MSE); returns the final loss.

    The observation normaliser (if any) first takes in the statistics of ``new_obs``
    (default: all of ``obs``), so the policy sees demonstrations exactly as it will see
    training observations.
    """
    import torch

    p = cfg.pretrain
    if vecnorm is not None:
        vecnorm.obs_rms.update(obs if new_obs is None else new_obs)
        x = vecnorm.normalize_obs(obs)
    else:
        x = obs
    X = torch.as_tensor(x, dtype=torch.float32)
    Y = torch.as_tensor(actions, dtype=torch.float32)
    opt = torch.optim.Adam(_actor_parameters(model), lr=p.learning_rate)
    gen = torch.Generator().manual_seed(cfg.seed)
    loss = float("nan")
    for epoch in range(p.epochs):
        perm = torch.randperm(len(X), generator=gen)
        total = 0.0
        for s in range(0, len(X), p.batch_size):
            idx = perm[s: s + p.batch_size]
            out = mean_action(model, X[idx])
            batch_loss = torch.mean((out - Y[idx]) ** 2)
            opt.zero_grad()
            batch_loss.backward()
            opt.step()
            total += float(batch_loss.detach()) * len(idx)
        loss = total / len(X)
        if (epoch + 1) % max(1, p.epochs // 5) == 0:
            log(f"  behaviour cloning: epoch {epoch + 1}/{p.epochs}, action MSE {loss:.5f}")
    if getattr(model, "actor_target", None) is not None:  # TD3: targets start from the clone
        model.actor_target.load_state_dict(model.actor.state_dict())
    return loss
