"""The payload: a planar polygon with a centre of mass and cable attachment points.

Coordinates given by the user (outline, COM, attachment points) are in the payload's own
drawing frame; :attr:`Payload.attachments` returns them relative to the COM, which is
the origin of the payload frame ``{o}`` used by the statics (paper Fig. 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Attachment", "Payload"]


@dataclass(frozen=True)
class Attachment:
    """Where a cable is pinned: a vertex, a point on an edge, or a free point.

    ``kind`` is ``"vertex"`` (``index``), ``"edge"`` (``index`` of the edge from vertex
    ``index`` to ``index + 1`` and ``fraction`` in [0, 1] along it) or ``"point"``
    (``point``, drawing-frame coordinates).
    """

    kind: str
    index: int = 0
    fraction: float = 0.0
    point: tuple[float, float] = (0.0, 0.0)

    @classmethod
    def vertex(cls, index: int) -> Attachment:
        return cls("vertex", index=int(index))

    @classmethod
    def edge(cls, index: int, fraction: float) -> Attachment:
        return cls("edge", index=int(index), fraction=float(fraction))

    @classmethod
    def at(cls, x: float, y: float) -> Attachment:
        return cls("point", point=(float(x), float(y)))

    def resolve(self, outline: NDArray[np.float64]) -> NDArray[np.float64]:
        """Drawing-frame coordinates of this attachment on ``outline``."""
        k = len(outline)
        if self.kind == "point":
            return np.asarray(self.point, dtype=float)
        if not 0 <= self.index < k:
            raise ValueError(f"attachment {self.kind} index {self.index} outside 0..{k - 1}")
        if self.kind == "vertex":
            return outline[self.index].copy()
        if self.kind == "edge":
            if not 0.0 <= self.fraction <= 1.0:
                raise ValueError(f"attachment edge fraction must be in [0, 1], got {self.fraction}")
            a, b = outline[self.index], outline[(self.index + 1) % k]
            return a + self.fraction * (b - a)
        raise ValueError(f"unknown attachment kind {self.kind!r} (vertex, edge or point)")


@dataclass(frozen=True)
class Payload:
    """A polygonal payload. ``com`` need not be the area centroid (non-uniform density)."""

    outline: NDArray[np.float64]
    com: NDArray[np.float64]
    attachment_specs: tuple[Attachment, ...]

    def __post_init__(self) -> None:
        outline = np.asarray(self.outline, dtype=float)
        if outline.ndim != 2 or outline.shape[1] != 2 or len(outline) < 3:
            raise ValueError(f"payload outline must be (k >= 3, 2), got shape {outline.shape}")
        if not np.all(np.isfinite(outline)):
            raise ValueError("payload outline has non-finite coordinates")
        com = np.asarray(self.com, dtype=float).reshape(-1)
        if com.shape != (2,) or not np.all(np.isfinite(com)):
            raise ValueError(f"payload com must be two finite numbers, got {self.com!r}")
        object.__setattr__(self, "outline", outline)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "attachment_specs", tuple(self.attachment_specs))
        for spec in self.attachment_specs:
            spec.resolve(outline)  # validates indices and fractions

    @property
    def attachments(self) -> NDArray[np.float64]:
        """Attachment points ``(m, 2)`` in the payload frame, relative to the COM."""
        if not self.attachment_specs:
            return np.zeros((0, 2))
        return np.array([s.resolve(self.outline) for s in self.attachment_specs]) - self.com

    @property
    def outline_about_com(self) -> NDArray[np.float64]:
        """Outline vertices relative to the COM (payload frame)."""
        return self.outline - self.com

    def with_attachments(self, specs: ArrayLike | tuple[Attachment, ...]) -> Payload:
        """A copy with other attachment specifications."""
        return Payload(self.outline, self.com, tuple(specs))

    def world_outline(self, pose: ArrayLike) -> NDArray[np.float64]:
        """Outline in world coordinates for the COM pose ``(x, y, phi)``."""
        x, y, phi = np.asarray(pose, dtype=float)
        c, s = np.cos(phi), np.sin(phi)
        R = np.array([[c, -s], [s, c]])
        return self.outline_about_com @ R.T + np.array([x, y])

    def perimeter_points(self, s: ArrayLike) -> NDArray[np.float64]:
        """Points ``(..., 2)`` about the COM at arclength fraction ``s in [0, 1]`` of the
        outline (0 and 1 are vertex 0), the parameterisation the design optimiser uses."""
        s = np.asarray(s, dtype=float)
        pts = np.vstack([self.outline, self.outline[:1]])
        seg = np.hypot(*np.diff(pts, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
        t = np.clip(s, 0.0, 1.0)
        i = np.clip(np.searchsorted(cum, t, side="right") - 1, 0, len(seg) - 1)
        frac = (t - cum[i]) / (cum[i + 1] - cum[i])
        return pts[i] + frac[..., None] * (pts[i + 1] - pts[i]) - self.com
