"""The envs' options (the ``make`` keyword arguments): the problem, the observation, the reward.

:class:`EnvConfig` holds the :class:`cable_envs.problem.Problem` fields (validated there,
with their defaults from there) and what only an env has: the observation parts and the
reward's weighted terms (:mod:`cable_envs.envs.rewards`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..problem import DEFAULTS, Problem
from ..trajectories import Pace
from .observations import DEPRECATED_PARTS, OBS_PARTS, OBSERVATION_PARTS, OPTIONAL_OBS_PARTS, PROBE_RADII

__all__ = ["ACTION_MODES", "AHEAD_STEPS", "OBS_PARTS", "OPTIONAL_OBS_PARTS", "PROBE_RADII",
           "RESET_OPTIONS", "EnvConfig", "UnknownOptionError"]

#: the "ahead" part's default lookahead (``ahead_steps``): TF of the current carriages
#: this many poses on
AHEAD_STEPS = (5, 10, 15, 20)
RESET_OPTIONS = ("trajectory", "initial_positions")
ACTION_MODES = ("position", "velocity")
INFEASIBLE_MODES = ("penalty", "terminate")
#: the fields that are the decision problem's (validated by :class:`Problem`)
PROBLEM_FIELDS = tuple(f.name for f in fields(Problem))


class UnknownOptionError(TypeError, ValueError):
    """An unknown keyword argument: a ``TypeError`` with Python's wording (what callers
    such as TorchRL expect), and a ``ValueError`` as every other bad option is."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an env (the ``make`` keyword arguments).

    The problem's fields (scenario to ``random_starts``) are :class:`Problem`'s; the
    rest choose the observation and the reward. The reward is the sum of
    ``reward_weights[name] * term`` over the terms of :data:`cable_envs.envs.rewards.REWARD_TERMS`
    (default ``{"tf": 1.0}``: the TF, ``closure_reward`` outside wrench closure).
    """

    scenario: Any = DEFAULTS["scenario"]
    trajectory: str | None = DEFAULTS["trajectory"]  #: a named trajectory; None: random
    trajectory_length: int = DEFAULTS["trajectory_length"]
    dt: float = DEFAULTS["dt"]
    v_max: float = DEFAULTS["v_max"]  #: maximum gantry velocity, m/s
    payload_max_speed: Pace = DEFAULTS["payload_max_speed"]
    payload_max_turn_rate: Pace = DEFAULTS["payload_max_turn_rate"]
    payload_tempo: Pace = DEFAULTS["payload_tempo"]
    hard_paths: float = DEFAULTS["hard_paths"]
    initial_positions: Any = DEFAULTS["initial_positions"]
    random_starts: float = DEFAULTS["random_starts"]
    horizon: int = 5  #: K: poses of the path ahead in the observation
    action_mode: str = "position"
    obs_include: tuple[str, ...] = OBS_PARTS
    #: the "ahead" observation part: poses ahead at which it evaluates the current carriages
    ahead_steps: tuple[int, ...] = AHEAD_STEPS
    closure_reward: float = -1.0  #: the "tf" term outside wrench closure
    #: the reward's terms and weights; None: ``{"tf": 1.0}``, or ``{"margin": 1.0}`` for a
    #: scenario with loads (a payload's mass or tension limits: what it must hold)
    reward_weights: dict[str, float] | None = None
    #: a step where the cables cannot produce the required wrench: "penalty" (the reward
    #: terms say so, the episode goes on) or "terminate" (it ends, as a real load drops)
    infeasible: str = "penalty"
    #: the probability per episode that one robot (drawn at random) fails at a random
    #: step: from then on its winch locks where it is (robustness to losing a teammate)
    failure_prob: float = 0.0
    #: the env whose options these are: every error message starts with it
    who: str = field(default="CableTransport", repr=False, compare=False)
    problem: Problem = field(init=False, repr=False, compare=False)

    @classmethod
    def from_kwargs(cls, kwargs: dict, who: str = "CableTransport") -> EnvConfig:
        """The config from ``make`` keyword arguments; an unknown one is an
        :class:`UnknownOptionError` (a ``TypeError``) that lists the known ones. ``who``
        (the env being made) starts every error message."""
        known = [f.name for f in fields(cls) if f.init and f.name != "who"]
        unknown = [k for k in kwargs if k not in known]
        if unknown:
            raise UnknownOptionError(f"{who}.__init__() got an unexpected keyword argument "
                                     f"{unknown[0]!r}; known options: {known}")
        return cls(**kwargs, who=who)

    def options(self) -> dict[str, Any]:
        """The ``make`` keyword arguments that give this config again."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.init and f.name != "who"}

    def __post_init__(self) -> None:
        def bad(name: str, msg: str) -> ValueError:
            return ValueError(f"{self.who}: {name} {msg}")

        try:
            problem = Problem(**{k: getattr(self, k) for k in PROBLEM_FIELDS})
        except ValueError as exc:
            raise ValueError(str(exc).replace("Problem:", f"{self.who}:", 1)) from None
        object.__setattr__(self, "problem", problem)
        for k in ("payload_max_speed", "payload_max_turn_rate", "payload_tempo",
                  "initial_positions"):
            object.__setattr__(self, k, getattr(problem, k))
        if self.action_mode not in ACTION_MODES:
            raise bad("action_mode", f"must be one of {ACTION_MODES}, got {self.action_mode!r}")
        obs = tuple(self.obs_include) if isinstance(self.obs_include, (list, tuple)) else ()
        old = [o for o in obs if o in DEPRECATED_PARTS]
        if old:
            warnings.warn(f"{self.who}: obs_include part(s) {old} are now called "
                          f"{[DEPRECATED_PARTS[o] for o in old]} (the old names go in the next "
                          "version)", DeprecationWarning, stacklevel=4)
            obs = tuple(DEPRECATED_PARTS.get(o, o) for o in obs)
        known = tuple(OBSERVATION_PARTS)
        unknown = [o for o in obs if o not in known]
        if unknown or not obs:
            raise bad("obs_include", f"must be a non-empty subset of {known}, got {self.obs_include!r}")
        object.__setattr__(self, "obs_include", obs)
        h = self.horizon
        if isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 0:
            raise bad("horizon", f"must be an integer >= 0, got {h!r}")
        steps = self.ahead_steps
        if (not isinstance(steps, (list, tuple)) or not steps
                or not all(isinstance(h, (int, np.integer)) and not isinstance(h, bool) and h >= 1
                           for h in steps)):
            raise bad("ahead_steps", f"must be a non-empty list of integers >= 1, got {steps!r}")
        object.__setattr__(self, "ahead_steps", tuple(int(h) for h in steps))
        v = self.closure_reward
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v)):
            raise bad("closure_reward", f"must be a finite number, got {v!r}")
        weights = self.reward_weights
        if weights is None:
            weights = {"margin": 1.0} if problem.load_scenario().loads.is_loaded else {"tf": 1.0}
        object.__setattr__(self, "reward_weights", _check_weights(weights, bad))
        p = self.failure_prob
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
            raise bad("failure_prob", f"must be a number in [0, 1], got {p!r}")
        if self.infeasible not in INFEASIBLE_MODES:
            raise bad("infeasible", f"must be one of {INFEASIBLE_MODES}, got {self.infeasible!r}")


def _check_weights(weights: Any, bad) -> dict[str, float]:
    from .rewards import REWARD_TERMS

    if not isinstance(weights, dict) or not weights:
        raise bad("reward_weights", f"must be a non-empty dict of term name to weight, got {weights!r}")
    unknown = [k for k in weights if k not in REWARD_TERMS]
    if unknown:
        raise bad("reward_weights", f"has unknown term(s) {unknown}; known: {list(REWARD_TERMS)}")
    for k, w in weights.items():
        if isinstance(w, bool) or not (isinstance(w, (int, float)) and np.isfinite(w)):
            raise bad(f"reward_weights[{k!r}]", f"must be a finite number, got {w!r}")
    return {k: float(w) for k, w in weights.items()}
