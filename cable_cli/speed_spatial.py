"""``cable-envs speed --only spatial``: spatial payloads (SE(3), eight cables).

The exact TF of batched configurations (the compiled null-space kernel of
:mod:`cable_envs.model.spatial_kernels`) beside scipy's HiGHS solving the same max-min LPs
one by one in the same run, then the envs on the spatial teams against CartPole-v1's raw
step (as the ``envs`` section times the planar teams).
"""

from __future__ import annotations

import numpy as np

from cable_cli.timing import best_of
from cable_envs.model import load_scenario

__all__ = ["bench_spatial"]


def _random_configs(scen, n: int, seed: int):
    rng = np.random.default_rng(seed)
    a = np.asarray(scen.arena)
    poses = np.column_stack([rng.uniform(a[0::2], a[1::2], (n, 3)), rng.normal(0, 0.15, (n, 3))])
    lo, hi = scen.q_bounds
    return poses, scen.project(rng.uniform(lo, hi, (n, scen.dof)))


def _scipy_tf(P: np.ndarray) -> float:
    """max t s.t. P f = 0, t <= f <= 1 by scipy's linprog (HiGHS), one map."""
    from scipy.optimize import linprog

    n, m = P.shape
    Ps = P / np.abs(P).max(axis=1, keepdims=True)
    res = linprog(np.r_[np.zeros(m), -1.0], A_ub=np.hstack([-np.eye(m), np.ones((m, 1))]),
                  b_ub=np.zeros(m), A_eq=np.hstack([Ps, np.zeros((n, 1))]), b_eq=np.zeros(n),
                  bounds=[(0.0, 1.0)] * m + [(None, None)], method="highs")
    t = float(res.x[-1]) if res.status == 0 else 0.0
    return t if t > 1e-9 else -1.0


def _tf_rows(name: str, n: int) -> list[tuple[str, str, str]]:
    scen = load_scenario(name)
    poses, q = _random_configs(scen, n, 0)
    scen.tension_factor(poses[:8], q[:8])  # compile
    t_fast = best_of(lambda: scen.tension_factor(poses, q), 3)
    k = 300
    P = scen.pulling_map(poses[:k], q[:k])
    t_ref = best_of(lambda: [_scipy_tf(p) for p in P], 2)
    ref = np.array([_scipy_tf(p) for p in P])
    tf = scen.tension_factor(poses[:k], q[:k])
    diff = float(np.abs(tf - ref).max())
    closed = float(np.mean(scen.tension_factor(poses, q) > 0))
    return [(f"configs -> exact TF, {name!r} (spatial, {scen.num_cables} cables, {n:.0e})",
             f"{n / t_fast / 1e3:,.0f} k/s",
             f"{(t_ref / k) / (t_fast / n):,.0f}x scipy HiGHS on the same LPs ({k / t_ref:,.0f}/s);"
             f" max |diff| {diff:.1e}; {closed:.0%} closed")]


def bench_spatial(n: int) -> list[tuple[str, str, str]]:
    """The spatial TF kernel and the envs on the spatial teams (see the module)."""
    import gymnasium as gym

    from cable_cli.speed import _bench_team, _steps_per_second

    rows = _tf_rows("ipanema8", n) + _tf_rows("gantry8", n) + _tf_rows("masts8", n)
    steps = 20_000 if n >= 1_000_000 else 5_000
    k = 300 if n >= 1_000_000 else 100
    cart = gym.make("CartPole-v1").unwrapped
    cart_rate = _steps_per_second(lambda: cart.step(0)[2], lambda: cart.reset(seed=0), steps)
    rows.append(("CartPole-v1 raw step (the reference)", f"{cart_rate:,.0f} steps/s", ""))
    for name in ("gantry8", "masts8"):
        rows += _bench_team(name, steps, k, cart_rate)
    return rows
