"""Scenario TOML files: parsing with errors that name the file and the field.

Schema (every length in metres, angles in degrees)::

    name = "my-robot"                      # optional
    space = "planar"                       # optional; "spatial": see model/spatial_file.py
    [arena]                                # optional, default the 2 m x 2 m frame
    x = [xmin, xmax]
    y = [ymin, ymax]
    [payload]
    outline = [[x, y], ...]                # >= 3 vertices, drawing frame
    com = [x, y]                           # centre of mass, drawing frame
    [[robots]]                             # one table per robot, in cable order
    name = "A"
    kind = "gantry"                        # a registered kind (ROBOT_KINDS): "gantry",
                                           #   "mobile", "fixed", "arm"; its own fields
                                           #   follow (each kind's ``file_fields``)
    attachment = { vertex = 1 }            # or { edge = 1, fraction = 0.5 }
                                           # or { point = [x, y] }
    tension = [1.0, 100.0]                 # optional: this cable's limits, N

Loads, all optional (a scenario without them is the paper's massless payload)::

    gravity = [0.0, -9.81]                 # m/s^2 in the plane of motion (vertical plane)
    friction = 0.3                         # or: Coulomb coefficient against the floor
    external_wrench = [0.0, 0.0, 0.0]      # fx, fy (world, N), tau (N m)
    tension = [1.0, 100.0]                 # every cable's default limits, N
    [payload]
    mass = 2.0                             # kg
    inertia = 0.02                         # kg m^2 about the COM
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .fields import MAX_COORD, Fields, ScenarioError, ScenarioWarning
from .geometry_checks import check_geometry
from .loads import Loads
from .payload import Attachment, Payload
from .random_team import is_random_team, random_team, random_team_family, random_team_seed
from .robots import ROBOT_KINDS, Robot
from .scenario import Scenario

__all__ = ["BUILTIN_SCENARIOS", "PLANAR_SCENARIOS", "SPATIAL_SCENARIOS", "ScenarioError",
           "ScenarioWarning", "load_scenario",
           "scenario_from_dict"]

BUILTIN_DIR = Path(__file__).parent / "scenarios"
BUILTIN_SCENARIOS = tuple(sorted(p.stem for p in BUILTIN_DIR.glob("*.toml")))
#: the built-ins whose payload moves in space (``space = "spatial"``); the rest are planar
SPATIAL_SCENARIOS = tuple(n for n in BUILTIN_SCENARIOS if tomllib.loads(
    (BUILTIN_DIR / f"{n}.toml").read_text(encoding="utf-8")).get("space") == "spatial")
PLANAR_SCENARIOS = tuple(n for n in BUILTIN_SCENARIOS if n not in SPATIAL_SCENARIOS)


def _attachment(spec: Any, where: str, source: str, n_vertices: int) -> Attachment:
    f = Fields(spec, where, source)
    keys = set(spec)
    if keys == {"vertex"}:
        v = f.get("vertex")
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < n_vertices:
            raise f.fail("vertex", f"must be an integer in 0..{n_vertices - 1}, got {v!r}")
        return Attachment.vertex(v)
    if keys == {"edge", "fraction"}:
        e = f.get("edge")
        if not isinstance(e, int) or isinstance(e, bool) or not 0 <= e < n_vertices:
            raise f.fail("edge", f"must be an integer in 0..{n_vertices - 1}, got {e!r}")
        frac = f.number("fraction")
        if not 0.0 <= frac <= 1.0:
            raise f.fail("fraction", f"must be in [0, 1], got {frac!r}")
        return Attachment.edge(e, frac)
    if keys == {"point"}:
        return Attachment.at(*f.pair("point"))
    raise ScenarioError(
        f"{source}: {where}: give exactly one of {{vertex = i}}, {{edge = i, fraction = s}} "
        f"or {{point = [x, y]}}, got keys {sorted(keys)}"
    )


def _triple(f: Fields, key: str) -> tuple[float, float, float]:
    v = f.get(key, [0.0, 0.0, 0.0])
    if not (isinstance(v, list) and len(v) == 3 and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v)):
        raise f.fail(key, f"must be three finite numbers [fx, fy, tau] (N, N, N m), got {v!r}")
    return float(v[0]), float(v[1]), float(v[2])


def _tension(f: Fields, key: str) -> tuple[float, float]:
    lo, hi = f.pair(key, increasing=True)
    if lo < 0:
        raise f.fail(key, f"must be [f_min, f_max] in N with 0 <= f_min < f_max, got {[lo, hi]}")
    return lo, hi


def robot_class(f: Fields, space: int) -> type[Robot]:
    """The registered kind a ``[[robots]]`` table names, which must be of the scenario's
    space (2: planar, 3: spatial)."""
    kind = f.string("kind", default="gantry" if space == 2 else "gantry3d")
    cls = ROBOT_KINDS.get(kind)
    if cls is None:
        raise f.fail("kind", f"unknown robot kind {kind!r} ({', '.join(ROBOT_KINDS)})")
    if cls.space != space:
        same = [k for k, c in ROBOT_KINDS.items() if c.space == space]
        if space == 2:
            raise f.fail("kind", f"{kind!r} is a spatial kind, and this scenario is planar "
                         f"(planar kinds: {', '.join(same)}; a spatial scenario says "
                         'space = "spatial")')
        raise f.fail("kind", f"{kind!r} is a planar kind, and this scenario is spatial "
                     f"(spatial kinds: {', '.join(same)})")
    return cls


def _agent(table: Any, i: int, source: str, n_vertices: int,
           key: str = "robots") -> tuple[Robot, Attachment, tuple[float, float] | None]:
    return read_robot(table, i, source, 2, lambda spec, where: _attachment(
        spec, where, source, n_vertices), key)


def cable_limits(own: list, default: tuple[float, float] | None, source: str,
                 key: str = "robots") -> list | None:
    """Every cable's ``[f_min, f_max]`` (its own, else the file's default), or None where no
    cable has limits; a ScenarioError naming the first cable left without them."""
    limits = [t if t is not None else default for t in own]
    if all(t is None for t in limits):
        return None
    if any(t is None for t in limits):
        i = next(i for i, t in enumerate(limits) if t is None)
        raise ScenarioError(f"{source}: {key}[{i}].tension: is missing (other cables give "
                            "theirs): give it here, or every cable's default as a top-level "
                            "tension = [f_min, f_max]")
    return limits


def read_robot(table: Any, i: int, source: str, space: int,
               attachment: Callable[[Any, str], Any], key: str = "robots"
               ) -> tuple[Robot, Any, tuple[float, float] | None]:
    """The robot, its attachment (``attachment(spec, where)`` parses it: a planar or a
    spatial payload's) and its tension limits (or None) of ``[[robots]]`` table ``i``."""
    where = f"{key}[{i}]"
    f = Fields(table, where, source)
    name = f.string("name", default=chr(ord("A") + i) if i < 26 else f"robot{i}")
    cls = robot_class(f, space)
    moves = len(cls.variables) > 0  # a robot that does not move has no speed limit
    v_max = f.number("v_max", positive=True) if "v_max" in f.table and moves else None
    try:
        agent = cls.from_table(f, name, v_max)
    except ScenarioError:
        raise
    except ValueError as exc:
        raise f.fail("kind", str(exc)) from None
    att = attachment(f.get("attachment"), f"{where}.attachment")
    tension = _tension(f, "tension") if "tension" in f.table else None
    f.finish()
    return agent, att, tension


def scenario_from_dict(data: dict, source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML table; ``source`` names it in errors
    (``space = "spatial"``: a :class:`~cable_envs.model.spatial_scenario.SpatialScenario`,
    :mod:`cable_envs.model.spatial_file`)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario file is a table, got {type(data).__name__}")
    space = data.get("space", "planar")
    if space == "spatial":
        from .spatial_file import spatial_scenario_from_dict

        return spatial_scenario_from_dict(data, source)
    if space != "planar":
        raise ScenarioError(f'{source}: space: must be "planar" or "spatial", got {space!r}')
    top = Fields(data, "", source)
    top.get("space", "planar")
    name = top.string("name", default=Path(source).stem or "scenario")
    arena = Fields(top.get("arena", {}), "arena", source)
    ax = arena.pair("x", default=[-1.0, 1.0], increasing=True)
    ay = arena.pair("y", default=[-1.0, 1.0], increasing=True)
    arena.finish()
    pay = Fields(top.get("payload"), "payload", source)
    outline = pay.get("outline")
    if not (isinstance(outline, list) and len(outline) >= 3 and all(
        isinstance(v, list) and len(v) == 2
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                for c in v) for v in outline)):
        raise pay.fail("outline", "must be a list of at least 3 [x, y] pairs of finite numbers")
    if max(abs(c) for v in outline for c in v) > MAX_COORD:
        raise pay.fail("outline", f"must be within +-{MAX_COORD:g} m")
    com = pay.pair("com")
    mass = pay.number("mass", default=0.0)
    inertia = pay.number("inertia", default=0.0)
    for k, v in (("mass", mass), ("inertia", inertia)):
        if v < 0:
            raise pay.fail(k, f"must be >= 0, got {v!r}")
    pay.finish()
    gravity = top.pair("gravity", default=[0.0, 0.0])
    friction = top.number("friction", default=0.0)
    if friction < 0:
        raise top.fail("friction", f"must be >= 0 (a Coulomb coefficient), got {friction!r}")
    if friction > 0 and any(gravity):
        raise top.fail("friction", "is a floor's, and gravity in the plane of motion means no "
                       "floor: give friction or gravity, not both")
    if friction > 0 and mass == 0:
        raise top.fail("friction", "needs the payload's mass (payload.mass): its normal load "
                       "is m g0")
    external = _triple(top, "external_wrench")
    default_tension = _tension(top, "tension") if "tension" in top.table else None
    # [[robots]]; files from before the rename say [[agents]], which still loads
    key = "agents" if "agents" in top.table and "robots" not in top.table else "robots"
    if "agents" in top.table and "robots" in top.table:
        raise top.fail("agents", "and [[robots]] both given: use [[robots]] only")
    robots_raw = top.get(key)
    if not isinstance(robots_raw, list) or not robots_raw:
        raise top.fail(key, f"must be a non-empty array of tables ([[{key}]])")
    top.finish()
    triples = [_agent(t, i, source, len(outline), key) for i, t in enumerate(robots_raw)]
    pairs = [(a, att) for a, att, _ in triples]
    payload = Payload(outline, com, tuple(att for _, att in pairs))
    tension = cable_limits([t for _, _, t in triples], default_tension, source, key)
    loads = Loads(mass, inertia, gravity, friction, external, tension)
    try:
        scenario = Scenario([a for a, _ in pairs], payload, (*ax, *ay), name, loads)
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    robots = [a for a, _ in pairs]
    for field, msg, fatal in check_geometry(robots, payload.outline, payload.com,
                                            payload.attachments + payload.com, (*ax, *ay), key,
                                            loads.moves_mass):
        if fatal:
            raise ScenarioError(f"{source}: {field}: {msg}")
        warnings.warn(f"{source}: {field}: {msg}", ScenarioWarning, stacklevel=3)
    return scenario


def load_scenario(name_or_path: str | Path = "paper") -> Scenario:
    """Load a built-in scenario by name (``"paper"``) or a scenario TOML file by path."""
    if isinstance(name_or_path, Scenario):
        return name_or_path
    text = str(name_or_path)
    if is_random_team(text):  # a drawn team (cable_envs.model.random_team)
        return random_team(random_team_seed(text), random_team_family(text))
    if text in BUILTIN_SCENARIOS:
        path = BUILTIN_DIR / f"{text}.toml"
    else:
        path = Path(text)
        if not path.exists():
            raise ScenarioError(
                f"scenario {text!r} is neither a built-in name {list(BUILTIN_SCENARIOS)}, "
                "a drawn team 'random:<seed>' / 'random_arms:<seed>' nor an existing TOML file"
            )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read scenario file: {exc}") from None
    return scenario_from_dict(data, str(path))
