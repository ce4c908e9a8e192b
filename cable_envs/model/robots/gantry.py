"""A gantry: a winch on a carriage along a straight rail (the paper's robot, Fig. 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .base import Robot, WinchForm, prismatic_twist, register_robot_kind, revolute_twist

__all__ = ["Gantry"]


@register_robot_kind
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

    variables = ("l1",)
    marker = ("s", "tab:red", 8)
    place = "rail"
    file_fields = """\
start = [x0, y0]                       # the rail's start
angle_deg = 0.0                        # the rail's direction phi0
stroke = 1.0                           # the rail's length (> 0)
v_max = 0.3                            # own speed limit, m/s (optional)"""

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([0.0]), np.array([float(self.stroke)])

    def direction(self) -> NDArray[np.float64]:
        """Unit vector of the rail in the world frame."""
        return np.array([np.cos(self.phi0), np.sin(self.phi0)])

    def rail(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.x0, self.y0], dtype=float), self.direction()

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array([self.x0, self.y0], dtype=float), self.direction()[:, None])

    def winch(self, base: ArrayLike = (0.0,)) -> NDArray[np.float64]:
        l1 = float(np.asarray(base, dtype=float).reshape(-1)[0])
        return np.array([self.x0, self.y0]) + l1 * self.direction()

    def winch_segment(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        o, d = self.rail()
        return o, o + self.stroke * d

    def reach(self) -> NDArray[np.float64]:
        return np.array(self.winch_segment())

    def cable_base_angle(self, base: ArrayLike = ()) -> float:
        return float(self.phi0)

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Paper eq. 9."""
        l1, theta2, _ = np.asarray(q, dtype=float)
        ex, ey = self.winch([l1])
        return np.column_stack(
            [prismatic_twist(self.phi0), revolute_twist(ex, ey), prismatic_twist(self.phi0 + theta2)]
        )

    def draw(self, ax: Any, base: ArrayLike) -> None:
        a, b = self.winch_segment()
        ax.plot([a[0], b[0]], [a[1], b[1]], color="0.35", lw=4, solid_capstyle="butt")

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> Gantry:
        x0, y0 = f.pair("start")
        return cls(name, x0, y0, math.radians(f.number("angle_deg")),
                   f.number("stroke", positive=True), v_max)
