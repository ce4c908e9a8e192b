"""Is a change slower? The env rows of ``cable-envs speed`` timed in two checkouts,
alternately, as pairs of short bursts.

    python -m cable_cli.compare_speed /path/to/old/checkout [/path/to/new/checkout] --pairs 80

On a shared machine the throughput of one run moves by up to 2x within minutes, so two
``cable-envs speed`` runs a minute apart cannot show a 3% change. Here each checkout runs
in a worker process of its own (its own ``cable_envs`` first on ``sys.path``); the
workers time one burst each, back to back, in alternating order, on the same CPU, and the table gives the
median over pairs of the new checkout's speed over the old one's (>1: the new one is
faster) with its quartiles. Timing a checkout against itself shows the method's own
noise (``--control``). The worker's code is this module's text, so it runs in old
checkouts that predate it; it needs the env classes of 0.1 (``GantryTransportEnv``,
``CableTransportEnv``, their vector envs, ``gantry_v0`` and ``transport_v0``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

__all__ = ["ROWS", "compare", "main"]

#: row name -> (what it times, as in ``cable-envs speed``)
ROWS = {
    "paper_single": "GantryTransport-v0 step, 2000 steps",
    "paper_vector": "GantryTransportVectorEnv(1024) step, 30 steps",
    "paper_pettingzoo": "gantry_v0 parallel step (local obs), 1000 steps",
    "mixed_single": "CableTransport-v0 step, 'mixed', 2000 steps",
    "mixed_vector": "CableTransportVectorEnv(1024, 'mixed') step, 30 steps",
    "mixed_pettingzoo": "transport_v0 parallel step, 'mixed' (local obs), 1000 steps",
}

_WORKER = r'''
import os, sys, time
if hasattr(os, "sched_setaffinity") and os.environ.get("COMPARE_SPEED_CPU"):
    os.sched_setaffinity(0, {int(os.environ["COMPARE_SPEED_CPU"])})
import numpy as np
from cable_envs.envs import (CableTransportEnv, CableTransportVectorEnv, GantryTransportEnv,
                             GantryTransportVectorEnv)
from cable_envs.multi import gantry_v0, transport_v0

def single(env, n):
    a = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=0)
    def run():
        for _ in range(n):
            if env.step(a)[2]:
                env.reset(seed=0)
    return run

def vector(v, shape, k):
    v.reset(seed=0)
    a = np.zeros((1024, *shape), np.float32)
    def run():
        for _ in range(k):
            v.step(a)
    return run

def parallel(p, n):
    acts = {ag: np.zeros(p.action_space(ag).shape, np.float32) for ag in p.possible_agents}
    p.reset(seed=0)
    def run():
        for _ in range(n):
            p.step(acts)
            if not p.agents:
                p.reset(seed=0)
    return run

mixed = CableTransportEnv(scenario="mixed")
rows = {
    "paper_single": single(GantryTransportEnv(), 2000),
    "paper_vector": vector(GantryTransportVectorEnv(1024), (4,), 30),
    "paper_pettingzoo": parallel(gantry_v0.parallel_env(obs_mode="local"), 1000),
    "mixed_single": single(mixed, 2000),
    "mixed_vector": vector(CableTransportVectorEnv(1024, scenario="mixed"),
                           mixed.action_space.shape, 30),
    "mixed_pettingzoo": parallel(transport_v0.parallel_env(scenario="mixed", obs_mode="local"),
                                 1000),
}
for run in rows.values():
    run()  # compile and warm up
print("ready", flush=True)
for line in sys.stdin:
    t0 = time.perf_counter()
    rows[line.strip()]()
    print(time.perf_counter() - t0, flush=True)
'''


class _Worker:
    def __init__(self, checkout: Path, cpu: int | None) -> None:
        if not (checkout / "cable_envs" / "__init__.py").exists():
            raise SystemExit(f"compare_speed: {checkout} is not a cable-envs checkout "
                             "(no cable_envs/__init__.py)")
        env = dict(os.environ, PYTHONPATH=str(checkout))
        if cpu is not None:
            env["COMPARE_SPEED_CPU"] = str(cpu)
        self.proc = subprocess.Popen([sys.executable, "-c", _WORKER], cwd=checkout, env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self.proc.stdout.readline().strip() != "ready":
            raise SystemExit(f"compare_speed: the worker in {checkout} did not start")

    def time(self, row: str) -> float:
        self.proc.stdin.write(row + "\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def compare(old: Path, new: Path, pairs: int, rows: list[str],
            cpu: int | None = None) -> list[tuple[str, float, float, float]]:
    """``(row, median, lower quartile, upper quartile)`` of new speed / old speed over
    ``pairs`` alternating pairs of bursts, both workers on CPU ``cpu`` (if given)."""
    a, b = _Worker(old, cpu), _Worker(new, cpu)
    out = []
    try:
        for row in rows:
            ratios = []
            for i in range(pairs):
                first, second = (a, b) if i % 2 == 0 else (b, a)
                t = {id(first): first.time(row), id(second): second.time(row)}
                ratios.append(t[id(a)] / t[id(b)])
            q = statistics.quantiles(ratios, n=4)
            out.append((row, statistics.median(ratios), q[0], q[2]))
            print(f"  {row}: {out[-1][1]:.3f}", file=sys.stderr, flush=True)
    finally:
        a.close()
        b.close()
    return out


def _default_cpu() -> int | None:
    return max(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m cable_cli.compare_speed",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("old", type=Path, help="the checkout to compare against")
    p.add_argument("new", type=Path, nargs="?", default=Path(__file__).resolve().parent.parent,
                   help="the checkout under test (default: this one)")
    p.add_argument("--pairs", type=int, default=80, help="alternating pairs per row")
    p.add_argument("--rows", nargs="*", choices=sorted(ROWS), default=list(ROWS))
    p.add_argument("--cpu", type=int, default=_default_cpu(),
                   help="the CPU both workers run on (default: the last one this process may "
                        "use; the same core for both, or a faster core biases the ratio)")
    p.add_argument("--control", action="store_true",
                   help="time the old checkout against itself (the method's noise)")
    a = p.parse_args(argv)
    if a.pairs < 4:
        p.error("--pairs must be at least 4")
    new = a.old if a.control else a.new
    res = compare(a.old.resolve(), new.resolve(), a.pairs, a.rows, a.cpu)
    print(f"\nnew ({new}) speed / old ({a.old}) speed, median of {a.pairs} alternating pairs")
    print("| row | what | median | quartiles |")
    print("|---|---|---|---|")
    for row, med, lo, hi in res:
        print(f"| {row} | {ROWS[row]} | {med:.3f} | {lo:.3f}-{hi:.3f} |")


if __name__ == "__main__":
    main()
