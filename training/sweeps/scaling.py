"""``python -m training.sweeps.scaling``: how the Ray parts scale with the CPUs, a table and
``docs/scaling.png``.

For each CPU count (1, 2, ... up to the machine's, ``--cpus``) it starts a local Ray with
that many CPUs and times (a) the DP expert's demonstrations (``ppo_bc``'s expert and env,
planned as Ray tasks, no plan cache) in demonstrations per second, and (b) a sweep of
tiny trials (``ppo`` shrunk to ``--trial-steps`` steps) in trials per hour. Numbers come
from the machine it runs on; the figure's title says which.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

from cable_envs.io import save_figure, write_csv
from cable_envs.plotting import pyplot
from training.base.config import dump_config, load_config
from training.base.parallel import RayExecutor, cpu_count
from training.runs.imitation import _demo_env, _demo_paths, plan_demo
from training.sweeps.sweep import sweep

__all__ = ["main", "measure"]


def _demos_per_second(executor, n: int) -> float:
    cfg = load_config("ppo_bc")
    cfg.pretrain.demos, cfg.pretrain.hard_demos = n, 0
    paths = _demo_paths(cfg, _demo_env(cfg).core)
    executor.map(plan_demo, [(cfg, paths[0][1], paths[0][2])])  # compile in every worker
    t = time.perf_counter()
    executor.map(plan_demo, [(cfg, seed, traj) for _, seed, traj in paths])
    return n / (time.perf_counter() - t)


def _trials_per_hour(n: int, steps: int, cpus: int) -> float:
    cfg = load_config("ppo", total_timesteps=steps, n_envs=2)
    cfg.eval.every = cfg.checkpoint.every = steps
    cfg.eval.trajectories = ["validation:0"]
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "c.toml").write_text(dump_config(cfg))
        t = time.perf_counter()
        sweep(Path(d) / "c.toml", [], list(range(n)), Path(d) / "sw", num_cpus=cpus,
              log=lambda *a: None)
        return n / (time.perf_counter() - t) * 3600


def measure(cpus: list[int], demos: int, trials: int, trial_steps: int, log=print) -> list[list]:
    """Rows ``[cpus, demonstrations/s, trials/hour]``."""
    import ray

    rows = []
    for c in cpus:
        if ray.is_initialized():
            ray.shutdown()
        ex = RayExecutor(num_cpus=c)
        d = _demos_per_second(ex, demos)
        ray.shutdown()
        tph = _trials_per_hour(trials, trial_steps, c)
        ray.shutdown()
        rows.append([c, round(d, 3), round(tph, 1)])
        log(f"  {c} CPU(s): {d:.2f} demonstrations/s, {tph:,.0f} trials/hour")
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.sweeps.scaling", description=__doc__)
    p.add_argument("--cpus", type=int, nargs="+", default=None,
                   help="CPU counts to try (default: 1, 2, 4, ... up to the machine's)")
    p.add_argument("--demos", type=int, default=16, help="demonstrations per measurement")
    p.add_argument("--trials", type=int, default=8, help="sweep trials per measurement")
    p.add_argument("--trial-steps", type=int, default=2048, help="timesteps of each trial")
    p.add_argument("--out", default="docs", help="folder of scaling.png and scaling.csv")
    args = p.parse_args(argv)
    n = cpu_count()
    cpus = args.cpus or sorted({1, *[2 ** k for k in range(1, 8) if 2 ** k <= n], n})
    machine = f"a {n}-CPU {platform.machine()} machine"
    print(f"scaling on {machine}: CPUs {cpus}")
    rows = measure(cpus, args.demos, args.trials, args.trial_steps)
    out = Path(args.out)
    write_csv(out / "scaling.csv", ["cpus", "demos_per_s", "trials_per_hour"], rows)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, col, label in ((axes[0], 1, "DP demonstrations / s"), (axes[1], 2, "sweep trials / hour")):
        x = [r[0] for r in rows]
        y = [r[col] for r in rows]
        ax.plot(x, y, "o-", label="measured")
        ax.plot(x, [y[0] * c / x[0] for c in x], "--", color="grey", label="linear")
        ax.set_xlabel("CPUs (Ray tasks)")
        ax.set_ylabel(label)
        ax.set_xticks(x)
        ax.legend(fontsize=8)
    fig.suptitle(f"Ray scaling ({machine})", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "scaling.png")
    print("| CPUs | demonstrations / s | trials / hour |\n|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:.2f} | {r[2]:,.0f} |")
    print(f"wrote {out / 'scaling.png'} and {out / 'scaling.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
