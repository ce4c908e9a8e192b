import numpy as np
import pytest

from cable_envs.model import (
    Attachment,
    FixedWinch,
    Gantry,
    MobileBase,
    Payload,
    RevoluteArm,
    Scenario,
    cable_end_frame,
    payload_body_twist,
    pulling_constraint,
    pulling_map_screw,
    team_jacobian,
)
from cable_envs.model.screws import spatial_twist

AGENTS = [
    (Gantry("G", -0.5, -1.0, 0.3, 1.0), np.array([0.4, 0.7, 1.3])),
    (FixedWinch("F", 0.8, -0.2), np.array([2.1, 0.9])),
    (MobileBase("M", (-1, 1), (-1, 1)), np.array([0.2, -0.4, -1.0, 0.8])),
    (RevoluteArm("R", 0.9, -0.1, 0.4, 1.5, 4.5), np.array([2.2, 0.6, 1.1])),
]


@pytest.mark.parametrize("agent,q", AGENTS, ids=lambda a: getattr(a, "kind", ""))
def test_spatial_jacobian_matches_finite_differences(agent, q):
    h = 1e-6
    J = agent.spatial_jacobian(q)
    g0 = cable_end_frame(agent, q)
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = h
        gdot = (cable_end_frame(agent, q + dq) - cable_end_frame(agent, q - dq)) / (2 * h)
        assert np.allclose(J[:, j], spatial_twist(g0, gdot), atol=1e-7), (agent.kind, j)


def test_gantry_jacobian_is_paper_eq9():
    g = Gantry("A", 0.2, -1.0, 0.7, 1.0)
    l1, t2 = 0.35, 1.1
    J = g.spatial_jacobian([l1, t2, 0.9])
    c, s = np.cos(g.phi0), np.sin(g.phi0)
    expected = np.array([[c, g.y0 + l1 * s, np.cos(g.phi0 + t2)],
                         [s, -g.x0 - c * l1, np.sin(g.phi0 + t2)],
                         [0, 1, 0]])
    assert np.allclose(J, expected)


@pytest.mark.parametrize("agent,q", AGENTS, ids=lambda a: getattr(a, "kind", ""))
def test_inverse_kinematics_closes_the_loop(agent, q):
    target = np.array([0.13, 0.27])
    qi = agent.inverse_kinematics(agent.base_of(q), target)
    assert np.allclose(agent.cable_end(qi), target)
    assert np.allclose(agent.base_of(qi), agent.base_of(q))


def mixed_scenario():
    # Fig. 1d: a gantry, a fixed winch and a mobile base sharing one payload
    outline = np.array([[0, 0], [0.4, 0], [0.4, 0.3], [0, 0.3]], dtype=float)
    agents = [Gantry("G", -0.5, -1.0, 0.0, 1.0), FixedWinch("F", 1.0, 0.2),
              MobileBase("M", (-0.4, 0.4), (0.7, 1.0)), FixedWinch("W", -1.0, 0.1)]
    pay = Payload(outline, (0.2, 0.15), tuple(Attachment.vertex(i) for i in range(4)))
    return Scenario(agents, pay, name="mixed")


@pytest.mark.parametrize("which", ["paper", "mixed", "arms"])
def test_pulling_constraint_holds_along_taut_motion(paper, which):
    from cable_envs.model import load_scenario

    scen = {"paper": paper, "mixed": None, "arms": load_scenario("arms")}[which] or mixed_scenario()
    lo, hi = scen.base_bounds

    def pose(t):
        return np.array([-0.1 + 0.3 * t, 0.05 + 0.2 * t ** 2, 0.4 - 0.8 * t])

    def base(t):
        return lo + (hi - lo) * (0.3 + 0.25 * np.sin(1 + t * np.arange(1, scen.base_dim + 1)))

    def joints(t):
        return np.concatenate(scen.joints(pose(t), base(t)))

    t0, h = 0.3, 1e-6
    qdot = (joints(t0 + h) - joints(t0 - h)) / (2 * h)
    xdot = payload_body_twist(pose(t0), (pose(t0 + h) - pose(t0 - h)) / (2 * h))
    A = pulling_constraint(scen, pose(t0), base(t0))
    assert A.shape == (scen.num_agents, len(qdot) + 3)
    residual = A @ np.concatenate([qdot, xdot])
    assert np.abs(residual).max() < 1e-7
    # and it is not vacuous: paying out cable without moving anything violates it
    bad = qdot.copy()
    bad[len(scen.robots[0].joint_names) - 1] += 0.1
    assert np.abs(A @ np.concatenate([bad, xdot])).max() > 0.09


def test_team_jacobian_gantry_row_matches_paper(paper):
    pose, base = np.array([0.1, -0.05, 0.3]), np.array([0.2, 0.6, 0.4, 0.9])
    J = team_jacobian(paper, pose, base)
    qs = paper.joints(pose, base)
    for i, q in enumerate(qs):
        row = J[i, 3 * i:3 * i + 3]
        # eq. 13: dJ/dl1 = -cos(theta2), rotation about the winch does not stretch, dl3 = -1
        assert np.allclose(row, [-np.cos(q[1]), 0.0, -1.0], atol=1e-12)
    assert np.count_nonzero(J) <= 3 * paper.num_agents  # block diagonal


def test_pulling_map_screw_route_matches_fast_map(paper):
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = np.array([*rng.uniform(-0.4, 0.4, 2), rng.uniform(-np.pi, np.pi)])
        base = rng.uniform(0, 1, 4)
        assert np.allclose(pulling_map_screw(paper, pose, base), paper.pulling_map(pose, base))


def test_pulling_map_matches_paper_eq10(paper):
    pose, base = np.array([-0.1, 0.1, np.radians(30)]), paper.mid_base()
    P = paper.pulling_map(pose, base)
    att = paper.attachments
    gamma = np.arctan2(P[1], -P[0])  # B = (-cos g, sin g)
    assert np.allclose(P[2], att[:, 1] * np.cos(gamma) + att[:, 0] * np.sin(gamma))
    assert np.allclose(np.hypot(P[0], P[1]), 1.0)
