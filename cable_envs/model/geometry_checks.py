"""Checks of a scenario's geometry that a file's syntax does not catch.

A scenario can parse and still be one where the cables never hold the payload: an outline
that crosses itself, a COM or attachment off the payload, two robots on one rail or winch
point, fewer cables than wrench closure needs. :func:`check_geometry` finds these and
returns them as ``(field, message, fatal)``; the scenario loader raises the fatal ones as
errors naming the file and field, and warns about the others (what a user may mean, with
what follows from it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .robots import Robot

__all__ = ["MIN_CABLES", "check_geometry", "point_in_polygon", "polygon_area", "self_intersects"]

#: wrench closure of a planar payload (n = 3 wrench coordinates) needs n + 1 cables
MIN_CABLES = 4
_TOL = 1e-9


def polygon_area(p: NDArray) -> float:
    """Signed area (shoelace); 0 for collinear vertices."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p1, p2, q1, q2) -> bool:
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > _TOL and d2 < -_TOL) or (d1 < -_TOL and d2 > _TOL)) and \
            ((d3 > _TOL and d4 < -_TOL) or (d3 < -_TOL and d4 > _TOL)):
        return True

    def on(a, b, c) -> bool:  # c on segment ab (collinear overlap)
        return (abs(_cross(a, b, c)) <= _TOL and min(a[0], b[0]) - _TOL <= c[0] <= max(a[0], b[0]) + _TOL
                and min(a[1], b[1]) - _TOL <= c[1] <= max(a[1], b[1]) + _TOL)

    return on(q1, q2, p1) or on(q1, q2, p2) or on(p1, p2, q1) or on(p1, p2, q2)


def self_intersects(p: NDArray) -> bool:
    """Whether two non-adjacent edges of the closed polygon touch or cross."""
    k = len(p)
    for i in range(k):
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue  # adjacent edges share a vertex
            if _segments_cross(p[i], p[(i + 1) % k], p[j], p[(j + 1) % k]):
                return True
    return False


def point_in_polygon(pt, p: NDArray, tol: float = 1e-9) -> bool:
    """Inside or on the boundary (within ``tol``) of the polygon ``p``."""
    x, y = float(pt[0]), float(pt[1])
    k = len(p)
    for i in range(k):  # on an edge
        a, b = p[i], p[(i + 1) % k]
        ab = b - a
        t = np.clip(np.dot(np.array([x, y]) - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
        if np.hypot(*(a + t * ab - (x, y))) <= tol:
            return True
    inside = False
    for i in range(k):
        (x1, y1), (x2, y2) = p[i], p[(i + 1) % k]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _in_convex_hull(pt, p: NDArray) -> bool:
    from scipy.spatial import ConvexHull

    hull = p[ConvexHull(p).vertices]
    return point_in_polygon(pt, hull)


def check_geometry(robots: list[Robot], outline: NDArray, com, attachments: NDArray,
                   arena: tuple[float, float, float, float], robot_key: str = "robots",
                   loaded: bool = False) -> list[tuple[str, str, bool]]:
    """Problems of a scenario's geometry, each ``(field, message, fatal)`` (see the module)."""
    out: list[tuple[str, str, bool]] = []
    p = np.asarray(outline, dtype=float)
    area = polygon_area(p)
    scale = max(float(np.ptp(p, axis=0).max()), 1e-12)
    if abs(area) <= 1e-9 * scale ** 2:
        out.append(("payload.outline", "has no area: its vertices are collinear", True))
        return out
    if self_intersects(p):
        out.append(("payload.outline", "crosses itself: give the vertices in order around "
                    "the payload (clockwise or anticlockwise)", True))
        return out
    com = np.asarray(com, dtype=float)
    if not point_in_polygon(com, p, 1e-9 * scale):
        if not _in_convex_hull(com, p):
            out.append(("payload.com", f"{com.tolist()} is outside the payload", True))
        else:
            out.append(("payload.com", f"{com.tolist()} is off the payload's outline (in a "
                        "notch of it): a COM there is possible only for an uneven density", False))
    for i, a in enumerate(np.asarray(attachments, dtype=float)):
        if not point_in_polygon(a, p, 1e-6 * scale):
            out.append((f"{robot_key}[{i}].attachment", f"{a.tolist()} is off the payload "
                        "(outside its outline)", True))
    m = len(robots)
    if m < MIN_CABLES - 1 or (m < MIN_CABLES and not loaded):
        why = ("wrench closure of a planar payload needs at least "
               f"{MIN_CABLES} cables (n + 1 for n = 3), so TF would be -1 everywhere"
               + ("" if loaded else "; with a load (payload.mass, an external wrench) three "
                  "cables may hold it where the path needs") if m >= MIN_CABLES - 1 else
               f"a planar wrench needs at least {MIN_CABLES - 1} cables")
        out.append((robot_key, f"has {m} robot(s): {why}", True))
    xmin, xmax, ymin, ymax = arena
    margin = 1e-9 * max(xmax - xmin, ymax - ymin)
    for i, r in enumerate(robots):
        pts = r.reach()  # a region (a mobile base's) is where it may go: it may lie anywhere
        outside = ((pts[:, 0] < xmin - margin) | (pts[:, 0] > xmax + margin)
                   | (pts[:, 1] < ymin - margin) | (pts[:, 1] > ymax + margin))
        if outside.any():
            out.append((f"{robot_key}[{i}]", f"robot {r.name!r}: its {r.place} leaves the arena "
                        f"x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g} (the payload's COM stays "
                        "inside it; cables from outside still pull, if you mean a wider frame)",
                        False))
    spans = [r.winch_segment() for r in robots]
    for i in range(m):
        for j in range(i + 1, m):
            if spans[i] is None or spans[j] is None:
                continue
            (a1, b1), (a2, b2) = spans[i], spans[j]
            ri, rj = robots[i], robots[j]
            if _segments_cross(a1, b1, a2, b2) and (
                    np.allclose(a1, b1) or np.allclose(a2, b2)
                    or abs(_cross(a1, b1, a2)) <= _TOL and abs(_cross(a1, b1, b2)) <= _TOL):
                what = ri.place if ri.place == rj.place else "rail"
                out.append((f"{robot_key}[{j}]", f"robot {rj.name!r} shares a {what} with "
                            f"robot {ri.name!r} (index {i}): two winches in one place", True))
    return out
