"""Where the shipped policies live, and how a config names a policy file."""

from __future__ import annotations

from pathlib import Path

__all__ = ["POLICY_DIR", "resolve_policy_file", "shipped_policy_names"]

#: the shipped policies (what ``cable-envs benchmark`` runs by default)
POLICY_DIR = Path(__file__).parent.parent / "policies"


def shipped_policy_names() -> list[str]:
    """Every policy file under ``training/policies``, named as a config names it: the
    benchmark's (``"ppo_bc"``) and, in sub-folders, the ones kept for another run's sake
    (``"teachers/ma_shared"``: a large policy a shipped one was distilled from)."""
    return sorted(p.relative_to(POLICY_DIR).with_suffix("").as_posix()
                  for p in POLICY_DIR.rglob("*.zip"))


def resolve_policy_file(name: str | Path) -> Path:
    """A policy file named in a config: a path (from the working directory), or a shipped
    policy's name (``"ma_shared_bc"`` is ``training/policies/ma_shared_bc.zip``,
    ``"teachers/ma_shared"`` is ``training/policies/teachers/ma_shared.zip``); a name that
    is neither is a FileNotFoundError listing the shipped ones."""
    path = Path(name)
    if path.is_file():
        return path
    rel = path.relative_to("training/policies") if path.is_relative_to("training/policies") \
        else path
    shipped = POLICY_DIR / (rel if rel.suffix == ".zip" else rel.with_name(f"{rel.name}.zip"))
    if not rel.is_absolute() and ".." not in rel.parts and shipped.is_file():
        return shipped
    raise FileNotFoundError(f"no policy file {str(name)!r} (a path, or one of the shipped "
                            f"policies: {shipped_policy_names()})")
