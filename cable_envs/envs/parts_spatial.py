"""The env step's compiled parts for a spatial payload (``pose_dim = 6``): evaluation,
observation features, the probe and ahead parts, and the loads.

They mirror :mod:`cable_envs.envs.parts` on the spatial kernels
(:mod:`cable_envs.model.spatial_kernels`). A spatial observation differs from a planar one
in two places: the pose and the path carry six numbers (position and rotation vector; a
path's orientation change is the difference of rotation vectors, exact for a rotation
about a fixed axis and close for the small tilts of a cable robot), and each cable is
described by its unit direction (winch to payload) and length, not an angle: a
direction has no wrap-around and no pole, which an azimuth and elevation have.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..model.kernels import CLOSED, DEGENERATE
from ..model.spatial_kernels import capacity_margin, spatial_closure_core, spatial_map_of

__all__ = ["ahead", "evaluate", "evaluate_loads", "features", "probe"]

FEAS_TOL = 1e-9  # relative to the largest tension limit: a margin above -tol is feasible


@nb.njit(cache=True)
def evaluate(idx, traj, k, q, wmap, attach, inv_lc, tf, status, tensions, lengths, angles,
             directions, closure_reward, tf_reward):
    """Closure, TF, tensions and cable geometry of envs ``idx`` at their current poses:
    ``directions (N, m, 3)`` the unit vector of each cable from its winch to the payload,
    ``angles`` its azimuth; ``tf_reward`` the "tf" reward term."""
    m = wmap[0].shape[0]
    P = np.empty((6, m))
    R = np.empty((3, 3))
    A = np.empty((6, m))
    piv = np.empty(m, dtype=np.int64)
    Nb = np.empty((m, max(m - 6, 1)))
    for i in idx:
        short = spatial_map_of(traj[i, k[i]], q[i], wmap, attach, inv_lc, R, P, lengths[i])
        for j in range(m):
            directions[i, j, 0] = -P[0, j]
            directions[i, j, 1] = -P[1, j]
            directions[i, j, 2] = -P[2, j]
            angles[i, j] = np.arctan2(-P[1, j], -P[0, j])
        if short:
            tf[i] = -1.0
            status[i] = DEGENERATE
            tensions[i, :] = 0.0
        else:
            tf[i], status[i] = spatial_closure_core(P, False, A, piv, Nb, tensions[i])
        tf_reward[i] = tf[i] if status[i] == CLOSED else closure_reward


@nb.njit(cache=True)
def features(traj, t_len, k, q, lo, hi, lengths, directions, tf, K, out):
    """Full observation features per env: pose (6), path (6 K), q scaled to [-1, 1],
    every cable's direction (3 m) then its length (m), tf."""
    N, d = q.shape
    m = lengths.shape[1]
    for i in range(N):
        ki = k[i]
        for c in range(6):
            out[i, c] = traj[i, ki, c]
        c0 = 6
        for h in range(1, K + 1):
            kk = min(ki + h, t_len[i] - 1)
            for c in range(6):
                out[i, c0 + c] = traj[i, kk, c] - traj[i, ki, c]
            c0 += 6
        for j in range(d):
            out[i, c0 + j] = 2.0 * (q[i, j] - lo[j]) / (hi[j] - lo[j]) - 1.0
        c0 += d
        for j in range(m):
            for c in range(3):
                out[i, c0 + 3 * j + c] = directions[i, j, c]
            out[i, c0 + 3 * m + j] = lengths[i, j]
        out[i, c0 + 4 * m] = tf[i]


@nb.njit(cache=True)
def _tf_at(pose, q, wmap, attach, inv_lc, R, P, A, piv, Nb, f, lengths):
    if spatial_map_of(pose, q, wmap, attach, inv_lc, R, P, lengths):
        return -1.0
    t, st = spatial_closure_core(P, False, A, piv, Nb, f)
    return t if st == CLOSED else -1.0


@nb.njit(cache=True)
def probe(traj, t_len, k, q, lo, hi, vstep, radii, wmap, attach, inv_lc, col, out):
    """The "probe" part (see :func:`cable_envs.envs.parts.probe`) on a spatial team."""
    N, d = q.shape
    m = wmap[0].shape[0]
    P, R, A = np.empty((6, m)), np.empty((3, 3)), np.empty((6, m))
    piv, Nb = np.empty(m, dtype=np.int64), np.empty((m, max(m - 6, 1)))
    f, lengths, qp = np.empty(m), np.empty(m), np.empty(d)
    for i in range(N):
        pose = traj[i, min(k[i] + 1, t_len[i] - 1)]
        base = _tf_at(pose, q[i], wmap, attach, inv_lc, R, P, A, piv, Nb, f, lengths)
        out[i, col] = base
        c = col + 1
        for r in radii:
            for j in range(d):
                for sgn in (1.0, -1.0):
                    qp[:] = q[i]
                    qp[j] = min(max(q[i, j] + sgn * r * vstep[j], lo[j]), hi[j])
                    out[i, c] = _tf_at(pose, qp, wmap, attach, inv_lc, R, P, A, piv, Nb, f,
                                       lengths) - base
                    c += 1


@nb.njit(cache=True)
def ahead(traj, t_len, k, q, steps, wmap, attach, inv_lc, col, out):
    """The "ahead" part (see :func:`cable_envs.envs.parts.ahead`) on a spatial team."""
    N = q.shape[0]
    m = wmap[0].shape[0]
    P, R, A = np.empty((6, m)), np.empty((3, 3)), np.empty((6, m))
    piv, Nb = np.empty(m, dtype=np.int64), np.empty((m, max(m - 6, 1)))
    f, lengths = np.empty(m), np.empty(m)
    for i in range(N):
        for c in range(steps.shape[0]):
            pose = traj[i, min(k[i] + steps[c], t_len[i] - 1)]
            out[i, col + c] = _tf_at(pose, q[i], wmap, attach, inv_lc, R, P, A, piv, Nb, f,
                                     lengths)


@nb.njit(cache=True)
def _nearest_tensions(P, w, fref, f, G, r):
    """``f = fref + P^T (P P^T)^-1 (w - P fref)``: the tensions nearest the middle of the
    limits that produce ``w`` (Pott's closed-form method); False when ``P P^T`` is
    singular."""
    n, m = P.shape
    for i in range(n):
        s = w[i]
        for j in range(m):
            s -= P[i, j] * fref[j]
        r[i] = s
        for k2 in range(n):
            g = 0.0
            for j in range(m):
                g += P[i, j] * P[k2, j]
            G[i, k2] = g
    for c in range(n):  # solve G y = r in place (partial pivoting)
        p = c
        for rr in range(c + 1, n):
            if abs(G[rr, c]) > abs(G[p, c]):
                p = rr
        if abs(G[p, c]) < 1e-14:
            return False
        if p != c:
            for j in range(n):
                G[c, j], G[p, j] = G[p, j], G[c, j]
            r[c], r[p] = r[p], r[c]
        for rr in range(c + 1, n):
            a = G[rr, c] / G[c, c]
            for j in range(c, n):
                G[rr, j] -= a * G[c, j]
            r[rr] -= a * r[c]
    for c in range(n - 1, -1, -1):
        s = r[c]
        for j in range(c + 1, n):
            s -= G[c, j] * r[j]
        r[c] = s / G[c, c]
    for j in range(m):
        s = fref[j]
        for i in range(n):
            s += P[i, j] * r[i]
        f[j] = s
    return True


@nb.njit(cache=True)
def evaluate_loads(traj, k, wrench, q, wmap, attach, inv_lc, fmin, fmax, force_scale, feas,
                   margin, tensions, feasible, margin_reward):
    """Feasibility, capacity margin (N, moments over ``l_c``) and tensions (N; zeros where
    the closed form finds none within the limits) of every env at its current pose for the
    wrench that pose requires (``wrench (N, T, 6)``, world frame); finite limits only."""
    N = k.shape[0]
    m = attach.shape[0]
    P, R = np.empty((6, m)), np.empty((3, 3))
    lengths, w, fref = np.empty(m), np.empty(6), np.empty(m)
    G, r = np.empty((6, 6)), np.empty(6)
    top = 1.0
    for j in range(m):
        fref[j] = 0.5 * (fmin[j] + fmax[j])
        top = max(top, fmax[j])
    for i in range(N):
        short = spatial_map_of(traj[i, k[i]], q[i], wmap, attach, inv_lc, R, P, lengths)
        for c in range(6):
            w[c] = wrench[i, k[i], c] * (inv_lc if c >= 3 else 1.0)
        mg = -np.inf if short else capacity_margin(P, w, fmin, fmax)
        margin[i] = mg
        ok = mg >= -FEAS_TOL * top
        feas[i] = 1 if ok else 0
        feasible[i] = ok
        margin_reward[i] = min(max(mg / force_scale, -1.0), 1.0)
        found = ok and _nearest_tensions(P, w, fref, tensions[i], G, r)
        for j in range(m):
            if found and not (fmin[j] - 1e-9 * top <= tensions[i, j] <= fmax[j] + 1e-9 * top):
                found = False
        if not found:
            tensions[i, :] = 0.0
