"""Gymnasium environments; importing this registers ``cable_envs/GantryTransport-v0``."""

import gymnasium as gym

from ..problem import DEFAULTS
from .gantry import GantryTransportEnv
from .vector import GantryTransportVectorEnv

ENV_ID = "cable_envs/GantryTransport-v0"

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

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "GantryTransportEnv", "GantryTransportVectorEnv"]
