"""One small runner per run kind: what differs between a centralised policy, a
parameter-shared decentralised one and independent learners.

==============  ==================================================================
``single``      one policy on the batched Gymnasium env (:class:`SingleAgentRunner`)
``shared``      one policy acting for every gantry on its local observation of the
                PettingZoo env, each gantry an SB3 sub-env (:class:`SharedRunner`)
``independent`` one policy per gantry; the learners train in turns, each against the
                others' current policies (:class:`IndependentRunner`)
==============  ==================================================================

A runner names the run's models, builds the SB3 env each model learns on, and runs the
learning loop. Everything else (the run folder, evaluation, checkpoints, resume) is the
:class:`training.runs.run.Run`'s, and a warm start or a soup is composed around it
(:mod:`training.runs.warm_start`, :mod:`training.runs.soup`).
"""

from __future__ import annotations

import math
from typing import Any

from training.stop import STOP

__all__ = ["RUNNERS", "IndependentRunner", "Runner", "SharedRunner", "SingleAgentRunner"]


class Runner:
    """The part of a training run that depends on its mode (see the module docstring)."""
    mode = ""

    def keys(self, cfg) -> list[str]:
        """The run's model keys: ``["shared"]``, or one per agent."""
        return ["shared"]

    def raw_env(self, cfg, key: str, run) -> Any:
        """The SB3 ``VecEnv`` model ``key`` learns on (before observation normalisation)."""
        raise NotImplementedError

    def learn(self, run, callback) -> None:
        """Learn until the run's total timesteps (``run.models`` exist and are set up)."""
        model = run.models["shared"]
        left = run.cfg.total_timesteps - model.num_timesteps
        if left > 0:
            model.learn(left, callback=callback, reset_num_timesteps=False, progress_bar=False)


class SingleAgentRunner(Runner):
    """A centralised policy on the natively batched env (:class:`cable_envs.envs.sb3.SB3VecEnv`)."""
    mode = "single"

    def raw_env(self, cfg, key: str, run) -> Any:
        from cable_envs.envs.sb3 import SB3VecEnv

        return SB3VecEnv(cfg.n_envs, **cfg.env)


class SharedRunner(Runner):
    """One parameter-shared policy; every gantry of every team copy is one SB3 sub-env."""
    mode = "shared"

    def raw_env(self, cfg, key: str, run) -> Any:
        from training.runs.vec_envs import ParallelEnvVecEnv, make_parallel_envs

        teams = cfg.team_names("train")
        if teams:  # one policy for every drawn team: n_envs copies of each, side by side
            from cable_envs.multi.sb3 import SB3TeamsVecEnv

            return SB3TeamsVecEnv([ParallelEnvVecEnv(make_parallel_envs(
                cfg.n_envs, cfg.for_team(t).env)) for t in teams])
        return ParallelEnvVecEnv(make_parallel_envs(cfg.n_envs, cfg.env))


class IndependentRunner(Runner):
    """One policy per gantry, trained in turns of ``total / (rounds * gantries)`` steps."""
    mode = "independent"

    def keys(self, cfg) -> list[str]:
        from cable_envs.multi import transport_v0

        return list(transport_v0.parallel_env(**cfg.env).possible_agents)

    def raw_env(self, cfg, key: str, run) -> Any:
        from training.runs.vec_envs import AgentViewVecEnv, make_parallel_envs

        # the other gantries act by their own learners' current (stochastic) policies
        return AgentViewVecEnv(make_parallel_envs(cfg.n_envs, cfg.env), key, run.other_action)

    def learn(self, run, callback) -> None:
        c = run.cfg
        keys = list(run.models)
        per_turn = math.ceil(c.total_timesteps / (c.rounds * len(keys)))

        while run.timesteps() < c.total_timesteps and not STOP.requested:
            key = keys[run.state["turn"]]
            run.models[key].learn(per_turn, callback=callback, reset_num_timesteps=False,
                                  progress_bar=False)
            run.state["turn"] += 1
            if run.state["turn"] == len(keys):
                run.state["turn"], run.state["round"] = 0, run.state["round"] + 1
            run.checkpoint()


RUNNERS: dict[str, Runner] = {r.mode: r for r in (SingleAgentRunner(), SharedRunner(),
                                                   IndependentRunner())}
