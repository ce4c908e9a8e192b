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

def _register(env_id: str, module: str, env: str, vector_env: str) -> None:
    # gym.make wraps TimeLimit(MAX_EPISODE_STEPS): the default episode's end. An env with
    # longer trajectories takes gym.make(..., max_episode_steps=T - 1) (or -1: no limit)
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=f"cable_envs.envs.{module}:{env}",
                     vector_entry_point=f"cable_envs.envs.vector:{vector_env}",
                     max_episode_steps=MAX_EPISODE_STEPS)


_register(ENV_ID, "gantry", "GantryTransportEnv", "GantryTransportVectorEnv")
_register(CABLE_ENV_ID, "transport", "CableTransportEnv", "CableTransportVectorEnv")

__all__ = ["CABLE_ENV_ID", "ENV_ID", "MAX_EPISODE_STEPS", "CableTransportEnv",
           "CableTransportVectorEnv", "GantryTransportEnv", "GantryTransportVectorEnv"]
