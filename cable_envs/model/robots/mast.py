"""A mobile base with a mast: a planar vehicle in its floor region whose winch sits at a
fixed height on a mast (a composite mobile-cable robot in space)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .base import WinchForm, register_robot_kind
from .mobile import MobileBase
from .spatial import SpatialRobot

__all__ = ["Mast"]


@register_robot_kind
@dataclass
class Mast(SpatialRobot, MobileBase):
    """A vehicle at ``(x, y)`` in its box or convex polygon region (a mobile base's), with
    its winch at ``height`` above the floor. ``q = (x, y, azimuth, elevation, l3)``; it
    moves at a planar speed, like a mobile base."""

    height: float = 1.0
    kind: str = field(default="mast", init=False)

    marker = ("o", "tab:green", 9)
    file_fields = MobileBase.file_fields.replace(
        "v_max = 0.3", "height = 2.0                           # the winch above the floor, m\n"
        "v_max = 0.3")

    def __post_init__(self) -> None:
        MobileBase.__post_init__(self)
        if not (np.isfinite(self.height) and self.height > 0):
            raise ValueError(f"mast {self.name!r}: height must be positive, got {self.height!r}")

    def winch(self, base: ArrayLike = (0.0, 0.0)) -> NDArray[np.float64]:
        x, y = np.asarray(base, dtype=float).reshape(2)
        return np.array([x, y, self.height])

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array([0.0, 0.0, self.height]),
                         np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]))

    def reach(self) -> NDArray[np.float64]:
        """The region's corners at the winch's height."""
        v = self.vertices()
        return np.column_stack([v, np.full(len(v), self.height)])

    def draw_views(self, axes: tuple, base: ArrayLike) -> None:
        import matplotlib.pyplot as plt

        axes[0].add_patch(plt.Polygon(self.vertices(), closed=True, fc="tab:green", alpha=0.12,
                                      ec="tab:green", ls="--"))
        if len(axes) > 1:
            x = float(np.asarray(base, dtype=float).reshape(2)[0])
            axes[1].plot([x, x], [0.0, self.height], color="tab:green", lw=2)

    def draw(self, ax: Any, base: ArrayLike) -> None:
        self.draw_views((ax,), base)

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> Mast:
        height = f.number("height", positive=True)
        base = MobileBase.from_table(f, name, v_max)
        return cls(name, base.x_range, base.y_range, base.region, v_max, height)
