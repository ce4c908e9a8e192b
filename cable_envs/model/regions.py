"""A mobile base's region: a box or a convex polygon, and the projection into it (compiled).

The region's convexity is what makes the robots' move simple: the straight move from a
point inside toward a target inside stays inside, so a move is "head for the target
projected into the region, at most ``v_max * dt``". A polygon is given counter-clockwise
(:func:`cable_envs.model.robots.convex_ccw`); a box needs no polygon (``nv = 0``: the
clip to the bounds is the projection).
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["first_outside", "inside_polygon", "project_planar", "project_rows"]


@nb.njit(cache=True)
def inside_polygon(px, py, verts, nv, tol):
    """Whether ``(px, py)`` lies in the convex CCW polygon ``verts[:nv]`` (within ``tol``
    metres of every edge's line)."""
    for k in range(nv):
        ax, ay = verts[k, 0], verts[k, 1]
        kn = k + 1 if k + 1 < nv else 0
        ex, ey = verts[kn, 0] - ax, verts[kn, 1] - ay
        # left of every edge (CCW): cross(e, p - a) >= 0, scaled to a distance
        if ex * (py - ay) - ey * (px - ax) < -tol * np.sqrt(ex * ex + ey * ey):
            return False
    return True


@nb.njit(cache=True)
def project_planar(px, py, lo_x, hi_x, lo_y, hi_y, verts, nv):
    """The point of the region nearest to ``(px, py)``: the box ``[lo, hi]``, or (``nv >
    0``) the convex CCW polygon ``verts[:nv]`` (whose bounding box that is)."""
    if nv == 0:
        return min(max(px, lo_x), hi_x), min(max(py, lo_y), hi_y)
    if inside_polygon(px, py, verts, nv, 0.0):
        return px, py
    best, bx, by = np.inf, px, py
    for k in range(nv):
        ax, ay = verts[k, 0], verts[k, 1]
        kn = k + 1 if k + 1 < nv else 0
        ex, ey = verts[kn, 0] - ax, verts[kn, 1] - ay
        t = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        cx, cy = ax + t * ex, ay + t * ey
        d = (cx - px) ** 2 + (cy - py) ** 2
        if d < best:
            best, bx, by = d, cx, cy
    return bx, by


@nb.njit(cache=True)
def project_rows(q, j, lo_x, hi_x, lo_y, hi_y, verts, nv):
    """Every row's ``(q[:, j], q[:, j + 1])`` projected into the region, in place."""
    for i in range(q.shape[0]):
        q[i, j], q[i, j + 1] = project_planar(q[i, j], q[i, j + 1], lo_x, hi_x, lo_y, hi_y,
                                              verts, nv)


@nb.njit(cache=True)
def first_outside_box(q, lo, hi, tol):
    """The first ``(row, column)`` of ``q (N, d)`` outside ``[lo - tol, hi + tol]``, or
    ``(-1, -1)``: one pass, no temporaries (a batch of 10^6 rows is checked on every call)."""
    for i in range(q.shape[0]):
        for j in range(q.shape[1]):
            v = q[i, j]
            if v < lo[j] - tol or v > hi[j] + tol:
                return i, j
    return -1, -1


@nb.njit(cache=True)
def first_outside(q, j, verts, nv, tol):
    """The first row whose ``(q[:, j], q[:, j + 1])`` lies outside the polygon (by more
    than ``tol``), or -1."""
    for i in range(q.shape[0]):
        if not inside_polygon(q[i, j], q[i, j + 1], verts, nv, tol):
            return i
    return -1
