"""The DP's plan is at least as good as every other planner's, on every task."""

import numpy as np
import pytest

from agents import PLANNERS, make_planner_on_grid, make_task, rollout
from agents.polish import plan_value, polish_plan
from cable_envs.trajectories import random_hard, random_smooth

TASK_SEEDS = range(9_100_000, 9_100_014)  # a stream of their own


def _random_task(seed: int):
    rng = np.random.default_rng(seed)
    v_max = float(rng.uniform(1.0, 1.5))
    if seed % 3 == 0:
        traj = random_hard(seed)[: int(rng.integers(12, 25))]
    else:
        traj = random_smooth(seed, int(rng.integers(12, 25)), 0.1, (-1, 1, -1, 1),
                             float(rng.uniform(0.1, 1.0)), 0.8)
    start = rng.uniform(0, 1, 4) if seed % 2 else None
    return make_task(traj, v_max=v_max, initial_positions=start, name=f"random {seed}")


@pytest.mark.parametrize("seed", TASK_SEEDS)
def test_the_dp_plan_is_at_least_every_other_planners(seed):
    """... but the trajectory optimiser's, which starts from every plan, the DP's too, and
    leaves the lattice: it is at least every plan, the DP's included."""
    task = _random_task(seed)
    res = {m: rollout(make_planner_on_grid(m, 11), task) for m in PLANNERS if m != "trajopt"}
    dp = res["dp"].metrics
    assert dp.velocity_violations == 0
    for m, r in res.items():
        assert dp.mean_tf >= r.metrics.mean_tf - 1e-12, (m, r.metrics.mean_tf, dp.mean_tf)
    best = make_planner_on_grid("trajopt", 11)
    best.offer(task, {m: r.plan.q for m, r in res.items()})
    top = rollout(best, task).metrics
    assert top.velocity_violations == 0 and top.mean_tf >= dp.mean_tf - 1e-12


def test_the_polish_never_lowers_a_plan_and_keeps_it_feasible():
    task = make_task("sprint_eight", v_max=1.0)
    for m in ("static", "cascaded", "greedy"):
        plan = rollout(make_planner_on_grid(m, 11), task).plan.q
        q, value, _ = polish_plan(task, plan)
        assert value >= plan_value(task, plan) - 1e-12 and value == pytest.approx(plan_value(task, q))
        steps = np.abs(np.diff(q, axis=0))
        assert np.all(steps <= task.vstep + 1e-9) and np.all((q >= 0) & (q <= 1))
        np.testing.assert_array_equal(q[0], plan[0])


def test_the_lattice_dp_alone_is_still_there_for_the_expert():
    task = make_task("line", T=15, v_max=1.0)
    alone = rollout(make_planner_on_grid("dp", 11).__class__(points=11, rivals=None), task)
    full = rollout(make_planner_on_grid("dp", 11), task)
    assert "polished_from" not in alone.plan.info and full.plan.info["polished_from"] in PLANNERS
    assert full.metrics.mean_tf >= alone.metrics.mean_tf - 1e-12


def test_a_dp_grid_that_does_not_fit_is_refused_by_name_and_the_ceiling_scales():
    from agents import Task
    from agents.ceiling import velocity_free_ceiling
    from cable_envs.model.reference import ring_scenario

    ring = ring_scenario(6)  # six gantries: 41^6 states do not fit
    task = Task(ring, np.zeros((6, 3)), v_max=1.0)
    with pytest.raises(ValueError, match=r"DP: a grid of 41 x 41 x 41 x 41 x 41 x 41 .* use fewer "
                                         r"points \(about \d+ on the longest axis fit"):
        rollout(make_planner_on_grid("dp", 41), task)
    c = velocity_free_ceiling(task)  # lattices capped for six variables
    assert max(c.levels) ** 6 <= 4e5 and c.mean_tf <= 1.0 and np.all(np.diff(c.level_means) >= 0)


def test_an_offered_plan_of_another_method_is_a_start_the_dp_never_falls_below():
    """The benchmark offers every method's plan (the policies' too) to the DP, so its plan
    is at least as good as every method's on every case."""
    from agents import make_planner, make_task, rollout
    from agents.dp import DPPlanner
    from agents.polish import plan_value

    task = make_task("fast_eight", T=30)
    other = make_planner("cascaded").plan(task).q  # stands for a policy's executed plan
    weak = DPPlanner(points=5, refine=0, rivals=("static",))  # a lattice DP far too coarse
    alone = rollout(weak, task).metrics.mean_tf
    weak.offer(task, {"my_policy": other})
    offered = rollout(weak, task)
    assert "my_policy" in weak.info["start_values"]  # it was one of the starts
    best_start = max(plan_value(task, other), alone * (task.T - 1))
    assert offered.metrics.mean_tf * (task.T - 1) >= best_start - 1e-9
    assert offered.metrics.velocity_violations == 0


def test_the_ceilings_lattice_follows_what_a_tf_costs():
    """Six planar cables cost C(6, 3) / 4 = 5 four-cable TFs: paper6's lattices go from
    (7, 8) to (4, 5, 6) points per axis (never below 5 at the top), and the searches climb
    from more starts; four-cable teams keep theirs, gantry8 (8 spatial cables, 8 variables)
    keeps 5 points. Each level still never falls."""
    from agents.ceiling import velocity_free_ceiling

    levels = {}
    for team, path in (("paper", "line"), ("mobile", "line"), ("paper6", "line"),
                       ("gantry8", "lift")):
        task = make_task(path, scenario=team, T=3)
        c = velocity_free_ceiling(task)
        levels[team] = c.levels
        assert np.all(np.diff(c.level_means) >= 0) and c.mean_tf <= 1.0
    assert levels["paper"][:4] == (7, 13, 19, 25)
    assert levels["mobile"][:3] == (3, 4, 5) and levels["gantry8"][:3] == (3, 4, 5)
    assert levels["paper6"][:3] == (4, 5, 6)


def test_the_ceiling_is_at_least_every_plan_offered_pose_by_pose():
    from agents.ceiling import velocity_free_ceiling

    task = make_task("fast_eight", scenario="mobile", T=8)
    plan = rollout(make_planner_on_grid("cascaded", 11), task).plan.q
    c = velocity_free_ceiling(task, starts=[plan])
    for t in range(1, task.T):
        assert c.tf[t] >= float(task.score(t, plan[t][None])[0]) - 1e-12
    with pytest.raises(ValueError, match=r"a start plan must have shape \(8, 8\), got \(7, 8\)"):
        velocity_free_ceiling(task, starts=[plan[1:]])
