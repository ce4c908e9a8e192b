"""Payloads with mass and cables with limits: the required wrench, wrench feasibility, the
tension distribution and the capacity margin, each checked against an independent
computation (an LP written here, finite differences, Newton-Euler by hand)."""

import math
import zlib

import numpy as np
import pytest
from scipy.optimize import linprog

from cable_envs.model import PLANAR_SCENARIOS, Scenario, load_scenario
from cable_envs.model.loads import FLOOR_GRAVITY, Loads
from cable_envs.model.scenario_file import BUILTIN_DIR, ScenarioError, scenario_from_dict, tomllib

from .conftest import shipped_rollout

LIMITS = (1.0, 100.0)


def loaded(name: str) -> Scenario:
    """A built-in with loads: its own, or 2 kg under gravity with [1, 100] N limits."""
    s = load_scenario(name)
    if s.loads != Loads():
        return s
    return Scenario(s.robots, s.payload, s.arena, f"{name}+load",
                    Loads(mass=2.0, inertia=0.02, gravity=(0.0, -9.81),
                          tension=np.tile(LIMITS, (s.num_cables, 1))))


def lp_feasible(P, w, fmin, fmax):
    """Independent: is there ``f`` with ``P f = w`` within the limits (HiGHS)?"""
    res = linprog(np.zeros(P.shape[1]), A_eq=P, b_eq=w,
                  bounds=[(a, None if not np.isfinite(b) else b) for a, b in zip(fmin, fmax)],
                  method="highs")
    return res.status == 0


def random_configs(s: Scenario, n: int, seed: int):
    rng = np.random.default_rng(seed)
    lo, hi = s.q_bounds
    q = s.project(rng.uniform(lo, hi, (n, s.dof)))
    poses = np.column_stack([rng.uniform(-0.35, 0.35, (n, 2)), rng.uniform(-0.8, 0.8, n)])
    # wrenches of tensions drawn a little beyond the limits: about half of them feasible
    fmin, fmax = s.tension_limits
    top = np.where(np.isfinite(fmax), fmax, 50.0)
    span = top - fmin
    f = rng.uniform(fmin - 0.25 * span, top + 0.1 * span, (n, s.num_cables))
    w = np.einsum("nij,nj->ni", s.pulling_map(poses, q), f)
    return poses, q, w


@pytest.mark.parametrize("name", [*PLANAR_SCENARIOS, "paper_unlimited"])
def test_feasibility_and_margin_agree_with_an_lp_on_random_configurations(name):
    """10^4 random configurations per built-in: ``feasible`` equals the LP's answer, the
    margin's sign agrees with it, and the closed-form tensions (where found) produce the
    wrench within the limits; the closed form never calls feasible what the LP does not."""
    if name == "paper_unlimited":  # the paper's team with no limits at all: [0, inf)
        s = load_scenario("paper")
    else:
        s = loaded(name)
    n = 10_000
    poses, q, w = random_configs(s, n, seed=zlib.crc32(name.encode()))
    feas = s.feasible(poses, q, w)
    f = s.tensions(poses, q, w)
    fmin, fmax = s.tension_limits
    finite = bool(np.isfinite(fmax).all())
    margin = s.capacity_margin(poses, q, w) if finite else None
    check = np.random.default_rng(1).choice(n, 600, replace=False)  # the LP on a sample
    for i in check:
        P = s.pulling_map(poses[i], q[i])
        assert feas[i] == lp_feasible(P, w[i], fmin, fmax), (name, i)
    assert 0.05 < feas.mean() < 0.95  # both answers are exercised
    found = np.isfinite(f).all(axis=1)
    assert not np.any(found & ~feas)  # the closed form is sound
    assert found.sum() >= 0.97 * feas.sum()  # and misses few
    for i in np.flatnonzero(found)[:400]:
        P = s.pulling_map(poses[i], q[i])
        np.testing.assert_allclose(P @ f[i], w[i], atol=1e-7 * max(1.0, np.abs(w[i]).max()))
        assert np.all(f[i] >= fmin - 1e-9) and np.all(f[i] <= fmax + 1e-9)
    if margin is not None:
        sure = np.abs(margin) > 1e-6
        np.testing.assert_array_equal((margin >= 0)[sure], feas[sure])


def test_the_margin_is_the_distance_to_the_wrench_sets_boundary():
    """Inside, moving the wrench by the margin along the nearest facet's normal reaches the
    boundary: a wrench ``margin`` away in some direction is infeasible, and every wrench
    within ``margin`` (sampled on a sphere of radius 0.99 margin) is feasible."""
    s = loaded("paper")
    pose, q = np.array([0.05, -0.1, 0.2]), np.array([0.45, 0.55, 0.5, 0.4])
    w = s.required_wrench(np.tile(pose, (3, 1)), 0.1)[1]
    mg = s.capacity_margin(pose, q, w)[0]
    assert mg > 1.0
    lc = 1.0 / s.inverse_length_scale
    rng = np.random.default_rng(0)
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d_wrench = d * [1.0, 1.0, lc]  # moments in N m: the margin measures them in N / l_c
    assert s.feasible(np.tile(pose, (400, 1)), q[None], w + 0.99 * mg * d_wrench).all()
    outside = s.feasible(np.tile(pose, (400, 1)), q[None], w + 1.2 * mg * d_wrench)
    assert not outside.all()


def test_a_square_team_has_one_distribution():
    s = load_scenario("tow3")
    rng = np.random.default_rng(3)
    lo, hi = s.q_bounds
    for _ in range(50):
        q = s.project(rng.uniform(lo, hi, s.dof))
        pose = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1, 1)])
        P = s.pulling_map(pose, q)
        f_true = rng.uniform(2.0, 50.0, 3)
        w = P @ f_true
        f = s.tensions(pose, q, w)[0]
        np.testing.assert_allclose(f, f_true, rtol=1e-8)
        np.testing.assert_allclose(s.tensions(pose, q, w, method="lp")[0], f_true, rtol=1e-6)
        assert s.feasible(pose, q, w)[0]


def test_the_lp_reference_distribution_is_feasible_and_centred():
    s = loaded("paper6")
    poses, q, w = random_configs(s, 200, seed=5)
    feas = s.feasible(poses, q, w)
    f = s.tensions(poses, q, w, method="lp")
    assert np.array_equal(np.isfinite(f).all(axis=1), feas)  # exact: a row for every feasible one
    fmin, fmax = s.tension_limits
    for i in np.flatnonzero(feas)[:50]:
        np.testing.assert_allclose(s.pulling_map(poses[i], q[i]) @ f[i], w[i], atol=1e-6)
        assert np.all(f[i] >= fmin - 1e-7) and np.all(f[i] <= fmax + 1e-7)


def test_the_required_wrench_is_newton_euler_of_the_path():
    s = Scenario(load_scenario("paper").robots, load_scenario("paper").payload, name="x",
                 loads=Loads(mass=2.0, inertia=0.05, gravity=(0.0, -9.81),
                             external=(1.0, 0.5, 0.2)))
    dt, T = 0.05, 80
    t = np.arange(T) * dt
    poses = np.column_stack([0.2 * np.sin(t), 0.1 * t ** 2, 0.3 * np.cos(2 * t)])
    w = s.required_wrench(poses, dt)
    # analytic accelerations; the finite differences match them to O(dt^2)
    acc = np.column_stack([-0.2 * np.sin(t), np.full(T, 0.2), -1.2 * np.cos(2 * t)])
    F = 2.0 * (acc[:, :2] - [0.0, -9.81]) - [1.0, 0.5]
    tau = 0.05 * acc[:, 2] - 0.2
    c, sn = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    want = np.column_stack([c * F[:, 0] + sn * F[:, 1], -sn * F[:, 0] + c * F[:, 1], tau])
    np.testing.assert_allclose(w[1:-1], want[1:-1], atol=2e-3)
    # a payload at rest under gravity alone: the cables carry its weight, straight up
    rest = s.required_wrench(np.zeros((5, 3)), 0.1)
    np.testing.assert_allclose(rest, np.tile([-1.0, 19.62 - 0.5, -0.2], (5, 1)))


def test_floor_friction_opposes_the_motion():
    s = load_scenario("tow3")
    m, mu = s.loads.mass, s.loads.friction
    poses = np.column_stack([np.linspace(0, 0.5, 11), np.zeros(11), np.full(11, 0.4)])
    w = s.required_wrench(poses, 0.1)  # a constant-speed slide along x, heading 0.4 rad
    F = mu * m * FLOOR_GRAVITY
    want = np.array([F * math.cos(0.4), -F * math.sin(0.4), 0.0])  # +x world, in {o}
    np.testing.assert_allclose(w, np.tile(want, (11, 1)), atol=1e-9)
    still = s.required_wrench(np.zeros((4, 3)), 0.1)
    np.testing.assert_array_equal(still, 0.0)  # at rest: no friction asked for


def test_some_poses_need_a_reconfiguration_to_be_feasible():
    """The built-ins' point: at mid-range some poses of a built-in path are infeasible,
    and another configuration within reach makes them feasible."""
    from cable_envs.trajectories import make_trajectory

    for name, traj in (("paper_vertical", "fast_eight"), ("tow3", "line")):
        s = load_scenario(name)
        poses = make_trajectory(traj, 100)
        w = s.required_wrench(poses, 0.1)
        at_mid = s.feasible(poses, s.q_mid[None], w)
        assert 0 < at_mid.mean() < 1, name
        bad = int(np.flatnonzero(~at_mid)[0])
        rng = np.random.default_rng(0)
        lo, hi = s.q_bounds
        Q = s.project(rng.uniform(lo, hi, (4000, s.dof)))
        assert s.feasible(np.tile(poses[bad], (len(Q), 1)), Q, w[bad]).any(), name


@pytest.mark.parametrize("edit,msg", [
    (("mass = 3.0", "mass = -1.0"), r"payload\.mass: must be >= 0"),
    (("tension = [1.0, 100.0]", "tension = [50.0, 10.0]"), r"tension: must be increasing"),
    (("tension = [1.0, 100.0]", "tension = [-1.0, 10.0]"), r"tension: must be \[f_min, f_max\]"),
    (("gravity = [0.0, -9.81]", "gravity = [0.0, -9.81]\nfriction = 0.2"),
     r"friction: is a floor's"),
    (("gravity = [0.0, -9.81]", "gravity = [0.0, -9.81]\nexternal_wrench = [1.0, 2.0]"),
     r"external_wrench: must be three finite numbers"),
])
def test_bad_loads_are_refused_naming_the_field(edit, msg):
    text = (BUILTIN_DIR / "paper_vertical.toml").read_text()
    assert edit[0] in text
    with pytest.raises(ScenarioError, match=msg):
        scenario_from_dict(tomllib.loads(text.replace(edit[0], edit[1], 1)), "pv.toml")


def test_a_robots_own_tension_limits_and_the_default():
    text = (BUILTIN_DIR / "paper_vertical.toml").read_text().replace(
        'attachment = { vertex = 2 }', 'attachment = { vertex = 2 }\ntension = [2.0, 50.0]')
    s = scenario_from_dict(tomllib.loads(text), "pv.toml")
    np.testing.assert_array_equal(s.tension_limits[0], [1.0, 2.0, 1.0, 1.0])
    np.testing.assert_array_equal(s.tension_limits[1], [100.0, 50.0, 100.0, 100.0])
    no_default = text.replace("tension = [1.0, 100.0]\n", "", 1)
    with pytest.raises(ScenarioError, match=r"robots\[0\]\.tension: is missing"):
        scenario_from_dict(tomllib.loads(no_default), "pv.toml")


def test_no_load_leaves_the_scenario_as_it_was():
    paper = load_scenario("paper")
    assert paper.loads == Loads()
    np.testing.assert_array_equal(paper.tension_limits[1], np.inf)
    with pytest.raises(ValueError, match="capacity margin needs finite tension limits"):
        paper.capacity_margin(np.zeros(3), paper.q_mid, np.zeros(3))
    # the fingerprint of a scenario without loads is the one it always had
    assert paper.fingerprint() == Scenario(paper.robots, paper.payload, paper.arena).fingerprint()
    assert loaded("paper").fingerprint() != paper.fingerprint()


def test_bad_wrench_input_is_refused_by_name():
    s = loaded("paper")
    with pytest.raises(ValueError, match=r"wrench must have shape \(2, 3\) or \(3,\)"):
        s.feasible(np.zeros((2, 3)), np.tile(s.q_mid, (2, 1)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"wrench row 1 is not finite"):
        s.feasible(np.zeros((2, 3)), np.tile(s.q_mid, (2, 1)), [[0, 0, 0], [np.nan, 0, 0]])
    with pytest.raises(ValueError, match="method must be 'closed_form' or 'lp'"):
        s.tensions(np.zeros(3), s.q_mid, np.zeros(3), method="pott")


# ------------------------------------------------------------------ the envs
@pytest.mark.parametrize("name", ["tow3", "paper_vertical"])
def test_the_envs_reward_is_the_models_margin_and_all_three_agree(name):
    import gymnasium as gym

    from cable_envs.multi import transport_v0

    s = load_scenario(name)
    single = gym.make("cable_envs/CableTransport-v0", scenario=name).unwrapped
    assert single.config.reward_weights == {"margin": 1.0}  # a loaded scenario's default
    vec = gym.make_vec("cable_envs/CableTransport-v0", num_envs=3,
                       vectorization_mode="vector_entry_point", scenario=name)
    par = transport_v0.parallel_env(scenario=name, obs_mode="global")
    o1, info = single.reset(seed=7)
    ov, _ = vec.reset(seed=[7, 8, 9])
    par.reset(seed=7)
    traj = single.trajectory
    want_w = s.required_wrench(traj, single.config.dt)
    scale = np.nanmax(np.where(np.isfinite(s.tension_limits[1]), s.tension_limits[1], np.nan))
    rng = np.random.default_rng(1)
    sl = par.agent_slices
    seen = set()
    for _ in range(40):
        a = rng.uniform(-1.3, 1.3, size=(3, s.dof)).astype(np.float32)
        o1, r1, *_, info = single.step(a[0])
        ov, rv, *_, vinfo = vec.step(a)
        _, rp, *_ = par.step({ag: a[0, sl[ag]] for ag in par.possible_agents})
        np.testing.assert_array_equal(o1, ov[0])
        assert r1 == rv[0] == rp[par.possible_agents[0]]
        pose, q = info["pose"], info["q"]
        np.testing.assert_allclose(info["required_wrench"], want_w[info["step"]])
        margin = s.capacity_margin(pose, q, info["required_wrench"])[0]
        assert info["margin"] == pytest.approx(margin, rel=1e-9, abs=1e-9)
        assert r1 == pytest.approx(np.clip(margin / scale, -1, 1), abs=1e-12)
        assert info["feasible"] == s.feasible(pose, q, info["required_wrench"])[0]
        if info["feasible"]:
            P = s.pulling_map(pose, q)
            np.testing.assert_allclose(P @ info["cable_tensions"], info["required_wrench"],
                                       atol=1e-7)
        else:
            np.testing.assert_array_equal(info["cable_tensions"], 0.0)  # never NaN
        np.testing.assert_array_equal(vinfo["margin"][0], info["margin"])
        seen.add(info["feasible"])
    assert seen == {True, False}  # both kinds of step were checked


def test_infeasible_terminate_ends_the_episode_and_penalty_does_not():
    import gymnasium as gym

    env = gym.make("cable_envs/CableTransport-v0", scenario="tow3", infeasible="terminate",
                   reward_weights={"feasible": 1.0})
    env.reset(seed=0)
    *_, r, term, trunc, info = env.step(np.zeros(6, np.float32))
    assert not info["feasible"] and term and not trunc and r == -1.0
    env = gym.make("cable_envs/CableTransport-v0", scenario="tow3",
                   reward_weights={"feasible": 1.0})
    env.reset(seed=0)
    *_, r, term, _, info = env.step(np.zeros(6, np.float32))
    assert not info["feasible"] and not term and r == -1.0
    with pytest.raises(ValueError, match=r"CableTransport: infeasible must be one of "
                                         r"\('penalty', 'terminate'\)"):
        gym.make("cable_envs/CableTransport-v0", scenario="tow3", infeasible="drop")


def test_the_wrench_ahead_part_observes_the_paths_next_wrenches():
    import gymnasium as gym

    from cable_envs.envs.observations import OBS_PARTS

    env = gym.make("cable_envs/CableTransport-v0", scenario="paper_vertical", horizon=3,
                   obs_include=[*OBS_PARTS, "wrench_ahead"]).unwrapped
    obs, _ = env.reset(seed=2)
    s = env.scenario
    w = s.required_wrench(env.trajectory, env.config.dt)
    names = env.observation_names
    i = names.index("wrench1_fx")
    assert names[i:i + 9] == [f"wrench{h}_{e}" for h in (1, 2, 3) for e in ("fx", "fy", "tau")]
    scale = np.array([1.0, 1.0, s.inverse_length_scale]) / 100.0
    np.testing.assert_allclose(obs[i:i + 9], (w[1:4] * scale).ravel(), rtol=1e-6, atol=1e-7)
    from cable_envs.multi import transport_v0

    par = transport_v0.parallel_env(scenario="paper_vertical", horizon=3,
                                    obs_include=[*OBS_PARTS, "wrench_ahead"])
    o, _ = par.reset(seed=2)
    assert all("wrench3_tau" in par.observation_names[a] for a in par.possible_agents)


def test_the_paper_keeps_its_reward_and_needs_no_loads():
    import gymnasium as gym

    env = gym.make("cable_envs/GantryTransport-v0").unwrapped
    assert env.config.reward_weights == {"tf": 1.0} and not env.core.loaded
    env.reset(seed=0)
    info = env.step(np.zeros(4, np.float32))[-1]
    assert "margin" not in info


# ----------------------------------------------------------- planners on loads
def test_the_planners_and_the_ceiling_plan_for_the_load():
    """On the margin objective every planner keeps the vertical payload feasible where the
    carriages at mid-stroke do not, the DP is the best of them and the ceiling bounds it."""
    from agents import make_planner, make_task, rollout
    from agents.ceiling import velocity_free_ceiling

    task = make_task("fast_eight", T=30, scenario="paper_vertical", objective="margin")
    static = task.path_score(np.tile(task.q_start, (task.T, 1)))
    feasible_static = task.scenario.feasible(task.trajectory, task.q_start[None], task.wrench)
    assert feasible_static[1:].mean() < 0.9
    means = {}
    for m in ("best_static", "greedy", "cascaded", "receding", "dp"):
        r = rollout(make_planner(m, **({"points": 15} if m in ("dp", "greedy") else {})), task)
        assert r.metrics.velocity_violations == 0
        score = task.path_score(r.plan.q)
        np.testing.assert_allclose(score, np.clip(task.scenario.capacity_margin(
            task.trajectory, r.plan.q, task.wrench) / 100.0, -1, 1))
        means[m] = score[1:].mean()
        assert means[m] > static[1:].mean()
    feas = task.scenario.feasible(task.trajectory, make_planner("cascaded").plan(task).q, task.wrench)
    assert feas[1:].all()
    assert means["dp"] >= max(means.values()) - 1e-9
    assert velocity_free_ceiling(task).tf[1:].mean() >= means["dp"] - 1e-9


@pytest.mark.parametrize("name", ["paper_vertical_ppo_bc", "paper_vertical_ma_shared_bc"])
def test_the_shipped_paper_vertical_policies_hold_the_load_where_mid_stroke_does_not(name):
    """The shipped loaded-team policies: trained on this scenario, every carriage within
    its stroke and speed, the margin the model's, feasibility as an LP decides it, the
    payload held on >= 95% of the poses (55% at mid-stroke), a larger mean margin than
    cascaded's."""
    from agents import make_planner, make_task

    s = load_scenario("paper_vertical")
    task = make_task("fast_eight", T=30, scenario="paper_vertical", objective="margin")
    q = shipped_rollout(name, task, s).plan.q
    margin = s.capacity_margin(task.trajectory, q, task.wrench)
    np.testing.assert_allclose(task.path_score(q), np.clip(margin / 100.0, -1, 1))
    fmin, fmax = s.tension_limits
    P = s.pulling_map(task.trajectory, q)
    by_lp = np.array([lp_feasible(P[t], task.wrench[t], fmin, fmax)
                      for t in range(task.T)])
    np.testing.assert_array_equal(s.feasible(task.trajectory, q, task.wrench), by_lp)
    at_mid = s.feasible(task.trajectory, task.q_start[None], task.wrench)
    assert by_lp[1:].mean() >= 0.95 > at_mid[1:].mean()
    # more to spare on the mean than the paper's one-step method (which holds every pose
    # here; the centralised policy misses one by 0.2 N: docs/loads.md)
    cascaded = make_planner("cascaded").plan(task).q
    assert task.path_score(q)[1:].mean() > task.path_score(cascaded)[1:].mean() + 0.03


def test_the_margin_objective_needs_limits():
    from agents import make_task

    with pytest.raises(ValueError, match="objective 'margin' needs finite tension limits"):
        make_task("line", scenario="paper", objective="margin")
    with pytest.raises(ValueError, match=r"objective must be one of \('tf', 'margin'\)"):
        make_task("line", scenario="paper_vertical", objective="wrench")


def test_the_loads_figure_is_drawn_for_a_loaded_scenario_and_refused_without_limits(tmp_path):
    import csv

    from cable_cli.main import main

    assert main(["figures", "--scenario", "paper_vertical", "--only", "loads", "--out",
                 str(tmp_path)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "fig_loads_paper_vertical.csv")))
    assert (tmp_path / "fig_loads_paper_vertical.png").stat().st_size > 10_000
    mid = np.mean([r["feasible_mid"] == "True" for r in rows])
    planned = np.mean([r["feasible_planned"] == "True" for r in rows])
    assert mid < planned == 1.0
    assert main(["figures", "--scenario", "paper", "--only", "loads", "--out", str(tmp_path)]) == 2


def test_the_plan_command_plans_for_the_load(capsys, tmp_path):
    from cable_cli.main import main

    assert main(["plan", "--scenario", "tow3", "--trajectory", "line", "--T", "20", "--method",
                 "static", "cascaded", "--objective", "margin", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    share = {m: int(out.split(f"  {m}: feasible ")[1].split("%")[0]) for m in ("static", "cascaded")}
    assert share["cascaded"] > share["static"]
    header = (tmp_path / "positions.csv").read_text().splitlines()[0]
    assert header == "method,step,x_A,y_A,x_B,y_B,x_C,y_C,tf"  # q's names, any team
    assert main(["plan", "--scenario", "paper", "--objective", "margin"]) == 2  # no limits


def test_the_benchmark_reports_feasibility_and_margin_on_a_loaded_scenario(tmp_path):
    """On ``paper_vertical`` the benchmark plans on the margin by default; its CSV's feasible
    share equals an LP's verdict on the plan it ran, its mean margin the model's, and the
    ratios are of the margin (the DP's and the ceiling's)."""
    import csv

    from agents import make_planner, rollout
    from cable_envs.trajectories import make_trajectory
    from training.evaluation.benchmark import make_cases, run_benchmark

    np.save(tmp_path / "short.npy", make_trajectory("line", 8))
    spec = str(tmp_path / "short.npy")
    md = run_benchmark(tmp_path / "res", [spec], seeds=1, methods=["static", "cascaded"],
                       policies={}, scenario="paper_vertical", dp_points=9, log=lambda *a: None)
    rows = {r["method"]: r for r in csv.DictReader(open(tmp_path / "res" / "benchmark.csv"))}
    assert set(rows) == {"static", "cascaded", "dp", "trajopt", "ceiling"}
    text = md.read_text()
    assert "| method | mean margin (± 95% CI) | feasible poses |" in text
    s = load_scenario("paper_vertical")
    task = make_cases([spec], 1, s, "margin")[0].task
    plan = rollout(make_planner("cascaded"), task).plan.q
    fmin, fmax = s.tension_limits
    P = s.pulling_map(task.trajectory, plan)
    lp = [lp_feasible(P[t], task.wrench[t], fmin, fmax) for t in range(1, task.T)]
    assert float(rows["cascaded"]["feasible_fraction"]) == pytest.approx(np.mean(lp))
    mg = s.capacity_margin(task.trajectory, plan, task.wrench)[1:] / task.force_scale
    assert float(rows["cascaded"]["mean_margin"]) == pytest.approx(np.clip(mg, -1, 1).mean())
    best, ceil = float(rows["trajopt"]["mean_margin"]), float(rows["ceiling"]["mean_margin"])
    for m in ("static", "cascaded", "dp", "trajopt"):
        r = rows[m]
        assert float(r["mean_margin"]) <= min(ceil, best) + 1e-9
        assert float(r["best_fraction"]) == pytest.approx(float(r["mean_margin"]) / best)
        assert float(r["ceiling_fraction"]) == pytest.approx(float(r["mean_margin"]) / ceil)
    with pytest.raises(ValueError, match="objective must be one of"):
        run_benchmark(tmp_path / "bad", [spec], seeds=1, methods=["static"], policies={},
                      scenario="paper_vertical", objective="mass")


def test_validation_scores_a_loaded_scenario_by_its_margin():
    """Runs pick their best policy by ``evaluate``'s ``score``: on ``tow3`` (TF -1
    everywhere) the mean clipped margin of the plan, its feasible share by an LP; on
    ``paper`` the mean TF itself."""
    from agents import make_planner, rollout
    from training.protocol.eval_sets import evaluate, make_eval_tasks

    tasks = make_eval_tasks(["validation:0", "line"], {"scenario": "tow3", "trajectory_length": 12})
    assert {t.objective for t in tasks} == {"margin"}
    res = evaluate(make_planner("cascaded"), tasks)
    assert res["mean_tf"] == -1.0
    s = load_scenario("tow3")
    fmin, fmax = s.tension_limits
    scores, lp = [], []
    for t in tasks:
        q = t.admissible(rollout(make_planner("cascaded"), t).plan.q)
        mg = s.capacity_margin(t.trajectory, q, t.wrench)[1:] / t.force_scale
        scores.append(np.clip(mg, -1, 1).mean())
        P = s.pulling_map(t.trajectory, q)
        lp.append(np.mean([lp_feasible(P[k], t.wrench[k], fmin, fmax) for k in range(1, t.T)]))
    assert res["score"] == pytest.approx(np.mean(scores))
    assert res["feasible_fraction"] == pytest.approx(np.mean(lp))
    paper = evaluate(make_planner("static"), make_eval_tasks(["line"], {"trajectory_length": 12}))
    assert paper["score"] == paper["mean_tf"] and "feasible_fraction" not in paper


def test_the_benchmarks_random_starts_lie_in_polygon_regions(tmp_path):
    """tow3's top base drives in a polygon: a start drawn in its bounding box is projected
    into it (it was refused as outside its region)."""
    from cable_envs.trajectories import make_trajectory
    from training.evaluation.benchmark import make_cases

    s = load_scenario("tow3")
    np.save(tmp_path / "short.npy", make_trajectory("line", 6))
    cases = make_cases([str(tmp_path / "short.npy")], 4, s, "margin")
    for c in cases[1:]:
        q = c.task.q_start
        np.testing.assert_allclose(s.project(q), q)  # admissible as it is
    assert len({tuple(c.task.q_start) for c in cases}) == 4
