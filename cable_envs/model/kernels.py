"""Compiled kernels behind every tension-factor evaluation (numba, no Python objects).

Two entry points do all the work:

* :func:`closure_of_matrices` takes pulling maps ``(B, n, m)`` of any size.
* :func:`closure_of_team` goes straight from configurations (payload poses and the
  team's configuration ``q``, any robot kinds) to TF, building each map in a scratch
  buffer and calling the same core as the first entry point. For the paper's four rails
  (``m = n + 1 = 4``) :func:`closure_of_rails4` uses the closed form in a branch-free loop.

Conventions (docs/design.md): the unit cable vector points from the attachment to the winch;
``TF = -1`` without wrench closure. The closed form for ``m = n + 1``: the null space of
``P`` is spanned by ``h_i = (-1)^i det(P without column i)``; closure holds exactly when
all ``h_i`` are non-zero with one sign, and then ``TF = min|h| / max|h|``. For
``m > n + 1`` the exact max-min LP ``max t s.t. P f = 0, t <= f_i <= 1`` is solved by a
small dense simplex with Bland's rule (cycling-free; the LP is tiny, so a dense tableau
beats any general solver's set-up cost by orders of magnitude).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.extending import overload

OPEN = 0
CLOSED = 1
DEGENERATE = 2

# Relative tolerances. The rows of P are scaled to unit size first, so these are
# dimensionless: below them a determinant, a tension or a cable length counts as zero.
SIGN_TOL = 1e-12  # |h_i| <= SIGN_TOL * max|h| counts as zero (boundary of the workspace)
RANK_TOL = 1e-12  # Gram determinant of the row-normalised P below this: rank loss
LENGTH_TOL = 1e-9  # cable shorter than LENGTH_TOL * characteristic length: degenerate
LP_TOL = 1e-11  # reduced-cost tolerance of the simplex
PIVOT_TOL = 1e-9  # smallest pivot element the simplex accepts
TF_TOL = 1e-9  # an LP optimum t* below this means no strictly positive tension exists

# Only reassociation-type flags: inputs are validated before they get here, and keeping
# NaN semantics means a bug cannot turn into a silently wrong comparison.
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}

_TWO_OVER_PI = 0.6366197723675814
_PIO2_HI = 1.57079632673412561417e00
_PIO2_LO = 6.07710050650619224932e-11
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def sincos(phi):
    """Branch-free ``(sin, cos)`` (fdlibm polynomials) so the TF loop vectorises.

    libm's sin/cos are opaque calls that stop LLVM from vectorising the loop; this one
    is plain arithmetic. Accurate to a few ulp for ``|phi| < 1e5``.
    """
    k = np.floor(phi * _TWO_OVER_PI + 0.5)
    r = (phi - k * _PIO2_HI) - k * _PIO2_LO
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    q = np.int64(k) & 3
    odd = (q & 1) == 1
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if (q & 2) == 2 else sn
    cs = -cs if ((q + 1) & 2) == 2 else cs
    return sn, cs


@nb.njit(inline="always")
def _det3(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    # det of the 3x3 matrix whose columns (or rows) are a, b, c: a . (b x c)
    return a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)


@nb.njit(inline="always")
def _null4(a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3):
    """``h_i = (-1)^i det(P without column i)`` of a 3x4 map with columns ``(a_j, b_j, c_j)``."""
    return (_det3(a1, b1, c1, a2, b2, c2, a3, b3, c3),
            -_det3(a0, b0, c0, a2, b2, c2, a3, b3, c3),
            _det3(a0, b0, c0, a1, b1, c1, a3, b3, c3),
            -_det3(a0, b0, c0, a1, b1, c1, a2, b2, c2))


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def _rail_column(x, y, s, c, ox, oy, dx, dy, px, py, l1, inv_lc):
    """Unnormalised column ``(v_x, v_y, r x v / lc)`` of one rail cable (world frame),
    ``v`` = winch minus attachment, and the squared cable length.

    Normalising ``v`` to ``u = v / L`` scales every ``h_i`` (i != j) by ``1 / L_j``, so
    ``h_i(u) = h_i(v) L_i / prod(L)``: the kernel multiplies by ``L_i`` instead of
    dividing four columns, which keeps divisions out of the hot loop.
    """
    rx = c * px - s * py
    ry = s * px + c * py
    vx = ox + l1 * dx - x - rx
    vy = oy + l1 * dy - y - ry
    return vx, vy, (rx * vy - ry * vx) * inv_lc, vx * vx + vy * vy


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def _closed_form4(a0, b0, c0, q0, a1, b1, c1, q1, a2, b2, c2, q2, a3, b3, c3, q3, min_len2):
    """``(TF, status)`` of four unnormalised columns ``(a, b, c)`` with squared lengths
    ``q`` (see :func:`_rail_column`): branch-free, so the calling loop vectorises."""
    n0, n1, n2, n3 = np.sqrt(q0), np.sqrt(q1), np.sqrt(q2), np.sqrt(q3)
    h0, h1, h2, h3 = _null4(a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3)
    e0, e1, e2, e3 = abs(h0) * n0, abs(h1) * n1, abs(h2) * n2, abs(h3) * n3
    amax = max(max(e0, e1), max(e2, e3))
    amin = min(min(e0, e1), min(e2, e3))
    pos = (h0 > 0.0) & (h1 > 0.0) & (h2 > 0.0) & (h3 > 0.0)
    neg = (h0 < 0.0) & (h1 < 0.0) & (h2 < 0.0) & (h3 < 0.0)
    short = (q0 <= min_len2) | (q1 <= min_len2) | (q2 <= min_len2) | (q3 <= min_len2)
    degenerate = short | (amax <= RANK_TOL * (n0 * n1 * n2 * n3))
    closed = (pos | neg) & (amin > SIGN_TOL * amax) & ~degenerate
    tf = amin / max(amax, 1e-300) if closed else -1.0
    return tf, CLOSED if closed else (DEGENERATE if degenerate else OPEN)


_BLOCK = 512


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy")
def closure_of_rails4(poses, rail_s, origin, direction, lo, hi, attach, inv_lc, tf, status):
    """Closed-form TF for four cables on linear rails, straight from configurations.

    ``poses (N, 3)`` (or one pose ``(1, 3)`` for all), ``rail_s (N, 4)`` rail coordinates
    within ``[lo, hi] (4,)``,
    ``origin``/``direction`` ``(4, 2)`` rails in the world frame, ``attach (4, 2)``
    payload-frame attachments about the COM, ``inv_lc`` one over the characteristic length
    (scales the moment row). Writes ``tf (N,)`` and ``status (N,)`` (``OPEN``, ``CLOSED``,
    ``DEGENERATE``) and returns the number of configurations with a non-finite value or a
    rail coordinate out of range (their outputs are meaningless; the caller raises).

    The map is built in the world frame: it differs from the payload-frame map by a
    rotation of the force rows (determinant 1), so every ``h_i`` is the same. Rows are
    copied block by block into structure-of-arrays scratch so that the arithmetic loop,
    all scalars and selects, is vectorised by LLVM; input validation rides along free.
    """
    min_len2 = (LENGTH_TOL / inv_lc) ** 2
    ox0, oy0, dx0, dy0 = origin[0, 0], origin[0, 1], direction[0, 0], direction[0, 1]
    ox1, oy1, dx1, dy1 = origin[1, 0], origin[1, 1], direction[1, 0], direction[1, 1]
    ox2, oy2, dx2, dy2 = origin[2, 0], origin[2, 1], direction[2, 0], direction[2, 1]
    ox3, oy3, dx3, dy3 = origin[3, 0], origin[3, 1], direction[3, 0], direction[3, 1]
    px0, py0, px1, py1 = attach[0, 0], attach[0, 1], attach[1, 0], attach[1, 1]
    px2, py2, px3, py3 = attach[2, 0], attach[2, 1], attach[3, 0], attach[3, 1]
    tol = 1e-9
    lo0, lo1, lo2, lo3 = lo[0] - tol, lo[1] - tol, lo[2] - tol, lo[3] - tol
    hi0, hi1, hi2, hi3 = hi[0] + tol, hi[1] + tol, hi[2] + tol, hi[3] + tol
    buf = np.empty((7, _BLOCK))
    X, Y, PH = buf[0], buf[1], buf[2]
    L0, L1, L2, L3 = buf[3], buf[4], buf[5], buf[6]
    n_bad = 0
    n_cfg = rail_s.shape[0]
    one_pose = poses.shape[0] == 1 and n_cfg > 1  # one pose broadcast over many bases
    for start in range(0, n_cfg, _BLOCK):
        nb_ = min(_BLOCK, n_cfg - start)
        for i in range(nb_):
            k = start + i
            kp = 0 if one_pose else k
            X[i] = poses[kp, 0]
            Y[i] = poses[kp, 1]
            PH[i] = poses[kp, 2]
            L0[i] = rail_s[k, 0]
            L1[i] = rail_s[k, 1]
            L2[i] = rail_s[k, 2]
            L3[i] = rail_s[k, 3]
        for i in range(nb_):
            x = X[i]
            y = Y[i]
            ph = PH[i]
            l0, l1, l2, l3 = L0[i], L1[i], L2[i], L3[i]
            # x - x is 0 only for finite x: NaN and inf both fail it
            fin = (x - x == 0.0) & (y - y == 0.0) & (ph - ph == 0.0)
            inb = ((l0 >= lo0) & (l0 <= hi0) & (l1 >= lo1) & (l1 <= hi1)
                   & (l2 >= lo2) & (l2 <= hi2) & (l3 >= lo3) & (l3 <= hi3))
            n_bad += 0 if (fin & inb) else 1
            s, c = sincos(ph)
            a0, b0, c0, q0 = _rail_column(x, y, s, c, ox0, oy0, dx0, dy0, px0, py0, l0, inv_lc)
            a1, b1, c1, q1 = _rail_column(x, y, s, c, ox1, oy1, dx1, dy1, px1, py1, l1, inv_lc)
            a2, b2, c2, q2 = _rail_column(x, y, s, c, ox2, oy2, dx2, dy2, px2, py2, l2, inv_lc)
            a3, b3, c3, q3 = _rail_column(x, y, s, c, ox3, oy3, dx3, dy3, px3, py3, l3, inv_lc)
            tf[start + i], status[start + i] = _closed_form4(a0, b0, c0, q0, a1, b1, c1, q1, a2,
                                                             b2, c2, q2, a3, b3, c3, q3, min_len2)
    return n_bad


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def _winch_column(x, y, s, c, wx, wy, px, py, inv_lc):
    """:func:`_rail_column` for a winch already placed at ``(wx, wy)``."""
    rx = c * px - s * py
    ry = s * px + c * py
    vx = wx - x - rx
    vy = wy - y - ry
    return vx, vy, (rx * vy - ry * vx) * inv_lc, vx * vx + vy * vy


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy")
def closure_of_team4(poses, q, wmap, lo, hi, attach, inv_lc, tf, status):
    """Closed-form TF for any team of four cables (gantries, mobile bases, fixed winches),
    straight from configurations: :func:`closure_of_rails4` with the winches placed by the
    team's winch map (:func:`winch_at`) in a first pass over each block.

    ``q (N, dof)`` within ``[lo, hi] (dof,)`` (box bounds only: a polygon region is the
    caller's check). Returns the number of configurations with a non-finite value or a
    coordinate out of range."""
    min_len2 = (LENGTH_TOL / inv_lc) ** 2
    px0, py0, px1, py1 = attach[0, 0], attach[0, 1], attach[1, 0], attach[1, 1]
    px2, py2, px3, py3 = attach[2, 0], attach[2, 1], attach[3, 0], attach[3, 1]
    d = q.shape[1]
    tol = 1e-9
    buf = np.empty((12, _BLOCK))
    X, Y, PH, OK = buf[0], buf[1], buf[2], buf[3]
    W = buf[4:]  # the four winches' x, y
    n_bad = 0
    n_cfg = q.shape[0]
    one_pose = poses.shape[0] == 1 and n_cfg > 1
    for start in range(0, n_cfg, _BLOCK):
        nb_ = min(_BLOCK, n_cfg - start)
        for i in range(nb_):
            k = start + i
            kp = 0 if one_pose else k
            X[i] = poses[kp, 0]
            Y[i] = poses[kp, 1]
            PH[i] = poses[kp, 2]
            inb = True
            for j in range(d):
                v = q[k, j]
                inb = inb & (v >= lo[j] - tol) & (v <= hi[j] + tol)  # False for NaN
            OK[i] = 1.0 if inb else 0.0
            for j in range(4):
                wx, wy = winch_at(j, q[k], wmap)
                W[2 * j, i] = wx
                W[2 * j + 1, i] = wy
        for i in range(nb_):
            x = X[i]
            y = Y[i]
            ph = PH[i]
            fin = (x - x == 0.0) & (y - y == 0.0) & (ph - ph == 0.0) & (OK[i] == 1.0)
            n_bad += 0 if fin else 1
            s, c = sincos(ph)
            a0, b0, c0, q0 = _winch_column(x, y, s, c, W[0, i], W[1, i], px0, py0, inv_lc)
            a1, b1, c1, q1 = _winch_column(x, y, s, c, W[2, i], W[3, i], px1, py1, inv_lc)
            a2, b2, c2, q2 = _winch_column(x, y, s, c, W[4, i], W[5, i], px2, py2, inv_lc)
            a3, b3, c3, q3 = _winch_column(x, y, s, c, W[6, i], W[7, i], px3, py3, inv_lc)
            tf[start + i], status[start + i] = _closed_form4(a0, b0, c0, q0, a1, b1, c1, q1, a2,
                                                             b2, c2, q2, a3, b3, c3, q3, min_len2)
    return n_bad


@nb.njit(cache=True)
def _scale_rows(P, out):
    """Copy ``P`` into ``out`` with each row scaled to max-abs 1 (null space unchanged).
    Returns False when a row is entirely zero (rank loss)."""
    n, m = P.shape
    ok = True
    for i in range(n):
        s = 0.0
        for j in range(m):
            s = max(s, abs(P[i, j]))
        if s == 0.0:
            ok = False
            s = 1.0
        for j in range(m):
            out[i, j] = P[i, j] / s
    return ok


@nb.njit(cache=True)
def _full_row_rank(P):
    """Gram determinant of the row-normalised ``P`` (in [0, 1]) above ``RANK_TOL``."""
    n, m = P.shape
    G = np.empty((n, n))
    norms = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += P[i, j] * P[i, j]
        norms[i] = np.sqrt(s)
        if norms[i] == 0.0:
            return False
    for i in range(n):
        for k in range(n):
            s = 0.0
            for j in range(m):
                s += P[i, j] * P[k, j]
            G[i, k] = s / (norms[i] * norms[k])
    return np.linalg.det(G) > RANK_TOL


@nb.njit(cache=True)
def _null_closed_form(P, f):
    """``h_i = (-1)^i det(P without column i)`` for an ``n x (n + 1)`` map, into ``f``."""
    n, m = P.shape
    minor = np.empty((n, n))
    for i in range(m):
        col = 0
        for j in range(m):
            if j != i:
                for r in range(n):
                    minor[r, col] = P[r, j]
                col += 1
        if n == 3:
            d = _det3(minor[0, 0], minor[1, 0], minor[2, 0], minor[0, 1], minor[1, 1],
                      minor[2, 1], minor[0, 2], minor[1, 2], minor[2, 2])
        else:
            d = np.linalg.det(minor)
        f[i] = d if i % 2 == 0 else -d


@nb.njit(cache=True)
def maxmin_simplex(P, f):
    """Solve ``max t s.t. P f = 0, t <= f_i <= 1`` by a dense simplex; returns ``t*``.

    All constraints are written as ``A x <= b`` with ``b >= 0`` (``P f = 0`` as two
    inequalities), so the slack basis is feasible at ``f = 0, t = 0`` and no phase one
    is needed. That vertex is massively degenerate (every ``b_i = 0`` row is active), and
    degenerate pivots on tiny elements wreck a dense tableau, so the ratio test runs on a
    slightly perturbed right-hand side (distinct ``b_i + eps_i``: no ties, no cycling)
    while a second column carries the true ``b`` through the same pivots. The final basis
    is optimal for the true problem too (reduced costs do not depend on ``b``), and the
    true column gives the exact ``t*`` and ``f``.
    """
    n, m = P.shape
    nv = m + 1
    nr = 2 * n + 2 * m
    rhs = nv + nr
    T = np.zeros((nr + 1, rhs + 2))
    basis = np.empty(nr, dtype=np.int64)
    for i in range(n):
        for j in range(m):
            T[i, j] = P[i, j]
            T[n + i, j] = -P[i, j]
    for j in range(m):
        T[2 * n + j, j] = -1.0
        T[2 * n + j, m] = 1.0
        T[2 * n + m + j, j] = 1.0
        T[2 * n + m + j, rhs] = 1.0
        T[2 * n + m + j, rhs + 1] = 1.0
    for r in range(nr):
        T[r, nv + r] = 1.0
        basis[r] = nv + r
        T[r, rhs] += 1e-7 * (1.0 + 0.618033988749895 * r % 1.0)
    T[nr, m] = -1.0
    for _ in range(20 * (nr + nv)):
        e = -1
        most = -LP_TOL
        for j in range(rhs):
            if T[nr, j] < most:
                most = T[nr, j]
                e = j
        if e < 0:
            break
        leave = -1
        best = np.inf
        for r in range(nr):
            a = T[r, e]
            if a > PIVOT_TOL:
                ratio = T[r, rhs] / a
                if ratio < best or (ratio == best and a > T[leave, e]):
                    best = ratio
                    leave = r
        if leave < 0:
            break  # unbounded cannot happen (t <= f_i <= 1); guard only
        piv = T[leave, e]
        for j in range(rhs + 2):
            T[leave, j] /= piv
        for r in range(nr + 1):
            if r != leave:
                a = T[r, e]
                if a != 0.0:
                    for j in range(rhs + 2):
                        T[r, j] -= a * T[leave, j]
        basis[leave] = e
    for j in range(m):
        f[j] = 0.0
    for r in range(nr):
        if basis[r] < m:
            f[basis[r]] = max(T[r, rhs + 1], 0.0)
    return T[nr, rhs + 1]


@nb.njit(cache=True)
def closure4_of_columns(P, f):
    """Closed-form TF of a planar 3x4 map of unit force columns, without any allocation
    (the per-step path of the environments). Same tolerances as the batched kernel."""
    h0, h1, h2, h3 = _null4(P[0, 0], P[1, 0], P[2, 0], P[0, 1], P[1, 1], P[2, 1],
                            P[0, 2], P[1, 2], P[2, 2], P[0, 3], P[1, 3], P[2, 3])
    e0, e1, e2, e3 = abs(h0), abs(h1), abs(h2), abs(h3)
    amax = max(max(e0, e1), max(e2, e3))
    amin = min(min(e0, e1), min(e2, e3))
    pos = (h0 > 0.0) and (h1 > 0.0) and (h2 > 0.0) and (h3 > 0.0)
    neg = (h0 < 0.0) and (h1 < 0.0) and (h2 < 0.0) and (h3 < 0.0)
    if amax <= RANK_TOL:
        f[:] = 0.0
        return -1.0, DEGENERATE
    if not (pos or neg) or amin <= SIGN_TOL * amax:
        f[:] = 0.0
        return -1.0, OPEN
    f[0], f[1], f[2], f[3] = e0 / amax, e1 / amax, e2 / amax, e3 / amax
    return amin / amax, CLOSED


@nb.njit(cache=True)
def closure_core(P, use_lp, f):
    """TF and status of one pulling map ``P (n, m)``; tensions into ``f`` (max 1, or 0).

    ``use_lp`` forces the simplex even where the closed form applies (``m = n + 1``).
    """
    n, m = P.shape
    Ps = np.empty((n, m))
    f[:] = 0.0
    if not _scale_rows(P, Ps) or not _full_row_rank(Ps):
        return -1.0, DEGENERATE
    for j in range(m):
        z = True
        for i in range(n):
            z = z and Ps[i, j] == 0.0
        if z:
            return -1.0, DEGENERATE  # a zero column: a cable with no direction
    if m < n + 1:
        return -1.0, OPEN
    if m == n + 1 and not use_lp:
        _null_closed_form(Ps, f)
        amax = 0.0
        amin = np.inf
        npos = 0
        for j in range(m):
            amax = max(amax, abs(f[j]))
            amin = min(amin, abs(f[j]))
            npos += f[j] > 0.0
        if amin <= SIGN_TOL * amax or (npos != 0 and npos != m):
            f[:] = 0.0
            return -1.0, OPEN
        for j in range(m):
            f[j] = abs(f[j]) / amax
        return amin / amax, CLOSED
    return simplex_closure(Ps, f)


@nb.njit(cache=True)
def simplex_closure(Ps, f):
    """TF and status of a row-scaled map ``Ps`` by :func:`maxmin_simplex`, tensions into
    ``f`` (max 1, or zeros without closure)."""
    m = Ps.shape[1]
    t = maxmin_simplex(Ps, f)
    if t <= TF_TOL:
        f[:] = 0.0
        return -1.0, OPEN
    fmax = 0.0
    fmin = np.inf
    for j in range(m):
        fmax = max(fmax, f[j])
        fmin = min(fmin, f[j])
    for j in range(m):
        f[j] /= fmax
    return fmin / fmax, CLOSED


@nb.njit(cache=True)
def closure_of_matrices(P, use_lp, tf, status, tensions):
    """:func:`closure_core` over a batch ``P (B, n, m)``."""
    for b in range(P.shape[0]):
        t, st = closure_core(P[b], use_lp, tensions[b])
        tf[b] = t
        status[b] = st


@nb.njit(inline="always")
def _cable_column(j, wx, wy, pose, s, c, attach, inv_lc, min_len2, P, lengths, angles):
    """Column ``j`` of the world-frame pulling map for a winch at ``(wx, wy)``, with the
    cable's length and world angle; True when the cable is too short to have a direction."""
    rx = c * attach[j, 0] - s * attach[j, 1]
    ry = s * attach[j, 0] + c * attach[j, 1]
    vx = wx - pose[0] - rx
    vy = wy - pose[1] - ry
    len2 = vx * vx + vy * vy
    length = np.sqrt(len2)
    lengths[j] = length
    angles[j] = np.arctan2(-vy, -vx)
    inv = 1.0 / max(length, np.sqrt(min_len2))
    P[0, j] = vx * inv
    P[1, j] = vy * inv
    P[2, j] = (rx * vy - ry * vx) * inv * inv_lc
    return len2 <= min_len2


@nb.njit(cache=True)
def rail_map(pose, rail_s, origin, direction, attach, inv_lc, P, lengths, angles):
    """World-frame pulling map of one rail configuration into ``P (3, m)``, with each
    cable's length and world angle (winch to attachment). Returns True when a cable is
    too short to have a direction (degenerate). (:func:`winch_map_of` for any team; this
    one, for rails only, is what keeps a gantry team's env step fast.)"""
    m = origin.shape[0]
    s, c = sincos(pose[2])
    min_len2 = (LENGTH_TOL / inv_lc) ** 2
    short = False
    for j in range(m):
        wx = origin[j, 0] + rail_s[j] * direction[j, 0]
        wy = origin[j, 1] + rail_s[j] * direction[j, 1]
        short = _cable_column(j, wx, wy, pose, s, c, attach, inv_lc, min_len2, P, lengths,
                              angles) or short
    return short


def _turning(j, q, wmap):  # pragma: no cover (compiled only: see its overload)
    """The turning term of cable ``j``'s winch (zero without one)."""


@overload(_turning, inline="always", fastmath=_FAST)
def _turning_impl(j, q, wmap):
    # chosen when the kernel compiles, by the winch map's form: a team without a turning
    # term (gantries, mobile bases, fixed winches) passes four arrays and compiles no branch
    if len(wmap) == 4:
        return lambda j, q, wmap: (0.0, 0.0)

    def impl(j, q, wmap):
        t = wmap[4][j]
        if t >= 0:
            s, co = sincos(q[t])
            return wmap[5][j] * co, wmap[5][j] * s
        return 0.0, 0.0

    return impl


@nb.njit(inline="always", fastmath=_FAST, error_model="numpy")
def winch_at(j, q, wmap):
    """World position of cable ``j``'s winch for the team configuration ``q``, by the
    team's winch map ``wmap = (origin, cols, coef, ncol[, turn, radius])``
    (:attr:`cable_envs.model.Scenario.winch_map`): ``origin[j] + sum_c coef[j, c] *
    q[cols[j, c]]`` over its ``ncol[j]`` variables (a gantry: its travel along the rail; a
    mobile base: x and y; a fixed winch: none), plus ``radius[j] (cos q[turn[j]], sin
    q[turn[j]])`` where ``turn[j] >= 0`` (a revolute arm's tip)."""
    origin, cols, coef, ncol = wmap[0], wmap[1], wmap[2], wmap[3]
    wx, wy = origin[j, 0], origin[j, 1]
    for c in range(ncol[j]):
        v = q[cols[j, c]]
        wx += coef[j, c, 0] * v
        wy += coef[j, c, 1] * v
    tx, ty = _turning(j, q, wmap)
    return wx + tx, wy + ty


@nb.njit(cache=True)
def winch_map_of(pose, q, wmap, attach, inv_lc, P, lengths, angles):
    """World-frame pulling map of one configuration ``q`` into ``P (3, m)``, with each
    cable's length and world angle (winch to attachment). The winches follow the affine
    winch map (:func:`winch_at`). Returns True when a cable is too short to have a
    direction (degenerate)."""
    m = wmap[0].shape[0]
    s, c = sincos(pose[2])
    min_len2 = (LENGTH_TOL / inv_lc) ** 2
    short = False
    for j in range(m):
        wx, wy = winch_at(j, q, wmap)
        short = _cable_column(j, wx, wy, pose, s, c, attach, inv_lc, min_len2, P, lengths,
                              angles) or short
    return short


@nb.njit(cache=True)
def closure_of_team(poses, q, wmap, attach, inv_lc, use_lp, tf, status, tensions):
    """Configurations to TF for any team (pulling map in a buffer): ``poses (N, 3)``,
    ``q (N, dof)``, the winch map (:func:`winch_at`), ``attach (m, 2)`` payload-frame
    attachments, ``inv_lc``; writes ``tf (N,)``, ``status (N,)`` and ``tensions (N, m)``."""
    m = wmap[0].shape[0]
    P = np.empty((3, m))
    lengths = np.empty(m)
    angles = np.empty(m)
    for k in range(poses.shape[0]):
        if winch_map_of(poses[k], q[k], wmap, attach, inv_lc, P, lengths, angles):
            tf[k] = -1.0
            status[k] = DEGENERATE
            tensions[k, :] = 0.0
            continue
        t, st = closure_core(P, use_lp, tensions[k])
        tf[k] = t
        status[k] = st
