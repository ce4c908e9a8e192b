"""``cable-envs plan``: run planners along a trajectory and print their metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cable_envs.io import atomic_write_text, write_csv
from cable_envs.problem import DEFAULTS

from . import PLANNERS, make_planner, make_task, rollout
from .metrics import Metrics
from .task import OBJECTIVES

__all__ = ["add_parser", "format_table", "run"]

_COLUMNS = [("mean_tf", "mean TF", "{:.4f}"), ("min_tf", "min TF", "{:.3f}"),
            ("final_tf", "final TF", "{:.3f}"), ("closure_fraction", "closure", "{:.1%}"),
            ("steps_to_closure", "to closure", "{}"), ("total_motion", "motion m", "{:.2f}"),
            ("peak_speed", "peak m/s", "{:.3f}"), ("velocity_violations", "violations", "{}"),
            ("ms_per_decision", "ms/decision", "{:.3f}")]


def format_table(rows: list[tuple[str, Metrics]]) -> str:
    """A Markdown table of metrics, one row per method."""
    head = "| method | " + " | ".join(c[1] for c in _COLUMNS) + " |"
    sep = "|---" * (len(_COLUMNS) + 1) + "|"
    lines = [head, sep]
    for name, m in rows:
        d = m.as_dict()
        cells = ["never" if d[k] is None else fmt.format(d[k]) for k, _, fmt in _COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("plan", help="run planners along a trajectory, print their metrics")
    p.add_argument("--method", nargs="+", default=["static", "greedy", "cascaded", "receding", "dp"],
                   choices=list(PLANNERS), help="planners to run")
    p.add_argument("--trajectory", default="paper",
                   help="named trajectory or a .npy/.csv file of poses (x, y, phi)")
    p.add_argument("--scenario", default="paper", help="built-in name or scenario TOML path")
    p.add_argument("--T", type=int, default=None, help="poses (named trajectories only)")
    p.add_argument("--dt", type=float, default=DEFAULTS["dt"], help="time step, s")
    p.add_argument("--v-max", type=float, default=DEFAULTS["v_max"], help="maximum robot (winch) speed, m/s")
    p.add_argument("--dp-points", type=int, default=41, help="DP and greedy grid points")
    p.add_argument("--horizon", type=int, default=5, help="receding-horizon steps")
    p.add_argument("--objective", default="tf", choices=list(OBJECTIVES),
                   help="what the planners maximise: TF, or the capacity margin (a loaded "
                        "scenario: feasibility first, then margin)")
    p.add_argument("--out", default=None, help="folder for metrics.json and positions.csv")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    task = make_task(args.trajectory, args.scenario, args.T, args.dt, args.v_max,
                     objective=args.objective)
    options = {"dp": {"points": args.dp_points}, "greedy": {"points": args.dp_points},
               "receding": {"horizon": args.horizon}}
    rows, results = [], []
    for k, name in enumerate(args.method, 1):
        print(f"[{k}/{len(args.method)}] {name} on '{task.name}' ({task.T} poses) ...", flush=True)
        res = rollout(make_planner(name, **options.get(name, {})), task)
        rows.append((name, res.metrics))
        results.append(res)
    print(format_table(rows))
    if task.objective == "margin":  # what the load asks: feasible poses and the margin
        s = task.scenario
        for r in results:
            q = task.admissible(r.plan.q)
            feas = s.feasible(task.trajectory, q, task.wrench)[1:].mean()
            margin = s.capacity_margin(task.trajectory, q, task.wrench)[1:]
            print(f"  {r.method}: feasible {feas:.0%} of the poses, mean margin "
                  f"{np.mean(np.maximum(margin, -task.force_scale)):.2f} N")
    if args.out:
        out = Path(args.out)
        atomic_write_text(out / "metrics.json", json.dumps(
            {"trajectory": task.name, "scenario": task.scenario.name,
             "methods": {n: m.as_dict() for n, m in rows}}, indent=2))
        coords = [f"{v}_{r.name}" for r in task.scenario.robots for v in r.variables]
        write_csv(out / "positions.csv", ["method", "step", *coords, "tf"],
                  [(r.method, t, *map(float, r.plan.q[t]), float(r.tf[t]))
                   for r in results for t in range(task.T)])
        print(f"wrote {out / 'metrics.json'} and {out / 'positions.csv'}")
    return 0
