"""Any team of cable robots: mobile bases and fixed winches beside gantries, in the model,
every env (with the conformance suites), the planners and the physics checks."""

import numpy as np
import pytest

from cable_envs.model import BUILTIN_SCENARIOS, PLANAR_SCENARIOS, MobileBase, load_scenario
from cable_envs.model.regions import inside_polygon, project_planar
from cable_envs.model.scenario_file import ScenarioError, scenario_from_dict

from .conftest import shipped_rollout

#: every built-in team with a robot that moves (planar and spatial: ipanema8 and suspended8,
#: fixed winches only, have nothing to decide and the envs refuse them)
TEAMS = [n for n in BUILTIN_SCENARIOS if load_scenario(n).dof > 0]
PLANAR = list(PLANAR_SCENARIOS)


# ------------------------------------------------------------------ the model
def test_q_is_every_robots_variables_in_order_and_the_winches_follow_it():
    s = load_scenario("mixed")  # A gantry, B mobile, C gantry, D fixed
    assert (s.dof, s.num_robots, s.num_cables) == (4, 4, 4)
    assert [a.name for a in s.movable_robots] == ["A", "B", "C"]
    q = np.array([0.3, 0.9, -0.2, 0.7])
    w = s.winch_positions(q)
    A, B, C, D = s.robots
    np.testing.assert_allclose(w[0], A.winch([0.3]))
    np.testing.assert_allclose(w[1], [0.9, -0.2])
    np.testing.assert_allclose(w[2], C.winch([0.7]))
    np.testing.assert_allclose(w[3], [D.x, D.y])
    np.testing.assert_allclose(s.q_mid, [0.5, 0.9, 0.0, 0.5])


@pytest.mark.parametrize("name", PLANAR)
def test_the_compiled_tf_equals_the_pulling_map_route_for_every_team(name):
    from cable_envs.model import tension_factor

    s = load_scenario(name)
    rng = np.random.default_rng(3)
    q = s.project(rng.uniform(*s.q_bounds, size=(300, s.dof)))
    poses = np.column_stack([rng.uniform(-0.4, 0.4, (300, 2)), rng.uniform(-1, 1, 300)])
    fast = s.tension_factor(poses, q)
    slow = tension_factor(s.pulling_map(poses, q), method="highs")
    np.testing.assert_allclose(fast, slow, atol=1e-7)
    if s.num_cables > 3:
        assert (fast > 0).mean() > 0.05  # a test that sees closed configurations too
    else:  # three cables never close a planar payload (the towing team needs no closure)
        assert np.all(fast == -1.0)


def test_polygon_regions_load_project_and_are_checked(tmp_path):
    tri = [[0.8, -0.6], [1.0, -0.6], [1.0, 0.6]]  # clockwise given: stored CCW
    b = MobileBase("B", region=tuple(map(tuple, tri[::-1])))
    assert b.x_range == (0.8, 1.0) and b.y_range == (-0.6, 0.6)
    v = b.vertices()
    # nearest point by brute force over a fine sampling of the boundary and inside
    rng = np.random.default_rng(0)
    for p in rng.uniform([-0.5, -1.0], [1.5, 1.0], size=(200, 2)):
        x, y = project_planar(p[0], p[1], 0.8, 1.0, -0.6, 0.6, v, len(v))
        assert inside_polygon(x, y, v, len(v), 1e-9)
        edges = [v[k] + t * (v[(k + 1) % 3] - v[k]) for k in range(3)
                 for t in np.linspace(0, 1, 2001)]
        d_best = min(np.hypot(*(p - e)) for e in edges)
        if inside_polygon(p[0], p[1], v, len(v), 0.0):
            assert (x, y) == (p[0], p[1])
        else:
            assert np.hypot(x - p[0], y - p[1]) == pytest.approx(d_best, abs=1e-3)
    with pytest.raises(ValueError, match="must be convex"):
        MobileBase("B", region=((0, 0), (1, 0), (0.2, 0.2), (0, 1)))
    data = {"payload": {"outline": [[0, 0], [0.4, 0], [0.4, 0.3], [0, 0.3]], "com": [0.2, 0.15]},
            "robots": [{"kind": "gantry", "start": [-0.5, -1.0], "angle_deg": 0.0, "stroke": 1.0,
                        "attachment": {"vertex": 0}, "v_max": 0.3},
                       {"kind": "mobile", "region": tri, "attachment": {"vertex": 1}},
                       {"kind": "fixed", "position": [0.0, 1.0], "attachment": {"vertex": 2}},
                       {"kind": "fixed", "position": [-1.0, 0.0], "attachment": {"vertex": 3}}]}
    s = scenario_from_dict(data, "tri.toml")
    assert s.robots[0].v_max == 0.3 and s.robots[1].region is not None
    with pytest.raises(ValueError, match="outside the region of robot 'B'"):
        s.check_base([0.5, 0.82, 0.5])  # inside B's box, outside its triangle
    bad = {**data, "robots": [dict(data["robots"][1], region=[[0, 0], [1, 0]])]}
    with pytest.raises(ScenarioError, match=r"robots\[0\]\.region"):
        scenario_from_dict(bad, "bad.toml")
    both = {**data, "robots": [dict(data["robots"][1], x_range=[0, 1])]}
    with pytest.raises(ScenarioError, match="region.*or x_range"):
        scenario_from_dict(both, "both.toml")


# ------------------------------------------------------------------- the envs
@pytest.mark.parametrize("name", TEAMS)
def test_gymnasium_and_sb3_checkers_pass_for_every_team(name):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("cable_envs/CableTransport-v0", scenario=name)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.shape == (load_scenario(name).dof,)
    sb3_check(env.unwrapped, warn=True)


@pytest.mark.parametrize("name", TEAMS)
def test_pettingzoo_suites_pass_for_every_team(name):
    from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, render_test, seed_test

    from cable_envs.multi import transport_v0

    kw = {"scenario": name, "trajectory_length": 30}
    parallel_api_test(transport_v0.parallel_env(**kw), num_cycles=60)
    api_test(transport_v0.env(**kw), num_cycles=40)
    seed_test(lambda **k: transport_v0.env(**kw, **k), num_cycles=20)
    render_test(lambda **k: transport_v0.env(**kw, **k))

    class Module:
        @staticmethod
        def parallel_env(max_cycles):
            return transport_v0.parallel_env(max_cycles=max_cycles, **kw)

        @staticmethod
        def env(max_cycles):
            return transport_v0.env(max_cycles=max_cycles, **kw)

    max_cycles_test(Module)


def test_agents_are_the_movable_robots_with_their_own_action_sizes():
    from cable_envs.multi import transport_v0

    env = transport_v0.parallel_env(scenario="mixed")
    assert env.possible_agents == ["gantry_0", "mobile_0", "gantry_1"]  # D is fixed
    assert [env.action_space(a).shape for a in env.possible_agents] == [(1,), (2,), (1,)]
    obs, _ = env.reset(seed=0)
    names = env.observation_names["mobile_0"]
    assert "x_B" in names and "y_B" in names and "l1_A" not in names
    with pytest.raises(ValueError, match=r"action of agent 'mobile_0' must have shape \(2,\)"):
        env.step({"gantry_0": [0.0], "mobile_0": [0.0], "gantry_1": [0.0]})


@pytest.mark.parametrize("name", ["mixed", "mobile", "masts8"])
def test_single_vector_and_parallel_envs_agree_and_the_reward_is_the_models_tf(name):
    import gymnasium as gym

    from cable_envs.multi import transport_v0

    s = load_scenario(name)
    single = gym.make("cable_envs/CableTransport-v0", scenario=name).unwrapped
    vec = gym.make_vec("cable_envs/CableTransport-v0", num_envs=3,
                       vectorization_mode="vector_entry_point", scenario=name)
    par = transport_v0.parallel_env(scenario=name, obs_mode="global")
    rng = np.random.default_rng(1)
    o1, _ = single.reset(seed=7)
    ov, _ = vec.reset(seed=[7, 8, 9])
    op, _ = par.reset(seed=7)
    np.testing.assert_array_equal(o1, ov[0])
    sl = par.agent_slices
    for _ in range(40):
        a = rng.uniform(-1.3, 1.3, size=(3, s.dof)).astype(np.float32)
        o1, r1, *_, info = single.step(a[0])
        ov, rv, *_ = vec.step(a)
        op, rp, *_ = par.step({ag: a[0, sl[ag]] for ag in par.possible_agents})
        np.testing.assert_array_equal(o1, ov[0])
        assert r1 == rv[0] == rp[par.possible_agents[0]]
        tf = s.tension_factor(info["pose"][None], info["q"][None])[0]
        assert r1 == pytest.approx(tf, abs=1e-12)


def test_a_mobile_base_moves_at_its_planar_speed_inside_its_region():
    import gymnasium as gym

    env = gym.make("cable_envs/CableTransport-v0", scenario="mobile").unwrapped
    env.reset(seed=0)
    s = env.scenario
    vstep = 0.5 * 0.1
    lo, hi = s.q_bounds
    q = env.core.q[0].copy()
    for a in ([1, 1] * 4, [-1, 1] * 4, [1, -1, -1, 1] * 2, [0.3, -1] * 4):
        for _ in range(8):
            *_, info = env.step(np.array(a, np.float32))
            dq = (info["q"] - q).reshape(4, 2)
            assert np.all(np.hypot(dq[:, 0], dq[:, 1]) <= vstep + 1e-12)
            assert np.all(info["q"] >= lo - 1e-12) and np.all(info["q"] <= hi + 1e-12)
            q = info["q"]
    # a diagonal target far away: the base moves v_max dt along the diagonal, not per axis
    env.reset(seed=0)
    *_, info = env.step(np.ones(8, np.float32))
    d = (info["q"] - s.q_mid).reshape(4, 2)
    assert np.hypot(d[:, 0], d[:, 1]).max() == pytest.approx(vstep)


def test_a_polygon_region_holds_in_the_env_and_velocity_commands_use_the_unit_disc(tmp_path):
    import gymnasium as gym

    from cable_envs.model.scenario_file import BUILTIN_DIR

    text = (BUILTIN_DIR / "mixed.toml").read_text().replace(
        'x_range = [0.8, 1.0]\ny_range = [-0.6, 0.6]', 'region = [[0.8, -0.6], [1.0, -0.6], [1.0, 0.6]]')
    (tmp_path / "tri.toml").write_text(text)
    for mode in ("position", "velocity"):
        env = gym.make("cable_envs/CableTransport-v0", scenario=str(tmp_path / "tri.toml"),
                       action_mode=mode).unwrapped
        env.reset(seed=0)
        v = env.scenario.robots[1].vertices()
        prev = env.core.q[0].copy()
        rng = np.random.default_rng(2)
        for _ in range(60):
            *_, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
            x, y = info["q"][1:3]
            assert inside_polygon(x, y, v, len(v), 1e-9)
            assert np.hypot(*(info["q"][1:3] - prev[1:3])) <= 0.05 + 1e-12
            prev = info["q"]


def test_gantry_only_envs_refuse_other_teams_by_name():
    import gymnasium as gym

    from cable_envs.multi import gantry_v0

    with pytest.raises(ValueError, match="use cable_envs/CableTransport-v0"):
        gym.make("cable_envs/GantryTransport-v0", scenario="mixed")
    with pytest.raises(ValueError, match="use cable_envs.multi.transport_v0"):
        gantry_v0.parallel_env(scenario="mobile")


def test_rendering_draws_each_kind(tmp_path):
    import gymnasium as gym

    env = gym.make("cable_envs/CableTransport-v0", scenario="mixed", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3)
    # the mobile base's region (green) and the fixed winch's mark (purple) are drawn
    green = (frame[..., 1] > 150) & (frame[..., 0] < 120) & (frame[..., 2] < 120)
    purple = (frame[..., 0] > 120) & (frame[..., 2] > 150) & (frame[..., 1] < 120)
    assert green.sum() > 20 and purple.sum() > 10


# --------------------------------------------------------------- the physics
def test_team_jacobian_and_pulling_constraint_by_finite_differences_for_a_mobile_base():
    from cable_envs.model import payload_body_twist, pulling_constraint, team_jacobian

    s = load_scenario("mixed")

    def pose(t):
        return np.array([-0.1 + 0.3 * t, 0.05 - 0.2 * t, 0.3 - 0.5 * t])

    for sign in (1.0, -1.0):  # B drives one way along its strip, then the other
        def base(t, sign=sign):
            return s.q_mid + sign * (t - 0.2) * np.array([0.2, 0.05, 0.4, 0.3])

        def joints(t):
            return s.joints(pose(t), base(t))

        t0, h = 0.2, 1e-6
        qs, qp, qm = joints(t0), joints(t0 + h), joints(t0 - h)
        qdot = np.concatenate([(a - b) / (2 * h) for a, b in zip(qp, qm)])
        assert np.sign(qdot[4]) == sign  # B's y really moves, both ways
        xdot = payload_body_twist(pose(t0), (pose(t0 + h) - pose(t0 - h)) / (2 * h))
        A = pulling_constraint(s, pose(t0), base(t0))
        assert np.abs(A @ np.concatenate([qdot, xdot])).max() < 1e-7
        # each row of J_T: the cable end's velocity (forward kinematics, differenced) along
        # its cable, for a joint rate that is not the loop-closing one
        J = team_jacobian(s, pose(t0), base(t0))
        ev = s.evaluate(pose(t0), base(t0))
        u = ev.winches - ev.attachments_world
        u /= np.linalg.norm(u, axis=1)[:, None]
        rng = np.random.default_rng(int(sign > 0))
        col = 0
        for i, (robot, q) in enumerate(zip(s.robots, qs)):
            rate = rng.normal(size=len(q))
            v = (robot.cable_end(q + h * rate) - robot.cable_end(q - h * rate)) / (2 * h)
            assert J[i, col:col + len(q)] @ rate == pytest.approx(u[i] @ v, abs=1e-6)
            col += len(q)


# --------------------------------------------------------------- the planners
@pytest.fixture(scope="module")
def mixed_task():
    from agents import make_task

    return make_task("paper", scenario="mixed", T=25)


def test_every_planner_runs_on_a_mixed_team_within_the_limits(mixed_task):
    from agents import PLANNERS, make_planner, rollout
    from agents.ceiling import velocity_free_ceiling

    res = {n: rollout(make_planner(n), mixed_task) for n in PLANNERS}
    for n, r in res.items():
        assert r.metrics.velocity_violations == 0, n
    best = res["trajopt"].metrics.mean_tf  # the best plan found: it starts from every plan
    assert all(best >= r.metrics.mean_tf - 1e-12 for r in res.values())
    dp = res["dp"].metrics.mean_tf
    assert all(dp >= r.metrics.mean_tf - 1e-12 for n, r in res.items() if n != "trajopt")
    ceil = velocity_free_ceiling(mixed_task)
    assert ceil.converged and ceil.mean_tf >= best - 1e-12
    assert res["cascaded"].metrics.mean_tf > res["static"].metrics.mean_tf


def test_the_dp_refuses_a_team_whose_grid_does_not_fit_and_the_ceiling_still_runs():
    from agents import make_planner, make_task, rollout
    from agents.ceiling import velocity_free_ceiling

    task = make_task("paper", scenario="mobile", T=6)
    with pytest.raises(ValueError, match=r"DP: a grid of .* states for 8 decision variables"):
        rollout(make_planner("dp"), task)
    c = velocity_free_ceiling(task)
    r = rollout(make_planner("cascaded"), task)
    assert r.metrics.velocity_violations == 0
    assert c.mean_tf >= r.metrics.mean_tf


def test_planners_on_a_polygon_region_stay_inside_it(tmp_path):
    from agents import make_planner, make_task, rollout
    from cable_envs.model.scenario_file import BUILTIN_DIR

    text = (BUILTIN_DIR / "mixed.toml").read_text().replace(
        'x_range = [0.8, 1.0]\ny_range = [-0.6, 0.6]', 'region = [[0.8, -0.6], [1.0, -0.6], [1.0, 0.6]]')
    (tmp_path / "tri.toml").write_text(text)
    task = make_task("paper", scenario=str(tmp_path / "tri.toml"), T=15)
    for name in ("greedy", "cascaded", "best_static"):
        r = rollout(make_planner(name), task)
        assert r.metrics.velocity_violations == 0, name


def test_the_benchmark_reports_every_method_against_the_ceiling_where_the_dp_cannot_run(tmp_path):
    import csv

    from cable_envs.trajectories import make_trajectory
    from training.evaluation.benchmark import run_benchmark

    np.save(tmp_path / "short.npy", make_trajectory("line", 6))
    logs: list[str] = []
    md = run_benchmark(tmp_path / "res", [str(tmp_path / "short.npy")], seeds=1,
                       methods=["static", "cascaded", "dp"], policies={}, scenario="mobile",
                       log=logs.append)
    assert any("no DP on 'mobile': DP: a grid of" in line for line in logs)
    rows = list(csv.DictReader(open(tmp_path / "res" / "benchmark.csv")))
    assert {r["method"] for r in rows} == {"static", "cascaded", "trajopt", "ceiling"}
    ceil = next(float(r["mean_tf"]) for r in rows if r["method"] == "ceiling")
    best = next(float(r["mean_tf"]) for r in rows if r["method"] == "trajopt")
    for r in rows:
        assert float(r["mean_tf"]) <= ceil + 1e-12
        assert float(r["ceiling_fraction"]) == pytest.approx(float(r["mean_tf"]) / ceil)
        if r["method"] != "ceiling":  # the best plan found: started from every other plan
            assert float(r["mean_tf"]) <= best + 1e-12
            assert float(r["velocity_violations"]) == 0
            assert float(r["best_fraction"]) == pytest.approx(float(r["mean_tf"]) / best)
    text = md.read_text()
    assert "| cascaded |" in text and "## By path kind" in text and "fast (1): mean" in text
    for png in ("overall_fraction_of_best.png", "fraction_by_kind.png"):
        assert (tmp_path / "res" / "plots" / png).read_bytes()[:4] == b"\x89PNG"


def test_a_paths_kind_is_hard_by_name_else_fast_or_slow_by_its_peak_speed():
    from agents import make_task
    from cable_envs.trajectories import make_trajectory
    from training.evaluation.benchmark import path_kind

    assert path_kind(make_task("fast_eight", "mobile")) == "hard"
    from cable_envs.model import load_scenario
    from training.evaluation.benchmark import make_cases

    case = make_cases(["validation_hard:0"], 1, load_scenario("mobile"))[0]
    assert path_kind(case.task) == "hard"  # a random path of the hard kind
    slow = make_task("line", "mobile")  # 0.073 m/s against v_max 0.5
    assert path_kind(slow) == "slow"
    # the same line in 12 poses: about 0.6 m/s, above half of v_max
    assert path_kind(make_task(make_trajectory("line", 12), "mobile")) == "fast"
    # the threshold is half the robots' speed limit
    peak = float(np.max(np.linalg.norm(np.diff(slow.trajectory[:, :2], axis=0), axis=1)) / slow.dt)
    assert path_kind(make_task("line", "mobile", v_max=1.9 * peak)) == "fast"
    assert path_kind(make_task("line", "mobile", v_max=2.1 * peak)) == "slow"


@pytest.mark.parametrize("name", ["mobile_ppo_bc", "mobile_ma_shared_bc"])
def test_the_shipped_mobile_policies_load_and_keep_every_base_in_its_disc(name):
    from agents import make_planner, make_task, rollout
    from cable_envs.model import load_scenario
    from training.base.policy_file import POLICY_DIR, load_bundle, planner_from_file

    path = POLICY_DIR / f"{name}.zip"
    trained_on = load_bundle(path).env_config.problem.load_scenario()
    assert trained_on.fingerprint() == load_scenario("mobile").fingerprint()
    task = make_task("fast_eight", "mobile", T=30)
    res = rollout(planner_from_file(path, name), task)
    q = res.plan.q
    assert res.metrics.velocity_violations == 0
    step = np.linalg.norm(np.diff(q, axis=0).reshape(29, 4, 2), axis=2)
    assert step.max() <= task.vstep[0] + 1e-9
    tf = task.scenario.tension_factor(task.trajectory, q)
    np.testing.assert_allclose(res.metrics.mean_tf, tf[1:].mean(), atol=1e-12)
    cascaded = rollout(make_planner("cascaded"), task).metrics.mean_tf
    assert res.metrics.mean_tf > cascaded  # on a fast path it moves ahead of the paper's method


@pytest.mark.parametrize("name", ["paper6_ppo_bc", "paper6_ma_shared_bc"])
def test_the_shipped_paper6_policies_move_the_six_gantries_within_their_limits(name):
    from agents import make_planner, make_task, rollout
    from cable_envs.model import load_scenario

    task = make_task("fast_eight", "paper6", T=30)
    res = shipped_rollout(name, task, load_scenario("paper6"))
    q = res.plan.q
    assert q.shape == (30, 6)
    tf = task.scenario.tension_factor(task.trajectory, q)  # the exact LP, recomputed
    np.testing.assert_allclose(res.metrics.mean_tf, tf[1:].mean(), atol=1e-12)
    cascaded = rollout(make_planner("cascaded"), task).metrics.mean_tf
    assert res.metrics.mean_tf > cascaded + 0.1  # the one-step method falls behind here


@pytest.mark.parametrize("name", ["arms_ppo_bc", "arms_ma_shared_bc"])
def test_the_shipped_arms_policies_turn_each_arm_within_its_tip_speed(name):
    """Both keep the arms' tips within their speed and are ahead of cascaded on this fast
    path (stop 59's pair -0.025 and -0.063 against -0.217; stop 42's -0.087 and -0.136; the
    128 x 128 student of stop 40 was behind)."""
    from agents import make_planner, make_task, rollout
    from cable_envs.model import load_scenario

    task = make_task("fast_eight", "arms", T=30)
    res = shipped_rollout(name, task, load_scenario("arms"))
    q = res.plan.q
    # an arm's tip (its winch) moves at most v_max dt a step: L |dtheta| <= v_max dt
    s = task.scenario
    for i in (1, 3):  # B and D, the arms: 0.5 m links
        assert s.robots[i].kind == "arm"
        assert (0.5 * np.abs(np.diff(q[:, i]))).max() <= task.v_max * task.dt + 1e-9
    tf = s.tension_factor(task.trajectory, q)
    np.testing.assert_allclose(res.metrics.mean_tf, tf[1:].mean(), atol=1e-12)
    cascaded = rollout(make_planner("cascaded"), task).metrics.mean_tf
    assert res.metrics.mean_tf > cascaded + 0.05  # it moves the arms ahead of the fast path
