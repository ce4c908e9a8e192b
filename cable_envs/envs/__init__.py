"""Gymnasium environments; importing this registers ``cable_envs/GantryTransport-v0``
(gantry teams) and ``cable_envs/CableTransport-v0`` (any team)."""

import gymnasium as gym

from ..problem import DEFAULTS
from .gantry import GantryTransportEnv
from .transport import CableTransportEnv
from .vector import CableTransportVectorEnv, GantryTransportVectorEnv

ENV_ID = "cable_envs/GantryTransport-v0"
CABLE_ENV_ID = "cable_envs/CableTransport-v0"

#: the default episode: a trajectory of the default length, one step per pose after the first
MAX_EPISODE_STEPS = DEFAULTS["trajectory_length"] - 1

if ENV_ID not in gym.registry:
    # gym.make wraps TimeLimit(MAX_EPISODE_STEPS): the default episode's end. An env with
    # longer trajectories takes gym.make(..., max_episode_steps=T - 1) (or -1: no limit)
    gym.register(
        id=ENV_ID,
        entry_point="cable_envs.envs.gantry:GantryTransportEnv",
        vector_entry_point="cable_envs.envs.vector:GantryTransportVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
if CABLE_ENV_ID not in gym.registry:
    gym.register(
        id=CABLE_ENV_ID,
        entry_point="cable_envs.envs.transport:CableTransportEnv",
        vector_entry_point="cable_envs.envs.vector:CableTransportVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

__all__ = ["CABLE_ENV_ID", "ENV_ID", "MAX_EPISODE_STEPS", "CableTransportEnv",
           "CableTransportVectorEnv", "GantryTransportEnv", "GantryTransportVectorEnv"]
