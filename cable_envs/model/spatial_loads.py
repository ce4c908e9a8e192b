"""Loads on a spatial payload: gravity along any direction (``-z`` for a lifted load), an
external wrench, the payload's mass and (isotropic) inertia, the cables' limits.

The required wrench is in the **world frame** (as the spatial pulling map,
:mod:`cable_envs.model.spatial_kernels`), moments about the COM:
``w = [m (a - g) - f_ext ; I alpha - tau_ext]``. The inertia is isotropic, ``I = i E``
(a payload treated as a sphere of gyration), so ``w x I w = 0`` and no orientation enters;
the angular velocity and acceleration come from the path's rotations by central
differences of ``log(R_{k+1} R_k^T)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from .loads import Loads

__all__ = ["STANDARD_GRAVITY", "SpatialLoads"]

#: what ``gravity = "down"`` means, m/s^2
STANDARD_GRAVITY = 9.81


@dataclass(frozen=True, eq=False)
class SpatialLoads(Loads):
    """:class:`~cable_envs.model.loads.Loads` in space: ``gravity (3,)`` m/s^2, ``external
    (6,)`` (N, N m, world frame), ``inertia`` the isotropic moment of inertia (kg m^2).
    Friction is a floor's, which a spatial payload has not: it must be 0."""

    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # type: ignore[assignment]
    external: tuple[float, ...] = (0.0,) * 6

    def __post_init__(self) -> None:
        for name, k in (("gravity", 3), ("external", 6)):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (k,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be {k} finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if self.friction != 0:
            raise ValueError("friction is a floor's: a spatial payload hangs in its cables")
        # the planar checks of mass, inertia and tension (gravity and external already
        # checked with their spatial lengths)
        g, e = self.gravity, self.external
        object.__setattr__(self, "gravity", (0.0, 0.0))
        object.__setattr__(self, "external", (0.0, 0.0, 0.0))
        try:
            super().__post_init__()
        finally:
            object.__setattr__(self, "gravity", g)
            object.__setattr__(self, "external", e)

    @property
    def moves_mass(self) -> bool:
        return self.mass > 0 or self.inertia > 0 or any(self.external)

    def required_wrench(self, poses: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """The wrench ``(T, 6)`` (world frame) the cables must produce along ``poses (T, 6)``
        at time step ``dt`` (see the module)."""
        p = np.asarray(poses, dtype=float)
        T = len(p)
        acc = np.zeros((T, 3))
        alpha = np.zeros((T, 3))
        if T >= 3:
            acc[1:-1] = (p[2:, :3] - 2 * p[1:-1, :3] + p[:-2, :3]) / (dt * dt)
            acc[0], acc[-1] = acc[1], acc[-2]
        if T >= 2 and self.inertia > 0:
            rot = Rotation.from_rotvec(p[:, 3:])
            omega = (rot[1:] * rot[:-1].inv()).as_rotvec() / dt  # (T - 1,) between poses
            if T >= 3:
                alpha[1:-1] = (omega[1:] - omega[:-1]) / dt
                alpha[0], alpha[-1] = alpha[1], alpha[-2]
        g, ext = np.asarray(self.gravity), np.asarray(self.external)
        force = self.mass * (acc - g) - ext[:3]
        moment = self.inertia * alpha - ext[3:]
        return np.hstack([force, moment])

    def fingerprint_data(self) -> dict | None:
        if self == SpatialLoads():
            return None
        d = {"mass": self.mass, "inertia": self.inertia, "gravity": list(self.gravity),
             "external": list(self.external)}
        if self.tension is not None:
            d["tension"] = self.tension.tolist()
        return d
