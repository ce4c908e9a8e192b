"""A fixed winch in space: a conventional (spatial) cable robot's anchor."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..fields import Fields
from .base import WinchForm, register_robot_kind
from .spatial import SpatialRobot

__all__ = ["FixedWinch3D"]


@register_robot_kind
@dataclass
class FixedWinch3D(SpatialRobot):
    """A winch fixed at ``position = (x, y, z)``. Joints ``q = (azimuth, elevation, l3)``."""

    name: str
    position: tuple[float, float, float]
    kind: str = field(default="fixed3d", init=False)

    variables = ()
    marker = ("^", "tab:purple", 9)
    place = "winch point"
    file_fields = """\
position = [x, y, z]                   # the winch"""

    def __post_init__(self) -> None:
        self.position = tuple(float(c) for c in self.position)

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.zeros(0), np.zeros(0)

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array(self.position, dtype=float), np.zeros((3, 0)))

    def winch_segment(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        w = np.array(self.position, dtype=float)
        return w, w

    def reach(self) -> NDArray[np.float64]:
        return np.array(self.position, dtype=float)[None]

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> FixedWinch3D:
        return cls(name, f.triple("position"))
