"""``cable_envs/CableTransport-v0``: any team of cable robots keeps a moving payload in
wrench closure.

The env is documented in :class:`CableTransportEnv`'s docstring; its gantry-only case,
``cable_envs/GantryTransport-v0``, in :class:`cable_envs.envs.gantry.GantryTransportEnv`'s
(laid out as Gymnasium's own, ``classic_control/cartpole.py``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..model.kernels import CLOSED
from .core import EnvConfig, TransportCore, check_gantry_team
from .parts import copy_finite, observation

__all__ = ["CableTransportEnv", "check_action", "read_action"]


def check_action(action: Any, shape: tuple[int, ...], what: str = "action") -> np.ndarray:
    """An action as float64 of exactly ``shape`` (the action space's).

    Real numbers only: a bool or complex dtype, or anything not numeric, is a
    ``TypeError``; another shape, NaN or inf a ``ValueError`` that names the bad entries
    (by row for a batch)."""
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what} must be an array of real numbers: {exc}") from None
    if raw.dtype.kind not in "fiu":
        raise TypeError(f"{what} must be real numbers (float or int), got dtype {raw.dtype}"
                        + (f" of {raw.dtype.type.__name__} objects" if raw.dtype.kind == "O" else ""))
    if raw.shape != shape:
        raise ValueError(f"{what} must have shape {shape} (the action space's), got {raw.shape}")
    a = raw.astype(np.float64)
    bad = ~np.isfinite(a)
    if bad.any():
        if a.ndim == 2 and a.shape[0] > 1:
            rows = np.flatnonzero(bad.any(axis=1))
            raise ValueError(f"{what}: row(s) {rows[:10].tolist()}{' ...' if len(rows) > 10 else ''} "
                             "contain NaN or inf")
        raise ValueError(f"{what} contains NaN or inf at index {np.argwhere(bad)[0].tolist()}")
    return a


def read_action(action: Any, out: np.ndarray, what: str = "action") -> np.ndarray:
    """An action of ``out``'s shape as float64: the common case (a float32 or float64 array
    of that shape) is copied into the buffer ``out`` in one compiled call, anything else
    goes through :func:`check_action` (a fresh array, or the error that names what is wrong)."""
    if (type(action) is np.ndarray and action.shape == out.shape and action.dtype.char in "fd"
            and copy_finite(action, out)):
        return out
    return check_action(action, out.shape, what)


class CableTransportEnv(gym.Env):
    """
    ## Description

    A planar payload follows a prescribed trajectory (one pose per step of ``dt``); a team
    of cable robots pays out one cable each, and the agent chooses where the movable ones
    go (Zhou, Tang and Krovi's cooperating mobile cable robots, eq. 1). Each robot kind
    has its own decision variables (``docs/design.md``): a **gantry** moves its carriage
    along its rail (``l1``), a **mobile base** drives in the plane inside its region, a box
    or a convex polygon (``x``, ``y``), a revolute **arm** turns its link (``theta``; its
    tip carries the winch), a **fixed winch** does not move. The team's configuration
    ``q`` is every robot's variables in robot order (``Scenario.dof`` of them). Each winch
    moves at most ``v_max * dt`` per step (a mobile base: in the plane; an arm: its tip,
    ``L |dtheta| <= v_max dt``; a robot's own ``v_max`` in the scenario file overrides the
    env's), within its bounds. The reward is the tension factor (TF) of the new
    configuration: how evenly the cables share the load (1 is perfect), ``closure_reward``
    (default -1) when the cables cannot hold the payload (no wrench closure).

    ## Action Space

    ``Box(-1, 1, (dof,), float32)``, in the order of ``q``. ``action_mode="position"``
    (default): each coordinate's target, -1 and 1 the ends of its range (a stroke, a
    region's box, an arm's angle range), **0 the middle** (a target outside a polygon region
    is projected into it). ``action_mode="velocity"``: velocities as fractions of each
    coordinate's rate limit (a mobile base's ``(x, y)`` command is clipped to the unit
    disc). Values outside [-1, 1] are clipped; NaN, inf or a wrong shape raise
    ``ValueError``.

    ## Observation Space

    ``Box(float32)`` of finite bounds; the parts chosen by ``obs_include``
    (:mod:`cable_envs.envs.observations`, one registry), in this order:

    =========  ====================  =======================================================
    part       size                  elements
    =========  ====================  =======================================================
    pose       3                     payload COM ``x, y`` (arena bounds), ``phi`` in [-pi, pi]
    path       3 K                   next ``K`` poses relative to the current: ``dx, dy, dphi``
    q          dof                   the team's configuration, each coordinate scaled to
                                     [-1, 1] (names ``l1_A``, ``x_B``, ``theta_E``)
    cables     2 m                   cable world angles (winch to payload), cable lengths
    tf         1                     TF of the current configuration (-1 outside closure)
    probe      1 + 4 dof             *optional*: TF at the **next** pose for the current
                                     ``q``, then its change when coordinate ``j`` moves
                                     ``+r`` and ``-r``, ``r`` one step's limit and a quarter
    ahead      len(ahead_steps)      *optional*: TF of the current ``q`` at the poses
                                     ``ahead_steps`` ahead (clipped to the last): a closure
                                     loss that only an early move avoids
    =========  ====================  =======================================================

    A spatial payload (``scenario.pose_dim == 6``: ``gantry8``, ``masts8``) observes six
    numbers a pose in ``pose`` and ``path`` (``x, y, z`` and the rotation vector) and
    ``4 m`` in ``cables`` (each cable's unit direction, winch to payload, then its length).

    ``env.unwrapped.observation_names`` names every element;
    :func:`cable_envs.envs.observations.register_observation_part` adds a part. The part
    ``q`` was called ``gantries`` before teams of any kind (still accepted, with a
    ``DeprecationWarning``).

    ## Rewards

    ``sum(weight * term)`` over the terms named in ``reward_weights`` (default
    ``{"tf": 1.0}``), from :data:`cable_envs.envs.rewards.REWARD_TERMS`:

    ==========  ============================================================
    ``tf``        TF of the new configuration; ``closure_reward`` outside closure
    ``motion``    ``sum |dq|`` this step (a negative weight makes it a cost)
    ``accel``     ``sum |dq - dq_prev|``
    ``feasible``  1 where the cables can produce the wrench the pose requires, -1 not
    ``margin``    the capacity margin over the largest tension limit, in [-1, 1]
    ==========  ============================================================

    A scenario with **loads** (a payload mass, gravity, friction, tension limits:
    ``tow3``, ``paper_vertical``) asks whether the cables can hold the payload along the
    path, not only closure: its default reward is ``{"margin": 1.0}``, whose sign is the
    wrench feasibility (:meth:`cable_envs.model.Scenario.capacity_margin`).

    :func:`cable_envs.envs.rewards.register_reward_term` adds a term.

    ## Starting State

    The robots start at ``initial_positions`` (a ``(dof,)`` configuration; default the middle
    of every range, a polygon region's centroid) at the trajectory's first pose. With no
    ``trajectory`` configured, ``reset(seed=...)`` draws a random smooth one from the seed
    (random trajectories' pace: ``payload_max_speed`` m/s, ``payload_max_turn_rate`` rad/s,
    ``payload_tempo``; each a number or a ``[lo, hi]`` range drawn once per episode).
    ``reset(options=...)`` takes ``{"trajectory": name, (T, 3) poses ((T, 6) in space) or a .npy/.csv path,
    "initial_positions": (dof,)}``; options apply to that reset only.

    ## Episode End

    One pass along the trajectory: after ``T - 1`` steps ``terminated=True``, whatever its
    length (``trajectory_length``, a hard path's own, a reset option's). The registration
    carries no step limit that could cut it short; ``gym.make(..., max_episode_steps=n)``
    adds Gymnasium's ``TimeLimit`` where a wrapper needs one.

    ## Arguments

    ``gymnasium.make("cable_envs/CableTransport-v0", scenario="mixed", **kwargs)``:

    =========================  ============  ================================================
    argument                   default       meaning
    =========================  ============  ================================================
    ``scenario``               ``"paper"``   built-in name (``"paper"``, ``"mobile"``,
                                             ``"mixed"``, ``"paper6"``, ``"arms"``, ``"tow3"``,
                                             ``"paper_vertical"``), a
                                             scenario TOML path or a Scenario
    ``trajectory``             None          a named trajectory; None: random per seed
    ``trajectory_length``      100           poses of a random (or named) trajectory
    ``dt``                     0.1           time step, s
    ``v_max``                  0.5           every winch's speed limit, m/s
    ``payload_max_speed``      0.2           random paths' COM speed bound (or a range)
    ``payload_max_turn_rate``  0.5           random paths' turn-rate bound, rad/s (or a range)
    ``payload_tempo``          1.0           random paths' frequency multiplier (or a range)
    ``hard_paths``             0.0           share of random episodes on a hard path
    ``initial_positions``      the middle    the team's configuration at the first pose
    ``random_starts``          0.0           share of episodes that start from a random
                                             configuration instead (the benchmark's s > 0)
    ``horizon``                5             ``K``: poses of the path ahead observed
    ``obs_include``            core parts    observation parts (see above)
    ``ahead_steps``            (5,10,15,20)  poses ahead of the ``ahead`` part
    ``action_mode``            "position"    or "velocity"
    ``reward_weights``         {"tf": 1.0}   weights of the reward's named terms
                                             (``{"margin": 1.0}`` for a loaded scenario)
    ``closure_reward``         -1.0          the ``tf`` term outside wrench closure
    ``infeasible``             "penalty"     a step whose wrench the cables cannot produce:
                                             "penalty" or "terminate" (the load drops)
    ``failure_prob``           0.0           probability per episode that one robot locks
                                             its winch from a random step on
    ``render_mode``            None          "human" or "rgb_array"
    =========================  ============  ================================================

    An unknown argument raises a ``TypeError`` (also a ``ValueError``) that lists these;
    every bad value a ``ValueError`` that starts with the env's name.

    ## Info

    ``tf``, ``closed``, ``q`` (the team's configuration after the step), ``pose`` (the
    payload pose it was scored at), ``tensions`` (m, max 1), ``cable_lengths``,
    ``cable_angles``, ``motion``, ``step``; with loads also ``feasible``, ``margin`` (N),
    ``cable_tensions`` (N; zeros where none is found) and ``required_wrench`` (payload
    frame).

    ## Vector Env

    ``gymnasium.make_vec("cable_envs/CableTransport-v0", num_envs=N,
    vectorization_mode="vector_entry_point", scenario=...)`` steps ``N`` envs as arrays in
    one compiled core (:class:`cable_envs.envs.vector.CableTransportVectorEnv`).

    ## Version History

    * v0: the env of any team (``GantryTransport-v0`` is its gantry-only case); over v0's
      life: revolute arms, the part ``q`` (was ``gantries``), no registered step limit (it
      had cut trajectories longer than 100 poses short without a word).
    """

    #: the env's name in its errors; GantryTransport-v0 also refuses other teams
    _who = "CableTransport"
    _gantry_only = False

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, **config: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {render_mode!r}")
        self.config = EnvConfig.from_kwargs(config, self._who)
        if self._gantry_only:
            check_gantry_team(self.config, f"{self._who}-v0", "cable_envs/CableTransport-v0")
        self.core = TransportCore(self.config, 1)
        self.render_mode = render_mode
        m = self.core.d
        self.action_space = spaces.Box(-1.0, 1.0, (m,), np.float32)
        self.observation_space = self.core.observation_box()
        self._obs_lo, self._obs_hi = self.observation_space.low, self.observation_space.high
        self.observation_names = self.core.observation_names()
        self._renderer = None
        self._has_reset = False
        self._row = np.zeros(m)  # the action buffer; the core steps it as one row
        self._action = self._row.reshape(1, m)

    @property
    def scenario(self):
        return self.core.scenario

    @property
    def trajectory(self) -> np.ndarray:
        """The current episode's poses ``(T, pose_dim)`` (a copy)."""
        return self.core.traj[0, : self.core.t_len[0]].copy()

    def _obs(self) -> np.ndarray:
        return observation(self.core.features, 0, self.core.obs_index, self._obs_lo, self._obs_hi)

    def _info(self) -> dict[str, Any]:
        c = self.core
        k = c.k.item(0)  # .item: a Python number in one call (the step is timed)
        info = {"tf": c.tf.item(0), "closed": c.status.item(0) == CLOSED,
                "tensions": c.tensions[0].copy(), "cable_lengths": c.lengths[0].copy(),
                "cable_angles": c.angles[0].copy(), "q": c.q[0].copy(),
                "pose": c.traj[0, k].copy(), "motion": c.motion.item(0), "step": k}
        # the optional keys: a plain team's step builds no dict for them (it is timed)
        if c.loaded:
            info.update(feasible=bool(c.feasible[0]), margin=float(c.margin[0]),
                        cable_tensions=c.cable_tensions[0].copy(),
                        required_wrench=c.wrench[0, k].copy())
        if c.failure_prob > 0:
            info["failed_robot"] = (c.scenario.movable_robots[c.failed_robot[0]].name
                                    if c.failed()[0] else None)
        return info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.core.reset_one(self.np_random, options)
        self._has_reset = True
        return self._obs(), self._info()

    def step(self, action):
        if not self._has_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = read_action(action, self._row)
        terminated = bool(self.core.step(self._action if a is self._row else a.reshape(1, -1))[0])
        if self.render_mode == "human":
            self.render()
        return self._obs(), self.core.reward.item(0), terminated, False, self._info()

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make()")
            return None
        if self._renderer is None:
            from .rendering import Renderer

            self._renderer = Renderer(self.core.scenario, self.render_mode)
        return self._renderer.draw_env(self.core)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
