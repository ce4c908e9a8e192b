"""Spatial payloads (SE(3)): the pulling map, the robots' Jacobians, closure and the exact
TF, each against an independent computation; the scenario files and their errors; loads in
space."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from cable_envs.model import load_scenario, scenario_from_dict
from cable_envs.model.fields import ScenarioError
from cable_envs.model.robots import Arm3D, FixedWinch3D, Gantry3D, Mast
from cable_envs.model.rotations import rotvecs_from_quaternions
from cable_envs.model.screws import coadjoint, skew3, spatial_twist
from cable_envs.model.spatial_payload import SpatialPayload
from cable_envs.model.spatial_scenario import SpatialScenario

SPATIAL = ["ipanema8", "gantry8", "masts8", "suspended8"]


def random_configs(sc, n, rng, spread=0.15):
    """Poses in the arena (rotations of ``spread`` rad) and configurations in the bounds."""
    a = np.asarray(sc.arena)
    poses = np.column_stack([rng.uniform(a[0], a[1], n), rng.uniform(a[2], a[3], n),
                             rng.uniform(a[4], a[5], n), rng.normal(0.0, spread, (n, 3))])
    lo, hi = sc.q_bounds
    return poses, rng.uniform(lo, hi, (n, sc.dof))


def lp_tension_factors(P: np.ndarray) -> np.ndarray:
    """max t s.t. P f = 0, t <= f <= 1 for a batch of maps ``(B, n, m)``, as one block-
    diagonal HiGHS LP (the blocks are independent, so the sum's optimum is each block's)."""
    B, n, m = P.shape
    nv = m + 1
    c = np.zeros(B * nv)
    c[m::nv] = -1.0
    eq = sparse.block_diag([np.hstack([p / np.abs(p).max(axis=1, keepdims=True),
                                       np.zeros((n, 1))]) for p in P], format="csr")
    one = np.hstack([-np.eye(m), np.ones((m, 1))])  # t - f_j <= 0
    ub = sparse.block_diag([one] * B, format="csr")
    bounds = ([(0.0, 1.0)] * m + [(None, None)]) * B
    res = linprog(c, A_ub=ub, b_ub=np.zeros(B * m), A_eq=eq, b_eq=np.zeros(B * n),
                  bounds=bounds, method="highs")
    assert res.status == 0
    return res.x[m::nv]


@pytest.mark.parametrize("name", SPATIAL)
def test_the_exact_tf_equals_an_lp_on_ten_thousand_configurations(name):
    sc = load_scenario(name)
    assert (sc.pose_dim, sc.wrench_dim) == (6, 6)
    rng = np.random.default_rng(1)
    poses, q = random_configs(sc, 10_000, rng)
    tf, status, f = sc.closure(poses, q)
    P = sc.pulling_map(poses, q)
    assert P.shape == (10_000, 6, sc.num_cables)
    ref = np.concatenate([lp_tension_factors(P[i:i + 2500]) for i in range(0, 10_000, 2500)])
    closed = ref > 1e-7
    np.testing.assert_array_equal(tf > 0, closed)
    np.testing.assert_allclose(tf[closed], ref[closed], atol=1e-7)
    assert np.all(tf[~closed] == -1.0)
    if name == "suspended8":
        assert not closed.any()  # every cable from above: no closure without gravity
        return
    assert closed.mean() > 0.1
    # the tensions attain it: P f = 0, max f = 1, min f = TF
    res = np.einsum("bnm,bm->bn", P[closed], f[closed])
    assert np.abs(res).max() < 1e-8 * np.abs(P).max()
    np.testing.assert_allclose(f[closed].max(axis=1), 1.0)
    np.testing.assert_allclose(f[closed].min(axis=1), tf[closed], atol=1e-12)


@pytest.mark.parametrize("m", [7, 9])
def test_seven_and_nine_cables_by_the_closed_form_and_the_simplex(m):
    base = load_scenario("ipanema8")
    robots = list(base.robots[:m]) if m < 8 else [*base.robots, FixedWinch3D("W8", (0.0, 3.0, 4.0))]
    pts = base.payload.points[:m] if m < 8 else np.vstack([base.payload.points,
                                                            [[0.0, 0.2, 0.15]]])
    sc = SpatialScenario(robots, SpatialPayload(base.payload.size, (0, 0, 0), pts), base.arena)
    poses, q = random_configs(sc, 3000, np.random.default_rng(2))
    tf = sc.tension_factor(poses, q)
    ref = lp_tension_factors(sc.pulling_map(poses, q))
    closed = ref > 1e-7
    assert 0.02 < closed.mean()
    np.testing.assert_array_equal(tf > 0, closed)
    np.testing.assert_allclose(tf[closed], ref[closed], atol=1e-7)
    # the simplex route agrees with the null-space route
    np.testing.assert_allclose(sc.tension_factor(poses, q, method="simplex"), tf, atol=1e-7)
    # the paper's LP (15): equal to the exact TF for m = n + 1, a lower bound above
    paper = sc.tension_factor(poses[:300], q[:300], method="paper")
    if m == 7:
        np.testing.assert_allclose(paper, tf[:300], atol=1e-7)
    else:
        assert np.all(paper <= tf[:300] + 1e-9) and np.any(paper < tf[:300] - 1e-3)


@pytest.mark.parametrize("name", ["ipanema8", "gantry8", "masts8"])
def test_the_pulling_map_is_the_wrench_of_the_cables_from_forward_kinematics(name):
    """Column j is the wrench about the COM of a unit pull along the cable, whose direction
    comes from each robot's inverse and forward kinematics (not from the map's code)."""
    sc = load_scenario(name)
    poses, q = random_configs(sc, 20, np.random.default_rng(3))
    for pose, qq in zip(poses, q):
        P = sc.pulling_map(pose, qq)
        R = Rotation.from_rotvec(pose[3:]).as_matrix()
        for j, (robot, sl) in enumerate(zip(sc.robots, sc.robot_slices)):
            point = pose[:3] + R @ (sc.payload.points[j] - sc.payload.com)
            joints = robot.inverse_kinematics(qq[sl], point)
            np.testing.assert_allclose(robot.cable_end(joints), point, atol=1e-12)
            pull = -robot.cable_end_frame(joints)[:3, 0]  # the cable pulls toward the winch
            np.testing.assert_allclose(P[:3, j], pull, atol=1e-12)
            np.testing.assert_allclose(P[3:, j], np.cross(point - pose[:3], pull), atol=1e-12)


def test_the_pulling_map_is_dual_to_the_cable_lengths_rates():
    """Kinematic duality: moving the payload with twist (v, w) (world, about the COM)
    shortens cable j at the rate (P^T (v, w))_j, by finite differences of the lengths."""
    sc = load_scenario("masts8")
    rng = np.random.default_rng(4)
    poses, q = random_configs(sc, 5, rng)
    h = 1e-6
    for pose, qq in zip(poses, q):
        v, w = rng.normal(size=3), rng.normal(size=3)

        def lengths(t, pose=pose, qq=qq, v=v, w=w):
            R = Rotation.from_rotvec(w * t) * Rotation.from_rotvec(pose[3:])
            p = np.r_[pose[:3] + v * t, R.as_rotvec()]
            return sc.evaluate(p, qq).cable_lengths

        rate = (lengths(h) - lengths(-h)) / (2 * h)
        np.testing.assert_allclose(-rate, sc.pulling_map(pose, qq).T @ np.r_[v, w], atol=1e-6)


@pytest.mark.parametrize("robot", [
    Gantry3D("g", (0.0, -3.0, 4.0), (8.0, 1.0, 3.0)),
    Mast("m", (1.0, 2.0), (-1.0, 1.0), None, None, 3.5),
    FixedWinch3D("w", (4.0, 3.0, 0.0)),
    Arm3D("a", 1.0, -2.0, 0.8, -1.0, 2.5, None, 3.0),
])
def test_each_spatial_jacobian_against_finite_differences(robot):
    """J^s qdot = (g_dot g^-1)^vee of the cable-end frame from forward kinematics."""
    rng = np.random.default_rng(5)
    lo, hi = robot.base_bounds()
    h = 1e-6
    for _ in range(10):
        q = np.r_[rng.uniform(lo, hi), rng.uniform(-np.pi, np.pi), rng.uniform(-1.2, 1.2),
                  rng.uniform(0.5, 5.0)]
        J = robot.spatial_jacobian(q)
        assert J.shape == (6, len(q))
        for k in range(len(q)):
            dq = np.zeros(len(q))
            dq[k] = h
            g = robot.cable_end_frame(q)
            g_dot = (robot.cable_end_frame(q + dq) - robot.cable_end_frame(q - dq)) / (2 * h)
            np.testing.assert_allclose(J[:, k], spatial_twist(g, g_dot), atol=1e-6)


def test_the_coadjoint_convention():
    """The code's co-adjoint is [[R, 0], [p^ R, R]] (p^ the skew matrix of p): a force f at
    the point p of a frame rotated by R is the wrench (R f, p x R f). The paper prints
    [[R, 0], [p^T R, R]], whose p^T = -p^ flips the moment."""
    rng = np.random.default_rng(6)
    R = Rotation.random(random_state=7).as_matrix()
    p = rng.normal(size=3)
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    f = rng.normal(size=3)
    np.testing.assert_allclose(coadjoint(g) @ np.r_[f, 0, 0, 0], np.r_[R @ f, np.cross(p, R @ f)])
    np.testing.assert_allclose(coadjoint(g)[3:, :3], skew3(p) @ R)


def test_loads_in_space_suspended8_holds_its_weight_only():
    sc = load_scenario("suspended8")
    rng = np.random.default_rng(8)
    poses, q = random_configs(sc, 200, rng, spread=0.05)
    still = np.repeat(poses[:1], 5, axis=0)
    w = sc.required_wrench(still, 0.1)
    np.testing.assert_allclose(w, np.tile([0, 0, 60 * 9.81, 0, 0, 0], (5, 1)), atol=1e-9)
    weight = w[0]
    feas = sc.feasible(poses, q, weight)
    assert feas.mean() > 0.9
    assert not sc.feasible(poses[:20], q[:20], -weight).any()  # it cannot pull down
    f = sc.tensions(poses[feas][:20], q[feas][:20], weight)
    P = sc.pulling_map(poses[feas][:20], q[feas][:20])
    np.testing.assert_allclose(np.einsum("bnm,bm->bn", P, f), np.tile(weight, (20, 1)),
                               atol=1e-6)
    assert np.all(f >= 10.0 - 1e-6) and np.all(f <= 2000.0 + 1e-6)
    margin = sc.capacity_margin(poses[:40], q[:40], weight)
    np.testing.assert_array_equal(margin > 1e-6, feas[:40] & (margin > 1e-6))
    assert np.all(margin[~feas[:40]] <= 1e-6)
    scale = np.r_[np.ones(3), np.full(3, sc.inverse_length_scale)]  # moments over l_c
    fmin, fmax = sc.tension_limits
    for i in range(10):  # the compiled cofactor facets against SVD normals
        P = sc.pulling_map(poses[i], q[i]) * scale[:, None]
        assert margin[i] == pytest.approx(_svd_margin(P, weight * scale, fmin, fmax), abs=1e-6)


def test_the_required_wrench_in_space_by_hand():
    """A lifted box accelerating up and spinning up about z: m (a - g) and I alpha."""
    sc = load_scenario("suspended8")
    dt, a, alpha = 0.1, 0.5, 0.3
    t = np.arange(6) * dt
    poses = np.zeros((6, 6))
    poses[:, 2] = 1.0 + 0.5 * a * t ** 2
    poses[:, 5] = 0.5 * alpha * t ** 2
    w = sc.required_wrench(poses, dt)
    np.testing.assert_allclose(w[:, 2], 60.0 * (a + 9.81), rtol=1e-9)
    np.testing.assert_allclose(w[:, 5], 2.0 * alpha, rtol=1e-6)
    np.testing.assert_allclose(w[:, [0, 1, 3, 4]], 0.0, atol=1e-9)


SPATIAL_FILE = """
space = "spatial"
[payload]
size = [0.6, 0.4, 0.3]
[[robots]]
kind = "fixed3d"
position = [1.0, 1.0, 1.0]
attachment = { corner = 7 }
"""


def _file(text):
    import tomllib

    return scenario_from_dict(tomllib.loads(text), "team.toml")


def test_bad_spatial_input_is_named():
    sc = load_scenario("ipanema8")
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\).*spatial"):
        sc.tension_factor(np.zeros((4, 3)), np.zeros((4, 0)))
    with pytest.raises(ValueError, match="not finite|NaN"):
        sc.tension_factor(np.full((2, 6), np.nan), np.zeros((2, 0)))
    with pytest.raises(ValueError, match=r"quaternions\[1\] has norm 2"):
        rotvecs_from_quaternions([[0, 0, 0, 1], [0, 0, 0, 2.0]])
    with pytest.raises(ValueError, match=r"quaternions\[0\] is not finite"):
        rotvecs_from_quaternions([[0, 0, np.nan, 1]])
    np.testing.assert_allclose(rotvecs_from_quaternions([[0, 0, np.sin(0.25), np.cos(0.25)]]),
                               [[0, 0, 0.5]])
    with pytest.raises(ScenarioError, match=r"team.toml: robots\[0\].kind: 'gantry' is a "
                       "planar kind, and this scenario is spatial"):
        _file(SPATIAL_FILE.replace('kind = "fixed3d"', 'kind = "gantry"'))
    with pytest.raises(ScenarioError, match=r"team.toml: robots\[0\].kind: 'fixed3d' is a "
                       "spatial kind, and this scenario is planar"):
        _file(SPATIAL_FILE.replace('space = "spatial"\n', "").replace(
            "size = [0.6, 0.4, 0.3]", "outline = [[0, 0], [1, 0], [0, 1]]\ncom = [0.3, 0.3]"))
    with pytest.raises(ScenarioError, match=r"robots\[0\].kind: gantry 'A': the rail has zero "
                       "length"):
        _file(SPATIAL_FILE.replace('kind = "fixed3d"\nposition = [1.0, 1.0, 1.0]',
                                   'kind = "gantry3d"\nstart = [1, 2, 3]\nend = [1, 2, 3]'))
    with pytest.raises(ScenarioError, match=r"robots\[0\].position: must be three finite"):
        _file(SPATIAL_FILE.replace("[1.0, 1.0, 1.0]", "[1.0, 1.0]"))
    with pytest.raises(ScenarioError, match=r"robots\[0\].attachment.corner: must be an integer "
                       "in 0..7"):
        _file(SPATIAL_FILE.replace("corner = 7", "corner = 8"))
    with pytest.raises(ScenarioError, match=r"payload.outline: is a planar payload's"):
        _file(SPATIAL_FILE.replace("size = [0.6, 0.4, 0.3]", "outline = [[0, 0], [1, 0]]"))
    with pytest.raises(ScenarioError, match=r"space: must be \"planar\" or \"spatial\""):
        _file(SPATIAL_FILE.replace('"spatial"', '"3d"'))
    with pytest.raises(ScenarioError, match=r"gravity: must be 3 finite numbers"):
        _file('gravity = [0, -9.81]\n' + SPATIAL_FILE)
    with pytest.raises(ValueError, match="wrench must have shape"):
        load_scenario("suspended8").feasible(np.zeros(6) + [0, 0, 2, 0, 0, 0], [], [0, 0, 1])


# ----------------------------------------------------------------- trajectories
def test_spatial_paths_stay_in_the_arena_within_their_pace_and_repeat_by_seed():
    from cable_envs.spatial_trajectories import (
        SPATIAL_NAMED,
        draw_hard_spatial,
        random_smooth_spatial,
    )
    from cable_envs.trajectories import make_trajectory, validate_trajectory
    from training.protocol.spatial_family import spatial_family_path

    arena = load_scenario("masts8").arena
    for name in SPATIAL_NAMED:
        validate_trajectory(make_trajectory(name), arena)
    for seed in range(300):  # the hard stream and the families stay inside too
        validate_trajectory(draw_hard_spatial(np.random.default_rng(seed)), arena)
        validate_trajectory(spatial_family_path(seed, 7_000_000, arena), arena)
    for seed in range(20):
        p = random_smooth_spatial(seed, 80, 0.1, arena, max_speed=0.5, max_turn_rate=0.4)
        assert p.shape == (80, 6)
        validate_trajectory(p, arena)
        speed = np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1) / 0.1
        assert speed.max() <= 0.5 * 1.02  # by construction (finite differences, 2% slack)
        assert np.abs(np.diff(p[:, 3:], axis=0)).max() / 0.1 <= 0.4 * 1.02
        assert np.abs(p[:, 3:5]).max() <= 0.2 + 1e-12
        np.testing.assert_array_equal(p, random_smooth_spatial(seed, 80, 0.1, arena, 0.5, 0.4))


def test_a_path_of_the_wrong_width_or_a_bad_quaternion_is_named(tmp_path):
    from cable_envs.trajectories import load_trajectory, validate_trajectory

    arena = load_scenario("masts8").arena
    with pytest.raises(ValueError, match=r"shape \(T >= 2, 6\).*spatial.*got \(5, 3\)"):
        validate_trajectory(np.zeros((5, 3)), arena)
    with pytest.raises(ValueError, match=r"\(T >= 2, 3\).*got \(5, 6\) \(a spatial path for a "
                       "planar scenario\\?\\)"):
        validate_trajectory(np.zeros((5, 6)), load_scenario("paper").arena)
    quat = np.column_stack([np.zeros((4, 2)), np.full(4, 2.0), np.tile([0, 0, 0, 1.0], (4, 1))])
    np.testing.assert_allclose(validate_trajectory(quat, arena)[:, 3:], 0.0)
    quat[2, 3:] = [0, 0, 0.5, 0.5]
    path = tmp_path / "q.csv"
    np.savetxt(path, quat, delimiter=",")
    with pytest.raises(ValueError, match=r"q.csv: the quaternion of pose\[2\] has norm 0.707107, "
                       "not 1: not a rotation"):
        load_trajectory(path, arena)
    quat[2, 3:] = [0, 0, np.nan, 1]
    with pytest.raises(ValueError, match=r"quaternion of pose\[2\] is not finite"):
        validate_trajectory(quat, arena)
    with pytest.raises(ValueError, match=r"leaves the arena x in \[-2.5, 2.5\], y in \[-1.8, "
                       r"1.8\], z in \[0.8, 3.2\] at pose 0"):
        validate_trajectory(np.zeros((3, 6)), arena)


# ------------------------------------------------------------------------ envs
def test_the_envs_refuse_a_team_with_nothing_to_decide():
    from cable_envs.envs import CableTransportEnv

    with pytest.raises(ValueError, match="'ipanema8' has no robot that moves"):
        CableTransportEnv(scenario="ipanema8")


def test_the_spatial_env_reports_its_observation_by_name_and_renders_two_views():
    from cable_envs.envs import CableTransportEnv

    env = CableTransportEnv(scenario="gantry8", render_mode="rgb_array", horizon=2)
    obs, info = env.reset(seed=3)
    names = env.core.observation_names()
    assert len(names) == obs.shape[0] == 6 + 12 + 8 + 32 + 1
    assert names[:6] == ["x", "y", "z", "rx", "ry", "rz"]
    assert names[6:8] == ["path1_dx", "path1_dy"] and "cable_uz_G3" in names
    np.testing.assert_allclose(obs[:6], env.trajectory[0], atol=1e-6)
    # the cable directions are unit vectors from the winch to the payload
    e = env.core.scenario.evaluate(info["pose"], info["q"])
    d = (e.attachments_world - e.winches) / e.cable_lengths[:, None]
    np.testing.assert_allclose(env.core.directions[0], d, atol=1e-12)
    np.testing.assert_allclose(info["cable_lengths"], e.cable_lengths, atol=1e-12)
    frame = env.render()
    assert frame.shape == (480, 960, 3)
    left, right = frame[:, :480], frame[:, 480:]
    assert left.std() > 5 and right.std() > 5 and not np.array_equal(left, right)


def _loaded_gantry8(tmp_path):
    import tomllib

    from cable_envs.model.scenario_file import BUILTIN_DIR

    data = tomllib.loads((BUILTIN_DIR / "gantry8.toml").read_text())
    data.update(name="gantry8_loaded", gravity=[0.0, 0.0, -9.81], tension=[5.0, 900.0])
    data["payload"].update(mass=20.0, inertia=0.5)
    return scenario_from_dict(data, "gantry8_loaded.toml")


def _svd_margin(P, w, fmin, fmax):
    """The zonotope margin by SVD normals (the env's kernel uses cofactors)."""
    from itertools import combinations

    best = np.inf
    for cols in combinations(range(P.shape[1]), P.shape[0] - 1):
        _, s, vt = np.linalg.svd(P[:, cols].T)
        if s[-1] < 1e-10 * s[0]:
            continue
        c = vt[-1]
        proj = c @ P
        lo = np.minimum(proj * fmin, proj * fmax).sum()
        hi = np.maximum(proj * fmin, proj * fmax).sum()
        best = min(best, c @ w - lo, hi - c @ w)
    return best


def test_loads_in_the_spatial_env_agree_with_an_lp_and_a_second_margin(tmp_path):
    from cable_envs.envs import CableTransportEnv

    sc = _loaded_gantry8(tmp_path)
    env = CableTransportEnv(scenario=sc, trajectory="helix", trajectory_length=30)
    obs, info = env.reset(seed=0)
    rng = np.random.default_rng(9)
    fmin, fmax = sc.tension_limits
    lc = 1.0 / sc.inverse_length_scale
    seen = set()
    for t in range(25):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 8).astype(np.float32))
        k = env.core.k[0]
        w = env.core.wrench[0, k]
        np.testing.assert_allclose(w, sc.required_wrench(env.trajectory, 0.1)[k])
        lp = sc.feasible(info["pose"], info["q"], w)[0]
        assert info["feasible"] == lp, t
        P = sc.pulling_map(info["pose"], info["q"])
        scale = np.r_[np.ones(3), np.full(3, 1 / lc)]
        ref = _svd_margin(P * scale[:, None], w * scale, fmin, fmax)
        assert info["margin"] == pytest.approx(ref, abs=1e-6 * fmax.max())
        f = info["cable_tensions"]
        if f.any():  # the closed form's tensions hold the load within the limits
            np.testing.assert_allclose(P @ f, w, atol=1e-6 * fmax.max())
            assert np.all(f >= fmin - 1e-6) and np.all(f <= fmax + 1e-6)
        seen.add(bool(lp))
    assert seen == {True, False}  # both answers met


# -------------------------------------------------------------------- planners
@pytest.fixture(scope="module")
def masts_task():
    from agents import make_task

    return make_task("fast_helix", "masts8", T=12)


@pytest.mark.parametrize("name", ["static", "best_static", "greedy", "cascaded", "receding"])
def test_every_planner_runs_on_sixteen_variables_within_the_limits(name, masts_task):
    from agents import make_planner, rollout
    from agents.ceiling import velocity_free_ceiling

    res = rollout(make_planner(name), masts_task)
    q = res.plan.q
    assert q.shape == (12, 16)
    lo, hi = masts_task.bounds
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    step = np.diff(q, axis=0).reshape(11, 8, 2)  # each mast's (x, y) move
    assert np.linalg.norm(step, axis=2).max() <= 0.5 * 0.1 + 1e-9  # its planar speed
    tf = masts_task.scenario.tension_factor(masts_task.trajectory, q)
    np.testing.assert_allclose(res.metrics.mean_tf, tf[1:].mean(), atol=1e-12)
    ceiling = velocity_free_ceiling(masts_task)
    assert np.all(tf[1:] <= ceiling.tf[1:] + 1e-9)  # the ceiling bounds every method


def test_the_benchmark_on_a_spatial_team(tmp_path):
    import csv

    from agents import make_task
    from training.evaluation.benchmark import run_benchmark

    path = tmp_path / "short.npy"
    np.save(path, make_task("helix", "gantry8", T=10).trajectory)
    notes = []
    md = run_benchmark(tmp_path / "out", [str(path)], 1, ["static", "greedy", "cascaded", "dp"],
                       {}, "gantry8", log=notes.append)
    rows = list(csv.DictReader(open(md.parent / "benchmark.csv")))
    by = {r["method"]: float(r["mean_tf"]) for r in rows}
    assert set(by) == {"static", "greedy", "cascaded", "trajopt", "ceiling"}  # no DP: 8 rails
    assert max(by["static"], by["greedy"], by["cascaded"]) <= by["trajopt"] + 1e-12
    assert any("no DP on 'gantry8'" in n for n in notes)
    assert all(by["ceiling"] >= v - 1e-9 for v in by.values())
    assert "Scenario `gantry8`" in md.read_text()


def test_a_plan_becomes_a_gif_written_whole(tmp_path):
    from PIL import Image

    from agents import make_planner, make_task, rollout
    from agents.animation import save_gif

    task = make_task("turn", "gantry8", T=6)
    q = rollout(make_planner("static"), task).plan.q
    out = save_gif(task, q, tmp_path / "a" / "plan.gif", stride=2, size_px=120)
    with Image.open(out) as im:
        assert im.n_frames == 3 and im.size == (240, 120)
    assert sorted(p.name for p in out.parent.iterdir()) == ["plan.gif"]  # no temporary left
    with pytest.raises(ValueError, match=r"q must have shape \(6, 8\)"):
        save_gif(task, q[:3], tmp_path / "b.gif")


def test_arms_in_space_turn_their_winch_and_keep_the_exact_tf():
    """Four slewing arms in place of ipanema8's high winches: the compiled turning term
    against the robots' own winch positions, TF against the LP, and a step in the env."""
    from cable_envs.envs import CableTransportEnv

    base = load_scenario("ipanema8")
    robots = [Arm3D(f"J{i}", *r.position[:2], 0.8, -np.pi, np.pi, None, r.position[2])
              if r.position[2] > 2 else r for i, r in enumerate(base.robots)]
    sc = SpatialScenario(robots, base.payload, base.arena, "arms8")
    assert sc.dof == 4
    poses, q = random_configs(sc, 2000, np.random.default_rng(10))
    w = sc.winch_positions(q[0])
    np.testing.assert_allclose(w, [r.winch(q[0][sl]) for r, sl in zip(sc.robots, sc.robot_slices)])
    tf = sc.tension_factor(poses, q)
    ref = lp_tension_factors(sc.pulling_map(poses, q))
    closed = ref > 1e-7
    assert closed.mean() > 0.3
    np.testing.assert_array_equal(tf > 0, closed)
    np.testing.assert_allclose(tf[closed], ref[closed], atol=1e-7)
    env = CableTransportEnv(scenario=sc, trajectory="turn", trajectory_length=10)
    env.reset(seed=0)
    _, r, *_, info = env.step(np.full(4, 0.3, np.float32))
    assert r == pytest.approx(sc.tension_factor(info["pose"][None], info["q"][None])[0], abs=1e-12)
    step = np.abs(info["q"] - sc.q_mid) * 0.8  # the tip moves at most v_max dt
    assert np.all(step <= 0.5 * 0.1 + 1e-9)


@pytest.mark.parametrize("name", ["masts8_ppo_bc", "masts8_ma_shared_bc", "gantry8_ppo_bc",
                                  "gantry8_ma_shared_bc"])
def test_the_shipped_spatial_policies_load_and_act_within_the_limits(name):
    from agents import make_planner, make_task, rollout
    from training.base.policy_file import POLICY_DIR, load_bundle, planner_from_file

    team = name.split("_")[0]
    path = POLICY_DIR / f"{name}.zip"
    bundle = load_bundle(path)
    trained_on = bundle.env_config.problem.load_scenario()
    assert trained_on.fingerprint() == load_scenario(team).fingerprint()
    task = make_task("lift", team, T=40)
    res = rollout(planner_from_file(path, name), task)
    q = res.plan.q
    lo, hi = task.bounds
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    # a mast moves at most v_max dt in the plane, a gantry's carriage along its rail
    moves = np.diff(q, axis=0).reshape(39, 8, -1)
    assert np.linalg.norm(moves, axis=2).max() <= 0.05 + 1e-9
    tf = task.scenario.tension_factor(task.trajectory, q)
    np.testing.assert_allclose(res.metrics.mean_tf, tf[1:].mean(), atol=1e-12)
    static = rollout(make_planner("static"), task).metrics.mean_tf
    # it moves the robots for the path (masts8: 0.355)
    assert res.metrics.mean_tf > static + 0.1
