"""A scenario: robots + payload + arena, the object every other layer works with.

Base coordinates ("base" below) are the concatenation of every robot's decision
variables, in robot order. For a gantry-only scenario (the paper's) that is one
carriage travel ``l1`` per robot, so ``base`` has shape ``(m,)`` and batches ``(N, m)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import feasibility, kernels
from .closure import Closure
from .loads import Loads, check_wrench
from .payload import Payload
from .regions import first_outside, first_outside_box, project_rows
from .robots import Robot
from .validation import as_finite_array

__all__ = ["Evaluation", "Scenario", "pulling_map_from"]


def pulling_map_from(
    poses: NDArray[np.float64],
    winches: NDArray[np.float64],
    attachments: NDArray[np.float64],
    length_scale: float = 1.0,
) -> NDArray[np.float64]:
    """Pulling maps ``(..., 3, m)`` in the payload frame from poses ``(..., 3)``, world
    winch positions ``(..., m, 2)`` and payload-frame attachments ``(..., m, 2)``.

    Column ``i`` is ``[u_i ; r_i x u_i]``, ``u_i`` the unit vector from the attachment to
    the winch in ``{o}``. A cable shorter than ``LENGTH_TOL * length_scale`` gives a zero
    column, which the closure code classifies as degenerate.
    """
    c, s = np.cos(poses[..., 2])[..., None], np.sin(poses[..., 2])[..., None]
    ax, ay = attachments[..., 0], attachments[..., 1]
    wx = poses[..., 0, None] + c * ax - s * ay
    wy = poses[..., 1, None] + s * ax + c * ay
    dx, dy = winches[..., 0] - wx, winches[..., 1] - wy
    length = np.hypot(dx, dy)
    inv = np.where(length > kernels.LENGTH_TOL * length_scale, 1.0 / np.maximum(length, 1e-300),
                   0.0)
    ux = (c * dx + s * dy) * inv  # R^T u
    uy = (-s * dx + c * dy) * inv
    return np.stack([ux, uy, ax * uy - ay * ux], axis=-2)


@dataclass(frozen=True)
class Evaluation:
    """Everything about one configuration: TF, closure and the cable geometry."""

    tf: float
    status: Closure
    tensions: NDArray[np.float64]  # (m,), max 1; zeros without closure
    winches: NDArray[np.float64]  # (m, 2) world
    attachments_world: NDArray[np.float64]  # (m, 2) world
    cable_lengths: NDArray[np.float64]  # (m,)
    cable_angles: NDArray[np.float64]  # (m,) world angle of the cable, winch -> payload

    @property
    def closed(self) -> bool:
        return self.status == Closure.CLOSED


@dataclass
class Scenario:
    """Robots pulling one planar payload inside a rectangular arena.

    Parameters
    ----------
    robots : list of Robot
        One cable each, in order; their names must be unique.
    payload : Payload
        Its attachment specifications are matched to ``robots`` in order.
    arena : (xmin, xmax, ymin, ymax)
        Where the payload's COM may go (trajectories are validated against it).
    name : str
        Shown in figures and errors.
    loads : Loads or None
        The payload's mass, inertia, gravity, friction, external wrench and the cables'
        tension limits (:class:`~cable_envs.model.loads.Loads`); None: none (the paper's
        massless payload, tensions in ``[0, inf)``).
    """

    #: the pose's length ``(x, y, phi)`` and the wrench's ``(f_x, f_y, tau)``: a planar
    #: payload's (a spatial one, :class:`~cable_envs.model.spatial_scenario.SpatialScenario`,
    #: has 6 and 6)
    pose_dim: ClassVar[int] = 3
    wrench_dim: ClassVar[int] = 3
    #: the winches' dimension (2: the plane)
    space: ClassVar[int] = 2

    robots: list[Robot]
    payload: Payload
    arena: tuple[float, float, float, float] = (-1.0, 1.0, -1.0, 1.0)
    name: str = "scenario"
    loads: Loads | None = None
    _rails: tuple | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.robots = list(self.robots)
        names = [a.name for a in self.robots]
        if len(set(names)) != len(names):
            raise ValueError(f"scenario {self.name!r}: robot names must be unique, got {names}")
        m = len(self.robots)
        k = len(self.payload.attachment_specs)
        if k != m:
            raise ValueError(
                f"scenario {self.name!r}: {m} robots but {k} payload attachments; "
                "each robot needs exactly one attachment"
            )
        if m < 1:
            raise ValueError(f"scenario {self.name!r}: needs at least one robot")
        self._check_arena()
        if self.loads is None:
            self.loads = Loads()
        try:
            self._fmin, self._fmax = self.loads.limits(m)
        except ValueError as exc:
            raise ValueError(f"scenario {self.name!r}: {exc}") from None
        self._refresh()

    def _check_arena(self) -> None:
        xmin, xmax, ymin, ymax = (float(v) for v in self.arena)
        if not (xmin < xmax and ymin < ymax):
            raise ValueError(f"scenario {self.name!r}: arena must have xmin < xmax, ymin < ymax")
        self.arena = (xmin, xmax, ymin, ymax)

    def _refresh(self) -> None:
        self._refresh_slices()
        start = int(self._lo.size)
        rails = [a.rail() for a in self.robots]
        att = self.payload.attachments
        lc = float(max(np.abs(att).max(), 1e-3))
        if all(r is not None for r in rails):  # every robot on a rail: the rail kernels
            origin = np.ascontiguousarray([r[0] for r in rails], dtype=float)
            direction = np.ascontiguousarray([r[1] for r in rails], dtype=float)
            self._rails = (origin, direction)
        else:
            self._rails = None
        self._attach = np.ascontiguousarray(att)
        self._inv_lc = 1.0 / lc
        # the winch map (kernels.winch_at): w_j = origin_j + sum_c coef[j, c] q[cols[j, c]]
        # + radius_j (cos q[turn_j], sin q[turn_j]), from each kind's WinchForm
        m, d = len(self.robots), start
        origin, cols = np.zeros((m, 2)), np.zeros((m, 2), dtype=np.int64)
        coef, ncol = np.zeros((m, 2, 2)), np.zeros(m, dtype=np.int64)
        turn, radius = np.full(m, -1, dtype=np.int64), np.zeros(m)
        dense = np.zeros((m, 2, d))
        for j, (a, sl) in enumerate(zip(self.robots, self._slices)):
            form = a.winch_form()
            M = np.asarray(form.coef, dtype=float).reshape(2, a.dof)
            if a.dof > 2:
                raise ValueError(f"robot {a.name!r}: the winch map takes at most two "
                                 f"variables per robot, {a.kind} has {a.dof}")
            origin[j] = form.origin
            dense[j, :, sl] = M
            ncol[j] = a.dof
            for c in range(a.dof):
                cols[j, c] = sl.start + c
                coef[j, c] = M[:, c]
            if form.turn >= 0:
                turn[j], radius[j] = sl.start + form.turn, form.radius
        # a team without a turning term passes four arrays: its kernels compile no branch
        self._turning = bool(np.any(turn >= 0))
        self._wmap = (origin, cols, coef, ncol, turn, radius) if self._turning else (
            origin, cols, coef, ncol)
        self._dense = dense
        self._refresh_motion()

    def _refresh_slices(self) -> None:
        """Each robot's slice of ``q`` and the bounds of ``q``."""
        self._slices = []
        start = 0
        for a in self.robots:
            self._slices.append(slice(start, start + a.dof))
            start += a.dof
        lo, hi = zip(*(a.base_bounds() for a in self.robots))
        self._lo = np.concatenate(lo)
        self._hi = np.concatenate(hi)

    def _refresh_motion(self) -> None:
        """The move's layout (:attr:`motion_layout`) and the polygon regions."""
        d = self.dof
        # the move's layout: -1 a scalar coordinate, r >= 0 the x of planar robot r, -2 its y
        planar = np.full(d, -1, dtype=np.int64)
        planars = [(a, sl) for a, sl in zip(self.robots, self._slices) if a.planar]
        regions = [a.region_vertices() for a, _ in planars]
        k_max = max([len(v) for v in regions if v is not None] or [1])
        verts = np.zeros((max(len(planars), 1), k_max, 2))
        nv = np.zeros(max(len(planars), 1), dtype=np.int64)
        for r, ((a, sl), v) in enumerate(zip(planars, regions)):
            if a.dof != 2:
                raise ValueError(f"robot {a.name!r}: a planar kind has two variables (x, y), "
                                 f"{a.kind} has {a.dof}")
            planar[sl.start], planar[sl.start + 1] = r, -2
            if v is not None:
                verts[r, : len(v)], nv[r] = v, len(v)
        self._motion = (planar, verts, nv)
        #: (x coordinate j, region r) of each mobile base whose region is a polygon
        self._polygons = [(int(j), int(planar[j])) for j in np.flatnonzero(planar >= 0)
                          if nv[planar[j]] > 0]

    # ------------------------------------------------------------------ names
    @property
    def num_agents(self) -> int:
        """Number of robots (= cables) ``m``."""
        return len(self.robots)

    @property
    def num_robots(self) -> int:
        """Number of robots ``m`` (each pays out one cable)."""
        return len(self.robots)

    @property
    def num_cables(self) -> int:
        """Number of cables ``m``."""
        return len(self.robots)

    @property
    def robot_names(self) -> list[str]:
        return [a.name for a in self.robots]

    @property
    def dof(self) -> int:
        """Length of the team's configuration ``q`` (docs/design.md; ``base_dim`` is its old name)."""
        return int(self._lo.size)

    @property
    def q_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bounds of the team's configuration ``q`` (the same as :attr:`base_bounds`)."""
        return self.base_bounds

    @property
    def q_mid(self) -> NDArray[np.float64]:
        """The middle of every robot's stroke or region (the same as :meth:`mid_base`)."""
        return self.mid_base()

    @property
    def rail_frames(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """Every gantry's rail start ``(m, 2)`` and unit direction ``(m, 2)``, or None
        unless every robot is a gantry (what the compiled rail kernels take)."""
        return self._rails

    @property
    def winch_map(self) -> tuple[NDArray, ...]:
        """The winch map ``(origin (m, 2), cols (m, 2), coef (m, 2, 2), ncol (m,)[, turn
        (m,), radius (m,)])``: cable ``j``'s winch is ``origin[j] + sum(coef[j, c] *
        q[cols[j, c]] for c < ncol[j]) + radius[j] * (cos q[turn[j]], sin q[turn[j]])``
        (the last term only where ``turn[j] >= 0``; a team with no turning term, no arm,
        has only the first four arrays), assembled from each robot kind's
        :class:`~cable_envs.model.robots.WinchForm`. What the compiled kernels take for
        any team (:func:`cable_envs.model.kernels.winch_at`)."""
        return self._wmap

    @property
    def motion_layout(self) -> tuple[NDArray, NDArray, NDArray]:
        """How each coordinate of ``q`` moves: ``(planar (dof,), verts (R, k, 2), nv
        (R,))``. ``planar[j]`` is -1 for a scalar coordinate (a gantry's travel), ``r >= 0``
        at the x of the ``r``-th planar robot (a mobile base, moved by its planar speed)
        and -2 at its y; ``verts[r, :nv[r]]`` its polygon region (``nv = 0``: its box)."""
        return self._motion

    @property
    def robot_slices(self) -> list[slice]:
        """Each robot's coordinates in ``q``, in robot order (empty for a fixed winch)."""
        return list(self._slices)

    @property
    def movable_robots(self) -> list[Robot]:
        """The robots with decision variables (all but the fixed winches), in order."""
        return [a for a in self.robots if a.dof > 0]

    def speed_limits(self, v_max: float) -> NDArray[np.float64]:
        """Each coordinate's rate limit ``(dof,)`` when each winch may move at its robot's
        own ``v_max``, else the given default (:meth:`Robot.rate_limits`: a distance
        variable's is that speed, a mobile base's its planar speed, an arm's angle
        ``v_max / L``)."""
        out = np.empty(self.dof)
        for a, sl in zip(self.robots, self._slices):
            out[sl] = a.rate_limits(float(v_max if a.v_max is None else a.v_max))
        return out

    @property
    def has_polygons(self) -> bool:
        """Whether a mobile base's region is a polygon (not just its box)."""
        return bool(self._polygons)

    def project(self, q: ArrayLike) -> NDArray[np.float64]:
        """``q (..., dof)`` with every coordinate in its bounds and every mobile base in
        its region (the nearest point of it): a planner's candidate made admissible."""
        out = np.clip(np.array(q, dtype=float), self._lo, self._hi)
        if not self._polygons:
            return out
        _, verts, nv = self._motion
        flat = out.reshape(-1, self.dof)
        for j, r in self._polygons:
            project_rows(flat, j, self._lo[j], self._hi[j], self._lo[j + 1], self._hi[j + 1],
                         verts[r], nv[r])
        return out

    @property
    def inverse_length_scale(self) -> float:
        """``1 / l_c``, ``l_c`` the largest attachment offset: scales the moment rows of
        the pulling map so that TF does not depend on the payload's size."""
        return self._inv_lc

    @property
    def base_dim(self) -> int:
        """Length of the base-coordinate vector (``m`` for gantries only)."""
        return int(self._lo.size)

    @property
    def base_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper bounds ``(base_dim,)`` of the base coordinates."""
        return self._lo.copy(), self._hi.copy()

    @property
    def is_gantry_only(self) -> bool:
        """Whether every robot is a gantry (what the gantry-only envs serve)."""
        return all(a.kind == "gantry" for a in self.robots)

    @property
    def attachments(self) -> NDArray[np.float64]:
        """Attachment points ``(m, 2)`` in the payload frame, relative to the COM."""
        return self._attach.copy()

    def mid_base(self) -> NDArray[np.float64]:
        """Every robot in the middle of its range (mid-stroke for gantries, the centre of a
        mobile base's region)."""
        mid = 0.5 * (self._lo + self._hi)
        for a, sl in zip(self.robots, self._slices):
            mid[sl] = a.mid_base()
        return mid

    def fingerprint(self) -> str:
        """A digest of what the scenario *is* (robots, payload, arena), not of what it is
        called: a file and its copy under another name, or a built-in and its TOML, agree."""
        import dataclasses
        import hashlib
        import json

        def num(v):
            return [num(x) for x in v] if isinstance(v, (list, tuple, np.ndarray)) else (
                round(float(v), 12) if isinstance(v, (int, float, np.floating, np.integer))
                and not isinstance(v, bool) else v)

        # unset options (None) are left out, so adding one does not change old fingerprints
        robots = [{k: num(v) for k, v in dataclasses.asdict(r).items() if v is not None}
                  for r in self.robots]
        data = {"robots": robots, "outline": num(np.asarray(self.payload.outline).tolist()),
                "com": num(np.asarray(self.payload.com).tolist()),
                "attachments": num(self.attachments.tolist()), "arena": num(list(self.arena))}
        loads = self.loads.fingerprint_data()
        if loads is not None:  # a scenario without loads keeps the fingerprint it had
            data["loads"] = {k: v if k == "tension" else num(v) for k, v in loads.items()}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def with_payload(self, payload: Payload) -> Scenario:
        """A copy with another payload (e.g. other attachment points)."""
        return type(self)(self.robots, payload, self.arena, self.name, self.loads)

    # ------------------------------------------------------------- validation
    def check_base(self, base: ArrayLike, what: str = "base coordinates") -> NDArray[np.float64]:
        """Validate base coordinates ``(..., base_dim)``: finite and inside the bounds."""
        b = as_finite_array(base, what)
        if b.ndim == 0 or b.shape[-1] != self.base_dim:
            raise ValueError(
                f"{what} must have shape (..., {self.base_dim}) for scenario {self.name!r}, "
                f"got {b.shape}"
            )
        if self.base_dim == 0 or b.size == 0:  # a team of fixed winches: nothing to check
            return b
        flat = np.ascontiguousarray(b.reshape(-1, self.base_dim))
        row, j = first_outside_box(flat, self._lo, self._hi, 1e-9)
        if row >= 0:
            idx = (*np.unravel_index(row, b.shape[:-1]), j)
            raise ValueError(
                f"{what}[{', '.join(str(int(i)) for i in idx)}] = {b[tuple(idx)]:.6g} is outside "
                f"the range [{self._lo[j]:.6g}, {self._hi[j]:.6g}] of "
                f"{self._coordinate_name(j)}"
            )
        if not self._polygons:
            return b
        _, verts, nv = self._motion
        for j, r in self._polygons:
            i = first_outside(flat, j, verts[r], nv[r], 1e-9)
            if i >= 0:
                raise ValueError(
                    f"{what}: ({flat[i, j]:.6g}, {flat[i, j + 1]:.6g}) (row {i}) is outside the "
                    f"region of {self._coordinate_name(j).rsplit(' coordinate', 1)[0]}"
                )
        return b

    def _coordinate_name(self, j: int) -> str:
        for a, sl in zip(self.robots, self._slices):
            if sl.start <= j < sl.stop:
                return f"robot {a.name!r} ({a.kind}) coordinate {j - sl.start}"
        return f"coordinate {j}"

    @staticmethod
    def check_poses(poses: ArrayLike, what: str = "poses") -> NDArray[np.float64]:
        p = as_finite_array(poses, what)
        if p.ndim == 0 or p.shape[-1] != 3:
            raise ValueError(f"{what} must have shape (..., 3) = (x, y, phi), got {p.shape}")
        return p

    # -------------------------------------------------------------- geometry
    def winch_positions(self, base: ArrayLike) -> NDArray[np.float64]:
        """World positions ``(m, 2)`` (or ``(..., m, 2)``) of the cable exit points."""
        return self.winch_positions_unchecked(self.check_base(base))

    def winch_positions_unchecked(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`winch_positions` of ``b (..., dof)`` without checking it is admissible
        (for bounds of spaces: a region's box corners may lie outside its polygon)."""
        b = np.asarray(b, dtype=float)
        if self._rails is not None:
            origin, direction = self._rails
            return origin + b[..., :, None] * direction
        w = self._wmap[0] + np.einsum("jkd,...d->...jk", self._dense, b)
        if self._turning:
            _, _, _, _, turn, radius = self._wmap
            j = np.flatnonzero(turn >= 0)
            t = b[..., turn[j]]
            w[..., j, 0] += radius[j] * np.cos(t)
            w[..., j, 1] += radius[j] * np.sin(t)
        return w

    def attachment_world(self, pose: ArrayLike) -> NDArray[np.float64]:
        """World positions ``(..., m, 2)`` of the attachment points for COM poses."""
        p = self.check_poses(pose)
        c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
        ax, ay = self._attach[:, 0], self._attach[:, 1]
        x = p[..., 0, None] + c[..., None] * ax - s[..., None] * ay
        y = p[..., 1, None] + s[..., None] * ax + c[..., None] * ay
        return np.stack([x, y], axis=-1)

    def pulling_map(self, pose: ArrayLike, base: ArrayLike) -> NDArray[np.float64]:
        """Pulling map ``(3, m)`` in the payload frame (paper eq. 10-12), batched too.

        Column ``i`` is ``[u_i ; r_i x u_i]`` with ``u_i`` the unit vector from the
        attachment to the winch and ``r_i`` the attachment about the COM, both in ``{o}``.
        A zero-length cable gives a zero column (classified as degenerate).
        """
        p = self.check_poses(pose)
        return pulling_map_from(p, self.winch_positions(base), self._attach, 1.0 / self._inv_lc)

    # ------------------------------------------------------------ batched TF
    def closure(
        self, poses: ArrayLike, base: ArrayLike, method: str = "exact"
    ) -> tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.float64]]:
        """TF ``(N,)``, :class:`Closure` status ``(N,)`` and tensions ``(N, m)``.

        ``poses (N, 3)`` and ``base (N, base_dim)`` (either may be a single row, which is
        broadcast). This is the fast batched path: configurations go straight to TF in
        compiled code without building the pulling maps in Python.
        """
        p = self.check_poses(poses).reshape(-1, self.pose_dim)
        b = self.check_base(base)
        b = b.reshape(int(np.prod(b.shape[:-1])), self.base_dim)
        if len(p) != len(b):
            if len(p) == 1:
                p = np.broadcast_to(p, (len(b), self.pose_dim))
            elif len(b) == 1:
                b = np.broadcast_to(b, (len(p), self.base_dim))
            else:
                raise ValueError(f"poses ({len(p)} rows) and base ({len(b)} rows) must match")
        return self._closure_unchecked(p, b, method)

    def _closure_unchecked(self, p, b, method="exact"):
        n_cfg, m = len(p), self.num_agents
        tf = np.empty(n_cfg)
        status = np.empty(n_cfg, dtype=np.int8)
        f = np.zeros((n_cfg, m))
        if method == "exact":
            p = np.ascontiguousarray(p, dtype=float)
            b = np.ascontiguousarray(b, dtype=float)
            if self.dof == 0:
                b = np.zeros((len(b), 1))  # the kernel reads q[...] only where ncol > 0
            kernels.closure_of_team(p, b, self._wmap, self._attach, self._inv_lc, False,
                                    tf, status, f)
            return tf, status, f
        from .closure import _evaluate

        tf, status, f, _ = _evaluate(self.pulling_map(p, b), method)
        return tf, status, f

    def tension_factor(
        self, poses: ArrayLike, base: ArrayLike, method: str = "exact"
    ) -> NDArray[np.float64]:
        """TF ``(N,)`` float64 of configurations ``poses (N, 3)``, ``base (N, base_dim)``.

        Either may be a single row, broadcast over the other. ``-1`` where there is no
        wrench closure. For four gantries this runs the closed-form compiled kernel,
        which also validates the inputs on the fly (no pulling maps are materialised, no
        extra pass over the arrays).
        """
        if method == "exact":
            fast = self._closure_rails4(poses, base)
            if fast is not None:
                return fast[0]
        return self.closure(poses, base, method)[0]

    def _closure_rails4(self, poses: ArrayLike, base: ArrayLike):
        """``(tf, status)`` by a four-cable closed-form kernel (four rails, or any team of
        four cables with box regions), or None where it does not apply (other shapes, a
        polygon region) or an input is bad (the caller's checks then raise with the
        position of the bad value)."""
        if self.num_agents != 4 or self.dof == 0 or self._polygons:
            return None
        p = np.ascontiguousarray(poses, dtype=float)
        b = np.ascontiguousarray(base, dtype=float)
        if not (p.ndim == 2 and p.shape[1] == 3 and b.ndim == 2 and b.shape[1] == self.dof
                and len(p) in (1, len(b))):
            return None
        tf = np.empty(len(b))
        status = np.empty(len(b), dtype=np.int8)
        if self._rails is not None:
            origin, direction = self._rails
            n_bad = kernels.closure_of_rails4(p, b, origin, direction, self._lo, self._hi,
                                              self._attach, self._inv_lc, tf, status)
        else:
            n_bad = kernels.closure_of_team4(p, b, self._wmap, self._lo, self._hi,
                                             self._attach, self._inv_lc, tf, status)
        return (tf, status) if n_bad == 0 else None

    def tf_and_closure(self, pose: ArrayLike, base: ArrayLike) -> tuple[float, Closure]:
        """TF and :class:`Closure` of one configuration, the fast way (a few microseconds)."""
        fast = self._closure_rails4(np.asarray(pose, dtype=float).reshape(1, -1),
                                    np.asarray(base, dtype=float).reshape(1, -1))
        tf, status = fast if fast is not None else self.closure(pose, base)[:2]
        return float(tf[0]), Closure(int(status[0]))

    def evaluate(self, pose: ArrayLike, base: ArrayLike) -> Evaluation:
        """TF, closure, tensions and cable geometry of one configuration."""
        p = self.check_poses(pose)
        b = self.check_base(base)
        if p.shape != (3,) or b.shape != (self.base_dim,):
            raise ValueError(f"evaluate takes one pose (3,) and one base ({self.base_dim},)")
        tf, status, f = self._closure_unchecked(p[None], b[None])
        e = self.winch_positions(b)
        a = self.attachment_world(p)
        d = a - e
        return Evaluation(
            tf=float(tf[0]),
            status=Closure(int(status[0])),
            tensions=f[0],
            winches=e,
            attachments_world=a,
            cable_lengths=np.hypot(d[:, 0], d[:, 1]),
            cable_angles=np.arctan2(d[:, 1], d[:, 0]),
        )

    def joints(self, pose: ArrayLike, base: ArrayLike) -> list[NDArray[np.float64]]:
        """Each robot's joint vector ``q_i`` (base coordinates, ``theta2``, ``l3``) by IK."""
        b = self.check_base(base)
        a = self.attachment_world(self.check_poses(pose))
        return [ag.inverse_kinematics(b[sl], a[i])
                for i, (ag, sl) in enumerate(zip(self.robots, self._slices))]

    # ------------------------------------------------------------------ loads
    @property
    def tension_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each cable's ``(f_min (m,), f_max (m,))`` in N (``[0, inf)`` without limits)."""
        return self._fmin.copy(), self._fmax.copy()

    def required_wrench(self, poses: ArrayLike, dt: float) -> NDArray[np.float64]:
        """The wrench ``(T, 3)`` the cables must produce along the path ``poses (T, 3)`` at
        time step ``dt`` (payload frame, ``P f = w``; :mod:`cable_envs.model.loads` says how
        the accelerations and friction are computed)."""
        p = self.check_poses(poses)
        if p.ndim != 2 or len(p) < 1:
            raise ValueError(f"poses must be a path (T, {self.pose_dim}), got shape {p.shape}")
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number, got {dt!r}")
        return self.loads.required_wrench(p, float(dt))

    def _wrench_batch(self, poses, q, wrench, margin: bool):
        p = self.check_poses(poses).reshape(-1, self.pose_dim)
        b = self.check_base(q, "q")
        b = b.reshape(int(np.prod(b.shape[:-1])), self.dof)
        n = max(len(p), len(b))
        if len(p) != len(b):
            if len(p) == 1:
                p = np.broadcast_to(p, (n, self.pose_dim))
            elif len(b) == 1:
                b = np.broadcast_to(b, (n, self.dof))
            else:
                raise ValueError(f"poses ({len(p)} rows) and q ({len(b)} rows) must match")
        w = check_wrench(wrench, n, dim=self.wrench_dim)
        if margin and not np.all(np.isfinite(self._fmax)):
            raise ValueError(f"scenario {self.name!r}: the capacity margin needs finite tension "
                             "limits (give tension = [f_min, f_max] in the scenario file)")
        p = np.ascontiguousarray(p, dtype=float)
        b = np.ascontiguousarray(b, dtype=float)
        if self.dof == 0:
            b = np.zeros((n, 1))
        feas = np.empty(n, dtype=np.int8)
        mg = np.empty(n)
        f = np.empty((n, self.num_cables))
        if self.num_cables == 4 and np.all(np.isfinite(self._fmax)):  # the scalar fast path
            feasibility.wrench_analysis4(p, b, self._wmap, self._attach, self._inv_lc, w,
                                         self._fmin, self._fmax, feas, mg, f)
        else:
            feasibility.wrench_analysis(p, b, self._wmap, self._attach, self._inv_lc, w,
                                        self._fmin, self._fmax, margin, feas, mg, f)
        unknown = np.flatnonzero(feas == feasibility.FEAS_UNKNOWN)
        for i in unknown:  # m > 4 with an unbounded tension: decided by an LP
            feas[i] = self._lp_tensions(p[i], b[i], w[0 if len(w) == 1 else i]) is not None
        return feas.astype(bool), mg, f

    def feasible(self, poses: ArrayLike, q: ArrayLike, wrench: ArrayLike) -> NDArray[np.bool_]:
        """Whether the cables can produce ``wrench (N, 3)`` (payload frame; one row for
        all) at configurations ``poses (N, 3)``, ``q (N, dof)`` with every tension within
        its limits: exact for any number of cables (:mod:`cable_envs.model.feasibility`)."""
        return self._wrench_batch(poses, q, wrench, False)[0]

    def capacity_margin(self, poses: ArrayLike, q: ArrayLike, wrench: ArrayLike
                        ) -> NDArray[np.float64]:
        """The signed distance ``(N,)`` in N from ``wrench`` to the boundary of the wrench
        set the cables can produce within their limits (positive inside; moments divided by
        the characteristic length ``l_c``, see :attr:`inverse_length_scale`); ``-inf`` for a
        degenerate configuration. Needs finite limits."""
        return self._wrench_batch(poses, q, wrench, True)[1]

    def tensions(self, poses: ArrayLike, q: ArrayLike, wrench: ArrayLike,
                 method: str = "closed_form") -> NDArray[np.float64]:
        """The tension distribution ``(N, m)`` in N: tensions within the limits with
        ``P f = wrench``; NaN rows where none is found.

        ``method="closed_form"``, compiled: three cables' one solution, four cables' exact
        least-squares one (nearest the middle of the limits), Pott's improved closed-form
        method for more (sound; it may miss a few feasible configurations near the
        boundary: :mod:`cable_envs.model.feasibility`). ``method="lp"``: the exact
        reference by HiGHS, the tensions nearest the middle of the limits in the largest
        deviation (every feasible row gets one; slow: one LP a row)."""
        if method not in ("closed_form", "lp"):
            raise ValueError(f"method must be 'closed_form' or 'lp', got {method!r}")
        feas, _, f = self._wrench_batch(poses, q, wrench, False)
        if method == "closed_form":
            return f
        p = self.check_poses(poses).reshape(-1, self.pose_dim)
        b = self.check_base(q, "q")
        b = b.reshape(max(1, int(np.prod(b.shape[:-1]))), self.dof)  # a fixed team: dof 0
        n = len(f)
        w = check_wrench(wrench, n, dim=self.wrench_dim)
        out = np.full_like(f, np.nan)
        for i in np.flatnonzero(feas):
            sol = self._lp_tensions(p[0 if len(p) == 1 else i], b[0 if len(b) == 1 else i],
                                    w[0 if len(w) == 1 else i])
            if sol is not None:
                out[i] = sol
        return out

    def _lp_tensions(self, pose, q, wrench):
        """min t s.t. ``P f = w``, ``|f - f_ref| <= t``, limits (HiGHS); None if infeasible."""
        from scipy.optimize import linprog

        P = self.pulling_map(pose, q)
        m = self.num_cables
        fmin, fmax = self._fmin, self._fmax
        ref = np.where(np.isfinite(fmax), 0.5 * (fmin + np.where(np.isfinite(fmax), fmax, 0)), fmin)
        c = np.zeros(m + 1)
        c[-1] = 1.0
        A_eq = np.hstack([P, np.zeros((self.wrench_dim, 1))])
        A_ub = np.vstack([np.hstack([np.eye(m), -np.ones((m, 1))]),
                          np.hstack([-np.eye(m), -np.ones((m, 1))])])
        b_ub = np.concatenate([ref, -ref])
        bounds = [(lo, None if not np.isfinite(hi) else hi) for lo, hi in zip(fmin, fmax)]
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=np.asarray(wrench, float),
                      bounds=[*bounds, (0, None)], method="highs")
        return res.x[:m] if res.status == 0 else None
