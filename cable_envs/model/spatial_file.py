"""Spatial scenario files: ``space = "spatial"``, parsed with errors that name the field.

Schema (metres, kg, N)::

    name = "ipanema8"
    space = "spatial"
    [arena]                                # where the payload's COM may go
    x = [xmin, xmax]
    y = [ymin, ymax]
    z = [zmin, zmax]
    [payload]
    size = [lx, ly, lz]                    # a box, centred on the box frame's origin
    com = [x, y, z]                        # optional, box frame (default its centre)
    mass = 10.0                            # optional, kg
    inertia = 0.5                          # optional, kg m^2 (isotropic, about the COM)
    [[robots]]                             # one table per robot, in cable order
    name = "W1"
    kind = "fixed3d"                       # a spatial kind: "gantry3d", "mast", "fixed3d",
                                           #   "arm3d" (each kind's file_fields)
    attachment = { corner = 5 }            # box corner (bit 0: +x, bit 1: +y, bit 2: +z)
                                           # or { point = [x, y, z] } in the box frame
    tension = [10.0, 1000.0]               # optional: this cable's limits, N

Loads, all optional::

    gravity = [0.0, 0.0, -9.81]            # m/s^2
    external_wrench = [0, 0, 0, 0, 0, 0]   # fx, fy, fz (N), tx, ty, tz (N m), world frame
    tension = [10.0, 1000.0]               # every cable's default limits, N
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .fields import Fields, ScenarioError
from .scenario_file import _tension, cable_limits, read_robot
from .spatial_loads import SpatialLoads
from .spatial_payload import SpatialPayload, box_corners
from .spatial_scenario import SpatialScenario

__all__ = ["spatial_scenario_from_dict"]


def _attachment3(spec: Any, where: str, source: str, size) -> tuple[float, float, float]:
    f = Fields(spec, where, source)
    keys = set(spec)
    if keys == {"corner"}:
        c = f.get("corner")
        if not isinstance(c, int) or isinstance(c, bool) or not 0 <= c < 8:
            raise f.fail("corner", f"must be an integer in 0..7, got {c!r}")
        return tuple(box_corners(size)[c])
    if keys == {"point"}:
        return f.triple("point")
    raise ScenarioError(f"{source}: {where}: give exactly one of {{corner = i}} or "
                        f"{{point = [x, y, z]}}, got keys {sorted(keys)}")


def _robot(table: Any, i: int, source: str, size):
    return read_robot(table, i, source, 3,
                      lambda spec, where: _attachment3(spec, where, source, size))


def _vector(f: Fields, key: str, n: int, default: list[float], what: str) -> tuple[float, ...]:
    v = f.get(key, default)
    if not (isinstance(v, list) and len(v) == n and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
            for c in v)):
        raise f.fail(key, f"must be {n} finite numbers {what}, got {v!r}")
    return tuple(float(c) for c in v)


def spatial_scenario_from_dict(data: dict, source: str = "<scenario>") -> SpatialScenario:
    """Build a :class:`SpatialScenario` from a parsed TOML table (see the module)."""
    top = Fields(data, "", source)
    top.get("space")
    name = top.string("name", default=Path(source).stem or "scenario")
    arena = Fields(top.get("arena", {}), "arena", source)
    box = [arena.pair(k, default=[-1.0, 1.0], increasing=True) for k in "xyz"]
    arena.finish()
    pay = Fields(top.get("payload"), "payload", source)
    if "outline" in pay.table:
        raise pay.fail("outline", "is a planar payload's; a spatial payload gives its box "
                       "size = [lx, ly, lz]")
    size = _vector(pay, "size", 3, [], "[lx, ly, lz] (m)")
    if min(size) <= 0:
        raise pay.fail("size", f"must be three positive lengths, got {list(size)}")
    com = pay.triple("com", default=[0.0, 0.0, 0.0])
    mass = pay.number("mass", default=0.0)
    inertia = pay.number("inertia", default=0.0)
    for k, v in (("mass", mass), ("inertia", inertia)):
        if v < 0:
            raise pay.fail(k, f"must be >= 0, got {v!r}")
    pay.finish()
    gravity = _vector(top, "gravity", 3, [0.0, 0.0, 0.0], "[gx, gy, gz] (m/s^2)")
    if "friction" in top.table:
        raise top.fail("friction", "is a floor's: a spatial payload hangs in its cables")
    external = _vector(top, "external_wrench", 6, [0.0] * 6,
                       "[fx, fy, fz, tx, ty, tz] (N, N m)")
    default_tension = _tension(top, "tension") if "tension" in top.table else None
    raw = top.get("robots")
    if not isinstance(raw, list) or not raw:
        raise top.fail("robots", "must be a non-empty array of tables ([[robots]])")
    top.finish()
    triples = [_robot(t, i, source, size) for i, t in enumerate(raw)]
    tension = cable_limits([t for _, _, t in triples], default_tension, source)
    winches = [r.winch_segment() for r, _, _ in triples]
    for i in range(len(winches)):
        for j in range(i):
            if winches[i] is not None and winches[j] is not None and all(
                    np.allclose(a, b) for a, b in zip(winches[i], winches[j])):
                raise ScenarioError(f"{source}: robots[{i}]: its winch is where robots[{j}]'s "
                                    "is (two cables from one point)")
    try:
        payload = SpatialPayload(size, com, np.array([p for _, p, _ in triples]))
        loads = SpatialLoads(mass, inertia, gravity, 0.0, external, tension)
        return SpatialScenario([r for r, _, _ in triples], payload,
                               tuple(v for pair in box for v in pair), name, loads)
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
