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
#: (the registration carries no limit: see :func:`_register`)
MAX_EPISODE_STEPS = DEFAULTS["trajectory_length"] - 1


def _register(env_id: str, module: str, env: str, vector_env: str) -> None:
    # No max_episode_steps: an episode is one pass along its trajectory and the env ends it
    # itself (terminated), whatever its length (trajectory_length, a hard path's own length,
    # a reset option's poses). A registered limit would cut the longer ones short without a
    # word. A wrapper that needs a limit (TimeAwareObservation) takes
    # gym.make(..., max_episode_steps=T - 1).
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=f"cable_envs.envs.{module}:{env}",
                     vector_entry_point=f"cable_envs.envs.vector:{vector_env}")


_register(ENV_ID, "gantry", "GantryTransportEnv", "GantryTransportVectorEnv")
_register(CABLE_ENV_ID, "transport", "CableTransportEnv", "CableTransportVectorEnv")

__all__ = ["CABLE_ENV_ID", "ENV_ID", "MAX_EPISODE_STEPS", "CableTransportEnv",
           "CableTransportVectorEnv", "GantryTransportEnv", "GantryTransportVectorEnv"]
