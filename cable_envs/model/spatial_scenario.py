"""A spatial scenario: robots pulling one rigid payload in SE(3) inside a box arena.

The same object as the planar :class:`~cable_envs.model.scenario.Scenario` (everything that
is not geometry is inherited: the team's ``q``, its bounds, the mobile bases' regions and
moves, the fingerprint), with ``pose_dim = wrench_dim = 6``: poses
``(x, y, z, r_x, r_y, r_z)`` (:mod:`cable_envs.model.rotations` says why a rotation
vector), a world-frame pulling map ``(6, m)`` and the compiled spatial kernels
(:mod:`cable_envs.model.spatial_kernels`). Its robots are spatial kinds (``space = 3``:
``gantry3d``, ``mast``, ``fixed3d``, ``arm3d``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import spatial_kernels
from .closure import Closure
from .loads import check_wrench
from .rotations import matrices_from_rotvecs
from .scenario import Evaluation, Scenario
from .spatial_loads import SpatialLoads
from .validation import as_finite_array

__all__ = ["SpatialScenario", "spatial_pulling_map"]


def spatial_pulling_map(poses: NDArray[np.float64], winches: NDArray[np.float64],
                        attachments: NDArray[np.float64], inv_lc: float) -> NDArray[np.float64]:
    """World-frame pulling maps ``(..., 6, m)`` from poses ``(..., 6)``, winches
    ``(..., m, 3)`` and payload-frame attachments ``(m, 3)`` about the COM (numpy; the
    kernels compute the same). Column ``j``: ``[u_j ; (R a_j) x u_j / l_c]``."""
    R = matrices_from_rotvecs(poses[..., 3:])
    r = np.einsum("...ik,jk->...ji", R, attachments)  # (..., m, 3) world lever arms
    d = winches - (poses[..., None, :3] + r)
    u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return np.concatenate([u, np.cross(r, u) * inv_lc], axis=-1).swapaxes(-1, -2)


@dataclass
class SpatialScenario(Scenario):
    """Robots pulling one payload in space; see the module. ``arena`` is
    ``(xmin, xmax, ymin, ymax, zmin, zmax)``; ``payload`` a
    :class:`~cable_envs.model.spatial_payload.SpatialPayload`; ``loads`` a
    :class:`~cable_envs.model.spatial_loads.SpatialLoads`."""

    pose_dim: ClassVar[int] = 6
    wrench_dim: ClassVar[int] = 6
    space: ClassVar[int] = 3

    arena: tuple[float, ...] = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)

    def __post_init__(self) -> None:
        for a in self.robots:
            if getattr(a, "space", 2) != 3:
                raise ValueError(f"scenario {self.name!r}: robot {a.name!r} is of the planar "
                                 f"kind {a.kind!r}; a spatial scenario takes spatial kinds "
                                 "(gantry3d, mast, fixed3d, arm3d)")
        if self.loads is None:
            self.loads = SpatialLoads()
        elif not isinstance(self.loads, SpatialLoads):
            raise ValueError(f"scenario {self.name!r}: a spatial payload's loads are "
                             "SpatialLoads (gravity in 3-D, a six-component external wrench)")
        super().__post_init__()

    def _check_arena(self) -> None:
        a = tuple(float(v) for v in self.arena)
        if len(a) != 6 or not (a[0] < a[1] and a[2] < a[3] and a[4] < a[5]):
            raise ValueError(f"scenario {self.name!r}: a spatial arena is (xmin, xmax, ymin, "
                             f"ymax, zmin, zmax) with each min < max, got {self.arena!r}")
        self.arena = a

    def _refresh(self) -> None:
        self._refresh_slices()
        att = self.payload.attachments
        self._attach = np.ascontiguousarray(att)
        self._inv_lc = 1.0 / float(max(np.abs(att).max(), 1e-3))
        self._rails = None
        m, d = len(self.robots), self.dof
        origin, cols = np.zeros((m, 3)), np.zeros((m, 2), dtype=np.int64)
        coef, ncol = np.zeros((m, 2, 3)), np.zeros(m, dtype=np.int64)
        turn, radius = np.full(m, -1, dtype=np.int64), np.zeros(m)
        dense = np.zeros((m, 3, d))
        for j, (a, sl) in enumerate(zip(self.robots, self._slices)):
            form = a.winch_form()
            if a.dof > 2:
                raise ValueError(f"robot {a.name!r}: a spatial winch takes at most two "
                                 f"variables, {a.kind} has {a.dof}")
            if form.turn >= 0:
                turn[j], radius[j] = sl.start + form.turn, form.radius
            M = np.asarray(form.coef, dtype=float).reshape(3, a.dof)
            origin[j] = form.origin
            dense[j, :, sl] = M
            ncol[j] = a.dof
            for c in range(a.dof):
                cols[j, c] = sl.start + c
                coef[j, c] = M[:, c]
        self._turning = bool(np.any(turn >= 0))
        self._wmap = (origin, cols, coef, ncol, turn, radius)
        self._dense = dense
        self._refresh_motion()

    # -------------------------------------------------------------- checks
    def check_poses(self, poses: ArrayLike, what: str = "poses") -> NDArray[np.float64]:  # type: ignore[override]
        """Validate spatial poses ``(..., 6) = (x, y, z, r_x, r_y, r_z)``: finite."""
        p = as_finite_array(poses, what)
        if p.ndim == 0 or p.shape[-1] != 6:
            raise ValueError(f"{what} must have shape (..., 6) = (x, y, z, r_x, r_y, r_z) for "
                             f"the spatial scenario {self.name!r}, got {p.shape}")
        return p

    # ------------------------------------------------------------ geometry
    def winch_positions_unchecked(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        b = np.asarray(b, dtype=float)
        w = self._wmap[0] + np.einsum("jkd,...d->...jk", self._dense, b)
        if self._turning:
            turn, radius = self._wmap[4], self._wmap[5]
            j = np.flatnonzero(turn >= 0)
            t = b[..., turn[j]]
            w[..., j, 0] += radius[j] * np.cos(t)
            w[..., j, 1] += radius[j] * np.sin(t)
        return w

    def attachment_world(self, pose: ArrayLike) -> NDArray[np.float64]:
        """World positions ``(..., m, 3)`` of the attachment points for COM poses."""
        p = self.check_poses(pose)
        R = matrices_from_rotvecs(p[..., 3:])
        return p[..., None, :3] + np.einsum("...ik,jk->...ji", R, self._attach)

    def pulling_map(self, pose: ArrayLike, base: ArrayLike) -> NDArray[np.float64]:
        """Pulling map ``(6, m)`` in the world frame, moments about the COM in N m per N
        (batched too): ``P f`` is the wrench of tensions ``f``. (The kernels scale the
        moment rows by ``1 / l_c``, which changes no TF.)"""
        p = self.check_poses(pose)
        return spatial_pulling_map(p, self.winch_positions(base), self._attach, 1.0)

    def _closure_unchecked(self, p, b, method="exact"):
        n_cfg, m = len(p), self.num_agents
        tf = np.empty(n_cfg)
        status = np.empty(n_cfg, dtype=np.int8)
        f = np.zeros((n_cfg, m))
        if method in ("exact", "simplex"):
            p = np.ascontiguousarray(p, dtype=float)
            b = np.ascontiguousarray(b, dtype=float)
            if self.dof == 0:
                b = np.zeros((len(b), 1))
            spatial_kernels.closure_of_spatial_team(p, b, self._wmap, self._attach,
                                                    self._inv_lc, method == "simplex", tf,
                                                    status, f)
            return tf, status, f
        from .closure import _evaluate

        tf, status, f, _ = _evaluate(self.pulling_map(p, b), method)
        return tf, status, f

    def _closure_rails4(self, poses, base):
        return None  # the four-cable closed forms are planar

    def evaluate(self, pose: ArrayLike, base: ArrayLike) -> Evaluation:
        """TF, closure, tensions and cable geometry of one configuration; ``cable_angles``
        are the cables' azimuths (winch to payload) in the world frame."""
        p = self.check_poses(pose)
        b = self.check_base(base)
        if p.shape != (6,) or b.shape != (self.base_dim,):
            raise ValueError(f"evaluate takes one pose (6,) and one base ({self.base_dim},)")
        tf, status, f = self._closure_unchecked(p[None], b[None])
        e = self.winch_positions(b)
        a = self.attachment_world(p)
        d = a - e
        return Evaluation(tf=float(tf[0]), status=Closure(int(status[0])), tensions=f[0],
                          winches=e, attachments_world=a,
                          cable_lengths=np.linalg.norm(d, axis=1),
                          cable_angles=np.arctan2(d[:, 1], d[:, 0]))

    # --------------------------------------------------------------- loads
    def _wrench_batch(self, poses, q, wrench, margin: bool):
        p = self.check_poses(poses).reshape(-1, 6)
        b = self.check_base(q, "q")
        b = b.reshape(int(np.prod(b.shape[:-1])), self.dof)
        n = max(len(p), len(b))
        if len(p) not in (1, n) or len(b) not in (1, n):
            raise ValueError(f"poses ({len(p)} rows) and q ({len(b)} rows) must match")
        w = check_wrench(wrench, n, dim=6)
        if margin and not np.all(np.isfinite(self._fmax)):
            raise ValueError(f"scenario {self.name!r}: the capacity margin needs finite tension "
                             "limits (give tension = [f_min, f_max] in the scenario file)")
        feas = np.zeros(n, dtype=bool)
        mg = np.full(n, -np.inf)
        f = np.full((n, self.num_cables), np.nan)
        for i in range(n):
            pi, bi, wi = p[0 if len(p) == 1 else i], b[0 if len(b) == 1 else i], w[
                0 if len(w) == 1 else i]
            sol = self._lp_tensions(pi, bi, wi)
            if sol is not None:
                feas[i], f[i] = True, sol
            if margin:
                mg[i] = self._margin(self.pulling_map(pi, bi), wi)
        return feas, mg, f

    def _margin(self, P: NDArray[np.float64], w: NDArray[np.float64]) -> float:
        """Signed distance (N; moments over ``l_c``) from ``w`` to the boundary of the
        zonotope ``{P f : f_min <= f <= f_max}`` (positive inside): the compiled facet
        kernel (:func:`cable_envs.model.spatial_kernels.capacity_margin`)."""
        scale = np.r_[np.ones(3), np.full(3, self._inv_lc)]  # moments over l_c, as planar
        return float(spatial_kernels.capacity_margin(
            np.ascontiguousarray(P * scale[:, None]), np.ascontiguousarray(w * scale),
            self._fmin, self._fmax))
