"""A revolute cable arm: the winch at the tip of a link turning about a fixed pivot.

The seed paper's "articulated cable arm" with one joint. Its winch,
``pivot + L (cos theta, sin theta)``, is not affine in its variable ``theta``: the
kernels' turning term of :class:`~cable_envs.model.robots.base.WinchForm` computes it.
Its speed limit is the tip's: ``L |dtheta| <= v_max dt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .base import Robot, WinchForm, prismatic_twist, register_robot_kind, revolute_twist

__all__ = ["RevoluteArm"]


@register_robot_kind
@dataclass
class RevoluteArm(Robot):
    """A link of length ``length`` turning about ``(px, py)``, ``theta`` (radians, world
    angle of the link) in ``[theta_min, theta_max]``; the winch at its tip. Joints
    ``q = (theta, theta2, l3)`` with ``theta2`` measured from the link."""

    name: str
    px: float
    py: float
    length: float
    theta_min: float
    theta_max: float
    v_max: float | None = None
    kind: str = field(default="arm", init=False)

    variables = ("theta",)
    marker = ("D", "tab:blue", 7)
    place = "arm"
    file_fields = """\
pivot = [x, y]                         # the link's fixed pivot
length = 0.3                           # the link's length L (> 0)
angle_range_deg = [lo, hi]             # the link's world angle, lo < hi, at most 360 apart
v_max = 0.3                            # own tip speed limit, m/s (optional)"""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and self.length > 0):
            raise ValueError(f"arm {self.name!r}: length must be positive, got {self.length!r}")
        lo, hi = self.theta_min, self.theta_max
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi <= lo + 2 * math.pi + 1e-12):
            raise ValueError(f"arm {self.name!r}: the angle range must be [lo, hi] with lo < hi "
                             f"<= lo + 360 degrees, got {[math.degrees(lo), math.degrees(hi)]}")

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([float(self.theta_min)]), np.array([float(self.theta_max)])

    def rate_limits(self, v_max: float) -> NDArray[np.float64]:
        """The tip moves at most ``v_max``: ``|dtheta/dt| <= v_max / L``."""
        return np.array([float(v_max) / self.length])

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array([self.px, self.py], dtype=float), np.zeros((2, 1)), turn=0,
                         radius=float(self.length))

    def reach(self) -> NDArray[np.float64]:
        t = np.linspace(self.theta_min, self.theta_max, 33)
        return np.column_stack([self.px + self.length * np.cos(t), self.py + self.length * np.sin(t)])

    def cable_base_angle(self, base: ArrayLike = ()) -> float:
        return float(np.asarray(base, dtype=float).reshape(1)[0])

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """The link turns about the pivot, the cable about the tip, then pays out."""
        theta, theta2, _ = np.asarray(q, dtype=float)
        ex, ey = self.winch([theta])
        return np.column_stack([revolute_twist(self.px, self.py), revolute_twist(ex, ey),
                                prismatic_twist(theta + theta2)])

    def draw(self, ax: Any, base: ArrayLike) -> None:
        arc = self.reach()
        ax.plot(arc[:, 0], arc[:, 1], color="tab:blue", lw=1, ls="--", alpha=0.6)
        tip = self.winch(base)
        ax.plot([self.px, tip[0]], [self.py, tip[1]], color="0.35", lw=3.5,
                solid_capstyle="round")
        ax.plot(self.px, self.py, marker="o", color="0.2", ms=5)

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> RevoluteArm:
        px, py = f.pair("pivot")
        lo, hi = f.pair("angle_range_deg", increasing=True)
        if hi - lo > 360.0:
            raise f.fail("angle_range_deg", f"must span at most 360 degrees, got {[lo, hi]}")
        return cls(name, px, py, f.number("length", positive=True), math.radians(lo),
                   math.radians(hi), v_max)
