"""A soak of the envs: many random steps with random options, resets and (some bad)
actions, across the single, vector and multi-agent envs (``CableTransport-v0``,
``transport_v0``) and every built-in scenario (every team). It counts NaN or inf in what
the envs return and exceptions other than the documented ``ValueError`` / ``TypeError`` of
bad input: both must stay 0.

``cable-envs speed --only soak`` runs 10^6 steps; the test suite a small one.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from cable_envs.envs import CableTransportEnv, CableTransportVectorEnv
from cable_envs.envs.config import OBS_PARTS, OPTIONAL_OBS_PARTS
from cable_envs.model.scenario_file import BUILTIN_SCENARIOS, load_scenario
from cable_envs.multi import transport_v0
from cable_envs.spatial_trajectories import SPATIAL_NAMED
from cable_envs.trajectories import NAMED

__all__ = ["SoakReport", "soak"]


@dataclass
class SoakReport:
    """What a soak saw."""

    steps: int = 0
    resets: int = 0
    refused: int = 0  #: bad input refused with the documented ValueError / TypeError
    non_finite: int = 0  #: NaN or inf in an observation, reward or info["tf"]
    unexpected: list[str] = field(default_factory=list)  #: any other exception
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.non_finite == 0 and not self.unexpected


def _options(rng: np.random.Generator) -> dict:
    kw: dict = {"trajectory_length": int(rng.integers(3, 60)),
                "action_mode": str(rng.choice(["position", "velocity"])),
                "horizon": int(rng.integers(0, 8))}
    if rng.random() < 0.5:
        kw["obs_include"] = list(OBS_PARTS) + [p for p in OPTIONAL_OBS_PARTS if rng.random() < 0.5]
    if rng.random() < 0.3:
        kw["payload_max_speed"] = sorted(rng.uniform(0.05, 1.5, 2).tolist())
    if rng.random() < 0.2:
        kw["hard_paths"] = float(rng.random())
    if rng.random() < 0.3:
        kw["reward_weights"] = {"tf": 1.0, "motion": -float(rng.random()), "accel": -float(rng.random())}
    return kw


def _action(rng: np.random.Generator, shape: tuple[int, ...]):
    u = rng.random()
    if u < 0.9:
        return rng.uniform(-1.5, 1.5, shape).astype(np.float32)
    if u < 0.93:
        a = rng.uniform(-1, 1, shape)
        a.flat[int(rng.integers(a.size))] = rng.choice([np.nan, np.inf])
        return a
    if u < 0.96:
        return rng.uniform(-1, 1, (*shape, 1))
    return rng.uniform(-1, 1, shape) > 0


def _reset_options(rng: np.random.Generator, scenario) -> dict | None:
    u = rng.random()
    if u < 0.6:
        return None
    if u < 0.8:  # a named path of the scenario's kind (planar or spatial)
        return {"trajectory": str(rng.choice(sorted(SPATIAL_NAMED if scenario.pose_dim == 6
                                                    else NAMED)))}
    lo, hi = scenario.q_bounds
    if u < 0.95:
        return {"initial_positions": rng.uniform(lo, hi).tolist()}
    w = hi - lo
    return {"initial_positions": rng.uniform(lo - w, hi + w).tolist()}  # may be refused


def _finite(*xs) -> bool:
    for x in xs:
        if isinstance(x, dict):
            x = np.array(list(x.values()), dtype=float)
        if not np.all(np.isfinite(np.asarray(x, dtype=float))):
            return False
    return True


def soak(steps: int = 1_000_000, seed: int = 0, log=None) -> SoakReport:
    """Run ``steps`` random env steps (see the module docstring)."""
    rng = np.random.default_rng(seed)
    report = SoakReport()
    scenarios = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in BUILTIN_SCENARIOS:  # every team with a robot that moves
            s = load_scenario(name)
            if s.dof > 0:
                scenarios.append(s)
    t0 = time.perf_counter()
    next_log = 0.1
    while report.steps < steps:
        kind = str(rng.choice(["single", "vector", "parallel"]))
        kw = {"scenario": scenarios[int(rng.integers(len(scenarios)))], **_options(rng)}
        m = kw["scenario"].dof
        n = int(rng.integers(2, 64))
        try:
            if kind == "single":
                env = CableTransportEnv(**kw)
                shape, stepper = (m,), env.step
            elif kind == "vector":
                env = CableTransportVectorEnv(n, **kw)
                shape, stepper = (n, m), env.step
            else:
                env = transport_v0.parallel_env(**kw)
                shape, stepper = None, None
            for _ in range(int(rng.integers(1, 5))):
                try:
                    obs, info = env.reset(seed=int(rng.integers(1 << 30)),
                                          options=_reset_options(rng, kw["scenario"]))
                except (ValueError, TypeError):
                    report.refused += 1
                    obs, info = env.reset(seed=0)
                report.resets += 1
                obs = np.concatenate(list(obs.values())) if isinstance(obs, dict) else obs
                report.non_finite += not _finite(obs)
                for _ in range(int(rng.integers(1, 80))):
                    try:
                        if kind == "parallel":
                            if not env.agents:
                                break
                            obs, r, term, trunc, info = env.step(
                                {a: _action(rng, env.action_space(a).shape) for a in env.agents})
                            tf = [i["tf"] for i in info.values()]
                            obs = np.concatenate(list(obs.values())) if obs else np.zeros(1)
                        else:
                            obs, r, term, trunc, info = stepper(_action(rng, shape))
                            tf = info["tf"]
                    except (ValueError, TypeError):
                        report.refused += 1
                        continue
                    report.steps += n if kind == "vector" else 1
                    report.non_finite += not _finite(obs, r, tf)
                    if kind == "single" and term:
                        break
        except (ValueError, TypeError) as exc:  # an option combination refused by name
            report.refused += 1
            if "CableTransport" not in str(exc) and "transport_v0" not in str(exc):
                report.unexpected.append(f"{type(exc).__name__}: {exc}")
        except Exception as exc:  # noqa: BLE001  (counted: must stay 0)
            report.unexpected.append(f"{type(exc).__name__}: {exc}")
        if log is not None and report.steps >= next_log * steps:
            log(f"  soak: {report.steps:,}/{steps:,} steps")
            next_log += 0.1
    report.seconds = time.perf_counter() - t0
    return report
