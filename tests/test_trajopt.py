"""The continuous trajectory optimiser (:mod:`agents.trajopt`): its projection against a
general solver, feasibility in the whole speed disc, monotone ascent, and the planner."""

import numpy as np
import pytest
from scipy.optimize import minimize

from agents import make_planner, make_task, rollout
from agents.metrics import velocity_violations
from agents.polish import plan_value
from agents.trajopt import TrajOptPlanner, optimise_plan, project_plan


def _random_plan(task, rng, spread=3.0):
    """A plan far off the limits: moves up to ``spread`` times the speed limit."""
    q = np.empty((task.T, task.m))
    q[0] = task.q_start
    v = task.vstep
    for t in range(1, task.T):
        q[t] = q[t - 1] + spread * v * rng.uniform(-1, 1, task.m)
    return q


@pytest.mark.parametrize("scenario", ["paper", "mobile", "mixed", "tow3"])
def test_the_projection_is_feasible_and_keeps_a_feasible_plan(scenario):
    """Any plan comes back inside every stroke and region with every move within its limit
    (a mobile base's planar distance: the disc); a feasible plan comes back as it was."""
    task = make_task("line", scenario, T=25)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = _random_plan(task, rng)
        p = project_plan(task, q)
        assert velocity_violations(task, p) == 0
        np.testing.assert_array_equal(p[0], q[0])
        again = project_plan(task, p)
        np.testing.assert_allclose(again, p, atol=1e-12)


def test_dykstra_finds_the_euclidean_projection_a_general_solver_finds():
    """On a mobile base team (four discs) the projection before the forward pass is the
    nearest feasible plan: SLSQP on the same problem (an independent solver) agrees."""
    task = make_task("line", "mobile", T=5)
    rng = np.random.default_rng(1)
    q = _random_plan(task, rng, spread=2.0)
    mine = project_plan(task, q, dykstra=3000)
    lo, hi = task.bounds
    v = task.vstep
    T, m = task.T, task.m

    def cons(x):
        z = np.vstack([q[:1], x.reshape(T - 1, m)])
        d = np.diff(z, axis=0)
        # each base's planar move (x, y pairs) within v
        return np.concatenate([v[j] ** 2 - d[:, j] ** 2 - d[:, j + 1] ** 2
                               for j in range(0, m, 2)])

    res = minimize(lambda x: np.sum((x - q[1:].ravel()) ** 2), project_plan(task, q).ravel()[m:],
                   jac=lambda x: 2 * (x - q[1:].ravel()), method="SLSQP",
                   bounds=list(zip(np.tile(lo, T - 1), np.tile(hi, T - 1))),
                   constraints=[{"type": "ineq", "fun": cons}], options={"ftol": 1e-14,
                                                                         "maxiter": 500})
    assert res.success
    np.testing.assert_allclose(mine[1:].ravel(), res.x, atol=2e-5)


def test_the_optimiser_climbs_stays_feasible_and_moves_bases_along_the_whole_disc():
    """From the cascaded plan on a fast path for four mobile bases: the value never falls
    (it is the path's recomputed TF), the plan is feasible, and some base moves faster
    along an axis than the box the lattice planners search allows (``v / sqrt(2)``)."""
    task = make_task("fast_eight", "mobile", T=30)
    start = rollout(make_planner("cascaded"), task).plan.q
    q, value, info = optimise_plan(task, start, iterations=60)
    assert value == pytest.approx(plan_value(task, q), abs=1e-9)
    assert info["start_value"] == pytest.approx(plan_value(task, start))
    assert value > info["start_value"] + 0.5  # a fast path: far from the start's
    assert velocity_violations(task, q) == 0
    box = task.box_vstep
    assert (np.abs(np.diff(q, axis=0)) > box * (1 + 1e-3)).any()


def test_the_optimiser_reaches_the_best_configuration_of_a_payload_at_rest():
    """A payload at rest: once the team has had time to get there, the plan's TF is the
    ceiling's (the best TF of that pose, found by its own search)."""
    from agents.ceiling import velocity_free_ceiling

    task = make_task(np.tile([[0.1, -0.05, 0.2]], (30, 1)), "paper")
    q, _, _ = optimise_plan(task, np.tile(task.q_start, (task.T, 1)), iterations=300)
    tf = task.path_score(q)
    ceiling = velocity_free_ceiling(task).tf
    assert np.all(tf[20:] >= ceiling[20:] - 1e-3)


def test_the_planner_beats_every_start_and_takes_offered_plans():
    task = make_task("fast_eight", "mixed", T=20)
    p = TrajOptPlanner(rivals=("cascaded", "static"), starts=2, iterations=40)
    r = rollout(p, task)
    assert r.metrics.velocity_violations == 0
    values = p.info["start_values"]
    assert set(values) == {"cascaded", "static"}
    assert p.info["value"] >= max(values.values()) - 1e-12
    assert r.metrics.mean_tf == pytest.approx(p.info["value"] / (task.T - 1))
    # an offered plan is a start too (and a rival's offered plan is not planned again)
    mine = rollout(make_planner("receding"), task).plan.q
    p.offer(task, {"cascaded": rollout(make_planner("cascaded"), task).plan.q, "mine": mine})
    p.reset(task)
    assert set(p.info["start_values"]) == {"cascaded", "static", "mine"}
    assert p.info["value"] >= plan_value(task, mine) - 1e-12


def test_its_dp_start_takes_its_rivals_and_no_other_planner(monkeypatch):
    """The DP start is the DP whose rivals are the optimiser's: by default the DP's own (so
    its start is the DP planner's plan), and with cheap rivals no costly planner runs."""
    from agents.dp import DPPlanner
    from agents.receding import RecedingHorizonPlanner

    task = make_task("line", "paper", T=12)
    p = TrajOptPlanner(starts=1, iterations=5)
    p.reset(task)
    dp = rollout(DPPlanner(points=31), task).plan.q
    assert p.info["start_values"]["dp"] == plan_value(task, dp)

    def refuse(*a, **k):
        raise AssertionError("the receding horizon ran")

    monkeypatch.setattr(RecedingHorizonPlanner, "reset", refuse)
    cheap = TrajOptPlanner(rivals=("dp", "greedy", "static"), starts=1, iterations=5)
    cheap.reset(task)
    assert set(cheap.info["start_values"]) == {"dp", "greedy", "static"}
    assert cheap.info["start_values"]["dp"] >= max(cheap.info["start_values"].values()) - 1e-12


@pytest.mark.parametrize("kw, msg", [({"rivals": ("trajopt",)}, "rivals must be other"),
                                      ({"rivals": ("nope",)}, "rivals must be other"),
                                      ({"starts": 0}, "starts must be an integer >= 1"),
                                      ({"iterations": 1.5}, "iterations must be an integer")])
def test_bad_options_are_named(kw, msg):
    with pytest.raises(ValueError, match=msg):
        TrajOptPlanner(**kw)
