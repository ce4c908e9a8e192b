"""The training layer's errors: each names the file and the key or field that is wrong."""

from __future__ import annotations

__all__ = ["ConfigError", "PolicyFileError"]


class ConfigError(ValueError):
    """A malformed training config; the message names the file and the key."""


class PolicyFileError(ValueError):
    """A missing, corrupt or incompatible policy file; the message names it."""
