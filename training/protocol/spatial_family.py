"""The held-out and validation families for a spatial payload: the planar family's four
kinds (:mod:`training.protocol.heldout`) in space, sized by the scenario's arena.

==========  =================================================================
``corners`` a polyline through 3-6 random points of the arena's middle, at a constant
            pace of 0.3-0.8 m/s, the yaw stepping at each corner
``helix``   a helix of 1-2.5 turns at a random height range, 0.2-0.6 m/s
``sweep``   a long slow raster sweep at a random height, 0.1-0.25 m/s
``fast``    a random smooth path at the top of the paces, 0.5-0.8 m/s
==========  =================================================================

Every path tilts a little (|r_x|, |r_y| <= 0.12 rad) and yaws up to 0.5 rad; lengths are
40 to 200 poses at ``dt = 0.1`` s. The seeds are the planar family's (the same reserved
ranges), so a spatial and a planar path ``k`` come from the same draw stream.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cable_envs.spatial_trajectories import helix, random_smooth_spatial

__all__ = ["SPATIAL_KINDS", "spatial_family_path"]

SPATIAL_KINDS = ("corners", "helix", "sweep", "fast")
DT = 0.1


def _along(points: NDArray, speed: float) -> NDArray:
    """Positions ``(T, 3)`` along the polyline ``points`` at a constant ``speed``."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.arange(0.0, s[-1], speed * DT)
    return np.column_stack([np.interp(u, s, points[:, c]) for c in range(3)])


def spatial_family_path(k: int, seed_base: int, arena, what: str = "family"
                        ) -> NDArray[np.float64]:
    """Path ``k`` ``(T, 6)`` of the spatial family drawn from ``seed_base + k`` inside
    ``arena = (xmin, xmax, ymin, ymax, zmin, zmax)`` (its middle 70%)."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise ValueError(f"{what}: k must be an integer >= 0, got {k!r}")
    rng = np.random.default_rng(seed_base + int(k))
    a = np.asarray(arena, dtype=float)
    mid, half = 0.5 * (a[0::2] + a[1::2]), 0.35 * (a[1::2] - a[0::2])
    kind = SPATIAL_KINDS[k % 4]
    T = int(rng.integers(40, 201)) if kind != "sweep" else int(rng.integers(150, 201))
    if kind == "fast":
        return random_smooth_spatial(rng, T, DT, arena, float(rng.uniform(0.5, 0.8)),
                                     float(rng.uniform(0.3, 0.6)), tempo=float(rng.uniform(1.5, 2.5)))
    if kind == "helix":
        r = float(rng.uniform(0.5, 0.9)) * half[:2].min()
        z = np.sort(mid[2] + rng.uniform(-1.0, 1.0, 2) * half[2])
        turns = float(rng.uniform(1.0, 2.5))
        length = np.hypot(2 * np.pi * r * turns, z[1] - z[0])
        T = int(np.clip(length / (rng.uniform(0.2, 0.6) * DT), 40, 200))
        p = helix(mid[:2] + rng.uniform(-0.3, 0.3, 2) * (half[:2] - r), r, tuple(z), T, turns,
                  yaw=float(rng.uniform(0.2, 0.5)), tilt=float(rng.uniform(0.03, 0.12)))
        return p
    if kind == "corners":
        pts = mid + rng.uniform(-1.0, 1.0, (int(rng.integers(3, 7)), 3)) * half
        xyz = _along(pts, float(rng.uniform(0.3, 0.8)))
    else:  # sweep, at one height
        rows = int(rng.integers(3, 6))
        ys = np.linspace(-half[1], half[1], rows) + mid[1]
        z = mid[2] + float(rng.uniform(-0.8, 0.8)) * half[2]
        x0, x1 = mid[0] - half[0], mid[0] + half[0]
        pts = np.concatenate([[[x0 if i % 2 == 0 else x1, y, z], [x1 if i % 2 == 0 else x0, y, z]]
                              for i, y in enumerate(ys)])
        xyz = _along(pts, float(rng.uniform(0.1, 0.25)))
    if len(xyz) > T:
        xyz = xyz[:T]
    if len(xyz) < 40:
        u = np.linspace(0, len(xyz) - 1, 40)
        xyz = np.column_stack([np.interp(u, np.arange(len(xyz)), xyz[:, c]) for c in range(3)])
    t = np.arange(len(xyz)) * DT
    w = 2 * np.pi * rng.uniform(0.05, 0.2, 3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    amp = np.array([rng.uniform(0.03, 0.12), rng.uniform(0.03, 0.12), rng.uniform(0.2, 0.5)])
    rot = amp * np.sin(w * t[:, None] + ph)
    return np.column_stack([xyz, rot])
