"""Orientations of a spatial payload: rotation vectors, with conversions and checks.

A spatial pose is ``(x, y, z, r_x, r_y, r_z)``: the COM and the rotation vector ``r``
(axis times angle, ``R = exp([r])``). Why a rotation vector and not a quaternion: it has
the twist's dimension (a pose and its velocity have 6 numbers, like the wrench), it is
minimal (no unit-norm constraint a policy or an optimiser could break), its components
are small and smooth for the orientations a cable robot reaches (|angle| well below pi)
and a planar path's ``phi`` is its ``r_z``. Quaternions are accepted where paths come
from outside (:func:`rotvecs_from_quaternions`) and checked for unit norm.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

__all__ = ["UNIT_TOL", "matrices_from_rotvecs", "rotvecs_from_matrices",
           "rotvecs_from_quaternions"]

#: a quaternion whose norm differs from 1 by more than this is not a rotation
UNIT_TOL = 1e-3


def matrices_from_rotvecs(r: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` of rotation vectors ``(..., 3)``."""
    r = np.asarray(r, dtype=float)
    return Rotation.from_rotvec(r.reshape(-1, 3)).as_matrix().reshape(*r.shape[:-1], 3, 3)


def rotvecs_from_matrices(R: ArrayLike, what: str = "rotation matrices") -> NDArray[np.float64]:
    """Rotation vectors ``(..., 3)`` of rotation matrices ``(..., 3, 3)``; a ValueError
    naming the first one that is not a rotation (not orthonormal, or a reflection)."""
    R = np.asarray(R, dtype=float)
    if R.ndim < 2 or R.shape[-2:] != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"{what} must be finite (..., 3, 3) arrays, got shape {R.shape}")
    flat = R.reshape(-1, 3, 3)
    err = np.abs(flat @ np.swapaxes(flat, 1, 2) - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero((err > UNIT_TOL) | (np.linalg.det(flat) < 0))
    if bad.size:
        raise ValueError(f"{what}[{int(bad[0])}] is not a rotation (R R^T - I = "
                         f"{err[bad[0]]:.3g}, det = {np.linalg.det(flat[bad[0]]):.3g})")
    return Rotation.from_matrix(flat).as_rotvec().reshape(*R.shape[:-2], 3)


def rotvecs_from_quaternions(q: ArrayLike, what: str = "quaternions") -> NDArray[np.float64]:
    """Rotation vectors ``(..., 3)`` of unit quaternions ``(..., 4)`` in scalar-last order
    ``(x, y, z, w)`` (scipy's); a ValueError naming the first row that is not finite or whose
    norm is off 1 by more than :data:`UNIT_TOL` (it is not a rotation)."""
    q = np.asarray(q, dtype=float)
    if q.ndim < 1 or q.shape[-1] != 4:
        raise ValueError(f"{what} must have shape (..., 4) = (x, y, z, w), got {q.shape}")
    flat = q.reshape(-1, 4)
    finite = np.all(np.isfinite(flat), axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ValueError(f"{what}[{i}] is not finite: {flat[i].tolist()}")
    norm = np.linalg.norm(flat, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > UNIT_TOL)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{what}[{i}] has norm {norm[i]:.6g}, not 1: not a rotation")
    return Rotation.from_quat(flat / norm[:, None]).as_rotvec().reshape(*q.shape[:-1], 3)
