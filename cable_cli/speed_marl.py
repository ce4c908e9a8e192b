"""``cable-envs speed --only marl``: the multi-agent paths on the paper's team, 1024 teams.

The natively batched multi-agent env against the single-agent ``VectorEnv`` and the
PettingZoo loop (one team at a time) in the same run; the same batch through TorchRL's
``EnvBase`` (:class:`cable_envs.multi.torchrl.TorchTransportEnv`, stepped as TorchRL's
collectors step it); the env's share of the wall time of decentralised SB3 PPO training
(the shipped ``ma_shared`` recipe on 16 teams, profiled); and VMAS's CPU ``transport``
scenario with 1024 envs where ``vmas`` is installed (an optional speed reference).
"""

from __future__ import annotations

import importlib.util
import tempfile
import time
from collections.abc import Callable

import numpy as np

from cable_cli.timing import best_of

__all__ = ["bench_marl"]

N_ENVS = 1024


def _best(fn: Callable[[], object]) -> float:
    return best_of(fn, 3)


def _team_rates(k: int, pz_steps: int) -> tuple[float, float, float]:
    """Team steps/s of the batched multi-agent env, the single-agent VectorEnv (both with
    1024 teams) and PettingZoo's parallel env (one team), on 'paper'."""
    from cable_envs.envs import CableTransportVectorEnv
    from cable_envs.multi import transport_v0

    vec = CableTransportVectorEnv(N_ENVS, scenario="paper")
    vec.reset(seed=0)
    va = np.zeros((N_ENVS, *vec.single_action_space.shape), np.float32)
    t_vec = _best(lambda: [vec.step(va) for _ in range(k)])
    batch = transport_v0.vector_env(N_ENVS, scenario="paper")
    batch.reset(seed=0)
    ba = {g: np.zeros((N_ENVS, *sp.shape), np.float32) for g, sp in batch.action_spaces.items()}
    t_batch = _best(lambda: [batch.step(ba) for _ in range(k)])
    par = transport_v0.parallel_env(scenario="paper")
    acts = {a: np.zeros(par.action_space(a).shape, np.float32) for a in par.possible_agents}
    par.reset(seed=0)

    def loop():
        for _ in range(pz_steps):
            par.step(acts)
            if not par.agents:
                par.reset(seed=0)

    t_pz = _best(loop)
    return N_ENVS * k / t_batch, N_ENVS * k / t_vec, pz_steps / t_pz


def _torchrl_rate(k: int) -> float | None:
    if importlib.util.find_spec("torchrl") is None:
        return None
    import torch

    from cable_envs.multi.torchrl import TorchTransportEnv

    env = TorchTransportEnv(num_envs=N_ENVS, scenario="paper")
    actions = env.full_action_spec.zero()
    td = env.reset()

    def run():
        nonlocal td
        for _ in range(k):  # as TorchRL's collectors step an env
            td.update(actions)
            _, td = env.step_and_maybe_reset(td)

    with torch.no_grad():
        return N_ENVS * k / _best(run)


def _sb3_env_share(timesteps: int) -> tuple[float, float] | None:
    """(the env's share of the wall time, the wall time) of ``ma_shared``'s PPO on 16
    teams for ``timesteps`` agent steps."""
    if importlib.util.find_spec("stable_baselines3") is None:
        return None
    import torch

    from training.base.config import load_config
    from training.runs.run import Run

    torch.set_num_threads(1)
    cfg = load_config("ma_shared", n_envs=16)
    with tempfile.TemporaryDirectory() as d:
        run = Run(cfg, d, progress=False, log=lambda *a, **k: None)
        run.build_models()
        model = run.models["shared"]
        inner = model.get_env()
        while hasattr(inner, "venv"):  # VecNormalize (the algorithm's) wraps the env
            inner = inner.venv
        spent = [0.0]
        for name in ("step_wait", "reset"):
            original = getattr(inner, name)

            def timed(*a, _f=original, **kw):
                t = time.perf_counter()
                out = _f(*a, **kw)
                spent[0] += time.perf_counter() - t
                return out

            setattr(inner, name, timed)
        t0 = time.perf_counter()
        model.learn(total_timesteps=timesteps)
        wall = time.perf_counter() - t0
    return spent[0] / wall, wall


def _vmas_rate(k: int) -> float | None:
    if importlib.util.find_spec("vmas") is None:
        return None
    import torch
    import vmas

    env = vmas.make_env("transport", num_envs=N_ENVS, device="cpu", continuous_actions=True,
                        seed=0)
    env.reset()
    acts = [torch.zeros((N_ENVS, 2)) for _ in env.agents]
    with torch.no_grad():
        return N_ENVS * k / _best(lambda: [env.step(acts) for _ in range(k)])


def bench_marl(n: int) -> list[tuple[str, str, str]]:
    quick = n < 1_000_000
    k = 50 if quick else 200
    batch, vec, pz = _team_rates(k, 1000 if quick else 4000)
    rows = [("batched multi-agent transport_v0.vector_env, 1024 teams, 'paper'",
             f"{batch / 1e6:.2f} M team steps/s",
             f"{batch / vec:.2f}x the single-agent VectorEnv ({vec / 1e6:.2f} M/s); "
             f"{batch / pz:.0f}x the PettingZoo loop ({pz:,.0f} team steps/s)")]
    t = _torchrl_rate(k)
    rows.append(("TorchRL EnvBase (TorchTransportEnv), 1024 teams, 'paper'",
                 f"{t / 1e6:.2f} M team steps/s" if t else "torchrl not installed",
                 f"{t / batch:.2f}x the batch underneath" if t else ""))
    share = _sb3_env_share(2 * 256 * 16 * 4 if quick else 4 * 256 * 16 * 4)
    rows.append(("decentralised SB3 PPO (ma_shared recipe), 16 teams: env's share of wall",
                 f"{share[0]:.1%}" if share else "stable-baselines3 not installed",
                 f"of {share[1]:.1f} s learning (rollouts and updates)" if share else ""))
    v = _vmas_rate(k)
    rows.append(("VMAS 'transport' (CPU), 1024 envs (reference)",
                 f"{v / 1e6:.2f} M env steps/s" if v else "vmas not installed",
                 f"{batch / v:.1f}x: our batch / VMAS" if v else "pip install vmas to compare"))
    return rows
