"""numba's on-disk cache, keyed by every compiled source of the project.

numba stamps a cached kernel with its own file only. A kernel that calls or inlines a
kernel of another module (``envs/parts.py`` inlines ``model/kernels.py``'s winch map)
holds that code too, so after an in-place upgrade that changed ``kernels.py`` alone, it
kept running the old code. :func:`install` puts a cache locator in front of numba's own
for the project's functions whose stamp is the hash of every project file that defines
compiled kernels: any change to any of them recompiles them all (once), never runs stale.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["PACKAGES", "install", "sources_digest"]

#: the packages whose compiled kernels share one stamp (they call each other's kernels)
PACKAGES = ("cable_envs", "agents")
_ROOT = Path(__file__).resolve().parent.parent
_digest: bytes | None = None


def _sources() -> list[Path]:
    out = []
    for pkg in PACKAGES:
        for p in sorted((_ROOT / pkg).rglob("*.py")):
            if "njit" in p.read_text(encoding="utf-8", errors="replace"):
                out.append(p)
    return out


def sources_digest() -> bytes:
    """The hash of every project source file that defines compiled kernels (their paths
    relative to the project and their bytes), computed once per process."""
    global _digest
    if _digest is None:
        h = hashlib.sha256()
        for p in _sources():
            h.update(str(p.relative_to(_ROOT)).encode())
            h.update(p.read_bytes())
        _digest = h.digest()
    return _digest


def _ours(py_file: str) -> bool:
    try:
        rel = Path(py_file).resolve().relative_to(_ROOT)
    except ValueError:
        return False
    return rel.parts[0] in PACKAGES


def install() -> None:
    """Put the project's cache locators in front of numba's (idempotent)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    if any(getattr(c, "_cable_envs", False) for c in impl._locator_classes):
        return

    def keyed(base):
        class Locator(base):
            _cable_envs = True

            @classmethod
            def from_function(cls, py_func, py_file):
                return super().from_function(py_func, py_file) if _ours(py_file) else None

            def get_source_stamp(self):
                return (super().get_source_stamp(), sources_digest())

        Locator.__name__ = f"Project{base.__name__}"
        return Locator

    # numba's file-backed locators, in numba's order (a user's NUMBA_CACHE_DIR first)
    ours = [keyed(c) for c in impl._locator_classes
            if c.__name__.lstrip("_") in ("UserProvidedCacheLocator", "InTreeCacheLocator",
                                          "UserWideCacheLocator")]
    impl._locator_classes[:0] = ours
