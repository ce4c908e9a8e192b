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
    of cable robots pays out one cable each and the agent chooses where the movable ones
    go (Zhou, Tang and Krovi's cooperating mobile cable robots, eq. 1): a **gantry** moves
    its carriage along its rail (1 variable), a **mobile base** drives in the plane inside
    its region, a box or a convex polygon (2 variables, ``x`` and ``y``), a **fixed
    winch** does not move (none). The team's configuration ``q`` is every robot's
    variables in robot order (``Scenario.dof`` of them). Each robot moves at most
    ``v_max * dt`` per step (a mobile base: in the plane; a robot's own ``v_max`` in the
    scenario file overrides the env's). The reward is the tension factor (TF) of the new
    configuration, ``closure_reward`` (default -1) without wrench closure.

    ## Action Space

    ``Box(-1, 1, (dof,), float32)``, in the order of ``q``. ``action_mode="position"``
    (default): each coordinate's target, -1 and 1 the ends of its stroke or of its
    region's box, **0 the middle** (a target outside a polygon region is projected into
    it). ``action_mode="velocity"``: velocities as fractions of ``v_max`` (a mobile base's
    ``(x, y)`` command is clipped to the unit disc). NaN, inf or a wrong shape raise.

    ## Observation Space

    As ``GantryTransport-v0``'s, with ``q`` for the carriages: the part ``gantries`` holds
    the ``dof`` coordinates of ``q`` scaled to [-1, 1] (names ``l1_A``, ``x_B``,
    ``y_B``), ``cables`` the ``m`` cable angles and lengths, and ``probe`` moves each
    coordinate of ``q`` in turn. ``env.unwrapped.observation_names`` names every element.

    ## Rewards, Starting State, Episode End, Info

    As ``GantryTransport-v0``'s (``motion`` and ``accel`` sum over the coordinates of
    ``q``). ``initial_positions`` is a ``(dof,)`` configuration (default: the middle of
    every stroke and region); ``info["q"]`` the team's configuration after the step.

    ## Arguments

    ``gymnasium.make("cable_envs/CableTransport-v0", scenario="mixed", **kwargs)``: the
    arguments of ``GantryTransport-v0``; ``scenario`` may be any team (built-in ``"paper"``,
    ``"mobile"``, ``"mixed"``, ``"paper6"``, or a scenario TOML path).

    ## Vector Env

    ``gymnasium.make_vec("cable_envs/CableTransport-v0", num_envs=N,
    vectorization_mode="vector_entry_point", scenario=...)``
    (:class:`cable_envs.envs.vector.CableTransportVectorEnv`).

    ## Version History

    * v0: the first version (the same core as ``GantryTransport-v0``, which is its
      gantry-only case).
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
        """The current episode's poses ``(T, 3)`` (a copy)."""
        return self.core.traj[0, : self.core.t_len[0]].copy()

    def _obs(self) -> np.ndarray:
        return observation(self.core.features, 0, self.core.obs_index, self._obs_lo, self._obs_hi)

    def _info(self) -> dict[str, Any]:
        c = self.core
        return {
            "tf": float(c.tf[0]),
            "closed": bool(c.status[0] == CLOSED),
            "tensions": c.tensions[0].copy(),
            "cable_lengths": c.lengths[0].copy(),
            "cable_angles": c.angles[0].copy(),
            "q": c.q[0].copy(),
            "pose": c.traj[0, c.k[0]].copy(),
            "motion": float(c.motion[0]),
            "step": int(c.k[0]),
        }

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
        return self._obs(), float(self.core.reward[0]), terminated, False, self._info()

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
