"""The reward's named terms: the reward of a step is ``sum(weight * term)`` over the terms
named in the env's ``reward_weights`` (default ``{"tf": 1.0}``).

==========  ===================================================================
``tf``      the TF of the new configuration; ``closure_reward`` (default -1)
            outside wrench closure (the paper's objective)
``motion``  ``sum |dq|``: how far the robots moved this step, m (weight < 0: a cost)
``accel``   ``sum |dq - dq_prev|``: the change of the move from the last step, m
``feasible`` 1 where the cables can produce the wrench the pose requires within
            their tension limits, -1 where not (a scenario with loads)
``margin``  the capacity margin over the force scale (the largest tension limit),
            clipped to [-1, 1]: how far inside the producible wrenches the
            required one lies (the default for a scenario with loads)
==========  ===================================================================

A term is a function of the env core after the step (:class:`cable_envs.envs.core.GantryCore`)
that returns one value per env, ``(N,)``. Adding one is one function and one
:func:`register_reward_term` call::

    def centring(core):
        pose = core.poses()                    # (N, 3) the poses the step was scored at
        return -np.hypot(pose[:, 0], pose[:, 1])

    register_reward_term("centring", centring, "minus the COM's distance from the origin, m")
    env = gym.make("cable_envs/GantryTransport-v0", reward_weights={"tf": 1.0, "centring": 0.1})
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["REWARD_TERMS", "RewardTerm", "register_reward_term", "unregister_reward_term"]


@dataclass(frozen=True)
class RewardTerm:
    """One named term of the reward: ``fn(core) -> (N,)`` and what it measures."""

    name: str
    fn: Callable[[Any], NDArray[np.float64]]
    doc: str


REWARD_TERMS: dict[str, RewardTerm] = {}


def register_reward_term(name: str, fn: Callable[[Any], NDArray[np.float64]], doc: str = "") -> None:
    """Add a term that ``reward_weights`` may name (an existing name is a ValueError)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"reward term name must be an identifier, got {name!r}")
    if name in REWARD_TERMS:
        raise ValueError(f"reward term {name!r} exists already; terms: {list(REWARD_TERMS)}")
    if not callable(fn):
        raise TypeError(f"reward term {name!r}: fn must be callable, got {fn!r}")
    REWARD_TERMS[name] = RewardTerm(name, fn, doc)


def unregister_reward_term(name: str) -> None:
    """Remove a term added by :func:`register_reward_term` (the built-in ones stay)."""
    if name in _BUILT_IN:
        raise ValueError(f"reward term {name!r} is built in")
    REWARD_TERMS.pop(name, None)


# the built-in terms read what the compiled evaluation and move parts wrote this step
# (module-level functions, so that an env pickles)
def tf_term(core) -> NDArray[np.float64]:
    """TF of the new configuration; ``closure_reward`` outside wrench closure."""
    return core.tf_reward


def motion_term(core) -> NDArray[np.float64]:
    """``sum |dq|`` this step, m."""
    return core.motion


def accel_term(core) -> NDArray[np.float64]:
    """``sum |dq - dq_prev|``, m."""
    return core.accel


def feasible_term(core) -> NDArray[np.float64]:
    """1 where the required wrench is feasible, -1 where not."""
    return np.where(core.feasible, 1.0, -1.0)


def margin_term(core) -> NDArray[np.float64]:
    """The capacity margin over the force scale, clipped to [-1, 1]."""
    return core.margin_reward


for _fn in (tf_term, motion_term, accel_term, feasible_term, margin_term):
    register_reward_term(_fn.__name__.removesuffix("_term"), _fn, _fn.__doc__)
_BUILT_IN = frozenset(REWARD_TERMS)
