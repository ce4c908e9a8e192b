"""Scenario TOML files: parsing with errors that name the file and the field.

Schema (every length in metres, angles in degrees)::

    name = "my-robot"                      # optional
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
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .fields import MAX_COORD, Fields, ScenarioError, ScenarioWarning
from .geometry_checks import check_geometry
from .payload import Attachment, Payload
from .robots import ROBOT_KINDS, Robot
from .scenario import Scenario

__all__ = ["BUILTIN_SCENARIOS", "ScenarioError", "ScenarioWarning", "load_scenario",
           "scenario_from_dict"]

BUILTIN_DIR = Path(__file__).parent / "scenarios"
BUILTIN_SCENARIOS = tuple(sorted(p.stem for p in BUILTIN_DIR.glob("*.toml")))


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


def _agent(table: Any, i: int, source: str, n_vertices: int,
           key: str = "robots") -> tuple[Robot, Attachment]:
    where = f"{key}[{i}]"
    f = Fields(table, where, source)
    name = f.string("name", default=chr(ord("A") + i) if i < 26 else f"robot{i}")
    kind = f.string("kind", default="gantry")
    cls = ROBOT_KINDS.get(kind)
    if cls is None:
        raise f.fail("kind", f"unknown robot kind {kind!r} ({', '.join(ROBOT_KINDS)})")
    moves = len(cls.variables) > 0  # a robot that does not move has no speed limit
    v_max = f.number("v_max", positive=True) if "v_max" in f.table and moves else None
    try:
        agent = cls.from_table(f, name, v_max)
    except ScenarioError:
        raise
    except ValueError as exc:
        raise f.fail("kind", str(exc)) from None
    att = _attachment(f.get("attachment"), f"{where}.attachment", source, n_vertices)
    f.finish()
    return agent, att


def scenario_from_dict(data: dict, source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML table; ``source`` names it in errors."""
    top = Fields(data, "", source)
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
    pay.finish()
    # [[robots]]; files from before the rename say [[agents]], which still loads
    key = "agents" if "agents" in top.table and "robots" not in top.table else "robots"
    if "agents" in top.table and "robots" in top.table:
        raise top.fail("agents", "and [[robots]] both given: use [[robots]] only")
    robots_raw = top.get(key)
    if not isinstance(robots_raw, list) or not robots_raw:
        raise top.fail(key, f"must be a non-empty array of tables ([[{key}]])")
    top.finish()
    pairs = [_agent(t, i, source, len(outline), key) for i, t in enumerate(robots_raw)]
    payload = Payload(outline, com, tuple(att for _, att in pairs))
    try:
        scenario = Scenario([a for a, _ in pairs], payload, (*ax, *ay), name)
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    robots = [a for a, _ in pairs]
    for field, msg, fatal in check_geometry(robots, payload.outline, payload.com,
                                            payload.attachments + payload.com, (*ax, *ay), key):
        if fatal:
            raise ScenarioError(f"{source}: {field}: {msg}")
        warnings.warn(f"{source}: {field}: {msg}", ScenarioWarning, stacklevel=3)
    return scenario


def load_scenario(name_or_path: str | Path = "paper") -> Scenario:
    """Load a built-in scenario by name (``"paper"``) or a scenario TOML file by path."""
    if isinstance(name_or_path, Scenario):
        return name_or_path
    text = str(name_or_path)
    if text in BUILTIN_SCENARIOS:
        path = BUILTIN_DIR / f"{text}.toml"
    else:
        path = Path(text)
        if not path.exists():
            raise ScenarioError(
                f"scenario {text!r} is neither a built-in name {list(BUILTIN_SCENARIOS)} "
                "nor an existing TOML file"
            )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read scenario file: {exc}") from None
    return scenario_from_dict(data, str(path))
