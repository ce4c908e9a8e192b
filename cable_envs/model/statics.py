"""Statics and the pulling constraint (paper eq. 2-6, 10-13), built from screws.

These functions construct everything from the screw utilities one configuration at a
time: they are the readable reference the fast kernels are tested against, and what
a user calls to inspect a configuration.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .scenario import Scenario
from .screws import coadjoint, planar_g, point_velocity

__all__ = [
    "cable_end_frame",
    "payload_body_twist",
    "pulling_constraint",
    "pulling_map_screw",
    "team_jacobian",
]


def cable_end_frame(robot, q: ArrayLike) -> NDArray[np.float64]:
    """SE(2) frame ``g_{F e_i}`` of the cable's free end: at the tip, x-axis along the cable."""
    q = np.asarray(q, dtype=float)
    x, y = robot.cable_end(q)
    return planar_g(x, y, robot.cable_base_angle(robot.base_of(q)) + q[-2])


def _world_units(scenario: Scenario, pose, base):
    e = scenario.winch_positions(base)
    a = scenario.attachment_world(pose)
    d = e - a
    return d / np.linalg.norm(d, axis=1, keepdims=True), a


def pulling_map_screw(scenario: Scenario, pose: ArrayLike, base: ArrayLike) -> NDArray[np.float64]:
    """Pulling map ``(3, m)`` by the co-adjoint route ``P_i = Ad_{g_oc}^{-T} B_ci`` (eq. 2, 10).

    ``{c_i}`` has the payload's orientation and sits at the attachment, so ``g_oc`` is a
    pure translation by ``p_oc``; ``B_ci`` is the cable direction in ``{o}`` (no moment).
    """
    pose = np.asarray(pose, dtype=float)
    u_world, _ = _world_units(scenario, pose, base)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    cols = []
    for p_oc, u in zip(scenario.attachments, u_world):
        B = np.array([*(R.T @ u), 0.0])
        cols.append(coadjoint(planar_g(p_oc[0], p_oc[1], 0.0)) @ B)
    return np.column_stack(cols)


def team_jacobian(scenario: Scenario, pose: ArrayLike, base: ArrayLike) -> NDArray[np.float64]:
    """Block-diagonal team Jacobian ``J_T (m, sum_i len(q_i))`` (eq. 5, 6, 13).

    ``J_ii = B_ci^T Ad_{g_Fci}^{-1} J^s_{Fe_i}``: each joint's spatial twist moves the
    attachment point (a point of the cable-end body), and the row keeps the part of that
    velocity along the cable.
    """
    qs = scenario.joints(pose, base)
    u_world, a = _world_units(scenario, pose, base)
    blocks = []
    for robot, q, u, ai in zip(scenario.robots, qs, u_world, a):
        Js = robot.spatial_jacobian(q)
        blocks.append(np.array([u @ point_velocity(Js[:, j], ai) for j in range(Js.shape[1])]))
    out = np.zeros((len(blocks), sum(len(b) for b in blocks)))
    col = 0
    for i, b in enumerate(blocks):
        out[i, col:col + len(b)] = b
        col += len(b)
    return out


def pulling_constraint(scenario: Scenario, pose: ArrayLike, base: ArrayLike) -> NDArray[np.float64]:
    """``A_p = [J_T, -P^T]`` with ``A_p [q_T_dot; x_o_dot] = 0`` (eq. 5, 6).

    ``x_o_dot`` is the payload's *body* twist (see :func:`payload_body_twist`).
    """
    return np.hstack([team_jacobian(scenario, pose, base),
                      -scenario.pulling_map(pose, base).T])


def payload_body_twist(pose: ArrayLike, pose_dot: ArrayLike) -> NDArray[np.float64]:
    """Body twist ``(R^T p_dot, phi_dot)`` of the payload from its pose rate."""
    x, y, phi = np.asarray(pose, dtype=float)
    xd, yd, phid = np.asarray(pose_dot, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.array([c * xd + s * yd, -s * xd + c * yd, phid])
