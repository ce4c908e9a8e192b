"""A revolute cable arm in space: the winch at the tip of a link turning in a horizontal
plane about the vertical through its pivot (a slewing crane's jib, a turret)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .arm import RevoluteArm
from .base import WinchForm, register_robot_kind
from .spatial import SpatialRobot

__all__ = ["Arm3D"]


@register_robot_kind
@dataclass
class Arm3D(SpatialRobot, RevoluteArm):
    """A link of length ``length`` turning about the vertical through ``(px, py, pz)``,
    ``theta`` (its world heading) in ``[theta_min, theta_max]``; the winch at its tip,
    ``(px + L cos theta, py + L sin theta, pz)``. Joints ``q = (theta, azimuth, elevation,
    l3)``; its speed limit is the tip's, ``L |dtheta| <= v_max dt`` (the planar arm's)."""

    pz: float = 0.0
    kind: str = field(default="arm3d", init=False)

    file_fields = """\
pivot = [x, y, z]                      # the link's pivot (it turns about the vertical)
length = 0.5                           # the link's length L (> 0)
angle_range_deg = [lo, hi]             # the link's heading, lo < hi, at most 360 apart
v_max = 0.3                            # own tip speed limit, m/s (optional)"""

    def winch(self, base: ArrayLike = (0.0,)) -> NDArray[np.float64]:
        t = float(np.asarray(base, dtype=float).reshape(1)[0])
        return np.array([self.px + self.length * math.cos(t), self.py + self.length * math.sin(t),
                         self.pz])

    def winch_jacobian(self, base: ArrayLike = (0.0,)) -> NDArray[np.float64]:
        t = float(np.asarray(base, dtype=float).reshape(1)[0])
        return np.array([[-self.length * math.sin(t)], [self.length * math.cos(t)], [0.0]])

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array([self.px, self.py, self.pz], dtype=float), np.zeros((3, 1)),
                         turn=0, radius=float(self.length))

    def reach(self) -> NDArray[np.float64]:
        t = np.linspace(self.theta_min, self.theta_max, 33)
        return np.column_stack([self.px + self.length * np.cos(t),
                                self.py + self.length * np.sin(t), np.full(len(t), self.pz)])

    def winch_segment(self) -> None:
        return None

    def draw_views(self, axes: tuple, base: ArrayLike) -> None:
        w = self.winch(base)
        for ax, (i, j) in zip(axes, ((0, 1), (0, 2))):
            p = (self.px, self.py, self.pz)
            ax.plot([p[i], w[i]], [p[j], w[j]], color="tab:blue", lw=2.5)

    def draw(self, ax: Any, base: ArrayLike) -> None:
        self.draw_views((ax,), base)

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> Arm3D:
        px, py, pz = f.triple("pivot")
        lo, hi = f.pair("angle_range_deg", increasing=True)
        return cls(name, px, py, f.number("length", positive=True), math.radians(lo),
                   math.radians(hi), v_max, pz)
