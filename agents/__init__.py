"""Planners: every method that chooses team configurations along a payload trajectory.

All of them implement :class:`Planner` and run on a :class:`Task` (scenario, trajectory,
limits), so the single-agent env, the multi-agent env and the benchmark drive them alike:

========================  ==========================================================
``static``                robots stay at mid-stroke  (conventional cable robot)
``best_static``           the design optimiser's best fixed configuration for the path
``greedy``                best neighbouring grid configuration one step ahead
``cascaded``              the paper's cascaded optimisation, with its recoveries
``receding``              receding horizon: best H-step plan, first move applied
``dp``                    global optimum on a grid by dynamic programming
``trajopt``               the best plan found: projected gradient from the others' plans
========================  ==========================================================

>>> from agents import make_planner, make_task, rollout
>>> result = rollout(make_planner("cascaded"), make_task("paper"))
>>> result.metrics.mean_tf  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

from .base import Plan, Planner, Result, rollout
from .cascaded import CascadedPlanner
from .dp import DPPlanner
from .drive import run_in_env, run_in_parallel_env
from .greedy import GreedyPlanner
from .metrics import Metrics, path_metrics
from .receding import RecedingHorizonPlanner
from .static import BestStaticPlanner, StaticPlanner
from .task import Task, make_task
from .trajopt import TrajOptPlanner

__all__ = [
    "GRID_PLANNERS",
    "PLANNERS",
    "BestStaticPlanner",
    "CascadedPlanner",
    "DPPlanner",
    "GreedyPlanner",
    "Metrics",
    "Plan",
    "Planner",
    "RecedingHorizonPlanner",
    "Result",
    "StaticPlanner",
    "Task",
    "TrajOptPlanner",
    "make_planner",
    "make_planner_on_grid",
    "make_task",
    "path_metrics",
    "rollout",
    "run_in_env",
    "run_in_parallel_env",
]

PLANNERS: dict[str, type[Planner]] = {
    "static": StaticPlanner,
    "best_static": BestStaticPlanner,
    "greedy": GreedyPlanner,
    "cascaded": CascadedPlanner,
    "receding": RecedingHorizonPlanner,
    "dp": DPPlanner,
    "trajopt": TrajOptPlanner,
}


def make_planner(name: str, **options: Any) -> Planner:
    """A planner by name (see :data:`PLANNERS`) with its keyword options."""
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; known: {list(PLANNERS)}")
    try:
        return PLANNERS[name](**options)
    except TypeError as exc:
        raise ValueError(f"planner {name!r}: bad option: {exc}") from None


#: the planners that search a grid of carriage positions (their ``points`` option)
GRID_PLANNERS = ("greedy", "dp", "trajopt")


def make_planner_on_grid(name: str, points: int) -> Planner:
    """:func:`make_planner` with ``points`` grid points per stroke where the planner takes a
    grid (:data:`GRID_PLANNERS`), its defaults otherwise."""
    return make_planner(name, **({"points": points} if name in GRID_PLANNERS else {}))
