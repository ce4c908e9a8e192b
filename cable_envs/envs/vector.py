"""A natively batched ``VectorEnv`` of :class:`GantryTransportEnv` (one compiled step).

``gymnasium.make_vec("cable_envs/GantryTransport-v0", num_envs=1024,
vectorization_mode="vector_entry_point")`` builds it. Autoreset follows Gymnasium 1.x's
default ``NEXT_STEP`` mode: the step after an episode ends resets that sub-env and
returns its first observation with reward 0 and ``terminated = truncated = False``.
Sub-env ``i`` seeded with ``seed + i`` gives exactly the episode a single env seeded
with ``seed + i`` gives (same trajectory draws, same compiled dynamics).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space

from ..model.kernels import CLOSED
from .core import EnvConfig, GantryCore
from .gantry import check_action
from .parts import copy_finite, observations

__all__ = ["GantryTransportVectorEnv"]

try:  # Gymnasium >= 1.1
    from gymnasium.vector import AutoresetMode

    _AUTORESET = {"autoreset_mode": AutoresetMode.NEXT_STEP}
except ImportError:  # pragma: no cover
    _AUTORESET = {}


class GantryTransportVectorEnv(VectorEnv):
    """``num_envs`` gantry-transport environments stepped as arrays."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, **_AUTORESET}

    def __init__(self, num_envs: int = 16, render_mode: str | None = None,
                 **config: Any) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.config = EnvConfig.from_kwargs(config)
        self.num_envs = int(num_envs)
        self.core = GantryCore(self.config, self.num_envs)
        self.render_mode = render_mode
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.core.m,), np.float32)
        self.single_observation_space = self.core.observation_box()
        self.observation_names = self.core.observation_names()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._lo = self.single_observation_space.low
        self._hi = self.single_observation_space.high
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._zero = np.zeros(self.num_envs, dtype=bool)
        self._renderer = None
        self._action = np.zeros((self.num_envs, self.core.m))

    def _obs(self) -> np.ndarray:
        return observations(self.core.features, self.core.obs_index, self._lo, self._hi)

    def _info(self) -> dict[str, Any]:
        c = self.core
        q = c.l1.copy()  # one copy under both names
        return {"tf": c.tf.copy(), "closed": c.status == CLOSED, "tensions": c.tensions.copy(),
                "cable_lengths": c.lengths.copy(), "cable_angles": c.angles.copy(),
                "q": q, "pose": c.poses(), "gantry_positions": q, "motion": c.motion.copy(),
                "step": c.k.copy()}

    def _trajectories(self, idx: np.ndarray, fixed: np.ndarray | None = None):
        """Trajectories for sub-envs ``idx``: ``fixed`` (a reset option), else the configured
        named one, else one random draw per sub-env from its own generator."""
        if fixed is not None:
            return np.broadcast_to(fixed, (len(idx), *fixed.shape))
        if self.core.named is not None:
            return np.broadcast_to(self.core.named, (len(idx), *self.core.named.shape))
        return self.core.draw_trajectories([self._rngs[i] for i in idx])

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: {len(seeds)} seeds for {self.num_envs} envs")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        # options apply to this reset only: autoresets start from the defaults
        fixed, start = self.core.parse_options(options)
        idx = np.arange(self.num_envs)
        self.core.reset(idx, self._trajectories(idx, fixed), start)
        self._autoreset[:] = False
        return self._obs(), self._info()

    def step(self, actions):
        a = self._action
        if not (type(actions) is np.ndarray and actions.shape == self.action_space.shape
                and actions.dtype.kind == "f" and copy_finite(actions, a)):
            a = check_action(actions, (self.num_envs, self.core.m), "actions")
        terminated = self.core.step(a)
        reward = self.core.reward.copy()
        done_before = np.flatnonzero(self._autoreset)
        if len(done_before):  # NEXT_STEP autoreset: these envs start over now
            self.core.reset(done_before, self._trajectories(done_before))
            reward[done_before] = 0.0
            terminated[done_before] = False
        self._autoreset = terminated.copy()
        return self._obs(), reward, terminated, self._zero.copy(), self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .rendering import Renderer

            self._renderer = Renderer(self.core.scenario, "rgb_array")
        return (self._renderer.draw_env(self.core),)

    def close_extras(self, **kwargs: Any) -> None:
        self._renderer = None
