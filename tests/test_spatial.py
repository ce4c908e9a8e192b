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
from cable_envs.model.robots import FixedWinch3D, Gantry3D, Mast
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
