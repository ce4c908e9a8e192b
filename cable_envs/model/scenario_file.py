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
    kind = "gantry"                        # "gantry", "fixed" or "mobile"
    start = [x0, y0]                       # gantry: rail start
    angle_deg = 0.0                        # gantry: rail direction phi0
    stroke = 1.0                           # gantry: rail length (> 0)
    position = [x, y]                      # fixed: winch position
    x_range = [lo, hi]                     # mobile: box of the vehicle
    y_range = [lo, hi]
    region = [[x, y], ...]                 # mobile: or a convex polygon (>= 3 vertices)
    v_max = 0.3                            # gantry, mobile: own speed limit, m/s (optional;
                                           #   default the problem's v_max)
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

from .geometry_checks import check_geometry
from .payload import Attachment, Payload
from .robots import FixedWinch, Gantry, MobileBase, Robot
from .scenario import Scenario

__all__ = ["BUILTIN_SCENARIOS", "ScenarioError", "ScenarioWarning", "load_scenario",
           "scenario_from_dict"]

BUILTIN_DIR = Path(__file__).parent / "scenarios"
BUILTIN_SCENARIOS = tuple(sorted(p.stem for p in BUILTIN_DIR.glob("*.toml")))


#: the largest coordinate a scenario file may give (metres): beyond it, a typo
MAX_COORD = 1e6


class ScenarioWarning(UserWarning):
    """A scenario that loads but may not be what its author meant (the message says what
    follows from it)."""


class ScenarioError(ValueError):
    """A scenario file or table is malformed; the message names the file and field."""


class _Fields:
    def __init__(self, table: Any, where: str, source: str) -> None:
        if not isinstance(table, dict):
            raise ScenarioError(f"{source}: {where} must be a table, got {type(table).__name__}")
        self.table, self.where, self.source = table, where, source
        self.used: set[str] = set()

    def fail(self, key: str, msg: str) -> ScenarioError:
        path = f"{self.where}.{key}" if self.where else key
        return ScenarioError(f"{self.source}: {path}: {msg}")

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, "required field is missing")
            return default
        return self.table[key]

    def number(self, key: str, default: Any = ..., positive: bool = False) -> float:
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(key, f"must be a finite number, got {v!r}")
        if abs(v) > MAX_COORD:
            raise self.fail(key, f"must be within +-{MAX_COORD:g} (metres or degrees), got {v!r}")
        if positive and v <= 0:
            raise self.fail(key, f"must be positive, got {v!r}")
        return float(v)

    def pair(self, key: str, default: Any = ..., increasing: bool = False) -> tuple[float, float]:
        v = self.get(key, default)
        ok = isinstance(v, (list, tuple)) and len(v) == 2 and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v
        )
        if not ok:
            raise self.fail(key, f"must be two finite numbers [a, b], got {v!r}")
        if max(abs(c) for c in v) > MAX_COORD:
            raise self.fail(key, f"must be within +-{MAX_COORD:g} m, got {v!r}")
        if increasing and not v[0] < v[1]:
            raise self.fail(key, f"must be increasing [lo, hi], got {v!r}")
        return float(v[0]), float(v[1])

    def string(self, key: str, default: Any = ...) -> str:
        v = self.get(key, default)
        if not isinstance(v, str) or not v:
            raise self.fail(key, f"must be a non-empty string, got {v!r}")
        return v

    def finish(self) -> None:
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise self.fail(extra[0], f"unknown field (known: {', '.join(sorted(self.used))})")


def _attachment(spec: Any, where: str, source: str, n_vertices: int) -> Attachment:
    f = _Fields(spec, where, source)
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
    f = _Fields(table, where, source)
    name = f.string("name", default=chr(ord("A") + i) if i < 26 else f"robot{i}")
    kind = f.string("kind", default="gantry")
    v_max = f.number("v_max", positive=True) if "v_max" in f.table and kind != "fixed" else None
    if kind == "gantry":
        x0, y0 = f.pair("start")
        agent: Robot = Gantry(name, x0, y0, math.radians(f.number("angle_deg")),
                              f.number("stroke", positive=True), v_max)
    elif kind == "fixed":
        agent = FixedWinch(name, *f.pair("position"))
    elif kind == "mobile":
        if "region" in f.table:
            if "x_range" in f.table or "y_range" in f.table:
                raise f.fail("region", "give a region or x_range and y_range, not both")
            v = f.get("region")
            if not (isinstance(v, list) and len(v) >= 3 and all(
                    isinstance(p, list) and len(p) == 2 and all(
                        isinstance(c, (int, float)) and not isinstance(c, bool)
                        and math.isfinite(c) and abs(c) <= MAX_COORD for c in p) for p in v)):
                raise f.fail("region", "must be a list of at least 3 [x, y] pairs of finite "
                             f"numbers (a convex polygon), got {v!r}")
            try:
                agent = MobileBase(name, region=tuple(tuple(float(c) for c in p) for p in v),
                                   v_max=v_max)
            except ValueError as exc:
                raise f.fail("region", str(exc).split(": region ", 1)[-1]) from None
        else:
            agent = MobileBase(name, f.pair("x_range", increasing=True),
                               f.pair("y_range", increasing=True), v_max=v_max)
    else:
        raise f.fail("kind", f"unknown robot kind {kind!r} (gantry, fixed or mobile)")
    att = _attachment(f.get("attachment"), f"{where}.attachment", source, n_vertices)
    f.finish()
    return agent, att


def scenario_from_dict(data: dict, source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML table; ``source`` names it in errors."""
    top = _Fields(data, "", source)
    name = top.string("name", default=Path(source).stem or "scenario")
    arena = _Fields(top.get("arena", {}), "arena", source)
    ax = arena.pair("x", default=[-1.0, 1.0], increasing=True)
    ay = arena.pair("y", default=[-1.0, 1.0], increasing=True)
    arena.finish()
    pay = _Fields(top.get("payload"), "payload", source)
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
