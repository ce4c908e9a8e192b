"""Gymnasium environments; importing this registers ``cable_envs/GantryTransport-v0``."""

import gymnasium as gym

from .gantry import GantryTransportEnv
from .vector import GantryTransportVectorEnv

ENV_ID = "cable_envs/GantryTransport-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="cable_envs.envs.gantry:GantryTransportEnv",
        vector_entry_point="cable_envs.envs.vector:GantryTransportVectorEnv",
    )

__all__ = ["ENV_ID", "GantryTransportEnv", "GantryTransportVectorEnv"]
