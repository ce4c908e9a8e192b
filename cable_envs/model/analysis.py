"""Workspace, sweeps and design optimisation (paper section IV.B-C).

Every function evaluates its configurations in one batch through
:meth:`Scenario.tension_factor` or :func:`tension_factor`, the single TF path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from .closure import tension_factor
from .payload import Attachment
from .scenario import Scenario, pulling_map_from

__all__ = [
    "PAPER_SWEEP_POSE",
    "DesignResult",
    "attachment_sweep",
    "base_sweep",
    "optimise_design",
    "orientation_workspace",
    "workspace_map",
]

#: Payload pose of the paper's Fig. 6 attachment sweep, also used for Fig. 7.
PAPER_SWEEP_POSE = np.array([-0.1, 0.1, np.radians(30.0)])


def _base_or_mid(scenario: Scenario, base: ArrayLike | None) -> NDArray[np.float64]:
    return scenario.mid_base() if base is None else scenario.check_base(base)


def workspace_map(
    scenario: Scenario, xs: ArrayLike, ys: ArrayLike, phi: float = 0.0,
    base: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """TF ``(len(ys), len(xs))`` over COM positions at a fixed orientation (Fig. 4).

    ``base`` defaults to mid-stroke; ``-1`` marks positions outside wrench closure.
    """
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    X, Y = np.meshgrid(xs, ys)
    poses = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, float(phi))])
    b = np.broadcast_to(_base_or_mid(scenario, base), (len(poses), scenario.base_dim))
    return scenario.tension_factor(poses, b).reshape(X.shape)


def orientation_workspace(
    scenario: Scenario, xs: ArrayLike, ys: ArrayLike, phis: ArrayLike,
    base: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """TF ``(len(phis), len(ys), len(xs))``: the workspace over orientations too."""
    return np.stack([workspace_map(scenario, xs, ys, p, base) for p in np.asarray(phis)])


def attachment_sweep(
    scenario: Scenario, fractions_a: ArrayLike, fractions_b: ArrayLike,
    pose: ArrayLike = PAPER_SWEEP_POSE, base: ArrayLike | None = None,
    agents: tuple[int, int] = (0, 1), edges: tuple[int, int] = (1, 2),
) -> NDArray[np.float64]:
    """TF ``(len(fractions_b), len(fractions_a))`` as two attachments slide along edges.

    The defaults are the paper's Fig. 6: robot A's attachment moves along edge 1 (the
    side from (0.4, 0) to (0.4, 0.15), i.e. ``y_cA``), B's along edge 2 (from (0.4, 0.15)
    to (0.15, 0.15), i.e. ``x_cB``); the other attachments stay at their tips, the
    gantries at mid-stroke, the payload at x = -0.1, y = 0.1, phi = 30 deg.
    """
    fa, fb = np.asarray(fractions_a, dtype=float), np.asarray(fractions_b, dtype=float)
    pay = scenario.payload
    specs = list(pay.attachment_specs)
    att = np.empty((len(fb), len(fa), scenario.num_agents, 2))
    att[:] = pay.attachments
    for j, s in enumerate(fb):
        for i, r in enumerate(fa):
            specs[agents[0]] = Attachment.edge(edges[0], r)
            specs[agents[1]] = Attachment.edge(edges[1], s)
            att[j, i, list(agents)] = [specs[k].resolve(pay.outline) - pay.com for k in agents]
    pose = scenario.check_poses(pose)
    winches = scenario.winch_positions(_base_or_mid(scenario, base))
    P = pulling_map_from(np.broadcast_to(pose, att.shape[:2] + (3,)), winches, att)
    return tension_factor(P)


def base_sweep(
    scenario: Scenario, values_a: ArrayLike, values_b: ArrayLike,
    pose: ArrayLike = PAPER_SWEEP_POSE, base: ArrayLike | None = None,
    coords: tuple[int, int] = (0, 1),
) -> NDArray[np.float64]:
    """TF ``(len(values_b), len(values_a))`` over two base coordinates (Fig. 7).

    Defaults: ``l1_A`` and ``l1_B`` over their strokes, the rest mid-stroke, payload at
    the Fig. 6 pose (the paper does not state Fig. 7's pose; this is our assumption).
    """
    va, vb = np.asarray(values_a, dtype=float), np.asarray(values_b, dtype=float)
    A, B = np.meshgrid(va, vb)
    bases = np.tile(_base_or_mid(scenario, base), (A.size, 1))
    bases[:, coords[0]] = A.ravel()
    bases[:, coords[1]] = B.ravel()
    poses = np.broadcast_to(scenario.check_poses(pose), (A.size, scenario.pose_dim))
    return scenario.tension_factor(poses, bases).reshape(A.shape)


@dataclass(frozen=True)
class DesignResult:
    """Best configuration found by :func:`optimise_design`."""

    tf: float
    params: NDArray[np.float64]  #: base coordinates, or perimeter fractions of attachments
    over: str
    base: NDArray[np.float64]
    attachments: NDArray[np.float64]  #: payload-frame attachments about the COM
    evaluations: int


def optimise_design(
    scenario: Scenario, pose: ArrayLike = PAPER_SWEEP_POSE, over: str = "base",
    n_samples: int = 4096, n_starts: int = 8, seed: int = 0,
    base: ArrayLike | None = None,
) -> DesignResult:
    """Maximise TF at one pose (or mean TF over poses ``(T, 3)``) over all base
    coordinates or all attachment positions.

    ``over="base"`` searches every robot's base coordinates within their bounds;
    ``over="attachments"`` every attachment's position along the payload perimeter
    (arclength fraction in [0, 1]) with the base fixed (default mid-stroke).

    TF is non-smooth (a ratio of minima and maxima, -1 off the workspace), so gradients
    are useless: a seeded batch of ``n_samples`` uniform candidates is evaluated in one
    call, and the ``n_starts`` best are polished by bounded Nelder-Mead.
    """
    if over not in ("base", "attachments"):
        raise ValueError(f"optimise_design: over must be 'base' or 'attachments', got {over!r}")
    if n_samples < 1 or n_starts < 1:
        raise ValueError("optimise_design: n_samples and n_starts must be >= 1")
    rng = np.random.default_rng(seed)
    poses = scenario.check_poses(pose).reshape(-1, scenario.pose_dim)
    n_p = len(poses)
    fixed_base = _base_or_mid(scenario, base)
    if over == "base":
        lo, hi = scenario.base_bounds

        def batch(x: NDArray) -> NDArray:
            x = scenario.project(x)  # a mobile base's polygon region: its nearest point
            tf = scenario.tension_factor(np.tile(poses, (len(x), 1)), np.repeat(x, n_p, axis=0))
            return tf.reshape(len(x), n_p).mean(axis=1)
    else:
        lo, hi = np.zeros(scenario.num_agents), np.ones(scenario.num_agents)
        winches = scenario.winch_positions(fixed_base)

        def batch(x: NDArray) -> NDArray:
            att = np.repeat(scenario.payload.perimeter_points(x), n_p, axis=0)
            P = pulling_map_from(np.tile(poses, (len(x), 1)), winches, att)
            return tension_factor(P).reshape(len(x), n_p).mean(axis=1)
    x0 = lo + (hi - lo) * rng.random((n_samples, len(lo)))
    tf0 = batch(x0)
    count = n_samples
    best_x, best_tf = x0[np.argmax(tf0)], float(tf0.max())
    for start in x0[np.argsort(-tf0)[:n_starts]]:
        def obj(x: NDArray) -> float:
            return -float(batch(np.clip(x, lo, hi)[None])[0])
        res = minimize(obj, start, method="Nelder-Mead", bounds=list(zip(lo, hi)),
                       options={"xatol": 1e-6, "fatol": 1e-9, "maxfev": 600})
        count += res.nfev
        if -res.fun > best_tf:
            best_tf, best_x = float(-res.fun), np.clip(res.x, lo, hi)
    if over == "base":
        best_x = scenario.project(best_x)
    att = (scenario.attachments if over == "base"
           else scenario.payload.perimeter_points(best_x))
    return DesignResult(best_tf, best_x, over, best_x if over == "base" else fixed_base, att,
                        count)
