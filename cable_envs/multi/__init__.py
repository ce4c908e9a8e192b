"""PettingZoo environments: ``from cable_envs.multi import gantry_v0, transport_v0``."""

from . import gantry_v0, transport_v0

__all__ = ["gantry_v0", "transport_v0"]
