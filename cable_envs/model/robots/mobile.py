"""A planar mobile base: a winch on a vehicle moving in a box or convex polygon region."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .base import Robot, WinchForm, prismatic_twist, register_robot_kind, revolute_twist

__all__ = ["MobileBase", "convex_ccw"]


@register_robot_kind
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

    variables = ("x", "y")
    planar = True
    marker = ("o", "tab:green", 9)
    place = "region"
    file_fields = """\
x_range = [lo, hi]                     # the vehicle's box
y_range = [lo, hi]
region = [[x, y], ...]                 # or a convex polygon (>= 3 vertices)
v_max = 0.3                            # own planar speed limit, m/s (optional)"""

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

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return (
            np.array([self.x_range[0], self.y_range[0]], dtype=float),
            np.array([self.x_range[1], self.y_range[1]], dtype=float),
        )

    def region_vertices(self) -> NDArray[np.float64] | None:
        return None if self.region is None else np.array(self.region, dtype=float)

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

    def winch(self, base: ArrayLike = (0.0, 0.0)) -> NDArray[np.float64]:
        return np.asarray(base, dtype=float).reshape(2).copy()

    def winch_form(self) -> WinchForm:
        return WinchForm(np.zeros(2), np.eye(2))

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        x, y, theta2, _ = np.asarray(q, dtype=float)
        return np.column_stack([prismatic_twist(0.0), prismatic_twist(np.pi / 2),
                                revolute_twist(x, y), prismatic_twist(theta2)])

    def draw(self, ax: Any, base: ArrayLike) -> None:
        import matplotlib.pyplot as plt

        ax.add_patch(plt.Polygon(self.vertices(), closed=True, fc="tab:green", alpha=0.12,
                                 ec="tab:green", ls="--"))

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> MobileBase:
        if "region" not in f.table:
            return cls(name, f.pair("x_range", increasing=True),
                       f.pair("y_range", increasing=True), v_max=v_max)
        if "x_range" in f.table or "y_range" in f.table:
            raise f.fail("region", "give a region or x_range and y_range, not both")
        v = f.points("region", 3, "a convex polygon")
        try:
            return cls(name, region=tuple(v), v_max=v_max)
        except ValueError as exc:
            raise f.fail("region", str(exc).split(": region ", 1)[-1]) from None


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
