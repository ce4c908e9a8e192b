"""A spatial gantry: a winch on a carriage along a straight rail anywhere in space (a
ceiling beam, a frame's edge)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fields import Fields
from .base import WinchForm, register_robot_kind
from .spatial import SpatialRobot

__all__ = ["Gantry3D"]


@register_robot_kind
@dataclass
class Gantry3D(SpatialRobot):
    """A winch travelling ``l1 in [0, stroke]`` from ``start`` towards ``end`` (3-D points);
    ``stroke = |end - start|``. Joints ``q = (l1, azimuth, elevation, l3)``."""

    name: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    v_max: float | None = None
    kind: str = field(default="gantry3d", init=False)

    variables = ("l1",)
    marker = ("s", "tab:red", 8)
    place = "rail"
    file_fields = """\
start = [x, y, z]                      # the rail's start
end = [x, y, z]                        # its end (the carriage's travel is 0 .. |end - start|)
v_max = 0.3                            # own speed limit, m/s (optional)"""

    def __post_init__(self) -> None:
        self.start = tuple(float(c) for c in self.start)
        self.end = tuple(float(c) for c in self.end)
        if len(self.start) != 3 or len(self.end) != 3:
            raise ValueError(f"gantry {self.name!r}: start and end must be [x, y, z] points")
        if self.stroke <= 1e-9:
            raise ValueError(f"gantry {self.name!r}: the rail has zero length (start = end = "
                             f"{list(self.start)})")

    @property
    def stroke(self) -> float:
        """The rail's length (the carriage's travel)."""
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    def direction(self) -> NDArray[np.float64]:
        """Unit vector ``(3,)`` of the rail."""
        return np.subtract(self.end, self.start) / self.stroke

    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([0.0]), np.array([self.stroke])

    def winch_form(self) -> WinchForm:
        return WinchForm(np.array(self.start, dtype=float), self.direction()[:, None])

    def winch_segment(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array(self.start, dtype=float), np.array(self.end, dtype=float)

    def reach(self) -> NDArray[np.float64]:
        return np.array(self.winch_segment())

    def draw_views(self, axes: tuple, base: ArrayLike) -> None:
        a, b = self.winch_segment()
        for ax, (i, j) in zip(axes, ((0, 1), (0, 2))):
            ax.plot([a[i], b[i]], [a[j], b[j]], color="0.35", lw=3, solid_capstyle="butt")

    def draw(self, ax: Any, base: ArrayLike) -> None:
        self.draw_views((ax,), base)

    @classmethod
    def from_table(cls, f: Fields, name: str, v_max: float | None) -> Gantry3D:
        return cls(name, f.triple("start"), f.triple("end"), v_max)
