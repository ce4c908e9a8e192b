"""Plain vectorised-numpy reference implementations.

Independent of the compiled kernels (no shared code beyond numpy), they serve as the
second algorithm in the tests and as the baseline the benchmark compares against.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .payload import Attachment, Payload
from .robots import Gantry
from .scenario import Scenario

__all__ = ["numpy_pulling_maps", "numpy_tf_closed_form", "numpy_wrench_analysis4", "random_configurations",
           "ring_scenario"]


def numpy_pulling_maps(poses: NDArray, winches: NDArray, attachments: NDArray) -> NDArray:
    """Pulling maps ``(N, 3, m)`` (payload frame) with nothing but numpy broadcasting."""
    phi = poses[:, 2]
    R = np.stack([np.stack([np.cos(phi), -np.sin(phi)], -1),
                  np.stack([np.sin(phi), np.cos(phi)], -1)], -2)  # (N, 2, 2)
    r_world = np.einsum("nij,mj->nmi", R, attachments)
    d = winches - (poses[:, None, :2] + r_world)
    u_world = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = np.einsum("nji,nmj->nmi", R, u_world)  # R^T u
    mom = attachments[None, :, 0] * u[..., 1] - attachments[None, :, 1] * u[..., 0]
    return np.concatenate([u, mom[..., None]], axis=-1).transpose(0, 2, 1)


def numpy_tf_closed_form(P: NDArray) -> NDArray:
    """TF of ``(N, n, n + 1)`` maps by ``h_i = (-1)^i det(P without column i)``."""
    m = P.shape[-1]
    h = np.stack([(-1) ** i * np.linalg.det(np.delete(P, i, axis=-1)) for i in range(m)], -1)
    a = np.abs(h)
    amax = a.max(-1)
    same = np.all(h > 0, -1) | np.all(h < 0, -1)
    ok = same & (a.min(-1) > 1e-12 * amax) & (amax > 1e-12)
    return np.where(ok, a.min(-1) / np.where(amax > 0, amax, 1.0), -1.0)


def numpy_wrench_analysis4(P: NDArray, w: NDArray, fmin: NDArray, fmax: NDArray, inv_lc: float
                           ) -> tuple[NDArray, NDArray, NDArray]:
    """Four cables' ``(feasible, margin, tensions)`` for maps ``P (N, 3, 4)`` and wrenches
    ``w (N, 3)`` (one frame), limits ``(4,)`` finite, by numpy broadcasting: the least-norm
    solution and the null vector's interval, the tensions nearest the middle on it, and the
    zonotope's six facets (moments over ``l_c``). NaN tensions where infeasible."""
    S = np.array([1.0, 1.0, inv_lc])
    P = P * S[None, :, None]
    w = w * S
    mid, half = 0.5 * (fmin + fmax), 0.5 * (fmax - fmin)
    h = np.stack([(-1) ** i * np.linalg.det(np.delete(P, i, axis=-1)) for i in range(4)], -1)
    u = h / np.linalg.norm(h, axis=-1, keepdims=True)
    fp = np.einsum("nij,ni->nj", P, np.linalg.solve(P @ P.transpose(0, 2, 1), w[..., None])[..., 0])
    t1, t2 = (fmin - fp) / u, (fmax - fp) / u
    lo = np.minimum(t1, t2).max(-1)
    hi = np.maximum(t1, t2).min(-1)
    feasible = lo <= hi
    lam = np.clip(np.einsum("nj,nj->n", u, mid - fp), lo, hi)
    f = np.where(feasible[:, None], np.clip(fp + lam[:, None] * u, fmin, fmax), np.nan)
    e = w - P @ mid
    margin = np.full(len(P), np.inf)
    for i in range(4):
        for j in range(i + 1, 4):
            n = np.cross(P[:, :, i], P[:, :, j])
            n /= np.linalg.norm(n, axis=-1, keepdims=True)
            reach = np.abs(np.einsum("ni,nik->nk", n, P)) @ half
            margin = np.minimum(margin, reach - np.abs(np.einsum("ni,ni->n", n, e)))
    return feasible, margin, f


def ring_scenario(m: int) -> Scenario:
    """``m`` gantries on tangents of a circle around a regular ``m``-gon payload."""
    ang = 2 * np.pi * np.arange(m) / m
    outline = 0.2 * np.column_stack([np.cos(ang), np.sin(ang)])
    robots = [Gantry(f"G{i}", 1.2 * np.cos(a) + 0.5 * np.sin(a), 1.2 * np.sin(a) - 0.5 * np.cos(a),
                     a + np.pi / 2, 1.0) for i, a in enumerate(ang)]
    payload = Payload(outline, (0.0, 0.0), tuple(Attachment.vertex(i) for i in range(m)))
    return Scenario(robots, payload, (-1.0, 1.0, -1.0, 1.0), f"ring{m}")


def random_configurations(scenario: Scenario, n: int, seed: int = 0):
    """``n`` random poses inside the arena's middle and random base coordinates."""
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = scenario.arena
    poses = np.column_stack([
        rng.uniform(0.5 * xmin, 0.5 * xmax, n), rng.uniform(0.5 * ymin, 0.5 * ymax, n),
        rng.uniform(-np.pi, np.pi, n)])
    lo, hi = scenario.base_bounds
    return poses, lo + (hi - lo) * rng.random((n, scenario.base_dim))
