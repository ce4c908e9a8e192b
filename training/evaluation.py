"""Evaluation trajectories (validation during training, the benchmark's test set) and
scoring a planner or policy on them."""

from __future__ import annotations

import numpy as np

from agents import Planner, Task, rollout
from cable_envs.envs.config import EnvConfig
from cable_envs.model import Scenario
from cable_envs.trajectories import (
    NAMED,
    is_trajectory_file,
    random_hard,
    random_smooth,
    resolve_trajectory,
    validate_trajectory,
)

__all__ = ["SEED_BASES", "SLOW_LENGTH", "SLOW_PACE", "evaluate", "make_eval_tasks", "parse_eval_trajectory"]

#: seeds of the random trajectories a spec ``"validation:k"`` / ``"test:k"`` names. Training
#: draws its trajectories from the run's seed stream, never from these.
#: ``"validation_fast:k"`` is drawn at the fast end of the env's pace ranges: random paths
#: of the pace where closure is at stake, so that choosing the best checkpoint does not
#: need the benchmark's hard trajectories.
#: ``"validation_hard:k"`` is :func:`cable_envs.trajectories.random_hard`: random paths of
#: the kind of the benchmark's hard ones (fast figure-eights and waypoints), which do lose
#: closure; the benchmark's own hard paths stay held out.
#: ``"validation_slow:k"`` is a random path of :data:`SLOW_PACE` over :data:`SLOW_LENGTH`
#: poses, whatever the env's pace: as slow as the benchmark's named paths, where TF = 1
#: holds on a wide plateau and precision decides.
#: ``"validation_family:k"`` is a path of the held-out family's kinds (corners, spirals,
#: sweeps, fast; :mod:`training.heldout`) from the validation seeds: recipes that must hold
#: on that family are chosen on it, never on ``heldout:k``.
SEED_BASES = {"validation": 1_000_000, "validation_fast": 1_500_000,
              "validation_hard": 1_700_000, "validation_slow": 1_800_000,
              "validation_family": 1_900_000, "test": 2_000_000, "heldout": 5_000_000}
#: specs a training config's [eval] may not use: the final report's family
REPORT_ONLY = ("heldout", "test")
#: ``validation_slow``'s (max speed m/s, max turn rate rad/s, tempo) and its length
SLOW_PACE, SLOW_LENGTH = (0.15, 0.3, 1.0), 100


def _fastest(pace):
    """The top of a pace range (a number is its own top)."""
    return max(pace) if isinstance(pace, (list, tuple)) else pace


def parse_eval_trajectory(spec: str) -> tuple[str, int | None]:
    """``"validation:3"`` -> ("validation", 3); a named trajectory or a file -> (spec, None)."""
    if not isinstance(spec, str):
        raise ValueError(f"an evaluation trajectory must be a string, got {spec!r}")
    kind, _, k = spec.partition(":")
    if kind in SEED_BASES:
        if not k.isdigit():
            raise ValueError(f"{spec!r}: use '{kind}:<non-negative integer>'")
        return kind, int(k)
    if spec in NAMED or is_trajectory_file(spec):
        return spec, None
    raise ValueError(f"unknown evaluation trajectory {spec!r}: use a named one "
                     f"{sorted(NAMED)}, {', '.join(repr(k + ':<k>') for k in SEED_BASES)} or a "
                     ".npy/.csv file")


def make_eval_tasks(specs: list[str], env: dict, scenario: Scenario | None = None) -> list[Task]:
    """Tasks for trajectory specs with the limits of environment options ``env``."""
    # the env options' problem: their limits and pace, the defaults where they name none
    problem = EnvConfig.from_kwargs(dict(env)).problem
    scen = scenario or problem.load_scenario()
    dt, v_max, T = problem.dt, problem.v_max, problem.trajectory_length
    tasks = []
    for spec in specs:
        kind, k = parse_eval_trajectory(spec)
        if kind in ("heldout", "validation_family"):
            from .heldout import family_path

            traj = validate_trajectory(family_path(k, SEED_BASES[kind], kind), scen.arena, spec)
        elif kind == "validation_hard":
            traj = validate_trajectory(random_hard(SEED_BASES[kind] + k), scen.arena)
        elif kind == "validation_slow":
            traj = random_smooth(SEED_BASES[kind] + k, SLOW_LENGTH, dt, scen.arena, SLOW_PACE[0],
                                 SLOW_PACE[1], tempo=SLOW_PACE[2])
        elif k is not None:
            pace = [problem.payload_max_speed, problem.payload_max_turn_rate, problem.payload_tempo]
            if kind == "validation_fast":
                pace = [_fastest(p) for p in pace]
            traj = random_smooth(SEED_BASES[kind] + k, T, dt, scen.arena, pace[0], pace[1],
                                 tempo=pace[2])
        else:
            traj = resolve_trajectory(spec, scen.arena)
        tasks.append(Task(scen, traj, dt, v_max, None, spec))
    return tasks


def evaluate(planner: Planner, tasks: list[Task]) -> dict[str, float]:
    """Mean TF and closure fraction of ``planner`` over ``tasks`` (averaged per task)."""
    ms = [rollout(planner, t).metrics for t in tasks]
    return {"mean_tf": float(np.mean([m.mean_tf for m in ms])),
            "closure_fraction": float(np.mean([m.closure_fraction for m in ms])),
            "min_tf": float(np.min([m.min_tf for m in ms]))}
