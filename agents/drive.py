"""Drive a planner through the environments (the same numbers as :func:`agents.rollout`).

The environments hold the trajectory and the limits; a driver builds the matching
:class:`Task`, resets the environment onto it, and turns each planned position into the
environment's action (position or velocity mode).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cable_envs.envs.core import TransportCore

from .base import Planner
from .task import Task

__all__ = ["action_for", "run_in_env", "run_in_parallel_env", "task_of_core"]


def task_of_core(core: TransportCore, name: str = "env") -> Task:
    """The :class:`Task` of environment 0 of a (reset) :class:`TransportCore`."""
    c = core.config
    traj = core.traj[0, : core.t_len[0]].copy()
    # the planners maximise what the env rewards: the margin where it is the reward's term
    objective = "margin" if list(c.reward_weights) == ["margin"] else "tf"
    return Task(core.scenario, traj, c.dt, c.v_max, core.q_init.copy(), name, objective)


def action_for(core: TransportCore, l1_next: NDArray) -> NDArray[np.float64]:
    """The action ``(m,)`` that moves env 0 of ``core`` to ``l1_next``."""
    if core.config.action_mode == "velocity":
        return np.clip((l1_next - core.q[0]) / core.vstep, -1.0, 1.0)
    return np.clip(2.0 * (l1_next - core.lo) / (core.hi - core.lo) - 1.0, -1.0, 1.0)


def run_in_env(planner: Planner, env, seed: int | None = None,
               options: dict | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One episode of a Gymnasium ``GantryTransport`` env driven by ``planner``.

    Returns the rewards ``(T-1,)`` and the team configurations ``(T, m)`` the env reports.
    """
    env.reset(seed=seed, options=options)
    core = env.unwrapped.core
    planner.reset(task_of_core(core))
    rewards, q = [], [core.q[0].copy()]
    done, t = False, 0
    while not done:
        nxt = planner.act(t, core.q[0].copy())
        _, r, term, trunc, _ = env.step(action_for(core, nxt))
        rewards.append(r)
        q.append(core.q[0].copy())
        done, t = term or trunc, t + 1
    return np.array(rewards), np.array(q)


def run_in_parallel_env(planner: Planner, env, seed: int | None = None,
                        options: dict | None = None
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One episode of a PettingZoo ``transport_v0`` (or ``gantry_v0``) parallel env: each
    robot (agent) gets its own coordinates of the planned configuration. Returns shared
    rewards and positions."""
    env.reset(seed=seed, options=options)
    core = env.unwrapped.core if hasattr(env, "unwrapped") else env.core
    planner.reset(task_of_core(core))
    rewards, q = [], [core.q[0].copy()]
    t = 0
    while env.agents:
        a = action_for(core, planner.act(t, core.q[0].copy()))
        sl = env.unwrapped.agent_slices if hasattr(env, "unwrapped") else env.agent_slices
        _, r, *_ = env.step({name: a[sl[name]] for name in env.possible_agents})
        rewards.append(next(iter(r.values())))
        q.append(core.q[0].copy())
        t += 1
    return np.array(rewards), np.array(q)
