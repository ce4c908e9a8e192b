"""The held-out family: test paths unlike the training ones, for the final report only.

``heldout:<k>`` (an evaluation-trajectory spec of the benchmark, never of a training
config's ``[eval]``, which refuses it) is path ``k`` of a family drawn from its own
reserved seed range (:data:`HELDOUT_SEED_BASE` + k, away from every training,
demonstration, validation and test stream). Four kinds, ``k % 4``:

==========  =================================================================
``corners`` a polyline through 3-6 random points with sharp corners, at a constant
            pace of 0.3-0.8 m/s (no smoothing: the heading jumps at each corner)
``spiral``  an Archimedean spiral out from (or in to) the centre, 0.2-0.6 m/s,
            turning the payload as it goes
``sweep``   a long slow raster sweep (boustrophedon) at 0.05-0.15 m/s
``fast``    a random smooth path at the top of the paces, 0.5-0.8 m/s
==========  =================================================================

Lengths are 40 to 200 poses (``dt = 0.1`` s), sized for the ``paper`` arena (the COM within
+-0.4 m). The benchmark's ``--seeds`` give the starts: seed 0 mid-stroke, the others
anywhere on the strokes. The protocol is in ``docs/protocol.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cable_envs.trajectories import random_smooth
from training.protocol.seeds import HELDOUT_SEED_BASE

__all__ = ["HELDOUT_KINDS", "family_path",
           "heldout_path"]

HELDOUT_KINDS = ("corners", "spiral", "sweep", "fast")
DT = 0.1


def _along(points: NDArray, speed: float, dt: float = DT) -> NDArray:
    """Constant-speed poses along a polyline of ``(x, y)`` points (corners kept sharp)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(s[-1] / (speed * dt)) + 1)
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, points[:, 0]), np.interp(u, s, points[:, 1])])


def heldout_path(k: int) -> NDArray[np.float64]:
    """Path ``k`` of the held-out family ``(T, 3)``, 40 <= T <= 200 (see the module)."""
    return family_path(k, HELDOUT_SEED_BASE, "heldout")


def family_path(k: int, seed_base: int, what: str = "family") -> NDArray[np.float64]:
    """Path ``k`` of the family's kinds drawn from ``seed_base + k`` (:func:`heldout_path`
    is the held-out draw; ``validation_family:<k>`` the validation one)."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise ValueError(f"{what}: k must be an integer >= 0, got {k!r}")
    rng = np.random.default_rng(seed_base + int(k))
    kind = HELDOUT_KINDS[k % 4]
    T = int(rng.integers(40, 201)) if kind != "sweep" else int(rng.integers(150, 201))  # long
    if kind == "fast":
        return random_smooth(rng, T, DT, (-1.0, 1.0, -1.0, 1.0), float(rng.uniform(0.5, 0.8)),
                             float(rng.uniform(0.6, 1.2)), tempo=float(rng.uniform(1.5, 2.5)))
    if kind == "corners":
        pts = rng.uniform(-0.35, 0.35, (int(rng.integers(3, 7)), 2))
        xy = _along(pts, float(rng.uniform(0.3, 0.8)))
    elif kind == "spiral":
        turns, r_max = rng.uniform(1.0, 2.5), rng.uniform(0.25, 0.38)
        a = np.linspace(0.0, 2 * np.pi * turns, 4000)
        r = r_max * a / a[-1]
        pts = np.column_stack([r * np.cos(a), r * np.sin(a)])
        if rng.random() < 0.5:
            pts = pts[::-1]
        xy = _along(pts, float(rng.uniform(0.2, 0.6)))
    else:  # sweep
        rows = int(rng.integers(3, 6))
        ys = np.linspace(-0.3, 0.3, rows)
        pts = np.concatenate([[[-0.35 if i % 2 == 0 else 0.35, y], [0.35 if i % 2 == 0 else -0.35, y]]
                              for i, y in enumerate(ys)])
        xy = _along(pts, float(rng.uniform(0.05, 0.15)))
    # at its pace: cut to T poses when longer (a part of the path), stretched (slower) to 40
    # when shorter
    if len(xy) > T:
        xy = xy[:T]
    if len(xy) < 40:
        u = np.linspace(0, len(xy) - 1, 40)
        xy = np.column_stack([np.interp(u, np.arange(len(xy)), xy[:, 0]),
                              np.interp(u, np.arange(len(xy)), xy[:, 1])])
    t = np.arange(len(xy)) * DT
    phi = rng.uniform(0.2, 0.5) * np.sin(2 * np.pi * rng.uniform(0.05, 0.2) * t + rng.uniform(0, 6.28))
    return np.column_stack([xy, phi])
