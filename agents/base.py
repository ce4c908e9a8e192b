"""One interface for every method that chooses team configurations along a trajectory.

A :class:`Planner` is driven step by step (:meth:`Planner.act`, what the environments'
drivers call) or over a whole task (:meth:`Planner.plan`, what the benchmark calls).
Plan-ahead methods (the DP optimum) compute everything in :meth:`Planner.reset` and
replay it in :meth:`Planner.act`; online ones decide at each call.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .metrics import Metrics, path_metrics
from .task import Task

__all__ = ["Plan", "Planner", "Result", "rollout"]


@dataclass
class Plan:
    """Team configurations ``q (T, m)`` at every pose and the wall time of each decision."""

    q: NDArray[np.float64]
    decision_seconds: NDArray[np.float64]
    info: dict = field(default_factory=dict)


@dataclass
class Result:
    """A plan, its TF at every pose ``(T,)`` and its :class:`Metrics`."""

    method: str
    task: Task
    plan: Plan
    tf: NDArray[np.float64]
    metrics: Metrics


class Planner(ABC):
    """Chooses the team configuration for pose ``t + 1`` from those at pose ``t``."""

    #: short name used by the CLI, the benchmark tables and the plots
    name: str = "planner"

    def reset(self, task: Task) -> None:
        """Start a new trajectory (plan-ahead methods do their work here)."""
        self.task = task

    @abstractmethod
    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The configuration ``q (m,)`` for pose ``t + 1``, within ``v_max * dt`` of ``q`` (pose ``t``)."""

    def plan(self, task: Task) -> Plan:
        """Run the planner along ``task``; times every decision (``reset`` is spread over
        the decisions for plan-ahead methods, see :attr:`plans_ahead`)."""
        t0 = time.perf_counter()
        self.reset(task)
        setup = time.perf_counter() - t0
        q = np.empty((task.T, task.m))
        q[0] = task.q_start
        secs = np.empty(task.T - 1)
        for t in range(task.T - 1):
            a = time.perf_counter()
            q[t + 1] = self.act(t, q[t].copy())
            if task.has_polygons:  # a candidate off a polygon region: its nearest point
                q[t + 1] = task.admissible(q[t + 1])
            secs[t] = time.perf_counter() - a
        secs += setup / max(task.T - 1, 1)
        return Plan(q, secs, dict(getattr(self, "info", {})))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


def rollout(planner: Planner, task: Task) -> Result:
    """Plan ``task`` with ``planner`` and score the plan."""
    plan = planner.plan(task)
    metrics, tf = path_metrics(task, plan.q, plan.decision_seconds)
    return Result(planner.name, task, plan, tf, metrics)
