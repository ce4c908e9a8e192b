"""Spatial payload trajectories: ``(T, 6)`` arrays of poses ``(x, y, z, r_x, r_y, r_z)``
(the COM and the rotation vector, :mod:`cable_envs.model.rotations`) at a fixed ``dt``.

The family mirrors the planar one (:mod:`cable_envs.trajectories`): named paths
(:data:`SPATIAL_NAMED`: lifts, a turn in place, helices, fast paths), random smooth paths
from a seed (:func:`random_smooth_spatial`, three harmonics per axis inside the middle of
the arena, speed and turn rate bounded by construction) and random hard ones
(:func:`draw_hard_spatial`). The named paths are sized for the IPAnema-sized frame of the
built-in spatial teams (arena about 5 m x 3.6 m x 2.4 m around ``(0, 0, 2)``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from .trajectories import check_pace, draw_pace

__all__ = ["SPATIAL_NAMED", "SPATIAL_N_PARAMS", "draw_hard_spatial", "helix", "lift",
           "random_batch_spatial", "random_smooth_spatial", "waypoints_spatial"]

H = 3  # harmonics per axis
SPATIAL_N_PARAMS = 6 + 6 * 3 * H  # centre (6) + per axis (weight, frequency, phase) x H
#: the largest tilt (rotation about x or y) of a random path, rad: a cable robot's payload
#: tilts far less than it turns about the vertical
MAX_TILT = 0.2


def lift(start: ArrayLike, end: ArrayLike, T: int = 100) -> NDArray[np.float64]:
    """Straight from ``start`` to ``end`` (poses ``(6,)``), the rotation by slerp."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    s = np.linspace(0.0, 1.0, int(T))
    rot = Slerp([0.0, 1.0], Rotation.from_rotvec([a[3:], b[3:]]))(s).as_rotvec()
    return np.column_stack([a[:3] + s[:, None] * (b[:3] - a[:3]), rot])


def helix(center: ArrayLike = (0.0, 0.0), radius: float = 1.2, z: tuple[float, float] = (1.2, 2.8),
          T: int = 100, turns: float = 1.0, yaw: float = 0.3, tilt: float = 0.1
          ) -> NDArray[np.float64]:
    """A helix about the vertical through ``center`` rising over ``z``, the payload yawing
    ``yaw * sin`` and tilting ``tilt * cos`` once per turn."""
    t = np.linspace(0.0, 2 * np.pi * turns, int(T))
    cx, cy = center
    return np.column_stack([cx + radius * np.sin(t), cy + radius * (1 - np.cos(t)) - radius,
                            np.linspace(z[0], z[1], int(T)), tilt * np.sin(t), np.zeros_like(t),
                            yaw * np.sin(t)])


def waypoints_spatial(points: ArrayLike, T: int = 100) -> NDArray[np.float64]:
    """Through ``points (k, 6)`` and back to the first, evenly in time, the rotations by
    slerp between neighbours."""
    p = np.asarray(points, dtype=float)
    p = np.vstack([p, p[:1]])
    s = np.linspace(0.0, len(p) - 1, int(T))
    knots = np.arange(len(p), dtype=float)
    pos = np.column_stack([np.interp(s, knots, p[:, c]) for c in range(3)])
    rot = Slerp(knots, Rotation.from_rotvec(p[:, 3:]))(s).as_rotvec()
    return np.column_stack([pos, rot])


SPATIAL_NAMED: dict[str, Callable[..., NDArray[np.float64]]] = {
    "lift": lambda T=100: lift([-1.0, -0.6, 1.2, 0.0, 0.0, 0.0], [1.0, 0.6, 2.6, 0.0, 0.0, 0.4], T),
    "turn": lambda T=80: lift([0.0, 0.0, 2.0, 0.0, 0.0, -0.5], [0.3, 0.0, 2.1, 0.1, 0.0, 0.5], T),
    "helix": lambda T=100: helix(T=T),
    # hard: fast for the robots' speed (two turns of a wider helix, sharp corners)
    "fast_helix": lambda T=50: helix(radius=1.5, turns=2.0, T=T, yaw=0.4, tilt=0.15),
    "fast_zigzag": lambda T=40: waypoints_spatial(
        [[-1.8, -1.2, 1.2, 0.1, 0.0, 0.3], [1.8, -1.0, 2.6, 0.0, 0.1, -0.3],
         [1.6, 1.2, 1.4, -0.1, 0.0, 0.4], [-1.6, 1.1, 2.8, 0.0, -0.1, -0.4]], T),
}


def random_batch_spatial(params: NDArray, T: int, dt: float, arena, max_speed: ArrayLike = 0.2,
                         max_turn_rate: ArrayLike = 0.5, max_rotation: float = np.pi / 4,
                         tempo: ArrayLike = 1.0) -> NDArray[np.float64]:
    """Random smooth spatial paths ``(B, T, 6)`` from parameter rows ``params (B,
    SPATIAL_N_PARAMS)`` in ``[0, 1)``: per axis a centre near the arena's and three
    harmonics; the COM's speed stays within ``max_speed`` (m/s), each rotation component's
    rate within ``max_turn_rate`` (rad/s), the yaw within ``max_rotation`` and the tilts
    within :data:`MAX_TILT`. ``max_speed``, ``max_turn_rate`` and ``tempo`` are scalars or
    one value per row."""
    p = np.asarray(params, dtype=float)
    B = len(p)
    lo = np.asarray(arena, dtype=float)[0::2]
    hi = np.asarray(arena, dtype=float)[1::2]
    half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
    speed = np.broadcast_to(np.asarray(max_speed, dtype=float), (B,))
    turn = np.broadcast_to(np.asarray(max_turn_rate, dtype=float), (B,))
    tempo_ = np.broadcast_to(np.asarray(tempo, dtype=float), (B,))
    limit = np.array([np.nan, np.nan, np.nan, MAX_TILT, MAX_TILT, max_rotation])
    t = np.arange(int(T)) * dt
    duration = (T - 1) * dt
    out = np.empty((B, int(T), 6))
    for axis in range(6):
        base = 6 + axis * 3 * H
        w = p[:, base:base + H]
        om = (2 * np.pi * tempo_[:, None] * (0.25 + 0.75 * p[:, base + H:base + 2 * H])
              * np.arange(1, H + 1) / duration)
        ph = 2 * np.pi * p[:, base + 2 * H:base + 3 * H]
        wsum, dsum = w.sum(axis=1), (w * om).sum(axis=1)
        if axis < 3:
            c = mid[axis] + 0.3 * half[axis] * (2 * p[:, axis] - 1)
            amp = np.minimum(0.5 * (0.7 * half[axis] - np.abs(c - mid[axis])),
                             speed / np.sqrt(3.0) * wsum / dsum)
        else:
            c = 0.5 * limit[axis] * (2 * p[:, axis] - 1)
            amp = np.minimum(0.5 * (limit[axis] - np.abs(c)), turn * wsum / dsum)
        a = (amp / wsum)[:, None] * w
        wave = np.sin(om[:, :, None] * t + ph[:, :, None]) - np.sin(ph)[:, :, None]
        out[:, :, axis] = c[:, None] + np.einsum("bh,bht->bt", a, wave)
    return out


def random_smooth_spatial(seed: int | np.random.Generator | None = None, T: int = 100,
                          dt: float = 0.1, arena=(-2.5, 2.5, -1.8, 1.8, 0.8, 3.2),
                          max_speed=0.2, max_turn_rate=0.5, max_rotation: float = np.pi / 4,
                          tempo=1.0) -> NDArray[np.float64]:
    """One random smooth spatial path from ``seed`` (see :func:`random_batch_spatial`);
    a pace given as a ``(lo, hi)`` range is drawn once (:func:`cable_envs.trajectories.draw_pace`)."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    params = rng.random(SPATIAL_N_PARAMS)[None]
    speed, turn, tempo_ = draw_pace(rng, check_pace(max_speed, "max_speed"),
                                    check_pace(max_turn_rate, "max_turn_rate"),
                                    check_pace(tempo, "tempo"))
    return random_batch_spatial(params, T, dt, arena, speed, turn, max_rotation, tempo_)[0]


def draw_hard_spatial(rng: np.random.Generator, eight: bool | None = None) -> NDArray[np.float64]:
    """A random path of the hard kind: a fast helix (``eight``, the planar family's
    name for its fast closed curve) or fast waypoints through the arena's four quadrants
    at alternating heights, sizes, turns and length drawn from ``rng``."""
    if eight is None:
        eight = bool(rng.random() < 0.5)
    if eight:
        return helix(rng.uniform(-0.2, 0.2, 2), rng.uniform(1.1, 1.5),
                     tuple(np.sort(rng.uniform(1.1, 2.9, 2))), int(rng.integers(40, 56)),
                     turns=rng.uniform(1.5, 2.5), yaw=rng.uniform(0.2, 0.45) * rng.choice([-1, 1]),
                     tilt=rng.uniform(0.05, 0.15))
    quadrants = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    xy = quadrants[rng.permutation(4)] * rng.uniform([1.2, 0.8], [1.8, 1.2], (4, 2))
    z = np.where(np.arange(4) % 2 == 0, rng.uniform(1.1, 1.5, 4), rng.uniform(2.4, 2.9, 4))
    rot = np.column_stack([rng.uniform(-0.12, 0.12, (4, 2)),
                           rng.uniform(0.2, 0.45, 4) * np.where(np.arange(4) % 2 == 0, 1, -1)])
    return waypoints_spatial(np.column_stack([xy, z, rot]), int(rng.integers(35, 46)))
