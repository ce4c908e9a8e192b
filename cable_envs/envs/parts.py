"""The env step's parts, compiled: the team's move, the evaluation, the observation parts.

:class:`cable_envs.envs.core.TransportCore` calls them in this order each step; each works on
all ``N`` envs at once (arrays), so the single, vector and PettingZoo envs share them.

=================  ==========================================================
:func:`team_move`  each robot toward its target (or at its commanded velocity),
                   by :func:`cable_envs.model.moves.team_toward` / ``team_velocity``
:func:`advance`    the payload to its next pose
:func:`evaluate`   closure, TF, tensions, cable geometry; the "tf" reward term
:func:`features`   the parts pose, path, robots (``q``), cables and tf
:func:`probe`      the optional part "probe": the TF landscape at the next pose
:func:`ahead`      the optional part "ahead": the TF of staying put further on
=================  ==========================================================
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..model.feasibility import wrench_analysis, wrench_analysis4
from ..model.kernels import (
    CLOSED,
    DEGENERATE,
    closure4_of_columns,
    closure_core,
    rail_map,
    winch_map_of,
)
from ..model.moves import move_toward, move_velocity, team_toward, team_velocity

__all__ = ["advance", "ahead", "copy_finite", "current_poses", "evaluate", "features", "observation",
           "evaluate_loads", "evaluate_rails", "observations", "probe",
           "team_move", "team_move_gantries"]


@nb.njit(inline="always")
def _targets(action, lo, hi, target):
    """Position-mode targets: each action clipped to [-1, 1], -1 and 1 the ends of each
    coordinate's range."""
    N, m = action.shape
    for i in range(N):
        for j in range(m):
            a = min(max(action[i, j], -1.0), 1.0)
            target[i, j] = lo[j] + 0.5 * (a + 1.0) * (hi[j] - lo[j])


@nb.njit(inline="always")
def _motion_sums(dq, dq_prev, motion, accel):
    """``motion = sum |dq|``, ``accel = sum |dq - dq_prev|`` per env; then ``dq_prev = dq``."""
    N, m = dq.shape
    for i in range(N):
        mo = 0.0
        ac = 0.0
        for j in range(m):
            mo += abs(dq[i, j])
            ac += abs(dq[i, j] - dq_prev[i, j])
            dq_prev[i, j] = dq[i, j]
        motion[i] = mo
        accel[i] = ac


@nb.njit(cache=True)
def team_move(action, velocity_mode, vstep, lo, hi, planar, verts, nv, q, target, dq, dq_prev,
              motion, accel):
    """Every env's robots by their actions in [-1, 1] (clipped): targets (-1 and 1 the
    ends of each stroke or of a region's box; ``target`` is scratch space), or velocities
    as fractions of ``v_max``; the team's motion layout (``planar``, ``verts``, ``nv``)
    is :attr:`cable_envs.model.Scenario.motion_layout`. ``dq`` gets the move, ``motion``
    its size ``sum |dq|``, ``accel`` the change ``sum |dq - dq_prev|``; then ``dq_prev``
    becomes ``dq``."""
    if velocity_mode:
        team_velocity(q, action, vstep, lo, hi, planar, verts, nv, dq)
    else:
        _targets(action, lo, hi, target)
        team_toward(q, target, vstep, lo, hi, planar, verts, nv, dq)
    _motion_sums(dq, dq_prev, motion, accel)


@nb.njit(cache=True)
def team_move_gantries(action, velocity_mode, vstep, lo, hi, q, target, dq, dq_prev, motion,
                       accel):
    """:func:`team_move` for a team whose every coordinate moves on its own (a gantry
    team): the same move with three arguments fewer to dispatch, which the single env's
    step notices."""
    if velocity_mode:
        move_velocity(q, action, vstep, lo, hi, dq)
    else:
        _targets(action, lo, hi, target)
        move_toward(q, target, vstep, lo, hi, dq)
    _motion_sums(dq, dq_prev, motion, accel)


@nb.njit(cache=True)
def advance(k, t_len, done):
    """Each env's pose index one on (it stays at the last pose); ``done``: at the last."""
    for i in range(k.shape[0]):
        k[i] = min(k[i] + 1, t_len[i] - 1)
        done[i] = k[i] >= t_len[i] - 1


@nb.njit(cache=True)
def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@nb.njit(cache=True)
def _closure(P, f):
    """``(TF, status)`` of pulling map columns ``P`` (3, m), tensions into ``f``: the
    4-cable closed form where it applies, the general solver otherwise."""
    if P.shape[1] == 4:
        return closure4_of_columns(P, f)
    return closure_core(P, False, f)


@nb.njit(cache=True)
def evaluate(idx, traj, k, q, wmap, attach, inv_lc, tf, status, tensions,
             lengths, angles, closure_reward, tf_reward):
    """Closure, TF, tensions and cable geometry of envs ``idx`` at their current poses;
    ``tf_reward`` gets the "tf" reward term (``closure_reward`` outside closure). ``wmap``
    is the team's winch map (:attr:`cable_envs.model.Scenario.winch_map`)."""
    m = wmap[0].shape[0]
    P = np.empty((3, m))
    for i in idx:
        pose = traj[i, k[i]]
        if winch_map_of(pose, q[i], wmap, attach, inv_lc, P, lengths[i], angles[i]):
            tf[i] = -1.0
            status[i] = DEGENERATE
            tensions[i, :] = 0.0
        else:
            tf[i], status[i] = _closure(P, tensions[i])
        tf_reward[i] = tf[i] if status[i] == CLOSED else closure_reward


@nb.njit(cache=True)
def evaluate_loads(traj, k, wrench, q, wmap, attach, inv_lc, fmin, fmax, four, force_scale,
                   poses, w, feas, margin, tensions, feasible, margin_reward):
    """Feasibility, capacity margin and tensions (N) of every env at its current pose for
    the wrench that pose requires (``wrench (N, T, 3)``), by
    :func:`cable_envs.model.feasibility.wrench_analysis4` (``four``: four cables, finite
    limits) or the general kernel; ``feasible`` and the "margin" reward term
    (``margin / force_scale`` in [-1, 1]) from them; tensions not found are zeros.
    ``poses``, ``w`` and ``feas`` are scratch space."""
    N = k.shape[0]
    for i in range(N):
        for c in range(3):
            poses[i, c] = traj[i, k[i], c]
            w[i, c] = wrench[i, k[i], c]
    if four:
        wrench_analysis4(poses, q, wmap, attach, inv_lc, w, fmin, fmax, feas, margin, tensions)
    else:
        finite = True
        for j in range(fmax.shape[0]):
            finite = finite and np.isfinite(fmax[j])
        wrench_analysis(poses, q, wmap, attach, inv_lc, w, fmin, fmax, finite, feas, margin,
                        tensions)
    for i in range(N):
        feasible[i] = feas[i] == 1
        margin_reward[i] = min(max(margin[i] / force_scale, -1.0), 1.0)
        for j in range(tensions.shape[1]):
            if not tensions[i, j] == tensions[i, j]:  # NaN: none found
                tensions[i, j] = 0.0


@nb.njit(cache=True)
def evaluate_rails(idx, traj, k, q, origin, direction, attach, inv_lc, tf, status, tensions,
                   lengths, angles, closure_reward, tf_reward):
    """:func:`evaluate` for a gantry team, by the rail kernel (rails ``origin`` and unit
    ``direction`` ``(m, 2)``): the same numbers, about 20% faster than the general winch
    map on the paper's team (the env step's largest part)."""
    m = q.shape[1]
    P = np.empty((3, m))
    for i in idx:
        pose = traj[i, k[i]]
        if rail_map(pose, q[i], origin, direction, attach, inv_lc, P, lengths[i], angles[i]):
            tf[i] = -1.0
            status[i] = DEGENERATE
            tensions[i, :] = 0.0
        else:
            tf[i], status[i] = _closure(P, tensions[i])
        tf_reward[i] = tf[i] if status[i] == CLOSED else closure_reward


@nb.njit(cache=True)
def features(traj, t_len, k, q, lo, hi, lengths, angles, tf, K, out):
    """Full observation features per env (see TransportCore.feature_names)."""
    N, d = q.shape
    m = lengths.shape[1]
    for i in range(N):
        c = 0
        ki = k[i]
        x, y, phi = traj[i, ki, 0], traj[i, ki, 1], traj[i, ki, 2]
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = _wrap(phi)
        c = 3
        for h in range(1, K + 1):
            kk = min(ki + h, t_len[i] - 1)
            out[i, c] = traj[i, kk, 0] - x
            out[i, c + 1] = traj[i, kk, 1] - y
            out[i, c + 2] = _wrap(traj[i, kk, 2] - phi)
            c += 3
        for j in range(d):
            out[i, c + j] = 2.0 * (q[i, j] - lo[j]) / (hi[j] - lo[j]) - 1.0
        for j in range(m):
            out[i, c + d + j] = angles[i, j]
            out[i, c + d + m + j] = lengths[i, j]
        out[i, c + d + 2 * m] = tf[i]


@nb.njit(cache=True)
def _tf_at(pose, q, wmap, attach, inv_lc, P, f, lengths, angles):
    """TF of one configuration (-1 outside closure or degenerate); scratch arrays given."""
    if winch_map_of(pose, q, wmap, attach, inv_lc, P, lengths, angles):
        return -1.0
    t, st = _closure(P, f)
    return t if st == CLOSED else -1.0


@nb.njit(cache=True)
def probe(traj, t_len, k, q, lo, hi, vstep, radii, wmap, attach, inv_lc, col, out):
    """The "probe" observation part into ``out[:, col:]``: TF at the next pose for the
    current configuration, then for each radius and each coordinate ``j`` the change of that
    TF when coordinate ``j`` of ``q`` moves by ``+r`` and by ``-r`` (within its bounds; a
    mobile base's x and y each on their own).

    It shows the policy the local shape of the TF landscape it is about to move on, which
    positions and cable angles describe only implicitly (the optimum is a sharp ridge)."""
    N, d = q.shape
    m = wmap[0].shape[0]
    P = np.empty((3, m))
    f = np.empty(m)
    lengths = np.empty(m)
    angles = np.empty(m)
    qp = np.empty(d)
    for i in range(N):
        pose = traj[i, min(k[i] + 1, t_len[i] - 1)]
        base = _tf_at(pose, q[i], wmap, attach, inv_lc, P, f, lengths, angles)
        out[i, col] = base
        c = col + 1
        for r in radii:
            for j in range(d):
                for sgn in (1.0, -1.0):
                    qp[:] = q[i]
                    qp[j] = min(max(q[i, j] + sgn * r * vstep[j], lo[j]), hi[j])
                    out[i, c] = _tf_at(pose, qp, wmap, attach, inv_lc, P, f, lengths,
                                       angles) - base
                    c += 1


@nb.njit(cache=True)
def ahead(traj, t_len, k, q, steps, wmap, attach, inv_lc, col, out):
    """The "ahead" observation part into ``out[:, col:]``: TF of the current ``q`` at
    the poses ``steps`` ahead (the last pose past the end).

    A full-stroke move takes 1 / (v_max dt) steps (20 at the defaults), so a closure loss
    that only an early move avoids shows up here while there is still time to move."""
    N = q.shape[0]
    m = wmap[0].shape[0]
    P = np.empty((3, m))
    f = np.empty(m)
    lengths = np.empty(m)
    angles = np.empty(m)
    for i in range(N):
        for c in range(steps.shape[0]):
            pose = traj[i, min(k[i] + steps[c], t_len[i] - 1)]
            out[i, col + c] = _tf_at(pose, q[i], wmap, attach, inv_lc, P, f, lengths, angles)


@nb.njit(cache=True)
def copy_finite(src, dst):
    """Copy an action array into the float64 buffer of the same shape; False where a
    value is NaN or inf (the caller then raises, naming it)."""
    flat_s, flat_d = src.reshape(-1), dst.reshape(-1)
    for j in range(flat_s.shape[0]):
        v = flat_s[j]
        if not np.isfinite(v):
            return False
        flat_d[j] = v
    return True


@nb.njit(cache=True)
def observations(features, select, lo, hi):
    """Fresh float32 observations of every env, ``(N, len(select))``: ``features[:, select]``
    clipped to ``[lo, hi]`` (the observation space's bounds; the same numbers as numpy's
    astype then clip)."""
    N = features.shape[0]
    out = np.empty((N, select.shape[0]), np.float32)
    for i in range(N):
        for j in range(select.shape[0]):
            v = np.float32(features[i, select[j]])
            out[i, j] = min(max(v, lo[j]), hi[j])
    return out


@nb.njit(cache=True)
def group_observations(features, index, ids, lo, hi):
    """One agent group's observations of every env, ``(N, n, d)`` float32: agent ``a``
    sees ``features[:, index[a]]``, then its one-hot id ``ids[a]`` (none if ``ids`` has no
    columns), clipped to ``[lo[a], hi[a]]`` (the numbers of numpy's astype, concatenate,
    clip: :mod:`cable_envs.multi.batched`)."""
    N = features.shape[0]
    n, k = index.shape
    e = ids.shape[1]
    out = np.empty((N, n, k + e), np.float32)
    for i in range(N):
        for a in range(n):
            for j in range(k):
                v = np.float32(features[i, index[a, j]])
                out[i, a, j] = min(max(v, lo[a, j]), hi[a, j])
            for j in range(e):
                out[i, a, k + j] = min(max(ids[a, j], lo[a, k + j]), hi[a, k + j])
    return out


@nb.njit(cache=True)
def observation(features, row, select, lo, hi):
    """Env ``row``'s observation ``(len(select),)``, as :func:`observations` makes it."""
    return observations(features[row:row + 1], select, lo, hi)[0]


@nb.njit(cache=True)
def current_poses(traj, k):
    """Each env's current pose, a fresh ``(N, pose_dim)`` array (``traj[i, k[i]]``)."""
    N, D = k.shape[0], traj.shape[2]
    out = np.empty((N, D))
    for i in range(N):
        for c in range(D):
            out[i, c] = traj[i, k[i], c]
    return out
