"""Trained policies as planners: acting from observations with a numpy actor.

:class:`LearnedPlanner` takes the actors and the env options a policy was trained with
(``training.base.policy_file`` reads both from a policy file) and drives the policy through its
own environment (the Gymnasium env, or the PettingZoo env for the decentralised modes), so
it sees exactly the observations it was trained on and the environment enforces the
velocity limit. Nothing here imports ``training``, SB3 or torch.

Decisions run through :class:`NumpyPolicy`, the deterministic actor copied out of the
torch network: the same actions as ``model.predict(obs, deterministic=True)`` without
torch. Its forward pass is one compiled call (:mod:`agents.actor_kernel`, about a
microsecond per decision instead of hundreds through torch and tens through numpy).
"""

from __future__ import annotations

import io
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .actor_kernel import PackedMLP, PackedMLPStack, is_kernel_array
from .base import Plan, Planner
from .task import Task

__all__ = ["POLICY_MODES", "LearnedPlanner", "NumpyPolicy"]

#: how a policy's actors act: ``single`` (one actor, the Gymnasium env's observation),
#: ``shared`` (one actor for every robot's local observation), ``independent`` (one per robot)
POLICY_MODES = ("single", "shared", "independent")

class NumpyPolicy:
    """The deterministic action of an actor network (an SB3 actor copied out of torch by
    ``training.base.algos``), without torch.

    Calling it runs the compiled float32 kernel (:class:`agents.actor_kernel.PackedMLP`);
    :meth:`reference` is the same network in float64 numpy, to check the kernel against.
    """

    def __init__(self, layers: list[tuple[str, Any]], squash: bool,
                 obs_mean: NDArray | None = None, obs_var: NDArray | None = None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        self.layers, self.squash = layers, squash
        self.obs_mean, self.obs_var = obs_mean, obs_var
        self.clip_obs, self.epsilon = clip_obs, epsilon
        self.packed = self._pack()

    def _pack(self) -> PackedMLP:
        weights, biases, acts = [], [], []
        for kind, p in self.layers:
            if kind == "linear":
                weights.append(p[0])
                biases.append(p[1])
                acts.append("none")
            elif not acts or acts[-1] != "none":
                raise TypeError(f"NumpyPolicy: a {kind} layer must follow a linear layer")
            else:
                acts[-1] = kind
        if not weights:
            raise TypeError("NumpyPolicy: the actor has no linear layer")
        return PackedMLP(weights, biases, acts, self.squash, self.obs_mean, self.obs_var,
                         self.clip_obs, self.epsilon)

    def normalize(self, obs: NDArray) -> NDArray:
        if self.obs_mean is None:
            return obs
        z = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs)

    def __call__(self, obs: NDArray) -> NDArray[np.float32]:
        """Actions ``(N, a)`` in ``[-1, 1]`` for raw observations ``(N, d)``."""
        return self.packed(obs)

    def reference(self, obs: NDArray) -> NDArray[np.float64]:
        """:meth:`__call__` in float64 numpy, layer by layer."""
        x = self.normalize(np.asarray(obs, dtype=np.float64))
        for kind, p in self.layers:
            if kind == "linear":
                x = x @ p[0] + p[1]
            elif kind == "tanh":
                x = np.tanh(x)
            else:
                x = np.maximum(x, 0.0)
        if self.squash:
            x = np.tanh(x)
        return np.clip(x, -1.0, 1.0)

    def to_npz(self) -> bytes:
        """The actor as an ``.npz`` (what a policy file stores for inference)."""
        arrays: dict[str, Any] = {"kinds": np.array([k for k, _ in self.layers]),
                                  "squash": np.array(self.squash),
                                  "clip_obs": np.array(self.clip_obs),
                                  "epsilon": np.array(self.epsilon)}
        for i, (kind, p) in enumerate(self.layers):
            if kind == "linear":
                arrays[f"W{i}"], arrays[f"b{i}"] = p
        if self.obs_mean is not None:
            arrays["obs_mean"], arrays["obs_var"] = self.obs_mean, self.obs_var
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_npz(cls, data: bytes) -> NumpyPolicy:
        with np.load(io.BytesIO(data), allow_pickle=False) as d:
            layers = [(str(k), (d[f"W{i}"], d[f"b{i}"]) if k == "linear" else None)
                      for i, k in enumerate(d["kinds"])]
            norm = ("obs_mean" in d.files)
            return cls(layers, bool(d["squash"]), d["obs_mean"] if norm else None,
                       d["obs_var"] if norm else None, float(d["clip_obs"]), float(d["epsilon"]))


class LearnedPlanner(Planner):
    """A trained policy behind the :class:`Planner` interface.

    Parameters
    ----------
    actors : dict of str to NumpyPolicy
        ``{"shared": actor}`` for the ``single`` and ``shared`` modes, else one actor per
        agent of the PettingZoo env.
    mode : str
        One of :data:`POLICY_MODES`.
    env_options : dict
        The env keyword arguments the policy was trained with (its observation); the
        task's scenario, ``dt`` and ``v_max`` replace theirs.
    name : str
        Shown in tables.

    The policy acts deterministically. Single-agent policies see the Gymnasium env's
    observation; decentralised ones each see their own robot's local observation.
    """

    def __init__(self, actors: dict[str, NumpyPolicy], mode: str, env_options: dict,
                 name: str = "policy") -> None:
        if mode not in POLICY_MODES:
            raise ValueError(f"LearnedPlanner: mode must be one of {POLICY_MODES}, got {mode!r}")
        if not actors or (mode != "independent" and set(actors) != {"shared"}):
            raise ValueError(f"LearnedPlanner: a {mode!r} policy needs "
                             f"{'one actor per agent' if mode == 'independent' else 'one actor, shared'}"
                             f", got {sorted(actors)}")
        self.mode, self.env_options, self.name = mode, dict(env_options), name
        self._policies = dict(actors)

    def _env_kwargs(self, task: Task) -> dict:
        kw = dict(self.env_options)
        kw.update(scenario=task.scenario, dt=task.dt, v_max=task.v_max, trajectory=None)
        return kw

    def reset(self, task: Task) -> None:
        super().reset(task)
        options = {"trajectory": task.trajectory, "initial_positions": task.q_start}
        #: what decides: one kernel for the whole team (None: one actor per robot, called
        #: in turn), its unchecked entry point and parameters, and the buffer it writes
        self._kernel: PackedMLP | PackedMLPStack | None = None
        self._padded = False  # shared: the agents' observations copied into self._batch
        if self.mode == "single":
            from cable_envs.envs import CableTransportEnv

            self.env = CableTransportEnv(**self._env_kwargs(task))
            self._obs, _ = self.env.reset(seed=0, options=options)
            self._kernel = self._policies["shared"].packed
        else:
            from cable_envs.multi import transport_v0

            self.env = transport_v0.parallel_env(obs_mode="local", **self._env_kwargs(task))
            self._obs, _ = self.env.reset(seed=0, options=options)
            n = len(self.env.possible_agents)
            self._sizes = [sl.stop - sl.start for sl in self.env.agent_slices.values()]
            if self.mode == "independent" and len(self._policies) != n:
                raise ValueError(f"{self.name}: {len(self._policies)} actors for {n} agents")
            width = self.env.observation_batch.shape[1]
            if self.mode == "independent":  # every robot's actor in one call, where they fit
                mlps = [actor.packed for actor in self._policies.values()]
                if PackedMLPStack.fits(mlps) and width == mlps[0].obs_dim:
                    self._kernel = PackedMLPStack(mlps)  # row i: agent i's observation
            else:  # every agent's row of the env's batch, zero-padded to the longest
                self._kernel = self._policies["shared"].packed
                if width > self._kernel.obs_dim:
                    raise ValueError(f"{self.name}: its actor reads {self._kernel.obs_dim} "
                                     f"inputs, but this team's longest observation has "
                                     f"{width} (a policy for another team?)")
                # one policy for every size (multi.sb3.pad) reads a wider batch of its own
                self._padded = width != self._kernel.obs_dim
                self._batch = np.zeros((n, self._kernel.obs_dim), np.float32)
        if self._kernel is not None:
            rows = 1 if self.mode == "single" else len(self.env.possible_agents)
            self._out = np.empty((rows, self._kernel.dims[-1]), np.float32)
            self._entry, self._params = self._kernel.entry, self._kernel.params
            self._kernel(np.zeros((rows, self._kernel.obs_dim), np.float32), self._out)
        self._t = 0
        self._decisions: list[float] = []
        for actor in self._policies.values():  # compile the kernel now, not in a timed decision
            actor(np.zeros((1, actor.packed.obs_dim), np.float32))

    def plan(self, task: Task) -> Plan:
        """As :meth:`Planner.plan`, but ``decision_seconds`` times the policy's forward pass
        only (all robots together), not the environment step that executes it."""
        plan = super().plan(task)
        plan.decision_seconds = np.asarray(self._decisions)
        return plan

    def act(self, t: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        # The caller's state is checked after the timed call (before the env steps), and
        # cheaply: np.allclose run just before it left a `mixed_ppo_bc` decision 1.8 us
        # slower (5.4 against 3.7 us a decision: code and data out of cache), a cost of the
        # benchmark's bookkeeping that no deployment pays.
        agents = None if self.mode == "single" else self.env.possible_agents
        if self._kernel is None:  # one actor per agent, in the agents' order (as trained)
            t0 = time.perf_counter()
            acts = [actor.packed(self._obs[a][None])[0]
                    for actor, a in zip(self._policies.values(), agents)]
            seconds = time.perf_counter() - t0
        else:
            obs = self._obs[None] if agents is None else self.env.observation_batch
            if not is_kernel_array(obs):  # the entry point reads only these (untimed)
                obs = np.ascontiguousarray(obs, dtype=np.float32)
                if obs.ndim != 2:
                    self._kernel(obs, self._out)  # the checked call names the shape
            entry, params, out = self._entry, self._params, self._out
            t0 = time.perf_counter()
            if self._padded:  # zeros beyond each agent's width stay zero
                obs = self._batch
                for i, a in enumerate(agents):
                    o = self._obs[a]
                    obs[i, : o.shape[0]] = o
            ok = entry(obs, *params, out)  # the kernel without the dispatcher's type checks
            seconds = time.perf_counter() - t0
            if not ok:  # a width that does not fit: the checked call names it
                self._kernel(obs, out)
            acts = out  # the env copies each row before the next decision writes it
        self._check_state(t, q)
        self._decisions.append(seconds)
        if agents is None:
            self._obs, *_ = self.env.step(acts[0])
        else:
            self._obs, *_ = self.env.step({a: acts[i][: self._sizes[i]]
                                           for i, a in enumerate(agents)})
        self._t += 1
        return self.env.core.q[0].copy()

    def _check_state(self, t: int, q: NDArray[np.float64]) -> None:
        """A RuntimeError unless ``(t, q)`` is where this planner's own env stands."""
        core = self.env.core  # both envs it builds expose their TransportCore
        # one ufunc chain, not np.allclose: less code run beside the timed call
        if t != self._t or not np.abs(core.q[0] - q).max() <= 1e-9:
            raise RuntimeError(f"{self.name}: a learned policy must be driven step by step from "
                               "its own reset (it keeps its environment's state)")
