"""Robots: the machines that each pay out one cable (paper section III.A and IV.A.1).

Every robot has *base coordinates* (what a planner chooses: a gantry's carriage travel,
a mobile base's position, nothing for a fixed winch) and *joints* ``q`` whose last two
entries are always the cable angle ``theta2`` and the cable length ``l3``. Those two
follow from closing the loop with the payload (inverse kinematics), so only the base
coordinates are decision variables.

Spatial Jacobians ``J^s`` map joint rates to the spatial twist ``(v_x, v_y, w)`` of the
cable-end frame ``{e_i}`` in the world frame ``{F}`` (paper eq. 1, eq. 9 for a gantry).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FixedWinch", "Gantry", "MobileBase", "Robot", "convex_ccw"]


def _prismatic(angle: float) -> NDArray[np.float64]:
    return np.array([np.cos(angle), np.sin(angle), 0.0])


def _revolute(px: float, py: float) -> NDArray[np.float64]:
    # Spatial twist of a unit rotation about the point (px, py): v = -w x p.
    return np.array([py, -px, 1.0])


class Robot(ABC):
    """A cable-paying robot. Subclasses fix the base coordinates and the joints."""

    name: str
    kind: str = "robot"

    @property
    @abstractmethod
    def dof(self) -> int:
        """Number of base coordinates (decision variables) of this robot."""

    @abstractmethod
    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper bounds of the base coordinates."""

    @abstractmethod
    def winch(self, base: ArrayLike) -> NDArray[np.float64]:
        """World position ``(2,)`` of the cable exit point for the given base coordinates."""

    @abstractmethod
    def joints_from_base(self, base: ArrayLike, theta2: float, l3: float) -> NDArray[np.float64]:
        """Full joint vector ``q`` from the base coordinates and the cable joints."""

    @abstractmethod
    def base_of(self, q: ArrayLike) -> NDArray[np.float64]:
        """Base coordinates contained in the joint vector ``q``."""

    @abstractmethod
    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Spatial Jacobian ``J^s (3, len(q))`` of the cable-end frame."""

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]:
        """Names of the entries of ``q``."""

    def cable_base_angle(self) -> float:
        """World angle that ``theta2`` is measured from (the rail direction for a gantry)."""
        return 0.0

    def mid_base(self) -> NDArray[np.float64]:
        """Middle of the base range (the default configuration)."""
        lo, hi = self.base_bounds()
        return 0.5 * (lo + hi)

    #: this robot's own speed limit (m/s); None: the problem's ``v_max``
    v_max: float | None = None

    @abstractmethod
    def winch_affine(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(origin (2,), M (2, dof))`` with ``winch(b) = origin + M @ b``: every robot
        kind's winch is affine in its base coordinates (what the compiled kernels take)."""

    def rail(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """``(origin, direction)`` when ``winch(s) = origin + s * direction`` for the
        robot's single base coordinate ``s`` (or none, for a fixed winch with
        ``direction = 0``); ``None`` otherwise. The fast batched kernels use this."""
        return None

    def inverse_kinematics(self, base: ArrayLike, attachment: ArrayLike) -> NDArray[np.float64]:
        """Joints ``q`` that put the cable end on the world point ``attachment``.

        ``theta2`` is the cable angle measured from :meth:`cable_base_angle` and
        ``l3`` the cable length (winch to attachment).
        """
        e = self.winch(base)
        d = np.asarray(attachment, dtype=float) - e
        l3 = float(np.hypot(d[0], d[1]))
        theta2 = float(np.arctan2(d[1], d[0]) - self.cable_base_angle())
        theta2 = (theta2 + np.pi) % (2 * np.pi) - np.pi
        return self.joints_from_base(base, theta2, l3)

    def cable_end(self, q: ArrayLike) -> NDArray[np.float64]:
        """Forward kinematics: world position of the cable's free end for joints ``q``."""
        q = np.asarray(q, dtype=float)
        e = self.winch(self.base_of(q))
        a = self.cable_base_angle() + q[-2]
        return e + q[-1] * np.array([np.cos(a), np.sin(a)])


@dataclass
class Gantry(Robot):
    """A winch on a carriage travelling ``l1 in [0, stroke]`` along a straight rail.

    The rail's start frame ``{0_i}`` is ``(x0, y0, phi0)``; joints ``q = (l1, theta2, l3)``
    with ``theta2`` measured from the rail direction (paper Fig. 3).
    """

    name: str
    x0: float
    y0: float
    phi0: float
    stroke: float
    v_max: float | None = None
    kind: str = field(default="gantry", init=False)

    @property
    def dof(self) -> int:
        return 1

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ("l1", "theta2", "l3")

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([0.0]), np.array([float(self.stroke)])

    def direction(self) -> NDArray[np.float64]:
        """Unit vector of the rail in the world frame."""
        return np.array([np.cos(self.phi0), np.sin(self.phi0)])

    def rail(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.x0, self.y0], dtype=float), self.direction()

    def winch_affine(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.x0, self.y0], dtype=float), self.direction()[:, None]

    def winch(self, base: ArrayLike) -> NDArray[np.float64]:
        l1 = float(np.asarray(base, dtype=float).reshape(-1)[0])
        return np.array([self.x0, self.y0]) + l1 * self.direction()

    def cable_base_angle(self) -> float:
        return float(self.phi0)

    def joints_from_base(self, base: ArrayLike, theta2: float, l3: float) -> NDArray[np.float64]:
        return np.array([float(np.asarray(base, dtype=float).reshape(-1)[0]), theta2, l3])

    def base_of(self, q: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(q, dtype=float)[:1]

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Paper eq. 9."""
        l1, theta2, _ = np.asarray(q, dtype=float)
        ex, ey = self.winch([l1])
        return np.column_stack(
            [_prismatic(self.phi0), _revolute(ex, ey), _prismatic(self.phi0 + theta2)]
        )


@dataclass
class FixedWinch(Robot):
    """A winch fixed at ``(x, y)``: a conventional cable robot's anchor. ``q = (theta2, l3)``."""

    name: str
    x: float
    y: float
    kind: str = field(default="fixed", init=False)

    @property
    def dof(self) -> int:
        return 0

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ("theta2", "l3")

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.zeros(0), np.zeros(0)

    def rail(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.x, self.y], dtype=float), np.zeros(2)

    def winch_affine(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.x, self.y], dtype=float), np.zeros((2, 0))

    def winch(self, base: ArrayLike = ()) -> NDArray[np.float64]:
        return np.array([self.x, self.y], dtype=float)

    def joints_from_base(self, base: ArrayLike, theta2: float, l3: float) -> NDArray[np.float64]:
        return np.array([theta2, l3])

    def base_of(self, q: ArrayLike) -> NDArray[np.float64]:
        return np.zeros(0)

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        theta2, _ = np.asarray(q, dtype=float)
        return np.column_stack([_revolute(self.x, self.y), _prismatic(theta2)])


@dataclass
class MobileBase(Robot):
    """A winch on a planar vehicle with actuated ``x, y`` inside its region.

    ``q = (x, y, theta2, l3)``; ``theta2`` is the world cable angle (the vehicle's heading
    does not move the winch, which sits at the vehicle's reference point). The region is
    the box ``x_range x y_range``, or the convex polygon ``region`` (vertices ``(k, 2)``,
    either orientation; the box is then its bounding box). Its speed is planar: at most
    ``v_max`` in any direction.
    """

    name: str
    x_range: tuple[float, float] = (0.0, 0.0)
    y_range: tuple[float, float] = (0.0, 0.0)
    region: tuple[tuple[float, float], ...] | None = None
    v_max: float | None = None
    kind: str = field(default="mobile", init=False)

    def __post_init__(self) -> None:
        if self.region is not None:
            v = np.asarray(self.region, dtype=float)
            if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3 or not np.all(np.isfinite(v)):
                raise ValueError(f"mobile base {self.name!r}: region must be >= 3 finite "
                                 f"[x, y] vertices, got {self.region!r}")
            v = convex_ccw(v, f"mobile base {self.name!r}: region")
            self.region = tuple((float(x), float(y)) for x, y in v)
            self.x_range = (float(v[:, 0].min()), float(v[:, 0].max()))
            self.y_range = (float(v[:, 1].min()), float(v[:, 1].max()))
        for what, r in (("x_range", self.x_range), ("y_range", self.y_range)):
            if not (len(r) == 2 and np.all(np.isfinite(r)) and r[0] < r[1]):
                raise ValueError(f"mobile base {self.name!r}: {what} must be [lo, hi] with "
                                 f"lo < hi, got {r!r}")

    @property
    def dof(self) -> int:
        return 2

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ("x", "y", "theta2", "l3")

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return (
            np.array([self.x_range[0], self.y_range[0]], dtype=float),
            np.array([self.x_range[1], self.y_range[1]], dtype=float),
        )

    def vertices(self) -> NDArray[np.float64]:
        """The region's vertices ``(k, 2)``, counter-clockwise (the box's four corners
        where no polygon is given)."""
        if self.region is not None:
            return np.array(self.region, dtype=float)
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)

    def mid_base(self) -> NDArray[np.float64]:
        """The region's centre: the box's middle, or the polygon's centroid (inside it)."""
        if self.region is None:
            return super().mid_base()
        v = self.vertices()
        x, y = v[:, 0], v[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        area = 0.5 * cross.sum()
        return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)

    def winch(self, base: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(base, dtype=float).reshape(2).copy()

    def winch_affine(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.zeros(2), np.eye(2)

    def joints_from_base(self, base: ArrayLike, theta2: float, l3: float) -> NDArray[np.float64]:
        x, y = np.asarray(base, dtype=float).reshape(2)
        return np.array([x, y, theta2, l3])

    def base_of(self, q: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(q, dtype=float)[:2]

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        x, y, theta2, _ = np.asarray(q, dtype=float)
        return np.column_stack(
            [_prismatic(0.0), _prismatic(np.pi / 2), _revolute(x, y), _prismatic(theta2)]
        )


def convex_ccw(v: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    """The polygon ``v (k, 2)`` counter-clockwise; a ValueError naming ``what`` unless it
    is convex with a positive area (no repeated vertex, no reflex corner)."""
    x, y = v[:, 0], v[:, 1]
    area = 0.5 * float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())
    if area < 0:
        v = v[::-1].copy()
    e = np.roll(v, -1, axis=0) - v
    if abs(area) <= 1e-12 or np.any(np.hypot(e[:, 0], e[:, 1]) <= 1e-12):
        raise ValueError(f"{what} must have a positive area and distinct vertices")
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if np.any(turn < -1e-12 * np.abs(e).max() ** 2):
        raise ValueError(f"{what} must be convex (vertices in order around it)")
    return v
