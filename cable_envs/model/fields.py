"""Reading a scenario file's tables: fields with errors that name the file and the field.

Robot kinds parse their own ``[[robots]]`` tables with :class:`Fields` (each kind's
``from_table``), so the scenario loader knows no kind's syntax.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MAX_COORD", "Fields", "ScenarioError", "ScenarioWarning"]

#: the largest coordinate a scenario file may give (metres): beyond it, a typo
MAX_COORD = 1e6


class ScenarioWarning(UserWarning):
    """A scenario that loads but may not be what its author meant (the message says what
    follows from it)."""


class ScenarioError(ValueError):
    """A scenario file or table is malformed; the message names the file and field."""


class Fields:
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

    def triple(self, key: str, default: Any = ..., what: str = "[x, y, z]"
               ) -> tuple[float, float, float]:
        """Three finite numbers (a point or vector in space, metres)."""
        v = self.get(key, default)
        ok = isinstance(v, (list, tuple)) and len(v) == 3 and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v
        )
        if not ok:
            raise self.fail(key, f"must be three finite numbers {what}, got {v!r}")
        if max(abs(c) for c in v) > MAX_COORD:
            raise self.fail(key, f"must be within +-{MAX_COORD:g} m, got {v!r}")
        return float(v[0]), float(v[1]), float(v[2])

    def string(self, key: str, default: Any = ...) -> str:
        v = self.get(key, default)
        if not isinstance(v, str) or not v:
            raise self.fail(key, f"must be a non-empty string, got {v!r}")
        return v

    def points(self, key: str, at_least: int, what: str) -> list[tuple[float, float]]:
        """A list of at least ``at_least`` finite ``[x, y]`` pairs."""
        v = self.get(key)
        if not (isinstance(v, list) and len(v) >= at_least and all(
                isinstance(p, list) and len(p) == 2 and all(
                    isinstance(c, (int, float)) and not isinstance(c, bool)
                    and math.isfinite(c) and abs(c) <= MAX_COORD for c in p) for p in v)):
            raise self.fail(key, f"must be a list of at least {at_least} [x, y] pairs of finite "
                            f"numbers ({what}), got {v!r}")
        return [(float(p[0]), float(p[1])) for p in v]

    def finish(self) -> None:
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise self.fail(extra[0], f"unknown field (known: {', '.join(sorted(self.used))})")
