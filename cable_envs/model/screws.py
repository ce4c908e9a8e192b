"""Screw utilities for SE(2) and SE(3) in Murray-Li-Sastry notation.

Twists are ordered ``(v, w)``: planar ``(v_x, v_y, w_z)``, spatial
``(v_x, v_y, v_z, w_x, w_y, w_z)``. Wrenches use the same order ``(f, m)``.
The dimension is read from the shape of the argument (3 or 6 for twists,
3x3 or 4x4 for homogeneous transforms), so one name serves both groups.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "adjoint",
    "body_twist",
    "coadjoint",
    "hat",
    "planar_g",
    "point_velocity",
    "skew3",
    "spatial_g",
    "spatial_twist",
    "vee",
]


def skew3(w: ArrayLike) -> NDArray[np.float64]:
    """Return the 3x3 skew matrix ``[w]`` with ``[w] v = w x v``."""
    wx, wy, wz = np.asarray(w, dtype=float).reshape(3)
    return np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])


def hat(xi: ArrayLike) -> NDArray[np.float64]:
    """Twist coordinates to the Lie algebra matrix (se(2): 3x3, se(3): 4x4)."""
    xi = np.asarray(xi, dtype=float).ravel()
    if xi.size == 3:
        vx, vy, w = xi
        return np.array([[0.0, -w, vx], [w, 0.0, vy], [0.0, 0.0, 0.0]])
    if xi.size == 6:
        out = np.zeros((4, 4))
        out[:3, :3] = skew3(xi[3:])
        out[:3, 3] = xi[:3]
        return out
    raise ValueError(f"hat: a twist has 3 (planar) or 6 (spatial) coordinates, got {xi.size}")


def vee(X: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`hat`: the twist coordinates of an se(2)/se(3) matrix."""
    X = np.asarray(X, dtype=float)
    if X.shape == (3, 3):
        return np.array([X[0, 2], X[1, 2], X[1, 0]])
    if X.shape == (4, 4):
        return np.array([X[0, 3], X[1, 3], X[2, 3], X[2, 1], X[0, 2], X[1, 0]])
    raise ValueError(f"vee: expected a 3x3 or 4x4 matrix, got shape {X.shape}")


def planar_g(x: float, y: float, phi: float) -> NDArray[np.float64]:
    """Homogeneous SE(2) transform of the planar pose ``(x, y, phi)``."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def spatial_g(R: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous SE(3) transform from a rotation matrix and a displacement."""
    g = np.eye(4)
    g[:3, :3] = np.asarray(R, dtype=float)
    g[:3, 3] = np.asarray(p, dtype=float)
    return g


def _split(g: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    g = np.asarray(g, dtype=float)
    if g.shape not in ((3, 3), (4, 4)):
        raise ValueError(f"expected a 3x3 (SE(2)) or 4x4 (SE(3)) transform, got shape {g.shape}")
    k = g.shape[0] - 1
    return g[:k, :k], g[:k, k]


def adjoint(g: ArrayLike) -> NDArray[np.float64]:
    """Adjoint ``Ad_g`` mapping body twists to spatial twists (paper eq. 7 for SE(2))."""
    R, p = _split(g)
    if R.shape == (2, 2):
        out = np.eye(3)
        out[:2, :2] = R
        out[:2, 2] = (p[1], -p[0])
        return out
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[:3, 3:] = skew3(p) @ R
    out[3:, 3:] = R
    return out


def coadjoint(g: ArrayLike) -> NDArray[np.float64]:
    """Co-adjoint ``Ad_{g^-1}^T``: a wrench in the child frame to the parent frame.

    For ``g = g_oc`` it maps a contact wrench in ``{c}`` to the object frame ``{o}``,
    which is how the pulling map columns are built (paper eq. 2 and 10).
    """
    R, p = _split(g)
    k = R.shape[0]
    g_inv = np.eye(k + 1)
    g_inv[:k, :k] = R.T
    g_inv[:k, k] = -R.T @ p
    return adjoint(g_inv).T


def body_twist(g: ArrayLike, g_dot: ArrayLike) -> NDArray[np.float64]:
    """Body twist ``(g^-1 g_dot)^vee``."""
    return vee(np.linalg.inv(np.asarray(g, dtype=float)) @ np.asarray(g_dot, dtype=float))


def spatial_twist(g: ArrayLike, g_dot: ArrayLike) -> NDArray[np.float64]:
    """Spatial twist ``(g_dot g^-1)^vee``."""
    return vee(np.asarray(g_dot, dtype=float) @ np.linalg.inv(np.asarray(g, dtype=float)))


def point_velocity(twist: ArrayLike, point: ArrayLike) -> NDArray[np.float64]:
    """Velocity of a point moving with the spatial twist: ``v + w x p``."""
    twist = np.asarray(twist, dtype=float)
    point = np.asarray(point, dtype=float)
    if twist.shape[0] == 3:
        return twist[:2] + twist[2] * np.array([-point[1], point[0]])
    return twist[:3] + np.cross(twist[3:], point)
