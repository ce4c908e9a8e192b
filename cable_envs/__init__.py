"""cable-envs: analysis and RL environments for cooperating mobile cable robots.

Importing the package registers ``cable_envs/GantryTransport-v0`` with Gymnasium. The
physics layer :mod:`cable_envs.model` never imports gymnasium.
"""

from . import compiled_cache

compiled_cache.install()  # before any kernel is compiled or loaded from the cache

from . import envs  # noqa: E402, F401  (registers the environments)
from .model import load_scenario  # noqa: E402

__version__ = "0.1.0"
__all__ = ["__version__", "load_scenario"]
