"""A natively batched ``VectorEnv`` of :class:`CableTransportEnv` (one compiled step), for
any team; :class:`GantryTransportVectorEnv` is its gantry-only case.

``gymnasium.make_vec("cable_envs/GantryTransport-v0", num_envs=1024,
vectorization_mode="vector_entry_point")`` builds the latter, and
``make_vec("cable_envs/CableTransport-v0", ..., scenario="mixed")`` the former. It follows
Gymnasium's own vector envs:

* ``autoreset_mode`` (an attribute and in ``metadata``; pass it to ``make_vec`` as a keyword
  argument) is one of :class:`gymnasium.vector.AutoresetMode`: ``NEXT_STEP`` (the default:
  the step after an episode ends resets that sub-env and returns its first observation with
  reward 0 and ``terminated = truncated = False``), ``SAME_STEP`` (the sub-env resets in the
  step that ends its episode; the last observation and info are in ``info["final_obs"]``
  and ``info["final_info"]``, masked by ``info["_final_obs"]``) or ``DISABLED`` (no
  autoreset: ``reset(options={"reset_mask": mask})`` resets the sub-envs of ``mask``).
* ``max_episode_steps`` truncates an episode after that many steps, as ``TimeLimit`` does
  (``make_vec`` passes the registered default, 99: the default trajectory's 100 poses).
* ``render()`` returns one frame per sub-env.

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
from .core import EnvConfig, TransportCore, check_gantry_team
from .parts import observations
from .transport import read_action

__all__ = ["CableTransportVectorEnv", "GantryTransportVectorEnv"]

from gymnasium.vector import AutoresetMode


def _autoreset_mode(mode: Any) -> AutoresetMode:
    """An :class:`AutoresetMode`, its value (``"SameStep"``) or its name (``"same_step"``)."""
    if isinstance(mode, AutoresetMode):
        return mode
    for m in AutoresetMode:
        if isinstance(mode, str) and mode.replace("_", "").lower() in (m.value.lower(),
                                                                        m.name.replace("_", "").lower()):
            return m
    raise ValueError(f"autoreset_mode must be an AutoresetMode or one of "
                     f"{[m.name for m in AutoresetMode]}, got {mode!r}")


def reset_indices(options: dict, num_envs: int, who: str = "reset") -> np.ndarray:
    """The envs a batched reset applies to: ``options["reset_mask"]`` (popped from
    ``options``; a bool array of ``num_envs``), else every env."""
    mask = options.pop("reset_mask", None)
    if mask is None:
        return np.arange(num_envs)
    mask = np.asarray(mask)
    if mask.shape != (num_envs,) or mask.dtype != bool:
        raise ValueError(f"{who}: reset_mask must be a bool array of shape ({num_envs},), "
                         f"got {mask.dtype} {mask.shape}")
    return np.flatnonzero(mask)


def seed_generators(rngs: list, seed: int | list[int] | None, idx: np.ndarray,
                    who: str = "reset") -> None:
    """Seed the generators ``rngs[i]`` of envs ``idx``: ``seed + i``, or ``seed[i]`` of a
    list of ``len(rngs)`` seeds (None: they go on)."""
    if seed is None:
        return
    n = len(rngs)
    seeds = [seed + i for i in range(n)] if isinstance(seed, (int, np.integer)) else list(seed)
    if len(seeds) != n:
        raise ValueError(f"{who}: {len(seeds)} seeds for {n} envs")
    for i in idx:
        rngs[i] = seeding.np_random(int(seeds[i]))[0]


def trajectories_for(core, rngs: list, idx: np.ndarray, fixed: np.ndarray | None = None):
    """Trajectories for envs ``idx`` of ``core``: ``fixed`` (a reset option), else the
    configured named one, else one random draw per env from its own generator."""
    if fixed is not None:
        return np.broadcast_to(fixed, (len(idx), *fixed.shape))
    if core.named is not None:
        return np.broadcast_to(core.named, (len(idx), *core.named.shape))
    return core.draw_trajectories([rngs[i] for i in idx])


class CableTransportVectorEnv(VectorEnv):
    """``num_envs`` cable-transport environments (any team) stepped as arrays."""

    _who = "CableTransport"
    _gantry_only = False

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 16, render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 max_episode_steps: int | None = None, **config: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {render_mode!r}")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not isinstance(
                max_episode_steps, (int, np.integer)) or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps must be a positive integer or None, "
                             f"got {max_episode_steps!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.config = EnvConfig.from_kwargs(config, self._who)
        if self._gantry_only:
            check_gantry_team(self.config, f"{self._who}-v0", "cable_envs/CableTransport-v0")
        self.num_envs = int(num_envs)
        self.core = TransportCore(self.config, self.num_envs)
        self.render_mode = render_mode
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.core.d,), np.float32)
        self.single_observation_space = self.core.observation_box()
        self.observation_names = self.core.observation_names()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._lo = self.single_observation_space.low
        self._hi = self.single_observation_space.high
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._renderer = None
        self._action = np.zeros((self.num_envs, self.core.d))

    def observations(self) -> np.ndarray:
        """Every sub-env's current observation, a fresh ``(num_envs, d)`` float32 array."""
        return observations(self.core.features, self.core.obs_index, self._lo, self._hi)

    def _info(self) -> dict[str, Any]:
        c = self.core
        q = c.q.copy()  # one copy under both names
        return {"tf": c.tf.copy(), "closed": c.status == CLOSED, "tensions": c.tensions.copy(),
                "cable_lengths": c.lengths.copy(), "cable_angles": c.angles.copy(),
                "q": q, "pose": c.poses(), **self._q_aliases(q), "motion": c.motion.copy(),
                "step": c.k.copy(),
                **({"feasible": c.feasible.copy(), "margin": c.margin.copy(),
                    "cable_tensions": c.cable_tensions.copy(),
                    "required_wrench": c.wrench[np.arange(c.N), c.k]} if c.loaded else {}),
                **({"failed": c.failed()} if c.failure_prob > 0 else {})}

    def _q_aliases(self, q: np.ndarray) -> dict[str, np.ndarray]:
        return {}

    def trajectories_for(self, idx: np.ndarray, fixed: np.ndarray | None = None):
        """Trajectories for sub-envs ``idx`` (:func:`trajectories_for`)."""
        return trajectories_for(self.core, self._rngs, idx, fixed)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-env (seeds ``seed + i``, or a list of ``num_envs`` seeds), or
        with ``options={"reset_mask": mask}`` only those of ``mask``. The other options
        (:data:`cable_envs.envs.config.RESET_OPTIONS`) apply to this reset only."""
        options = dict(options or {})
        idx = reset_indices(options, self.num_envs)
        seed_generators(self._rngs, seed, idx)
        # options apply to this reset only: autoresets start from the defaults
        fixed, start = self.core.parse_options(options)
        self.core.reset(idx, self.trajectories_for(idx, fixed), start, [self._rngs[i] for i in idx])
        self._autoreset[idx] = False
        self._elapsed[idx] = 0
        return self.observations(), self._info()

    def step(self, actions):
        a = read_action(actions, self._action, "actions")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise ValueError(f"step: sub-env(s) {np.flatnonzero(self._autoreset).tolist()} ended "
                             "and autoreset_mode is DISABLED: reset them first with "
                             "reset(options={'reset_mask': mask})")
        terminated = self.core.step(a)
        reward = self.core.reward.copy()
        self._elapsed += 1
        truncated = (self._elapsed >= self.max_episode_steps if self.max_episode_steps is not None
                     else np.zeros(self.num_envs, dtype=bool))
        infos: dict[str, Any] = {}
        if mode == AutoresetMode.NEXT_STEP:
            done_before = np.flatnonzero(self._autoreset)
            if len(done_before):  # these envs start over now
                self._restart(done_before)
                reward[done_before] = 0.0
                terminated[done_before] = False
                truncated[done_before] = False
            self._autoreset = terminated | truncated
            return self.observations(), reward, terminated, truncated, self._info()
        ended = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and ended.any():
            done = np.flatnonzero(ended)
            final_obs, final_info = self.observations(), self._info()
            for i in done:
                infos = self._add_info(infos, {"final_obs": final_obs[i], "final_info": {
                    k: v[i] for k, v in final_info.items()}}, i)
            self._restart(done)
        else:
            self._autoreset = ended
        return self.observations(), reward, terminated, truncated, {**self._info(), **infos}

    def _restart(self, idx: np.ndarray) -> None:
        self.core.reset(idx, self.trajectories_for(idx), rngs=[self._rngs[i] for i in idx])
        self._elapsed[idx] = 0

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``rgb_array`` frame per sub-env (as Gymnasium's vector envs render)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .rendering import Renderer

            self._renderer = Renderer(self.core.scenario, "rgb_array")
        return tuple(self._renderer.draw_env(self.core, i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._renderer = None


class GantryTransportVectorEnv(CableTransportVectorEnv):
    """``num_envs`` gantry-transport environments stepped as arrays (gantry teams only)."""

    _who = "GantryTransport"
    _gantry_only = True

    def _q_aliases(self, q: np.ndarray) -> dict[str, np.ndarray]:
        return {"gantry_positions": q}
