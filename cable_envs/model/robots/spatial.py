"""What the spatial robot kinds share: a winch at a 3-D point, a cable in space.

A spatial robot's winch is affine in its decision variables, ``origin + coef @ b`` with
``origin (3,)`` and ``coef (3, dof)`` (its :class:`~.base.WinchForm`). Its joints are
``q_i = (b, azimuth, elevation, l3)``: the cable leaves the winch along
``(cos el cos az, cos el sin az, sin el)`` in the world frame and ends, after ``l3``, at
the payload's attachment point.

Spatial Jacobians ``J^s (6, len(q_i))`` map joint rates to the spatial twist ``(v, w)`` of
the cable-end frame ``{e_i}`` (Murray-Li-Sastry: ``(g_dot g^-1)^vee``). The frame's x axis
is the cable direction and its y axis horizontal: the elevation turns the frame about
``-y`` (``R_e = Rz(az) Ry(-el)``).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import Robot

__all__ = ["SpatialRobot", "cable_frame"]


def cable_frame(azimuth: float, elevation: float) -> NDArray[np.float64]:
    """``R_e = Rz(az) Ry(-el)``: its first column is the cable direction."""
    ca, sa, ce, se = np.cos(azimuth), np.sin(azimuth), np.cos(elevation), np.sin(elevation)
    Rz = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[ce, 0.0, -se], [0.0, 1.0, 0.0], [se, 0.0, ce]])
    return Rz @ Ry


class SpatialRobot(Robot):
    """A robot whose winch is a point in space (subclasses are the spatial kinds)."""

    #: the winch's dimension: 3 for a spatial kind (a planar kind's is 2)
    space: ClassVar[int] = 3

    def winch(self, base: ArrayLike = ()) -> NDArray[np.float64]:
        """World position ``(3,)`` of the cable exit point for the decision variables."""
        b = np.asarray(base, dtype=float).reshape(self.dof)
        f = self.winch_form()
        return np.asarray(f.origin, dtype=float) + np.asarray(f.coef, dtype=float) @ b

    def winch_jacobian(self, base: ArrayLike = ()) -> NDArray[np.float64]:
        """``d winch / d base`` ``(3, dof)``."""
        return np.array(self.winch_form().coef, dtype=float).reshape(3, self.dof)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return (*self.variables, "azimuth", "elevation", "l3")

    def joints_from_base(self, base: ArrayLike, azimuth: float, elevation: float,  # type: ignore[override]
                         l3: float) -> NDArray[np.float64]:
        return np.array([*np.asarray(base, dtype=float).reshape(self.dof), azimuth, elevation, l3])

    def inverse_kinematics(self, base: ArrayLike, attachment: ArrayLike) -> NDArray[np.float64]:
        """Joints ``(b, azimuth, elevation, l3)`` that put the cable end on ``attachment``."""
        d = np.asarray(attachment, dtype=float).reshape(3) - self.winch(base)
        l3 = float(np.linalg.norm(d))
        az = float(np.arctan2(d[1], d[0]))
        el = float(np.arctan2(d[2], np.hypot(d[0], d[1])))
        return self.joints_from_base(base, az, el, l3)

    def cable_end(self, q: ArrayLike) -> NDArray[np.float64]:
        """Forward kinematics: the cable's free end ``(3,)`` for joints ``q_i``."""
        q = np.asarray(q, dtype=float)
        return self.winch(self.base_of(q)) + q[-1] * cable_frame(q[-3], q[-2])[:, 0]

    def cable_end_frame(self, q: ArrayLike) -> NDArray[np.float64]:
        """The cable-end frame ``g (4, 4)`` in the world frame (forward kinematics)."""
        q = np.asarray(q, dtype=float)
        g = np.eye(4)
        g[:3, :3] = cable_frame(q[-3], q[-2])
        g[:3, 3] = self.cable_end(q)
        return g

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """``J^s (6, dof + 3)``: a variable translates the whole chain, ``(dw/db, 0)``; the
        azimuth turns it about the vertical through the winch, the elevation about the
        horizontal axis ``-R_e e_y`` through it (a rotation about axis ``w`` through point
        ``p`` has the twist ``(-w x p, w)``); the length slides the end along the cable,
        ``(u, 0)``."""
        q = np.asarray(q, dtype=float)
        base = self.base_of(q)
        w = self.winch(base)
        R = cable_frame(q[-3], q[-2])
        cols = [np.concatenate([c, np.zeros(3)]) for c in self.winch_jacobian(base).T]
        for axis in (np.array([0.0, 0.0, 1.0]), -R[:, 1]):
            cols.append(np.concatenate([-np.cross(axis, w), axis]))
        cols.append(np.concatenate([R[:, 0], np.zeros(3)]))
        return np.column_stack(cols)

    def reach(self) -> NDArray[np.float64]:
        """Points ``(k, 3)`` that outline where the winch can be."""
        return np.zeros((0, 3))

    def draw_views(self, axes: tuple, base: ArrayLike) -> None:  # noqa: B027 (optional)
        """Draw what the robot stands on in a top view (x, y) and a side view (x, z)."""
