"""Evaluation trajectories (validation during training, the benchmark's test set) and
scoring a planner or policy on them."""

from __future__ import annotations

import zlib

import numpy as np
from numpy.typing import NDArray

from agents import Planner, Task, rollout
from agents.task import default_objective
from cable_envs.envs.config import EnvConfig
from cable_envs.problem import Problem
from cable_envs.spatial_trajectories import SPATIAL_NAMED, draw_hard_spatial, random_smooth_spatial
from cable_envs.trajectories import (
    NAMED,
    is_trajectory_file,
    random_hard,
    random_smooth,
    resolve_trajectory,
    validate_trajectory,
)
from training.protocol.heldout import family_path
from training.protocol.seeds import SEED_BASES, SLOW_LENGTH, SLOW_PACE
from training.protocol.spatial_family import spatial_family_path

__all__ = ["evaluate", "make_eval_tasks", "parse_eval_trajectory", "start_of", "summarise",
           "with_starts"]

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
    if spec in NAMED or spec in SPATIAL_NAMED or is_trajectory_file(spec):
        return spec, None
    raise ValueError(f"unknown evaluation trajectory {spec!r}: use a named one "
                     f"{sorted(NAMED)} (spatial: {sorted(SPATIAL_NAMED)}), "
                     f"{', '.join(repr(k + ':<k>') for k in SEED_BASES)} or a "
                     ".npy/.csv file")


def start_of(problem: Problem, trajectory: NDArray, s: int) -> NDArray | None:
    """The start of a path's case ``s``: None (the problem's start, mid-stroke by default)
    for ``s = 0``; else a configuration drawn by :meth:`Problem.draw_start` from a
    generator seeded by ``s`` and the poses themselves (the same path gives the same
    starts wherever its file lies). The benchmark's cases and ``cable-envs compare
    --starts`` both start here."""
    if s == 0:
        return None
    return problem.draw_start(np.random.default_rng([s, zlib.crc32(trajectory.tobytes())]))


def with_starts(tasks: list[Task], problem: Problem, starts: int) -> list[Task]:
    """Each task from ``starts`` starts (:func:`start_of`), task by task: ``starts = 1``
    gives ``tasks`` themselves."""
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise ValueError(f"starts must be an integer >= 1, got {starts!r}")
    out = []
    for task in tasks:
        out.append(task)
        for s in range(1, starts):
            out.append(Task.of(problem, task.trajectory, task.name,
                               start_of(problem, task.trajectory, s), task.objective))
    return out


def make_eval_tasks(specs: list[str], problem: Problem | EnvConfig | dict,
                    objective: str | None = None) -> list[Task]:
    """Tasks for trajectory specs, each a case of ``problem`` (its scenario, limits and
    pace; env options are resolved into their problem first, the defaults where they name
    none), on ``objective`` (default: the scenario's, :func:`agents.task.default_objective`)."""
    if isinstance(problem, dict):
        problem = EnvConfig.from_kwargs(dict(problem))
    if isinstance(problem, EnvConfig):
        problem = problem.problem
    scen = problem.load_scenario()
    objective = objective or default_objective(scen)
    dt, T = problem.dt, problem.trajectory_length
    tasks = []
    for spec in specs:
        kind, k = parse_eval_trajectory(spec)
        if scen.pose_dim == 6:  # a spatial payload: the spatial families
            tasks.append(Task.of(problem, _spatial_path(spec, kind, k, problem), spec,
                                 objective=objective))
            continue
        if kind in ("heldout", "validation_family"):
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
        tasks.append(Task.of(problem, traj, spec, objective=objective))
    return tasks


def _spatial_path(spec: str, kind: str, k: int | None, problem: Problem) -> NDArray:
    """A spatial scenario's path for ``spec``: its family (:mod:`training.protocol.
    spatial_family`), hard paths (:func:`cable_envs.spatial_trajectories.draw_hard_spatial`)
    or random smooth ones from the same seed ranges as the planar ones."""
    arena = problem.load_scenario().arena
    if k is None:
        return resolve_trajectory(spec, arena)
    if kind in ("heldout", "validation_family"):
        return validate_trajectory(spatial_family_path(k, SEED_BASES[kind], arena, kind), arena,
                                   spec)
    if kind == "validation_hard":
        rng = np.random.default_rng(SEED_BASES[kind] + k)
        return validate_trajectory(draw_hard_spatial(rng, (SEED_BASES[kind] + k) % 2 == 0),
                                   arena, spec)
    if kind == "validation_slow":
        return random_smooth_spatial(SEED_BASES[kind] + k, SLOW_LENGTH, problem.dt, arena,
                                     SLOW_PACE[0], SLOW_PACE[1], tempo=SLOW_PACE[2])
    pace = [problem.payload_max_speed, problem.payload_max_turn_rate, problem.payload_tempo]
    if kind == "validation_fast":
        pace = [_fastest(p) for p in pace]
    return random_smooth_spatial(SEED_BASES[kind] + k, problem.trajectory_length, problem.dt,
                                 arena, pace[0], pace[1], tempo=pace[2])


def evaluate(planner: Planner, tasks: list[Task], per_task: bool = False) -> dict:
    """Mean TF and closure fraction of ``planner`` over ``tasks`` (averaged per task), and
    ``score``, the mean of the tasks' objective over their decided poses (what runs pick
    their best policy by: the mean TF on TF tasks, the mean clipped capacity margin on a
    loaded scenario's, with ``feasible_fraction`` then). With ``per_task``, ``scores`` too:
    each task's own score, in the tasks' order (what paired comparisons need)."""
    return summarise([rollout(planner, t) for t in tasks], tasks, per_task)


def summarise(results: list, tasks: list[Task], per_task: bool = False) -> dict:
    """:func:`evaluate`'s figures from rollouts made already (``results[i]`` of
    ``tasks[i]``, e.g. as parallel tasks)."""
    if len(results) != len(tasks):
        raise ValueError(f"summarise: {len(results)} rollouts for {len(tasks)} tasks")
    ms = [r.metrics for r in results]
    out = {"mean_tf": float(np.mean([m.mean_tf for m in ms])),
           "closure_fraction": float(np.mean([m.closure_fraction for m in ms])),
           "min_tf": float(np.min([m.min_tf for m in ms]))}
    if any(t.objective != "tf" for t in tasks):
        q = [t.admissible(r.plan.q) for t, r in zip(tasks, results)]
        scores = [float(t.path_score(x)[1:].mean()) for t, x in zip(tasks, q)]
        out["feasible_fraction"] = float(np.mean([
            t.scenario.feasible(t.trajectory, x, t.wrench)[1:].mean() for t, x in zip(tasks, q)]))
    else:
        scores = [m.mean_tf for m in ms]
    out["score"] = float(np.mean(scores))
    if per_task:
        out["scores"] = scores
    return out
