"""The robots' move, compiled: every coordinate of ``q`` toward its target (or at a
commanded velocity) within its step limit and its bounds or region.

A scalar coordinate (a gantry's travel, an arm's angle) moves on its own by at most its
step limit (``v_max dt``; an arm's ``v_max dt / L``, its tip's speed) within its bounds; a
planar robot's ``(x, y)`` (a mobile base) heads for its target projected into its region by
at most ``v_max dt`` in the plane, so its planar speed, not each axis, is limited; a fixed
winch has nothing to move. The layout (which coordinates are planar, their regions) is
:attr:`cable_envs.model.Scenario.motion_layout`, the step limits
:meth:`cable_envs.problem.Problem.step_limits`. The envs and the planners share these.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .regions import project_planar

__all__ = ["move_toward", "move_velocity", "team_toward", "team_velocity"]


@nb.njit(cache=True)
def move_toward(q, target, vstep, lo, hi, dq):
    """Move every row of ``q`` (``(N, d)``, in place) toward the same row of ``target`` by
    at most ``vstep`` per variable, within ``[lo, hi]``; the move goes into ``dq``."""
    N, d = q.shape
    for i in range(N):
        for j in range(d):
            step = min(max(target[i, j] - q[i, j], -vstep[j]), vstep[j])
            new = min(max(q[i, j] + step, lo[j]), hi[j])
            dq[i, j] = new - q[i, j]
            q[i, j] = new


@nb.njit(cache=True)
def move_velocity(q, fraction, vstep, lo, hi, dq):
    """Move every row of ``q`` (``(N, d)``, in place) by ``fraction * vstep`` (a velocity
    command as a fraction of the limit, clipped to [-1, 1]), within ``[lo, hi]``; the move
    goes into ``dq``."""
    N, d = q.shape
    for i in range(N):
        for j in range(d):
            a = min(max(fraction[i, j], -1.0), 1.0)
            new = min(max(q[i, j] + a * vstep[j], lo[j]), hi[j])
            dq[i, j] = new - q[i, j]
            q[i, j] = new


@nb.njit(inline="always")
def _planar_toward(x, y, tx, ty, v, lo_x, hi_x, lo_y, hi_y, verts, r, nv):
    # head for the target projected into the region, at most v in the plane; the straight
    # move stays inside a convex region, and the final projection only absorbs rounding
    if nv == 0:  # a box: clipping is the projection
        tx, ty = min(max(tx, lo_x), hi_x), min(max(ty, lo_y), hi_y)
    else:
        tx, ty = project_planar(tx, ty, lo_x, hi_x, lo_y, hi_y, verts[r], nv)
    dx, dy = tx - x, ty - y
    n2 = dx * dx + dy * dy
    if n2 > v * v:
        s = v / np.sqrt(n2)
        dx, dy = dx * s, dy * s
    if nv == 0:
        return min(max(x + dx, lo_x), hi_x), min(max(y + dy, lo_y), hi_y)
    return project_planar(x + dx, y + dy, lo_x, hi_x, lo_y, hi_y, verts[r], nv)


@nb.njit(cache=True)
def team_toward(q, target, vstep, lo, hi, planar, verts, nv, dq):
    """Move every row of the team's configurations ``q`` (``(N, d)``, in place) toward the
    same row of ``target``: a scalar coordinate (``planar[j] == -1``) as
    :func:`move_toward` does, a planar robot's ``(x, y)`` (``planar[j] = r >= 0``) by at
    most ``vstep[j]`` in the plane, inside its region ``r`` (``verts[r, :nv[r]]``, or its
    box). The move goes into ``dq``. ``planar``, ``verts``, ``nv``:
    :attr:`cable_envs.model.Scenario.motion_layout`."""
    N, d = q.shape
    for i in range(N):
        for j in range(d):
            r = planar[j]
            if r == -1:
                step = min(max(target[i, j] - q[i, j], -vstep[j]), vstep[j])
                new = min(max(q[i, j] + step, lo[j]), hi[j])
                dq[i, j] = new - q[i, j]
                q[i, j] = new
            elif r >= 0:
                x, y = q[i, j], q[i, j + 1]
                nx, ny = _planar_toward(x, y, target[i, j], target[i, j + 1], vstep[j], lo[j],
                                        hi[j], lo[j + 1], hi[j + 1], verts, r, nv[r])
                dq[i, j], dq[i, j + 1] = nx - x, ny - y
                q[i, j], q[i, j + 1] = nx, ny


@nb.njit(cache=True)
def team_velocity(q, fraction, vstep, lo, hi, planar, verts, nv, dq):
    """Move every row of ``q`` (``(N, d)``, in place) by the velocity command ``fraction``
    (of each limit, clipped to [-1, 1]; a planar robot's ``(x, y)`` command to the unit
    disc), within the bounds and regions; the move goes into ``dq``."""
    N, d = q.shape
    for i in range(N):
        for j in range(d):
            r = planar[j]
            if r == -1:
                a = min(max(fraction[i, j], -1.0), 1.0)
                new = min(max(q[i, j] + a * vstep[j], lo[j]), hi[j])
                dq[i, j] = new - q[i, j]
                q[i, j] = new
            elif r >= 0:
                ax = min(max(fraction[i, j], -1.0), 1.0)
                ay = min(max(fraction[i, j + 1], -1.0), 1.0)
                n = np.sqrt(ax * ax + ay * ay)
                if n > 1.0:
                    ax, ay = ax / n, ay / n
                v = vstep[j]
                nx, ny = project_planar(q[i, j] + ax * v, q[i, j + 1] + ay * v, lo[j], hi[j],
                                        lo[j + 1], hi[j + 1], verts[r], nv[r])
                dq[i, j], dq[i, j + 1] = nx - q[i, j], ny - q[i, j + 1]
                q[i, j], q[i, j + 1] = nx, ny
