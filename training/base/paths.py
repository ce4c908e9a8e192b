"""Where the shipped policies live, and how a config names a policy file."""

from __future__ import annotations

from pathlib import Path

__all__ = ["POLICY_DIR", "resolve_policy_file"]

#: the shipped policies (what ``cable-envs benchmark`` runs by default)
POLICY_DIR = Path(__file__).parent.parent / "policies"


def resolve_policy_file(name: str | Path) -> Path:
    """A policy file named in a config: a path (from the working directory), or a shipped
    policy's name (``"ma_shared_bc"`` is ``training/policies/ma_shared_bc.zip``); a name that
    is neither is a FileNotFoundError listing the shipped ones."""
    path = Path(name)
    if path.is_file():
        return path
    shipped = POLICY_DIR / (path.name if path.suffix == ".zip" else f"{path.name}.zip")
    if path.parent in (Path("."), Path("training/policies")) and shipped.is_file():
        return shipped
    raise FileNotFoundError(f"no policy file {str(name)!r} (a path, or one of the shipped "
                            f"policies: {sorted(p.stem for p in POLICY_DIR.glob('*.zip'))})")
