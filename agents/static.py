"""Fixed-base baselines: the conventional cable robot whose robots never move."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cable_envs.model.analysis import optimise_design

from .base import Planner
from .task import Task

__all__ = ["BestStaticPlanner", "StaticPlanner"]


class StaticPlanner(Planner):
    """The robots stay where they start (mid-stroke by default)."""

    name = "static"

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        return q


class BestStaticPlanner(Planner):
    """The best fixed configuration for the whole trajectory: the design optimiser's answer
    (:func:`cable_envs.model.analysis.optimise_design` on the mean TF over the poses).

    The robots start where the task says and drive to it at the velocity limit, then
    stay: a fixed-base robot set up for this path, reached without breaking the limits.
    """

    name = "best_static"
    plans_ahead = True

    def __init__(self, n_samples: int = 512, n_starts: int = 2, seed: int = 0) -> None:
        self.n_samples, self.n_starts, self.seed = n_samples, n_starts, seed
        self.info: dict = {}

    def reset(self, task: Task) -> None:
        super().reset(task)
        if task.objective != "tf":  # the best of seeded samples on the task's objective
            rng = np.random.default_rng(self.seed)
            lo, hi = task.bounds
            cand = task.admissible(np.vstack([task.scenario.q_mid,
                                              rng.uniform(lo, hi, (self.n_samples, task.m))]))
            means = [task.path_score(np.tile(c, (task.T, 1)))[1:].mean() for c in cand]
            best = int(np.argmax(means))
            self.target = cand[best]
            self.info = {"static_mean_score": float(means[best]),
                         "target": np.round(self.target, 4).tolist()}
            return
        res = optimise_design(task.scenario, task.trajectory, over="base",
                              n_samples=self.n_samples, n_starts=self.n_starts, seed=self.seed)
        self.target = res.base
        self.info = {"static_mean_tf": res.tf, "target": np.round(res.base, 4).tolist()}

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.task.toward(q, self.target)
