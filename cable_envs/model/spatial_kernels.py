"""Compiled kernels for spatial payloads: configurations to the 6 x m pulling map, closure
and the exact tension factor (numba, no Python objects).

A spatial pose is ``(x, y, z, r_x, r_y, r_z)``: the COM's position and the rotation vector
``r`` of the payload's orientation (``R = exp([r])``, Rodrigues). The pulling map is built
in the **world frame** with moments about the COM: column ``j`` is
``[u_j ; (R a_j) x u_j / l_c]``, ``u_j`` the unit vector from the attachment point to the
winch. It differs from the payload-frame map by ``diag(R, R)``, which changes neither the
null space nor the tension factor; loads (gravity along -z) are naturally world-frame.

The exact TF (``max min(f) / max(f)`` over ``P f = 0, f > 0``) is solved through the null
space of ``P``, found by Gaussian elimination with full pivoting on the row-scaled map:

* null space of dimension 1 (``m = 7``): ``f`` is the basis vector; closure holds when its
  entries share one sign.
* dimension 2 (``m = 8``, the IPAnema and CoGiRo case): ``f = N c`` for ``c`` in the plane.
  ``min f / max f`` is quasi-concave on the cone ``N c > 0`` and, along the circle of
  directions, a ratio of two linear forms between its breakpoints, hence monotone there:
  its maximum lies where two tensions are equal, ``(N_i - N_j) . c = 0``. Every pair's
  two directions are tried (``m (m - 1)`` candidates): exact, and no LP.
* larger: the dense simplex of :mod:`cable_envs.model.kernels`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import CLOSED, DEGENERATE, LENGTH_TOL, OPEN, TF_TOL, simplex_closure

__all__ = ["capacity_margin", "closure_of_spatial_matrices", "closure_of_spatial_team", "rotation_matrix",
           "spatial_map_of"]

PIVOT_RANK_TOL = 1e-9  # an elimination pivot below this (rows scaled to 1): rank loss


@nb.njit(cache=True, inline="always")
def rotation_matrix(rx, ry, rz, R):
    """Rodrigues: ``R = exp([r])`` into ``R (3, 3)`` (a series near ``r = 0``)."""
    th2 = rx * rx + ry * ry + rz * rz
    if th2 < 1e-12:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        th = np.sqrt(th2)
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
    R[0, 0] = 1.0 - b * (ry * ry + rz * rz)
    R[1, 1] = 1.0 - b * (rx * rx + rz * rz)
    R[2, 2] = 1.0 - b * (rx * rx + ry * ry)
    R[0, 1] = b * rx * ry - a * rz
    R[1, 0] = b * rx * ry + a * rz
    R[0, 2] = b * rx * rz + a * ry
    R[2, 0] = b * rx * rz - a * ry
    R[1, 2] = b * ry * rz - a * rx
    R[2, 1] = b * ry * rz + a * rx


@nb.njit(cache=True)
def spatial_map_of(pose, q, wmap, attach, inv_lc, R, P, lengths):
    """World-frame pulling map ``P (6, m)`` of one configuration, each cable's length into
    ``lengths``. ``wmap = (origin (m, 3), cols (m, 2), coef (m, 2, 3), ncol (m,))``: winch
    ``j`` is ``origin[j] + sum_c coef[j, c] q[cols[j, c]]``. Returns True when a cable is
    too short to have a direction (degenerate)."""
    origin, cols, coef, ncol, turn, radius = wmap[0], wmap[1], wmap[2], wmap[3], wmap[4], wmap[5]
    m = origin.shape[0]
    rotation_matrix(pose[3], pose[4], pose[5], R)
    min_len = LENGTH_TOL / inv_lc
    short = False
    for j in range(m):
        wx, wy, wz = origin[j, 0], origin[j, 1], origin[j, 2]
        for c in range(ncol[j]):
            v = q[cols[j, c]]
            wx += coef[j, c, 0] * v
            wy += coef[j, c, 1] * v
            wz += coef[j, c, 2] * v
        if turn[j] >= 0:  # an arm's tip, turning in the horizontal plane
            wx += radius[j] * np.cos(q[turn[j]])
            wy += radius[j] * np.sin(q[turn[j]])
        ax, ay, az = attach[j, 0], attach[j, 1], attach[j, 2]
        rx = R[0, 0] * ax + R[0, 1] * ay + R[0, 2] * az
        ry = R[1, 0] * ax + R[1, 1] * ay + R[1, 2] * az
        rz = R[2, 0] * ax + R[2, 1] * ay + R[2, 2] * az
        dx, dy, dz = wx - pose[0] - rx, wy - pose[1] - ry, wz - pose[2] - rz
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        lengths[j] = length
        if length <= min_len:
            short = True
            length = min_len
        inv = 1.0 / length
        ux, uy, uz = dx * inv, dy * inv, dz * inv
        P[0, j] = ux
        P[1, j] = uy
        P[2, j] = uz
        P[3, j] = (ry * uz - rz * uy) * inv_lc
        P[4, j] = (rz * ux - rx * uz) * inv_lc
        P[5, j] = (rx * uy - ry * ux) * inv_lc
    return short


@nb.njit(cache=True)
def _null_basis(P, A, piv, N):
    """Null-space basis of ``P (n, m)`` into ``N[:, :m - n]`` (entries ``N[j, c]``) by
    elimination with full pivoting on ``A`` (scratch, rows scaled to max-abs 1). Returns
    False on rank loss (a pivot below ``PIVOT_RANK_TOL``, or a zero row)."""
    n, m = P.shape
    for i in range(n):
        s = 0.0
        for j in range(m):
            s = max(s, abs(P[i, j]))
        if s == 0.0:
            return False
        for j in range(m):
            A[i, j] = P[i, j] / s
    for j in range(m):
        piv[j] = j  # column order: piv[:n] pivots, piv[n:] free
    for r in range(n):
        best, bi, bj = 0.0, r, r
        for i in range(r, n):
            for jj in range(r, m):
                v = abs(A[i, piv[jj]])
                if v > best:
                    best, bi, bj = v, i, jj
        if best < PIVOT_RANK_TOL:
            return False
        if bi != r:
            for j in range(m):
                A[r, j], A[bi, j] = A[bi, j], A[r, j]
        piv[r], piv[bj] = piv[bj], piv[r]
        pc = piv[r]
        inv = 1.0 / A[r, pc]
        for j in range(m):
            A[r, j] *= inv
        for i in range(n):
            if i != r:
                a = A[i, pc]
                if a != 0.0:
                    for j in range(m):
                        A[i, j] -= a * A[r, j]
    k = m - n
    for c in range(k):
        fc = piv[n + c]
        for j in range(m):
            N[j, c] = 0.0
        N[fc, c] = 1.0
        for r in range(n):
            N[piv[r], c] = -A[r, fc]
    return True


@nb.njit(cache=True)
def spatial_closure_core(P, use_lp, A, piv, N, f):
    """TF and status of one pulling map ``P (n, m)`` (any ``n``; built for ``n = 6``);
    tensions into ``f`` (max 1, or zeros). ``use_lp`` forces the simplex."""
    n, m = P.shape
    f[:] = 0.0
    if m < n + 1:
        return -1.0, OPEN if m == n and _null_basis(P, A, piv, N) else DEGENERATE
    if not _null_basis(P, A, piv, N):
        return -1.0, DEGENERATE
    k = m - n
    if k == 1 and not use_lp:
        amax, amin, npos = 0.0, np.inf, 0
        for j in range(m):
            amax = max(amax, abs(N[j, 0]))
            amin = min(amin, abs(N[j, 0]))
            npos += N[j, 0] > 0.0
        if amin <= TF_TOL * amax or (npos != 0 and npos != m):
            return -1.0, OPEN
        for j in range(m):
            f[j] = abs(N[j, 0]) / amax
        return amin / amax, CLOSED
    if k == 2 and not use_lp:
        best, b0, b1 = 0.0, 0.0, 0.0
        for i in range(m):
            for j in range(i + 1, m):
                d0 = N[i, 0] - N[j, 0]
                d1 = N[i, 1] - N[j, 1]
                if d0 == 0.0 and d1 == 0.0:
                    continue
                c0, c1 = -d1, d0  # (N_i - N_j) . c = 0
                fmin, fmax = np.inf, -np.inf
                for r in range(m):
                    v = N[r, 0] * c0 + N[r, 1] * c1
                    fmin = min(fmin, v)
                    fmax = max(fmax, v)
                if fmin > 0.0:
                    t = fmin / fmax
                elif fmax < 0.0:  # the opposite direction
                    t = fmax / fmin
                    c0, c1 = -c0, -c1
                else:
                    continue
                if t > best:
                    best, b0, b1 = t, c0, c1
        if best <= TF_TOL:
            return -1.0, OPEN
        fmax = 0.0
        for r in range(m):
            f[r] = N[r, 0] * b0 + N[r, 1] * b1
            fmax = max(fmax, f[r])
        for r in range(m):
            f[r] /= fmax
        return best, CLOSED
    Ps = A  # the simplex on the row-scaled map (same null space)
    for i in range(n):
        s = 0.0
        for j in range(m):
            s = max(s, abs(P[i, j]))
        for j in range(m):
            Ps[i, j] = P[i, j] / s
    return simplex_closure(Ps, f)


@nb.njit(cache=True)
def closure_of_spatial_matrices(P, use_lp, tf, status, tensions):
    """:func:`spatial_closure_core` over a batch ``P (B, n, m)``."""
    _, n, m = P.shape
    A = np.empty((n, m))
    piv = np.empty(m, dtype=np.int64)
    N = np.empty((m, max(m - n, 1)))
    for b in range(P.shape[0]):
        t, st = spatial_closure_core(P[b], use_lp, A, piv, N, tensions[b])
        tf[b] = t
        status[b] = st


@nb.njit(cache=True)
def closure_of_spatial_team(poses, q, wmap, attach, inv_lc, use_lp, tf, status, tensions):
    """Configurations to TF for a spatial team: ``poses (N, 6)``, ``q (N, dof)`` (a row
    ``(N, 1)`` of zeros for a team with no variables), the winch map, ``attach (m, 3)``
    (payload frame, about the COM), ``inv_lc``; writes ``tf``, ``status``, ``tensions``."""
    m = wmap[0].shape[0]
    n = 6
    P = np.empty((n, m))
    R = np.empty((3, 3))
    lengths = np.empty(m)
    A = np.empty((n, m))
    piv = np.empty(m, dtype=np.int64)
    N = np.empty((m, max(m - n, 1)))
    for k in range(poses.shape[0]):
        if spatial_map_of(poses[k], q[k], wmap, attach, inv_lc, R, P, lengths):
            tf[k] = -1.0
            status[k] = DEGENERATE
            tensions[k, :] = 0.0
            continue
        t, st = spatial_closure_core(P, use_lp, A, piv, N, tensions[k])
        tf[k] = t
        status[k] = st


@nb.njit(cache=True)
def _det(M, n):
    """Determinant of ``M[:n, :n]`` by elimination with partial pivoting (``M`` overwritten)."""
    d = 1.0
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if M[p, c] == 0.0:
            return 0.0
        if p != c:
            for j in range(n):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            d = -d
        d *= M[c, c]
        for r in range(c + 1, n):
            a = M[r, c] / M[c, c]
            for j in range(c, n):
                M[r, j] -= a * M[c, j]
    return d


@nb.njit(cache=True)
def capacity_margin(P, w, fmin, fmax):
    """Signed distance from ``w (n,)`` to the boundary of the zonotope ``{P f : fmin <= f <=
    fmax}`` (positive inside): over every ``n - 1`` columns spanning a hyperplane, its unit
    normal ``c`` (the generalised cross product: cofactors), ``min(c.w - lo, hi - c.w)``
    with ``[lo, hi]`` the zonotope's extent along ``c``. ``-inf`` when no ``n - 1`` columns
    span a hyperplane."""
    n, m = P.shape
    idx = np.arange(n - 1)
    sub = np.empty((n - 1, n - 1))
    c = np.empty(n)
    best = np.inf
    while True:
        for r in range(n):  # cofactor r: the minor without row r
            rr = 0
            for i in range(n):
                if i != r:
                    for j in range(n - 1):
                        sub[rr, j] = P[i, idx[j]]
                    rr += 1
            det = _det(sub, n - 1)
            c[r] = det if r % 2 == 0 else -det
        norm = np.sqrt((c * c).sum())
        if norm > 1e-10:
            lo = 0.0
            hi = 0.0
            for j in range(m):
                pj = 0.0
                for i in range(n):
                    pj += c[i] * P[i, j]
                pj /= norm
                lo += min(pj * fmin[j], pj * fmax[j])
                hi += max(pj * fmin[j], pj * fmax[j])
            x = 0.0
            for i in range(n):
                x += c[i] * w[i]
            x /= norm
            best = min(best, min(x - lo, hi - x))
        # the next combination of n - 1 columns
        t = n - 2
        while t >= 0 and idx[t] == m - (n - 1) + t:
            t -= 1
        if t < 0:
            break
        idx[t] += 1
        for j in range(t + 1, n - 1):
            idx[j] = idx[j - 1] + 1
    return best if best < np.inf else -np.inf
