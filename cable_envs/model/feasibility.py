"""Wrench feasibility, tension distribution and capacity margin, compiled and batched.

For a configuration with pulling map ``P`` (3, m) and a required wrench ``w`` (what the
cables must produce, ``P f = w``), with each cable's tension in ``[f_min, f_max]``:

- **feasible**: some ``f`` within the limits gives ``P f = w``. Exact for every ``m``:
  ``m = 3`` is the one solution ``P^-1 w``; ``m = 4`` the interval of ``lambda`` with
  ``f = f_p + lambda h`` (``f_p`` the least-norm solution, ``h`` the null vector) inside
  the box; ``m > 4`` the capacity margin's sign (below), which needs finite limits.
- **tensions** (the tension distribution), in closed form: for three cables the one
  solution; for four the exact least-squares one, the tensions nearest ``f_ref`` (the
  middle of the limits, ``f_min`` where ``f_max`` is infinite) on the feasible interval
  of ``lambda``; for more, Pott's improved closed-form method: ``f = f_ref + P^+ (w - P
  f_ref)``, and while a tension leaves its limits, the one furthest out is fixed at its
  limit and the rest solved again (at most ``m - 3`` times). Pott's method is sound (its
  tensions satisfy ``P f = w`` within the limits) but not complete: it may find none
  where ``feasible`` is True (NaN rows then); the exact reference for any ``m`` is
  :meth:`cable_envs.model.Scenario.tensions`'s ``method="lp"``.
- **capacity margin**: the signed distance from ``w`` to the boundary of the wrench set
  the cables can produce, the zonotope ``{P f : f_min <= f <= f_max}``: the minimum over
  its facets (one pair of columns ``i < j`` each, normal ``n = P_i x P_j``) of
  ``sum_k |n.P_k| (f_max_k - f_min_k) / 2 - |n.(w - P f_mid)|``. Positive inside (the
  distance to the nearest facet), negative outside. Moments are divided by the
  scenario's characteristic length ``l_c`` (as in TF), so the margin is in newtons.

Everything is in the world frame here, moments scaled by ``1 / l_c``: the kernels build
``P`` with :func:`cable_envs.model.kernels.winch_map_of`, and the caller rotates the
payload-frame wrench into it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import RANK_TOL, _null4, sincos, winch_map_of

__all__ = ["FEAS_UNKNOWN", "wrench_analysis"]

#: ``feasible`` code of a row the compiled kernel cannot decide (``m > 4`` with an infinite
#: limit and no closed-form solution): the caller decides it by an LP
FEAS_UNKNOWN = 2
#: a tension this far (relative to the largest finite limit, or 1 N) outside its limits
#: still counts as within them (rounding)
FEAS_TOL = 1e-9


@nb.njit(inline="always")
def _solve3(G, r, y):
    """``y = G^-1 r`` for a symmetric 3x3 ``G`` by its adjugate; False if singular."""
    a, b, c = G[0, 0], G[0, 1], G[0, 2]
    d, e, f = G[1, 1], G[1, 2], G[2, 2]
    A = d * f - e * e
    B = c * e - b * f
    C = b * e - c * d
    det = a * A + b * B + c * C
    scale = (abs(a) + abs(d) + abs(f)) ** 3
    if not abs(det) > RANK_TOL * scale:
        return False
    D = a * f - c * c
    E = b * c - a * e
    F = a * d - b * b
    inv = 1.0 / det
    y[0] = (A * r[0] + B * r[1] + C * r[2]) * inv
    y[1] = (B * r[0] + D * r[1] + E * r[2]) * inv
    y[2] = (C * r[0] + E * r[1] + F * r[2]) * inv
    return True


@nb.njit(inline="always")
def _closed_form(P, w, fmin, fmax, fref, free, f, G, r, y, tol):
    """Pott's improved closed-form distribution into ``f``; True if one was found."""
    m = P.shape[1]
    for j in range(m):
        free[j] = True
        f[j] = fref[j]
    n_free = m
    while n_free >= 3:
        for a in range(3):
            r[a] = w[a]
            for b in range(3):
                G[a, b] = 0.0
        for j in range(m):
            v = fref[j] if free[j] else f[j]
            for a in range(3):
                r[a] -= P[a, j] * v
            if free[j]:
                for a in range(3):
                    for b in range(3):
                        G[a, b] += P[a, j] * P[b, j]
        if not _solve3(G, r, y):
            return False
        worst, jw, at = 0.0, -1, 0.0
        for j in range(m):
            if free[j]:
                f[j] = fref[j] + P[0, j] * y[0] + P[1, j] * y[1] + P[2, j] * y[2]
                if f[j] < fmin[j] - tol and fmin[j] - f[j] > worst:
                    worst, jw, at = fmin[j] - f[j], j, fmin[j]
                elif f[j] > fmax[j] + tol and f[j] - fmax[j] > worst:
                    worst, jw, at = f[j] - fmax[j], j, fmax[j]
        if jw < 0:
            for j in range(m):
                f[j] = min(max(f[j], fmin[j]), fmax[j])  # rounding only (within tol)
            return True
        free[jw] = False
        f[jw] = at
        n_free -= 1
    return False


@nb.njit(inline="always")
def _margin(P, w, fmin, fmax):
    """The capacity margin of ``w`` for the zonotope of ``P`` and the limits (see the
    module); ``-inf`` where ``P`` has no facet (rank loss)."""
    m = P.shape[1]
    best = np.inf
    any_facet = False
    for i in range(m):
        for j in range(i + 1, m):
            nx = P[1, i] * P[2, j] - P[2, i] * P[1, j]
            ny = P[2, i] * P[0, j] - P[0, i] * P[2, j]
            nz = P[0, i] * P[1, j] - P[1, i] * P[0, j]
            nn = np.sqrt(nx * nx + ny * ny + nz * nz)
            if not nn > 1e-12:
                continue
            nx, ny, nz = nx / nn, ny / nn, nz / nn
            half, dc = 0.0, 0.0
            for k in range(m):
                d = nx * P[0, k] + ny * P[1, k] + nz * P[2, k]
                half += abs(d) * 0.5 * (fmax[k] - fmin[k])
                dc += d * 0.5 * (fmax[k] + fmin[k])
            s = half - abs(nx * w[0] + ny * w[1] + nz * w[2] - dc)
            any_facet = True
            if s < best:
                best = s
    return best if any_facet else -np.inf


@nb.njit(cache=True)
def wrench_analysis(poses, q, wmap, attach, inv_lc, wrench, fmin, fmax, want_margin,
                    feasible, margin, tensions):
    """Feasibility (0, 1 or :data:`FEAS_UNKNOWN`), capacity margin and the closed-form
    tension distribution (NaN rows where none is found) of configurations ``poses (N,
    3)``, ``q (N, dof)`` (the team's winch map ``wmap``) for payload-frame wrenches
    ``wrench (N, 3)`` (or one row for all) and limits ``fmin, fmax (m,)``."""
    m = attach.shape[0]
    P = np.empty((3, m))
    lengths = np.empty(m)
    angles = np.empty(m)
    w = np.empty(3)
    f = np.empty(m)
    free = np.empty(m, dtype=np.bool_)
    G = np.empty((3, 3))
    r = np.empty(3)
    y = np.empty(3)
    fref = np.empty(m)
    finite = True
    top = 1.0
    for j in range(m):
        if np.isfinite(fmax[j]):
            fref[j] = 0.5 * (fmin[j] + fmax[j])
            top = max(top, abs(fmax[j]))
        else:
            fref[j] = fmin[j]
            finite = False
        top = max(top, abs(fmin[j]))
    tol = FEAS_TOL * top
    one = wrench.shape[0] == 1
    for k in range(poses.shape[0]):
        pose = poses[k]
        wr = wrench[0] if one else wrench[k]
        s, c = sincos(pose[2])
        w[0] = c * wr[0] - s * wr[1]  # payload frame -> world
        w[1] = s * wr[0] + c * wr[1]
        w[2] = wr[2] * inv_lc
        short = winch_map_of(pose, q[k], wmap, attach, inv_lc, P, lengths, angles)
        for a in range(3):
            for b in range(3):
                G[a, b] = P[a, 0] * P[b, 0]
                for j in range(1, m):
                    G[a, b] += P[a, j] * P[b, j]
        if short or not _solve3(G, w, y):  # a cable too short, or P of rank < 3: no wrench
            # set spans R^3, so (but for measure zero) no required wrench is feasible
            feasible[k] = 0
            margin[k] = -np.inf
            tensions[k, :] = np.nan
            continue
        if m == 4:  # y = (P P^T)^-1 w: the least-norm solution is P^T y
            ok = _four(P, y, fmin, fmax, fref, tol, f)
        else:
            ok = _closed_form(P, w, fmin, fmax, fref, free, f, G, r, y, tol)
        if ok:
            tensions[k, :] = f
        else:
            tensions[k, :] = np.nan
        mg = _margin(P, w, fmin, fmax) if (want_margin or (m > 4 and finite)) else np.nan
        margin[k] = mg
        if m <= 4 or ok:  # three and four cables: exact; more: a distribution proves it
            feasible[k] = 1 if ok else 0
        elif finite:
            feasible[k] = 1 if mg >= -tol else 0
        else:
            feasible[k] = FEAS_UNKNOWN


@nb.njit(inline="always")
def _four(P, y, fmin, fmax, fref, tol, f):
    """Four cables, exactly: ``f = f_p + lambda h`` (``f_p = P^T y`` the least-norm
    solution of ``P f = w``, ``h`` the unit null vector from ``h_i = (-1)^i det(P without
    column i)``) is inside the box for an interval of ``lambda``; if it is not empty, ``f``
    gets the tensions nearest ``fref`` in it (the exact least-squares distribution)."""
    h0, h1, h2, h3 = _null4(P[0, 0], P[1, 0], P[2, 0], P[0, 1], P[1, 1], P[2, 1],
                            P[0, 2], P[1, 2], P[2, 2], P[0, 3], P[1, 3], P[2, 3])
    hn = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2 + h3 * h3)
    inv = 1.0 / hn if hn > 0 else 0.0
    lo, hi, best = -np.inf, np.inf, 0.0
    for j in range(4):
        fp = P[0, j] * y[0] + P[1, j] * y[1] + P[2, j] * y[2]
        hj = (h0, h1, h2, h3)[j] * inv
        f[j] = fp
        best += hj * (fref[j] - fp)
        if abs(hj) > 1e-12:
            t1 = (fmin[j] - tol - fp) / hj
            t2 = (fmax[j] + tol - fp) / hj
            lo = max(lo, min(t1, t2))
            hi = min(hi, max(t1, t2))
        elif fp < fmin[j] - tol or fp > fmax[j] + tol:
            return False
    if not lo <= hi:
        return False
    lam = min(max(best, lo), hi)
    for j in range(4):
        f[j] = min(max(f[j] + lam * (h0, h1, h2, h3)[j] * inv, fmin[j]), fmax[j])
    return True
