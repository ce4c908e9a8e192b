"""``gantry_v0``: one PettingZoo agent per gantry, a shared team reward (the TF).

====================  ====================================================================
Import                ``from cable_envs.multi import gantry_v0``
Actions               Continuous
Parallel API          Yes
Manual Control        No
Agents                ``agents = ['gantry_0', 'gantry_1', 'gantry_2', 'gantry_3']``
Agents                4 (one per gantry of the scenario)
Action Shape          ``(1,)``
Action Values         ``[-1, 1]`` (the target carriage position; 0 is mid-stroke)
Observation Shape     ``(25,)`` local (default options), ``(31,)`` global
Observation Values    finite bounds per element (``observation_space(agent)``)
State Shape           ``(31,)`` (the single-agent env's observation)
State Values          finite bounds per element
====================  ====================================================================

This is :mod:`cable_envs.multi.transport_v0` (whose docstring is the full documentation)
for a team of gantries only; another team is refused, naming ``transport_v0``. The
dynamics, trajectories and seeding are those of ``cable_envs/GantryTransport-v0`` (the
same compiled core), so for the same seed and actions both give identical rewards.

Agents are named ``<kind>_<n>`` in the scenario's robot order (``gantry_0`` ... ``gantry_3``
for ``paper``). Each acts with its own target position, ``Box(-1, 1, (1,), float32)`` (0 is
mid-stroke). ``observation_spaces``, ``action_spaces`` and ``state_space`` are PettingZoo's.

Observation modes:

``"global"``
    Every agent sees the single-agent env's full observation.
``"local"``
    What one robot could sense: the payload pose and path ahead, its own carriage
    position, its own cable angle and length, and a one-hot agent id (so one shared
    policy can tell the gantries apart). The optional parts of ``obs_include`` add, where
    named: ``"probe"``, the team's TF at the next pose and its change when this gantry
    alone moves (the single-agent probe's entries for this gantry); ``"ahead"``, the
    team's TF at the poses ahead. The team's TF is the shared reward, which every robot
    is told anyway.

``max_cycles`` truncates an episode after that many steps (default: the trajectory).
Use :func:`parallel_env` for the Parallel API, :func:`env` for AEC.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils import parallel_to_aec, wrappers

from .transport_v0 import OBS_MODES, TransportParallelEnv

__all__ = ["GantryParallelEnv", "OBS_MODES", "env", "parallel_env", "raw_env"]


class GantryParallelEnv(TransportParallelEnv):
    """Parallel gantry transport, one agent per gantry (see the module docs): the
    gantry-only case of :class:`cable_envs.multi.transport_v0.TransportParallelEnv`."""

    metadata = {**TransportParallelEnv.metadata, "name": "gantry_v0"}
    _gantry_only = True


def parallel_env(**kwargs: Any) -> GantryParallelEnv:
    """The Parallel API environment (keyword arguments as in :class:`GantryParallelEnv`)."""
    return GantryParallelEnv(**kwargs)


def raw_env(**kwargs: Any):
    """The AEC environment without wrappers (``parallel_to_aec`` of :func:`parallel_env`)."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC environment with PettingZoo's order-enforcing wrapper."""
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
