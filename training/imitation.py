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

from agents import make_planner_on_grid
from agents.drive import action_for, task_of_core
from cable_envs.trajectories import random_smooth

from .plan_cache import PlanCache

__all__ = ["DEMO_SEED_BASE", "collect_demos", "dagger_round", "pretrain_policy"]

#: demonstration trajectories come from seeds DEMO_SEED_BASE + 10_000 * run seed + k,
#: away from the validation and test seeds
DEMO_SEED_BASE = 3_000_000


def _planner(cfg):
    p = cfg.pretrain
    return make_planner_on_grid(p.expert, p.dp_points)


def collect_demos(cfg, log=print, plans: list | None = None
                  ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{model key: (observations, expert actions)}`` over ``cfg.pretrain.demos`` trajectories.

    With a list ``plans``, each demonstration's ``(trajectory, expert positions (T, m))`` is
    appended to it (what :func:`dagger_round` tracks).
    """
    from cable_envs.envs import GantryTransportEnv
    from cable_envs.multi import gantry_v0

    p, env_kw = cfg.pretrain, dict(cfg.env)
    single = cfg.mode == "single"
    env = GantryTransportEnv(**env_kw) if single else gantry_v0.parallel_env(obs_mode="local", **env_kw)
    core = env.core
    T = int(env_kw.get("trajectory_length", 100))
    data: dict[str, tuple[list, list]] = {}
    planner = _planner(cfg)
    cache = PlanCache(p.plan_cache, cfg) if p.plan_cache else None
    if cache is not None and cache.loaded:
        log(f"  plan cache {cache.path}: {cache.loaded} plans")
    for k in range(p.demos):
        seed = DEMO_SEED_BASE + 10_000 * cfg.seed + k
        cached = cache.get(seed) if cache is not None else None
        if cached is None:
            traj = random_smooth(seed, T, core.config.dt, core.scenario.arena,
                                 core.config.payload_max_speed, core.config.payload_max_turn_rate,
                                 tempo=core.config.payload_tempo)
        else:
            traj = cached[0]
        obs, _ = env.reset(seed=seed, options={"trajectory": traj})
        if cached is None:
            planner.reset(task_of_core(core))
        elif not np.allclose(core.l1[0], cached[1][0], atol=1e-9):
            raise ValueError(f"plan cache {cache.path}: demonstration {seed} starts elsewhere "
                             "than this environment does; delete the cache to re-plan")
        track = [core.l1[0].copy()]
        for t in range(T - 1):
            target = planner.act(t, core.l1[0].copy()) if cached is None else cached[1][t + 1]
            a = action_for(core, target)
            if single:
                data.setdefault("shared", ([], []))[0].append(obs)
                data["shared"][1].append(a)
                obs, *_ = env.step(a)
            else:
                for i, ag in enumerate(env.possible_agents):
                    key = "shared" if cfg.mode == "shared" else ag
                    data.setdefault(key, ([], []))[0].append(obs[ag])
                    data[key][1].append(a[i: i + 1])
                obs, *_ = env.step({ag: a[i: i + 1] for i, ag in enumerate(env.possible_agents)})
            track.append(core.l1[0].copy())
        if cache is not None and cached is None:
            cache.put(seed, traj, np.array(track))
        if plans is not None:
            plans.append((traj, np.array(track)))
        if (k + 1) % max(1, p.demos // 5) == 0:
            if cache is not None:
                cache.save()  # planning is the slow part: keep it if the run stops here
            log(f"  demonstrations: {k + 1}/{p.demos} trajectories ({p.expert})")
    if cache is not None:
        cache.save()
    return {key: (np.asarray(o, dtype=np.float32), np.asarray(a, dtype=np.float32))
            for key, (o, a) in data.items()}


def dagger_round(cfg, model, vecnorm, plans: list
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The policy drives each ``(trajectory, expert positions)`` of ``plans``; returns the
    raw observations it met, for each the move toward the expert's next positions, and
    the policy's own action there.

    Single-agent runs only (the config check says so)."""
    from agents.learned import NumpyPolicy
    from cable_envs.envs import GantryTransportEnv

    from .bundle import obs_norm_stats

    env = GantryTransportEnv(**dict(cfg.env))
    core = env.core
    # the compiled copy of the actor (what the benchmark runs), ~50x faster than predict
    actor = NumpyPolicy.from_model(model, obs_norm_stats(vecnorm)).packed
    obs_all, act_all, own_all = [], [], []
    for traj, track in plans:
        obs, _ = env.reset(seed=0, options={"trajectory": traj})
        for t in range(len(traj) - 1):
            obs_all.append(obs)
            act_all.append(action_for(core, track[t + 1]))
            a = actor(obs[None])[0]
            own_all.append(a)
            obs, *_ = env.step(a)
    return (np.asarray(obs_all, dtype=np.float32), np.asarray(act_all, dtype=np.float32),
            np.asarray(own_all, dtype=np.float32))


def _mean_action(model, obs_t):
    name = type(model).__name__
    if name == "PPO":
        return model.policy.get_distribution(obs_t).distribution.mean
    if name == "SAC":
        return model.policy.actor(obs_t, deterministic=True)
    return model.policy.actor(obs_t)


def lr_scheduler(opt, p, steps: int):
    """The scheduler of ``[pretrain] lr_schedule`` over a fit of ``steps`` batches (None:
    constant)."""
    import torch

    if p.lr_schedule == "cosine":
        return torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, steps))
    return None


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
    params: list[Any] = [q for n, q in model.policy.named_parameters()
                         if not n.startswith(("value_net", "critic", "mlp_extractor.value_net",
                                              "log_std"))]
    opt = torch.optim.Adam(params, lr=p.learning_rate)
    sched = lr_scheduler(opt, p, p.epochs * -(-len(X) // p.batch_size))
    gen = torch.Generator().manual_seed(cfg.seed)
    loss = float("nan")
    for epoch in range(p.epochs):
        perm = torch.randperm(len(X), generator=gen)
        total = 0.0
        for s in range(0, len(X), p.batch_size):
            idx = perm[s: s + p.batch_size]
            out = _mean_action(model, X[idx])
            batch_loss = torch.mean((out - Y[idx]) ** 2)
            opt.zero_grad()
            batch_loss.backward()
            opt.step()
            if sched is not None:
                sched.step()
            total += float(batch_loss.detach()) * len(idx)
        loss = total / len(X)
        if (epoch + 1) % max(1, p.epochs // 5) == 0:
            log(f"  behaviour cloning: epoch {epoch + 1}/{p.epochs}, action MSE {loss:.5f}")
    if getattr(model, "actor_target", None) is not None:  # TD3: targets start from the clone
        model.actor_target.load_state_dict(model.actor.state_dict())
    return loss
