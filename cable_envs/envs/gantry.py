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

    A planar payload follows a prescribed trajectory (one pose per step of ``dt``); each of
    the ``m`` gantries carries a winch along its rail, and the agent chooses where the
    carriages go (Zhou, Tang and Krovi's cooperating mobile cable robots, Section IV). A
    carriage moves at most ``v_max * dt`` per step and stays within its stroke. The reward is
    the tension factor (TF) of the new configuration: how evenly the cables share the load
    (1 is perfect), ``closure_reward`` (default -1) when the cables cannot hold the payload
    (no wrench closure).

    ## Action Space

    ``Box(-1, 1, (m,), float32)``. ``action_mode="position"`` (default): the target carriage
    position of each gantry, -1 and 1 the ends of its stroke, **0 mid-stroke**.
    ``action_mode="velocity"``: the carriage velocity as a fraction of ``v_max``. Values
    outside [-1, 1] are clipped; NaN, inf or a wrong shape raise ``ValueError``.

    ## Observation Space

    ``Box(float32)`` of finite bounds; the parts chosen by ``obs_include``, in this order:

    =========  ====================  =======================================================
    part       size                  elements
    =========  ====================  =======================================================
    pose       3                     payload COM ``x, y`` (arena bounds), ``phi`` in [-pi, pi]
    path       3 K                   next ``K`` poses relative to the current: ``dx, dy, dphi``
    gantries   m                     carriage positions scaled to [-1, 1]
    cables     2 m                   cable world angles (winch to payload), cable lengths
    tf         1                     TF of the current configuration (-1 outside closure)
    probe      1 + 4 m               *optional*: TF at the **next** pose for the current
                                     carriages, then its change when carriage ``j`` moves
                                     ``+r`` and ``-r``, ``r = v_max dt`` and ``v_max dt / 4``
    ahead      len(ahead_steps)      *optional*: TF of the current carriages at the poses
                                     ``ahead_steps`` ahead (clipped to the last): a closure
                                     loss that only an early move avoids
    =========  ====================  =======================================================

    ``env.unwrapped.observation_names`` names every element.

    ## Rewards

    ``sum(weight * term)`` over the terms named in ``reward_weights`` (default
    ``{"tf": 1.0}``), from :data:`cable_envs.envs.rewards.REWARD_TERMS`:

    ==========  ============================================================
    ``tf``      TF of the new configuration; ``closure_reward`` outside closure
    ``motion``  ``sum |dl1|`` this step, m (a negative weight makes it a cost)
    ``accel``   ``sum |dl1 - dl1_prev|``, m
    ==========  ============================================================

    :func:`cable_envs.envs.rewards.register_reward_term` adds a term.

    ## Starting State

    The carriages start at ``initial_positions`` (default mid-stroke) at the trajectory's
    first pose. With no ``trajectory`` configured, ``reset(seed=...)`` draws a random smooth
    one from the seed (random trajectories' pace: ``payload_max_speed`` m/s,
    ``payload_max_turn_rate`` rad/s, ``payload_tempo``; each a number or a ``[lo, hi]`` range
    drawn once per episode with one shared draw). ``reset(options=...)`` takes
    ``{"trajectory": name, (T, 3) poses or a .npy/.csv path, "initial_positions": (m,)}``;
    options apply to that reset only.

    ## Episode End

    One pass along the trajectory: after ``T - 1`` steps ``terminated=True``. The env
    itself never truncates.

    ## Arguments

    ``gymnasium.make("cable_envs/GantryTransport-v0", **kwargs)``:

    =========================  ============  ================================================
    argument                   default       meaning
    =========================  ============  ================================================
    ``scenario``               ``"paper"``   built-in name, scenario TOML path or Scenario
    ``trajectory``             None          a named trajectory; None: random per seed
    ``trajectory_length``      100           poses of a random (or named) trajectory
    ``dt``                     0.1           time step, s
    ``v_max``                  0.5           carriage speed limit, m/s
    ``payload_max_speed``      0.2           random paths' COM speed bound (or a range)
    ``payload_max_turn_rate``  0.5           random paths' turn-rate bound, rad/s (or a range)
    ``payload_tempo``          1.0           random paths' frequency multiplier (or a range)
    ``hard_paths``             0.0           share of random episodes on a hard path
    ``initial_positions``      mid-stroke    the carriages at the first pose
    ``horizon``                5             ``K``: poses of the path ahead observed
    ``obs_include``            core parts    observation parts (see above)
    ``ahead_steps``            (5,10,15,20)  poses ahead of the ``ahead`` part
    ``action_mode``            "position"    or "velocity"
    ``reward_weights``         {"tf": 1.0}   weights of the reward's named terms
    ``closure_reward``         -1.0          the ``tf`` term outside wrench closure
    ``render_mode``            None          "human" or "rgb_array"
    =========================  ============  ================================================

    An unknown argument raises a ``TypeError`` (also a ``ValueError``) that lists these.

    ## Info

    ``tf``, ``closed``, ``q`` (the team's configuration after the step; ``l1`` in metres,
    also as ``gantry_positions``), ``pose`` (the payload pose it was scored at),
    ``tensions`` (m, max 1), ``cable_lengths``, ``cable_angles``, ``motion``, ``step``.

    ## Vector Env

    ``gymnasium.make_vec("cable_envs/GantryTransport-v0", num_envs=N,
    vectorization_mode="vector_entry_point")`` steps ``N`` envs as arrays in one core
    (:class:`cable_envs.envs.vector.GantryTransportVectorEnv`).

    ## Version History

    * v0: the options ``obs_include`` (with ``probe`` and ``ahead``), ``ahead_steps``,
      ``action_mode``, the random paths' pace ranges and ``hard_paths`` were added over v0's
      life; ``reward_weights`` replaced ``motion_penalty`` and ``accel_penalty`` (the same
      rewards: ``{"tf": 1, "motion": -p, "accel": -q}``); reset options apply to one reset
      only (``initial_positions`` used to stay); ``info`` gained ``q`` and ``pose``.
    """

    _who = "GantryTransport"
    _gantry_only = True

    def _info(self) -> dict[str, Any]:
        info = super()._info()
        info["gantry_positions"] = info["q"].copy()
        return info
