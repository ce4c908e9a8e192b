"""cable-envs: analysis and RL environments for cooperating mobile cable robots."""

from .model import load_scenario

__version__ = "0.1.0"
__all__ = ["__version__", "load_scenario"]
