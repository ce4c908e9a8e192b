"""Writes ``rollout_paper.npz``: observations and rewards of every env on the ``paper``
scenario under fixed seeds and actions, and every planner's plans. It was run once, before
the env core was split into named parts; ``tests/test_rollout.py`` checks that the envs
still give these numbers bit for bit. Rerun it only on purpose (it overwrites the
reference): the DP's plans were rewritten once, when the DP began to polish the best of
every planner's plans (a change of behaviour, not a refactor); nothing else changed then.
The DP's and the receding horizon's plans on ``mixed`` and ``mobile`` were rewritten once
more, when they began to plan a mobile base in its whole speed disc (stop 31)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import cable_envs  # noqa: F401
from cable_envs.multi import gantry_v0

#: env options each rollout runs with (the default, and each optional part of the step)
CASES = {
    "default": {},
    "velocity": {"action_mode": "velocity"},
    "probe_ahead": {"obs_include": ["pose", "path", "q", "cables", "tf", "probe", "ahead"],
                    "horizon": 10},
    # written before the change as motion_penalty=0.1, accel_penalty=0.05
    "penalties": {"reward_weights": {"tf": 1.0, "motion": -0.1, "accel": -0.05},
                  "closure_reward": -2.0},
    "hard": {"hard_paths": 0.5, "payload_max_speed": [0.2, 1.2]},
}
STEPS = 150


def rollouts() -> dict[str, np.ndarray]:
    out = {}
    for name, kw in CASES.items():
        env = gym.make("cable_envs/GantryTransport-v0", **kw).unwrapped
        rng = np.random.default_rng(1)
        obs, _ = env.reset(seed=3)
        o, r = [obs], []
        for _ in range(STEPS):
            obs, rew, term, trunc, _ = env.step(rng.uniform(-1.2, 1.2, 4).astype(np.float32))
            o.append(obs)
            r.append(rew)
            if term:
                obs, _ = env.reset()
                o.append(obs)
        out[f"single_{name}_obs"], out[f"single_{name}_rew"] = np.array(o), np.array(r)

        vec = gym.make_vec("cable_envs/GantryTransport-v0", num_envs=8,
                           vectorization_mode="vector_entry_point", **kw)
        rng = np.random.default_rng(2)
        obs, _ = vec.reset(seed=5)
        o, r = [obs], []
        for _ in range(STEPS):
            obs, rew, *_ = vec.step(rng.uniform(-1.2, 1.2, (8, 4)).astype(np.float32))
            o.append(obs)
            r.append(rew)
        out[f"vector_{name}_obs"], out[f"vector_{name}_rew"] = np.array(o), np.array(r)

        for mode in ("local", "global"):
            par = gantry_v0.parallel_env(obs_mode=mode, **kw)
            rng = np.random.default_rng(4)
            obs, _ = par.reset(seed=7)
            o, r = [np.stack([obs[a] for a in par.possible_agents])], []
            for _ in range(STEPS):
                if not par.agents:
                    obs, _ = par.reset()
                    o.append(np.stack([obs[a] for a in par.possible_agents]))
                act = {a: rng.uniform(-1.2, 1.2, 1).astype(np.float32) for a in par.agents}
                obs, rew, *_ = par.step(act)
                o.append(np.stack([obs[a] for a in par.possible_agents]))
                r.append(rew[par.possible_agents[0]] if rew else np.nan)
            out[f"parallel_{mode}_{name}_obs"] = np.array(o)
            out[f"parallel_{mode}_{name}_rew"] = np.array(r)
    from agents import make_planner, make_task

    for method in ("static", "greedy", "cascaded", "receding", "dp"):
        for traj in ("paper", "figure_eight"):
            task = make_task(traj, T=40, initial_positions=[0.2, 0.7, 0.4, 0.9])
            out[f"plan_{method}_{traj}"] = make_planner(method).plan(task).q
    return out


#: the teams of other robot kinds, stored before robot kinds became plug-ins
TEAMS = ("mixed", "mobile")


def team_rollouts() -> dict[str, np.ndarray]:
    """Observations and rewards of the general envs on :data:`TEAMS`, and the planners'
    plans there (``rollout_teams.npz``)."""
    from agents import make_planner, make_task
    from cable_envs.multi import transport_v0

    out = {}
    for team in TEAMS:
        for name, kw in (("default", {}), ("velocity", {"action_mode": "velocity"}),
                         ("probe_ahead", CASES["probe_ahead"])):
            kw = {"scenario": team, **kw}
            vec = gym.make_vec("cable_envs/CableTransport-v0", num_envs=4,
                               vectorization_mode="vector_entry_point", **kw)
            d = vec.single_action_space.shape[0]
            rng = np.random.default_rng(2)
            obs, _ = vec.reset(seed=5)
            o, r = [obs], []
            for _ in range(STEPS):
                obs, rew, *_ = vec.step(rng.uniform(-1.2, 1.2, (4, d)).astype(np.float32))
                o.append(obs)
                r.append(rew)
            out[f"{team}_vector_{name}_obs"], out[f"{team}_vector_{name}_rew"] = np.array(o), np.array(r)
            par = transport_v0.parallel_env(**kw)
            rng = np.random.default_rng(4)
            obs, _ = par.reset(seed=7)
            o, r = [np.concatenate([obs[a] for a in par.possible_agents])], []
            for _ in range(STEPS):
                if not par.agents:
                    obs, _ = par.reset()
                    o.append(np.concatenate([obs[a] for a in par.possible_agents]))
                act = {a: rng.uniform(-1.2, 1.2, par.action_space(a).shape).astype(np.float32)
                       for a in par.agents}
                obs, rew, *_ = par.step(act)
                o.append(np.concatenate([obs[a] for a in par.possible_agents]))
                r.append(rew[par.possible_agents[0]] if rew else np.nan)
            out[f"{team}_parallel_{name}_obs"] = np.array(o)
            out[f"{team}_parallel_{name}_rew"] = np.array(r)
        methods = ("static", "greedy", "cascaded", "receding") + (("dp",) if team == "mixed" else ())
        for method in methods:
            task = make_task("figure_eight", T=30, scenario=team)
            out[f"{team}_plan_{method}"] = make_planner(method).plan(task).q
    return out


if __name__ == "__main__":
    np.savez_compressed(Path(__file__).with_name("rollout_paper.npz"), **rollouts())
    np.savez_compressed(Path(__file__).with_name("rollout_teams.npz"), **team_rollouts())
