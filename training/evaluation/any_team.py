"""``python -m training.evaluation.any_team``: one policy for any team, team by team.

Runs the benchmark's cases on each team (a built-in name, a drawn team ``random:<seed>``
or a range ``random:<a>-<b>``, or the same with ``random_arms``) with the policy, the
planners asked for and, where the team has them, its own shipped policies, then the best
plan found (``trajopt`` from all their plans); then prints one table: per team, each
method's mean TF and the policy's ratio to the cascaded optimisation, to the best
team-specific policy and to the best plan.

    python -m training.evaluation.any_team --policy training/policies/any_team_bc.zip \\
        --teams mixed mobile random:1000000-1000007 --trajectories heldout:0-7 --seeds 1

``--ray`` runs every case of every team as a Ray task, all at once (a drawn six-robot
team's cascaded optimisation takes minutes a case: the other teams need not wait for it).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cable_envs.io import atomic_write_text, write_csv
from cable_envs.model import load_scenario
from cable_envs.model.random_team import random_team_family
from training.base.parallel import Executor, make_executor, progress_log
from training.evaluation.benchmark import (
    BEST,
    PLANNER_METHODS,
    POLICY_DIR,
    _planners,
    _run_methods,
    load_policies,
    make_cases,
)
from training.evaluation.compare import expand_set

__all__ = ["any_team_report", "expand_teams"]


def expand_teams(specs: list[str]) -> list[str]:
    """Team specs with ranges spelt out: ``random:5-7`` is ``random:5 random:6 random:7``
    (``random_arms:5-7`` likewise)."""
    out = []
    for spec in specs:
        head, _, tail = spec.rpartition("-")
        family = random_team_family(spec)
        if family and head and tail.isdigit():
            lo = head.removeprefix(f"{family}:")
            if not lo.isdigit() or int(lo) > int(tail):
                raise ValueError(f"--teams: {spec!r} is not a range {family}:<a>-<b> with a <= b")
            out += [f"{family}:{k}" for k in range(int(lo), int(tail) + 1)]
        else:
            out.append(spec)
    return out


def any_team_report(policy: str | Path, teams: list[str], trajectories: list[str], seeds: int = 1,
                    methods: list[str] | None = None, out: str | Path = "results/any_team",
                    own_policies: str | Path = POLICY_DIR, log=print,
                    executor: Executor | None = None) -> str:
    """The report (see the module); returns its markdown, also written to
    ``<out>/any_team.md`` with every case in ``<out>/any_team.csv``. With an ``executor``
    (:mod:`training.base.parallel`) every team's cases run as its tasks, all teams at once;
    the numbers are the same."""
    policy = Path(policy)
    if not policy.is_file():
        raise ValueError(f"--policy: {policy} is not a policy file")
    name = policy.stem
    methods = list(methods or ["cascaded"])
    bad = [m for m in methods if m not in PLANNER_METHODS or m == BEST]
    if bad:
        raise ValueError(f"--methods: {bad} are not planners {[m for m in PLANNER_METHODS if m != BEST]}"
                         f" ({BEST} always runs last)")
    out = Path(out)
    rows, table = [], []
    t0 = time.perf_counter()
    plan = []  # per team: (team, its own policies, the methods run, its cases)
    for team in teams:
        scen = load_scenario(team)
        own = {m: p for m, p in load_policies(Path(own_policies), scen, lambda *a: None).items()
               if m != name and not _is_any_team(p)}
        plan.append((team, {name: policy, **own}, [*methods, name, *own, BEST],
                     make_cases(trajectories, seeds, scen)))
    parallel = executor is not None and executor.name != "serial"
    if parallel:  # every case of every team at once: the slow teams do not hold the others
        jobs = [(case, run, pol) for _, pol, run, cases in plan for case in cases]
        names = [f"{team} {c.trajectory} seed {c.seed}" for team, _, _, cases in plan for c in cases]
        log(f"  {len(jobs)} cases of {len(plan)} teams as {executor.name} tasks")
        done = iter(executor.map(_team_case, jobs, progress_log(log, "cases", len(jobs),
                                                                label=names.__getitem__)))
    for k, (team, pol, run, cases) in enumerate(plan, 1):
        own = [m for m in pol if m != name]
        log(f"[{k}/{len(plan)}] {team}: {name}, {' '.join(methods)}"
            + (f", its own {' '.join(own)}" if own else ""))
        score: dict[str, list[float]] = {m: [] for m in run}
        for i, case in enumerate(cases, 1):
            res = next(done) if parallel else _team_case((case, run, pol))
            for m in run:
                mt = res[m].metrics
                score[m].append(mt.mean_tf)
                rows.append([team, case.trajectory, case.seed, m, mt.mean_tf,
                             mt.closure_fraction, mt.ms_per_decision])
            if not parallel:  # the tasks report as they arrive
                log(f"  case {i}/{len(cases)} {case.trajectory} seed {case.seed}: {name} "
                    f"{score[name][-1]:.3f}, best plan {score[BEST][-1]:.3f} "
                    f"({time.perf_counter() - t0:.0f} s)")
        means = {m: float(np.mean(v)) for m, v in score.items()}
        table.append((team, means, own))
        log(f"  {name} {means[name]:.3f}, "
            + ", ".join(f"{m} {means[m]:.3f}" for m in [*methods, *own, BEST])
            + f" ({time.perf_counter() - t0:.0f} s)")
    write_csv(out / "any_team.csv", ["team", "trajectory", "seed", "method", "mean_tf",
                                     "closure_fraction", "ms_per_decision"], rows)
    lines = [f"# `{name}` on each team", "",
             f"{len(trajectories)} paths x {seeds} start(s) a team ({' '.join(trajectories)}). "
             f"Mean TF; the ratios are `{name}`'s mean TF over each reference's. Best plan: "
             f"`{BEST}` from every plan here (the DP and the ceiling are left out: on six "
             "variables they take minutes a case).", "",
             f"| team | `{name}` | cascaded | best team policy | best plan | x cascaded | "
             "x team policy | x best plan |", "|---|---|---|---|---|---|---|---|"]
    ran_cascaded = "cascaded" in methods
    for team, m, own in table:
        mine = m[name]
        best_own = max(own, key=m.get) if own else None
        casc = f"{m['cascaded']:.3f}" if ran_cascaded else "-"
        lines.append(f"| `{team}` | {mine:.3f} | {casc} | "
                     + (f"{m[best_own]:.3f} (`{best_own}`)" if best_own else "-")
                     + f" | {m[BEST]:.3f} | "
                     + (_ratio(mine, m["cascaded"]) if ran_cascaded else "-") + " | "
                     + (_ratio(mine, m[best_own]) if best_own else "-")
                     + f" | {_ratio(mine, m[BEST])} |")
    mean = {k: float(np.mean([m[k] for _, m, _ in table])) for k in (name, BEST)}
    lines += ["", f"Mean over the {len(table)} teams: `{name}` {mean[name]:.3f}, best plan "
              f"{mean[BEST]:.3f}."]
    if ran_cascaded:
        beats = sum(m[name] > m["cascaded"] for _, m, _ in table)
        lines.append(f"Above cascaded on {beats} of {len(table)} teams.")
    else:  # no claim about a method that did not run
        lines.append("Cascaded was not run (it is not among --methods).")
    if any(m[k] <= 0 for _, m, _ in table for k in m):
        lines.append("A ratio is `-` where its reference's mean TF is <= 0 (it would not read"
                     " as a fraction).")
    lines += [f"Wall time {time.perf_counter() - t0:.0f} s.", ""]
    text = "\n".join(lines)
    atomic_write_text(out / "any_team.md", text)
    log(text)
    return text


def _team_case(job: tuple) -> dict:
    """Every method of one team's case: ``job = (case, methods, policy files)``; the planners
    built afresh, so the result is a pure function of the job (a Ray task, or run here)."""
    case, run, pol = job
    return _run_methods(_planners(run, 21, pol), run, case.task, ceiling=False)


def _ratio(mine: float, ref: float) -> str:
    """``mine / ref`` to two places, or ``-`` where ``ref <= 0``: over a reference below zero
    the quotient reads backwards (a policy further below zero would score above 1)."""
    return f"{mine / ref:.2f}" if ref > 0 else "-"


def _is_any_team(path: Path) -> bool:
    from training.base.policy_file import load_bundle

    return bool(load_bundle(path).meta.get("env", {}).get("describe"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.evaluation.any_team",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", required=True, help="the policy file (trained with describe)")
    p.add_argument("--teams", nargs="+", required=True,
                   help="built-in names, random:<seed>, random:<a>-<b> "
                        "(random_arms: the same, arms drawn too)")
    p.add_argument("--trajectories", nargs="+", required=True,
                   help="trajectory specs; validation:0-7 style ranges are spelt out")
    p.add_argument("--seeds", type=int, default=1, help="starts per path (seed 0: mid-range)")
    p.add_argument("--methods", nargs="+", default=["cascaded"], help="planners beside it")
    p.add_argument("--out", default="results/any_team")
    p.add_argument("--own-policies", default=str(POLICY_DIR),
                   help="folder of the teams' own policies (compared where they exist)")
    p.add_argument("--ray", action="store_true",
                   help="every team's cases as Ray tasks, all at once (a local Ray)")
    p.add_argument("--address", default=None,
                   help="with --ray: an existing Ray cluster ('auto' or host:port)")
    args = p.parse_args(argv)
    trajs = [t for spec in args.trajectories for t in expand_set(spec)]
    any_team_report(args.policy, expand_teams(args.teams), trajs, args.seeds, args.methods,
                    args.out, args.own_policies, executor=make_executor(args.ray, args.address))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
