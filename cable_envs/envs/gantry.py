"""``cable_envs/GantryTransport-v0``: gantries keep a moving payload in wrench closure.

The env is documented in :class:`GantryTransportEnv`'s docstring (laid out as Gymnasium's
own, ``classic_control/cartpole.py``). It is the gantry-only case of
:class:`cable_envs.envs.transport.CableTransportEnv` (one core serves both).
"""

from __future__ import annotations

from typing import Any

from .transport import CableTransportEnv, check_action, read_action

__all__ = ["GantryTransportEnv", "check_action", "read_action"]


class GantryTransportEnv(CableTransportEnv):
    """
    ## Description

    :class:`cable_envs.envs.transport.CableTransportEnv` (``CableTransport-v0``, whose
    docstring is the full documentation: spaces, rewards, arguments, episode end) for a
    team of gantries only, the paper's case: ``q`` is every carriage's travel ``l1``, an
    action each carriage's target (0 mid-stroke). Another team is refused, naming
    ``CableTransport-v0``.

    ## Info

    As ``CableTransport-v0``'s, and ``gantry_positions`` (``q``, the carriages in metres).

    ## Version History

    * v0: as ``CableTransport-v0``'s; ``reward_weights`` replaced ``motion_penalty`` and
      ``accel_penalty`` (the same rewards: ``{"tf": 1, "motion": -p, "accel": -q}``); reset
      options apply to one reset only; ``info`` gained ``q`` and ``pose``.
    """

    _who = "GantryTransport"
    _gantry_only = True

    def _info(self) -> dict[str, Any]:
        info = super()._info()
        info["gantry_positions"] = info["q"].copy()
        return info
