"""A spatial payload: a box (for drawing and the arena checks) with a centre of mass and
cable attachment points anywhere on or in it (a mesh-free list of points).

Coordinates are in the box's frame, its origin at the box's centre; :attr:`attachments`
returns them about the COM, the origin of the payload frame ``{o}`` of the statics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .rotations import matrices_from_rotvecs

__all__ = ["SpatialPayload", "box_corners"]


def box_corners(size: ArrayLike) -> NDArray[np.float64]:
    """The box's eight corners ``(8, 3)`` about its centre; corner ``i`` takes the plus side
    of x where bit 0 of ``i`` is set, of y for bit 1, of z for bit 2."""
    half = 0.5 * np.asarray(size, dtype=float)
    return np.array([[half[0] * (1 if i & 1 else -1), half[1] * (1 if i & 2 else -1),
                      half[2] * (1 if i & 4 else -1)] for i in range(8)])


@dataclass(frozen=True)
class SpatialPayload:
    """A box ``size = (l_x, l_y, l_z)``, its COM ``com (3,)`` and attachments ``points
    (m, 3)``, both in the box frame."""

    size: tuple[float, float, float]
    com: NDArray[np.float64]
    points: NDArray[np.float64]

    def __post_init__(self) -> None:
        size = np.asarray(self.size, dtype=float).reshape(-1)
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise ValueError(f"payload size must be three positive lengths, got {self.size!r}")
        com = np.asarray(self.com, dtype=float).reshape(-1)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError(f"payload com must be three finite numbers, got {self.com!r}")
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ValueError(f"payload attachment points must be finite (m, 3), got shape "
                             f"{pts.shape}")
        object.__setattr__(self, "size", tuple(float(v) for v in size))
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "points", pts)

    @property
    def attachment_specs(self) -> tuple[tuple[float, ...], ...]:
        """One entry per cable (the points, as tuples): what the scenario counts."""
        return tuple(tuple(p) for p in self.points.tolist())

    @property
    def attachments(self) -> NDArray[np.float64]:
        """Attachment points ``(m, 3)`` in the payload frame, about the COM."""
        return self.points - self.com

    @property
    def outline(self) -> NDArray[np.float64]:
        """The box's corners ``(8, 3)`` in the box frame (:func:`box_corners`)."""
        return box_corners(self.size)

    @property
    def outline_about_com(self) -> NDArray[np.float64]:
        """The corners about the COM (payload frame)."""
        return self.outline - self.com

    def with_attachments(self, points: ArrayLike) -> SpatialPayload:
        """A copy with other attachment points ``(m, 3)`` (box frame)."""
        return SpatialPayload(self.size, self.com, np.asarray(points, dtype=float))

    def world_outline(self, pose: ArrayLike) -> NDArray[np.float64]:
        """The corners ``(8, 3)`` in the world for the COM pose ``(x, y, z, r_x, r_y, r_z)``."""
        p = np.asarray(pose, dtype=float).reshape(6)
        return self.outline_about_com @ matrices_from_rotvecs(p[3:]).T + p[:3]
