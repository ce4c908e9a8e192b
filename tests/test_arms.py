"""The revolute cable arm: a robot kind whose winch is not affine in its variable, plugged
in through its own file and registration (the ``arms`` team: two gantries, two arms)."""

import math

import numpy as np
import pytest

from cable_envs.model import ROBOT_KINDS, RevoluteArm, load_scenario
from cable_envs.model.closure import tension_factor
from cable_envs.model.scenario import pulling_map_from
from cable_envs.model.scenario_file import BUILTIN_DIR, ScenarioError, scenario_from_dict


@pytest.fixture(scope="module")
def arms():
    return load_scenario("arms")


def test_the_arm_is_a_registered_kind_with_its_own_variable(arms):
    assert ROBOT_KINDS["arm"] is RevoluteArm
    assert [r.kind for r in arms.robots] == ["gantry", "arm", "gantry", "arm"]
    B = arms.robots[1]
    assert (B.px, B.py, B.length) == (1.0, 0.0, 0.5)
    np.testing.assert_allclose(B.base_bounds(), ([math.radians(95)], [math.radians(265)]))
    np.testing.assert_allclose(arms.q_mid, [0.5, math.pi, 0.5, 0.0])
    # its tip is the winch: pivot + L (cos theta, sin theta), not affine in theta
    for theta in (1.7, math.pi, 4.4):
        q = np.array([0.2, theta, 0.8, 0.3])
        w = arms.winch_positions(q)
        np.testing.assert_allclose(w[1], [1.0 + 0.5 * math.cos(theta), 0.5 * math.sin(theta)])
        np.testing.assert_allclose(w[3], [-1.0 + 0.5 * math.cos(0.3), 0.5 * math.sin(0.3)])


@pytest.mark.parametrize("theta", [1.7, 2.9, 4.4])
def test_the_winch_jacobian_matches_finite_differences(theta):
    arm = RevoluteArm("R", 0.3, -0.2, 0.45, 1.0, 5.0)
    h = 1e-6
    fd = (arm.winch([theta + h]) - arm.winch([theta - h])) / (2 * h)
    np.testing.assert_allclose(arm.winch_jacobian([theta])[:, 0], fd, atol=1e-8)
    assert np.linalg.norm(fd) == pytest.approx(0.45, rel=1e-6)  # the tip's speed is L |dtheta|


def test_every_tf_route_agrees_on_the_arms_team(arms):
    """The closed-form kernel (four cables), the general compiled kernel, and the pulling
    maps built in numpy from the winch positions give one TF."""
    rng = np.random.default_rng(0)
    lo, hi = arms.q_bounds
    q = rng.uniform(lo, hi, (3000, 4))
    poses = np.column_stack([rng.uniform(-0.3, 0.3, (3000, 2)), rng.uniform(-0.6, 0.6, 3000)])
    fast = arms.tension_factor(poses, q)
    general = arms.closure(poses, q)[0]
    numpy_route = tension_factor(pulling_map_from(poses, arms.winch_positions(q), arms.attachments))
    np.testing.assert_allclose(fast, general, atol=1e-12)
    np.testing.assert_allclose(fast, numpy_route, atol=1e-10)
    assert 0.2 < (fast > 0).mean() < 0.9  # both closed and open configurations are tried


def test_an_arm_moves_at_most_its_tip_speed_in_the_env(arms):
    import gymnasium as gym

    env = gym.make("cable_envs/CableTransport-v0", scenario="arms").unwrapped
    env.reset(seed=0)
    dt, v = 0.1, 0.5
    q = env.core.q[0].copy()
    rng = np.random.default_rng(1)
    moved = 0.0
    for _ in range(40):
        *_, info = env.step(rng.choice([-1.0, 1.0], 4).astype(np.float32))
        tips = arms.winch_positions(np.stack([q, info["q"]]))
        dtheta = np.abs(info["q"][[1, 3]] - q[[1, 3]])
        assert np.all(0.5 * dtheta <= v * dt + 1e-12)  # the arc: L |dtheta| <= v_max dt
        assert np.all(np.hypot(*(tips[1, [1, 3]] - tips[0, [1, 3]]).T) <= v * dt + 1e-12)
        moved = max(moved, dtheta.max())
        q = info["q"]
    assert moved == pytest.approx(v * dt / 0.5)  # and a full-speed move reaches the limit


@pytest.mark.parametrize("field,value,msg", [
    ("length", "0.0", "length: must be positive"),
    ("angle_range_deg", "[265.0, 95.0]", "angle_range_deg: must be increasing"),
    ("angle_range_deg", "[0.0, 400.0]", "angle_range_deg: must span at most 360 degrees"),
    ("pivot", "[1.0]", "pivot: must be two finite numbers"),
])
def test_a_bad_arm_table_is_refused_naming_the_field(field, value, msg):
    from cable_envs.model.scenario_file import tomllib

    text = (BUILTIN_DIR / "arms.toml").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith(f"{field} ="))
    data = tomllib.loads(text.replace(line, f"{field} = {value}", 1))
    with pytest.raises(ScenarioError, match=rf"robots\[1\]\.{msg}"):
        scenario_from_dict(data, "arms.toml")


def test_planners_and_the_ceiling_run_on_the_arms_team(arms):
    from agents import make_planner, make_task, rollout
    from agents.ceiling import velocity_free_ceiling

    task = make_task("figure_eight", T=25, scenario="arms")
    means = {}
    for m in ("static", "greedy", "cascaded", "receding", "dp"):
        r = rollout(make_planner(m, **({"points": 15} if m in ("dp", "greedy") else {})), task)
        assert r.metrics.velocity_violations == 0, m
        means[m] = r.metrics.mean_tf
    ceiling = velocity_free_ceiling(task).tf
    assert means["dp"] >= max(means.values()) - 1e-12  # the DP polishes every rival's plan
    assert ceiling[1:].mean() >= means["dp"] - 1e-9  # the ceiling bounds every method
