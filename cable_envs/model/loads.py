"""What the payload weighs and what the cables may pull: mass, inertia, gravity, floor
friction, an external wrench, and each cable's tension limits.

The **required wrench** is what the cables must produce on the payload so that it follows
its path: Newton-Euler, ``F = m (a - g) - F_ext + F_friction``, ``tau = I alpha - tau_ext +
tau_friction`` (world frame), returned in the payload frame of
:meth:`cable_envs.model.Scenario.pulling_map` (``P f = w``), forces in N and the moment in
N m about the COM.

- **Accelerations** come from the path at ``dt`` (the heading unwrapped first): the second
  central difference ``(p[t+1] - 2 p[t] + p[t-1]) / dt^2`` at every inner pose, the
  neighbouring pose's value at the two ends; velocities are central differences
  ``(p[t+1] - p[t-1]) / (2 dt)``, one-sided at the ends.
- **Friction** (a payload dragged on a floor): Coulomb's, coefficient ``mu``, normal load
  ``m g0`` (``g0 = 9.81`` m/s^2, the floor's gravity, which is not in the plane of motion).
  The force ``mu m g0`` opposes the COM's velocity; a matching torque ``mu m g0 rho``
  opposes the turning, ``rho = sqrt(I / m)`` the payload's radius of gyration (a uniform
  floor pressure turning about the COM). At rest (speed or turn rate below ``1e-9``) the
  friction is zero: static friction can take any value up to its bound, and zero is the
  value that asks the cables for least. A robot in a vertical plane (``gravity`` given)
  has no floor: giving both is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FLOOR_GRAVITY", "Loads", "check_wrench"]

#: the floor's gravity (m/s^2), the normal load of floor friction
FLOOR_GRAVITY = 9.81
_REST = 1e-9


@dataclass(frozen=True)
class Loads:
    """A payload's loads and its cables' limits (all optional; the default is the paper's
    massless payload with unlimited tensions ``[0, inf)``).

    Parameters
    ----------
    mass : float
        kg, >= 0.
    inertia : float
        kg m^2 about the COM, >= 0.
    gravity : (gx, gy)
        m/s^2, in the plane of motion (``(0, -9.81)`` for a vertical plane; zero for a
        table top).
    friction : float
        Coulomb coefficient against the floor, >= 0 (see the module).
    external : (fx, fy, tau)
        A constant external wrench on the payload, world frame (N, N, N m).
    tension : (m, 2) array or None
        Each cable's ``[f_min, f_max]`` in N (``0 <= f_min < f_max``, ``f_max`` may be
        inf); None: ``[0, inf)`` for every cable.
    """

    mass: float = 0.0
    inertia: float = 0.0
    gravity: tuple[float, float] = (0.0, 0.0)
    friction: float = 0.0
    external: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tension: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "friction"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name, k in (("gravity", 2), ("external", 3)):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (k,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be {k} finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if self.friction > 0 and any(self.gravity):
            raise ValueError("friction is a floor's, and gravity in the plane of motion means "
                             "there is no floor: give one or the other")
        if self.friction > 0 and self.mass == 0:
            raise ValueError("friction needs the payload's mass (its normal load is m g0)")
        if self.tension is not None:
            t = np.asarray(self.tension, dtype=float)
            if t.ndim != 2 or t.shape[1] != 2:
                raise ValueError(f"tension must be [f_min, f_max] per cable, got shape {t.shape}")
            bad = ~(np.isfinite(t[:, 0]) & (t[:, 0] >= 0) & (t[:, 0] < t[:, 1]))
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(f"tension of cable {i} must be 0 <= f_min < f_max, got "
                                 f"{t[i].tolist()}")
            object.__setattr__(self, "tension", t)

    @property
    def moves_mass(self) -> bool:
        """Whether the path asks the cables for anything (a mass, inertia or external wrench)."""
        return self.mass > 0 or self.inertia > 0 or any(self.external)

    @property
    def is_loaded(self) -> bool:
        """Whether there is anything to hold: a mass, inertia or external wrench, or
        tension limits (the envs' default reward is then the capacity margin)."""
        return self.moves_mass or self.tension is not None

    def limits(self, m: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(f_min, f_max)`` of ``m`` cables."""
        if self.tension is None:
            return np.zeros(m), np.full(m, np.inf)
        if len(self.tension) != m:
            raise ValueError(f"tension limits for {len(self.tension)} cables, the team has {m}")
        return self.tension[:, 0].copy(), self.tension[:, 1].copy()

    def required_wrench(self, poses: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """The wrench ``(T, 3)`` the cables must produce along ``poses (T, 3)`` at time
        step ``dt``, payload frame (see the module)."""
        p = np.array(poses, dtype=float)
        p[:, 2] = np.unwrap(p[:, 2])
        T = len(p)
        vel = np.zeros_like(p)
        acc = np.zeros_like(p)
        if T >= 2:
            vel[1:-1] = (p[2:] - p[:-2]) / (2 * dt)
            vel[0] = (p[1] - p[0]) / dt
            vel[-1] = (p[-1] - p[-2]) / dt
        if T >= 3:
            acc[1:-1] = (p[2:] - 2 * p[1:-1] + p[:-2]) / (dt * dt)
            acc[0], acc[-1] = acc[1], acc[-2]
        m, inertia = self.mass, self.inertia
        fx = m * (acc[:, 0] - self.gravity[0]) - self.external[0]
        fy = m * (acc[:, 1] - self.gravity[1]) - self.external[1]
        tau = inertia * acc[:, 2] - self.external[2]
        if self.friction > 0:
            normal = self.friction * m * FLOOR_GRAVITY
            speed = np.hypot(vel[:, 0], vel[:, 1])
            moving = speed > _REST
            # friction opposes the motion: the cables must pull the payload against it
            fx = fx + np.where(moving, normal * vel[:, 0] / np.maximum(speed, _REST), 0.0)
            fy = fy + np.where(moving, normal * vel[:, 1] / np.maximum(speed, _REST), 0.0)
            rho = np.sqrt(inertia / m)
            tau = tau + np.where(np.abs(vel[:, 2]) > _REST, normal * rho * np.sign(vel[:, 2]), 0.0)
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        return np.column_stack([c * fx + s * fy, -s * fx + c * fy, tau])

    def fingerprint_data(self) -> dict | None:
        """What the loads add to a scenario's fingerprint (None for the default: older
        fingerprints stay as they were)."""
        if self == Loads():
            return None
        d = {"mass": self.mass, "inertia": self.inertia, "gravity": list(self.gravity),
             "friction": self.friction, "external": list(self.external)}
        if self.tension is not None:
            d["tension"] = self.tension.tolist()
        return d

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Loads):
            return NotImplemented
        same = (self.mass, self.inertia, self.gravity, self.friction, self.external) == (
            other.mass, other.inertia, other.gravity, other.friction, other.external)
        if self.tension is None or other.tension is None:
            return same and self.tension is None and other.tension is None
        return same and np.array_equal(self.tension, other.tension)

    __hash__ = None  # type: ignore[assignment]


def check_wrench(wrench: ArrayLike, n: int, what: str = "wrench", dim: int = 3
                 ) -> NDArray[np.float64]:
    """A wrench batch ``(n, dim)`` (or one row ``(dim,)`` for every configuration), finite
    (``dim`` 3 for a planar payload, 6 for a spatial one)."""
    w = np.asarray(wrench, dtype=float)
    if w.ndim == 1:
        w = w[None]
    if w.ndim != 2 or w.shape[1] != dim or len(w) not in (1, n):
        parts = ("fx, fy, tau in the payload frame" if dim == 3
                 else "fx, fy, fz, tx, ty, tz in the world frame")
        raise ValueError(f"{what} must have shape ({n}, {dim}) or ({dim},) ({parts}), got "
                         f"{np.shape(wrench)}")
    if not np.all(np.isfinite(w)):
        i = int(np.argwhere(~np.isfinite(w))[0, 0])
        raise ValueError(f"{what} row {i} is not finite: {w[i].tolist()}")
    return np.ascontiguousarray(w)
