"""A fixed winch: a conventional cable robot's anchor (no decision variable)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .base import Robot, WinchForm, prismatic_twist, register_robot_kind, revolute_twist

__all__ = ["FixedWinch"]


@register_robot_kind
@dataclass
class FixedWinch(Robot):
    """A winch fixed at ``(x, y)``. Joints ``q = (theta2, l3)``."""

    name: str
    x: float
    y: float
    kind: str = field(default="fixed", init=False)

    variables = ()
    marker = ("^", "tab:purple", 9)
    place = "winch point"
    file_fields = """\
position = [x, y]                      # the winch"""

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.zeros(0), np.zeros(0)

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array([self.x, self.y], dtype=float), np.zeros((2, 0)))

    def winch(self, base: ArrayLike = ()) -> NDArray[np.float64]:
        return np.array([self.x, self.y], dtype=float)

    def winch_segment(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        w = self.winch()
        return w, w

    def reach(self) -> NDArray[np.float64]:
        return self.winch()[None]

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        theta2, _ = np.asarray(q, dtype=float)
        return np.column_stack([revolute_twist(self.x, self.y), prismatic_twist(theta2)])

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> FixedWinch:
        return cls(name, *f.pair("position"))
