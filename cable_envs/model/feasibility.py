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

from .kernels import _FAST, LENGTH_TOL, RANK_TOL, _null4, sincos, winch_at, winch_map_of

__all__ = ["FEAS_UNKNOWN", "wrench_analysis", "wrench_analysis4"]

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


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def _unit_column(x, y, s, c, wx, wy, px, py, inv_lc, min_len2):
    """Column ``(u_x, u_y, (r x u) / l_c)`` of a cable from the attachment ``(px, py)``
    (payload frame) at pose ``(x, y, phi)`` to the winch ``(wx, wy)``, world frame; and
    whether it is too short to have a direction."""
    rx = c * px - s * py
    ry = s * px + c * py
    vx = wx - x - rx
    vy = wy - y - ry
    len2 = vx * vx + vy * vy
    inv = 1.0 / np.sqrt(max(len2, min_len2))
    ux, uy = vx * inv, vy * inv
    return ux, uy, (rx * uy - ry * ux) * inv_lc, len2 <= min_len2


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def _facet(ax, ay, az, bx, by, bz, ha, hb, da, db, ex, ey, ez):
    """One facet of four cables' zonotope, the pair of columns ``a, b``: the margin of the
    wrench offset ``e = w - P f_mid`` to it. The other two columns' distances to its plane
    are the null vector's entries of the pair (``n.P_k = +-h_l``, ``{k, l}`` the other
    two), ``da, db`` their limits' half-widths."""
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    nn = np.sqrt(nx * nx + ny * ny + nz * nz)
    s = abs(hb) * da + abs(ha) * db - abs(nx * ex + ny * ey + nz * ez)
    return s / nn if nn > 1e-12 else np.inf


_BLOCK = 256


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def _bound(fp, u, lo, hi, tol):
    """The interval of ``lambda`` keeping ``fp + lambda u`` in ``[lo - tol, hi + tol]``
    (branch-free: ``u`` is never 0 where the configuration has rank 3, see the caller)."""
    iu = 1.0 / u
    t1 = (lo - tol - fp) * iu
    t2 = (hi + tol - fp) * iu
    return min(t1, t2), max(t1, t2)


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy")
def wrench_analysis4(poses, q, wmap, attach, inv_lc, wrench, fmin, fmax, feasible, margin,
                     tensions):
    """:func:`wrench_analysis` for four cables, every step in closed form on scalars (the
    fast path: no LP, no arrays per configuration; in blocks, a first pass places the
    winches, a second, branch-free and on contiguous block buffers only, so that LLVM
    vectorises it (3x the scalar loop), does the rest, a third writes the output rows).
    ``fmax`` finite; the margin always.

    A zero entry of the null vector means three columns are dependent; the Gram
    determinant of such a configuration is not zero in general, so it is caught by the
    entry's size instead (degenerate, as a cable too short)."""
    min_len2 = (LENGTH_TOL / inv_lc) ** 2
    px0, py0, px1, py1 = attach[0, 0], attach[0, 1], attach[1, 0], attach[1, 1]
    px2, py2, px3, py3 = attach[2, 0], attach[2, 1], attach[3, 0], attach[3, 1]
    lo0, lo1, lo2, lo3 = fmin[0], fmin[1], fmin[2], fmin[3]
    hi0, hi1, hi2, hi3 = fmax[0], fmax[1], fmax[2], fmax[3]
    m0, m1, m2, m3 = 0.5 * (lo0 + hi0), 0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2), 0.5 * (lo3 + hi3)
    d0, d1, d2, d3 = 0.5 * (hi0 - lo0), 0.5 * (hi1 - lo1), 0.5 * (hi2 - lo2), 0.5 * (hi3 - lo3)
    tol = FEAS_TOL * max(1.0, max(max(hi0, hi1), max(hi2, hi3)))
    one = wrench.shape[0] == 1
    n_cfg = poses.shape[0]
    buf = np.empty((20, _BLOCK))
    X, Y, PH, W0, W1, W2 = buf[0], buf[1], buf[2], buf[3], buf[4], buf[5]
    WX = buf[6:10]
    WY = buf[10:14]
    OK, MG, T0, T1, T2, T3 = buf[14], buf[15], buf[16], buf[17], buf[18], buf[19]
    for start in range(0, n_cfg, _BLOCK):
        nb_ = min(_BLOCK, n_cfg - start)
        for i in range(nb_):
            k = start + i
            kw = 0 if one else k
            X[i] = poses[k, 0]
            Y[i] = poses[k, 1]
            PH[i] = poses[k, 2]
            W0[i] = wrench[kw, 0]
            W1[i] = wrench[kw, 1]
            W2[i] = wrench[kw, 2]
            for j in range(4):
                wx, wy = winch_at(j, q[k], wmap)
                WX[j, i] = wx
                WY[j, i] = wy
        for i in range(nb_):
            k = start + i
            x, y = X[i], Y[i]
            s, c = sincos(PH[i])
            w0 = c * W0[i] - s * W1[i]  # payload frame -> world
            w1 = s * W0[i] + c * W1[i]
            w2 = W2[i] * inv_lc
            a0, b0, c0, s0 = _unit_column(x, y, s, c, WX[0, i], WY[0, i], px0, py0, inv_lc, min_len2)
            a1, b1, c1, s1 = _unit_column(x, y, s, c, WX[1, i], WY[1, i], px1, py1, inv_lc, min_len2)
            a2, b2, c2, s2 = _unit_column(x, y, s, c, WX[2, i], WY[2, i], px2, py2, inv_lc, min_len2)
            a3, b3, c3, s3 = _unit_column(x, y, s, c, WX[3, i], WY[3, i], px3, py3, inv_lc, min_len2)
            h0, h1, h2, h3 = _null4(a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3)
            # G = P P^T and its adjugate: the least-norm solution f_p = P^T G^-1 w
            g00 = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3
            g01 = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3
            g02 = a0 * c0 + a1 * c1 + a2 * c2 + a3 * c3
            g11 = b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3
            g12 = b0 * c0 + b1 * c1 + b2 * c2 + b3 * c3
            g22 = c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3
            A = g11 * g22 - g12 * g12
            B = g02 * g12 - g01 * g22
            C = g01 * g12 - g02 * g11
            D = g00 * g22 - g02 * g02
            E = g01 * g02 - g00 * g12
            F = g00 * g11 - g01 * g01
            det = g00 * A + g01 * B + g02 * C
            hn = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2 + h3 * h3)
            hmin = min(min(abs(h0), abs(h1)), min(abs(h2), abs(h3)))
            bad = (s0 | s1 | s2 | s3 | (abs(det) <= RANK_TOL * (g00 + g11 + g22) ** 3)
                   | (hmin <= 1e-12 * hn))
            inv = 1.0 / (det if not bad else 1.0)
            ih = 1.0 / (hn if not bad else 1.0)
            y0 = (A * w0 + B * w1 + C * w2) * inv
            y1 = (B * w0 + D * w1 + E * w2) * inv
            y2 = (C * w0 + E * w1 + F * w2) * inv
            fp0 = a0 * y0 + b0 * y1 + c0 * y2
            fp1 = a1 * y0 + b1 * y1 + c1 * y2
            fp2 = a2 * y0 + b2 * y1 + c2 * y2
            fp3 = a3 * y0 + b3 * y1 + c3 * y2
            u0, u1, u2, u3 = h0 * ih, h1 * ih, h2 * ih, h3 * ih
            l0, r0 = _bound(fp0, u0 if not bad else 1.0, lo0, hi0, tol)
            l1, r1 = _bound(fp1, u1 if not bad else 1.0, lo1, hi1, tol)
            l2, r2 = _bound(fp2, u2 if not bad else 1.0, lo2, hi2, tol)
            l3, r3 = _bound(fp3, u3 if not bad else 1.0, lo3, hi3, tol)
            lo_l = max(max(l0, l1), max(l2, l3))
            hi_l = min(min(r0, r1), min(r2, r3))
            ok = (lo_l <= hi_l) & ~bad
            lam = u0 * (m0 - fp0) + u1 * (m1 - fp1) + u2 * (m2 - fp2) + u3 * (m3 - fp3)
            lam = min(max(lam, lo_l), hi_l)
            OK[i] = 1.0 if ok else 0.0
            T0[i] = min(max(fp0 + lam * u0, lo0), hi0)
            T1[i] = min(max(fp1 + lam * u1, lo1), hi1)
            T2[i] = min(max(fp2 + lam * u2, lo2), hi2)
            T3[i] = min(max(fp3 + lam * u3, lo3), hi3)
            # the margin: six facets, one per pair of columns (complement in the null entries)
            ex = w0 - (a0 * m0 + a1 * m1 + a2 * m2 + a3 * m3)
            ey = w1 - (b0 * m0 + b1 * m1 + b2 * m2 + b3 * m3)
            ez = w2 - (c0 * m0 + c1 * m1 + c2 * m2 + c3 * m3)
            mg = _facet(a0, b0, c0, a1, b1, c1, h2, h3, d2, d3, ex, ey, ez)
            mg = min(mg, _facet(a0, b0, c0, a2, b2, c2, h1, h3, d1, d3, ex, ey, ez))
            mg = min(mg, _facet(a0, b0, c0, a3, b3, c3, h1, h2, d1, d2, ex, ey, ez))
            mg = min(mg, _facet(a1, b1, c1, a2, b2, c2, h0, h3, d0, d3, ex, ey, ez))
            mg = min(mg, _facet(a1, b1, c1, a3, b3, c3, h0, h2, d0, d2, ex, ey, ez))
            mg = min(mg, _facet(a2, b2, c2, a3, b3, c3, h0, h1, d0, d1, ex, ey, ez))
            MG[i] = -np.inf if bad else mg
        # a third pass: the rows of the outputs (strided stores keep the second one scalar)
        for i in range(nb_):
            k = start + i
            ok = OK[i] > 0.5
            feasible[k] = 1 if ok else 0
            margin[k] = MG[i]
            tensions[k, 0] = T0[i] if ok else np.nan
            tensions[k, 1] = T1[i] if ok else np.nan
            tensions[k, 2] = T2[i] if ok else np.nan
            tensions[k, 3] = T3[i] if ok else np.nan
