"""``cable-envs compare``: planners and policy files side
by side on evaluation sets, one row per method and one column per set.

For choosing between recipes without looking at the benchmark: the sets are validation
specs (``validation:4-19`` is ``validation:4`` ... ``validation:19``) whose seeds training
never draws, and which a run's own ``[eval]`` need not contain either::

    cable-envs compare training/policies/ppo_bc.zip results/runs/x/policy.zip cascaded \\
        --sets validation:4-19 validation_hard:4-19 validation_fast:4-19

``expert`` is the planner the ``--config``'s ``[pretrain]`` clones: beside the policy and
the best plan (``trajopt``) it says whether a policy is held back by fitting its expert or
by the expert itself::

    cable-envs compare expert training/policies/arms_ppo_bc.zip trajopt --config arms_ppo_bc
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from agents import PLANNERS, Planner, Task, make_planner_on_grid, rollout
from cable_envs.envs.config import EnvConfig
from training.base.config import expert_planner, load_config
from training.base.parallel import Executor, make_executor, progress_log
from training.base.policy_file import PolicyFileError, planner_from_file
from training.protocol.eval_sets import make_eval_tasks, parse_eval_trajectory, summarise, with_starts

__all__ = ["add_parser", "compare", "expand_set", "format_table", "fraction_table",
           "paired_difference"]


def expand_set(spec: str) -> list[str]:
    """``"validation:4-7"`` -> ``["validation:4", ..., "validation:7"]``; any other
    evaluation spec -> ``[spec]``."""
    kind, sep, rng = spec.partition(":")
    if sep and "-" in rng:
        lo, _, hi = rng.partition("-")
        if not (lo.isdigit() and hi.isdigit()) or int(hi) < int(lo):
            raise ValueError(f"compare: set {spec!r}: use '{kind}:<first>-<last>' with "
                             "0 <= first <= last")
        specs = [f"{kind}:{k}" for k in range(int(lo), int(hi) + 1)]
    else:
        specs = [spec]
    for s in specs:
        parse_eval_trajectory(s)  # names an unknown kind or trajectory
    return specs


#: the method name of a training config's ``[pretrain]`` expert (:func:`expert_planner`)
EXPERT = "expert"


def _method(name: str, dp_points: int, pretrain=None) -> Planner:
    if name.endswith(".zip"):

        return planner_from_file(name, Path(name).stem)
    if name == EXPERT:
        if pretrain is None:
            raise ValueError("compare: 'expert' is a training config's [pretrain] expert: "
                             "pass its [pretrain] (pretrain=; --config on the command line)")
        return expert_planner(pretrain)
    if name not in PLANNERS:
        raise ValueError(f"compare: {name!r} is neither a policy file (.zip), a planner "
                         f"{sorted(PLANNERS)} nor {EXPERT!r} (the config's [pretrain] expert)")
    return make_planner_on_grid(name, dp_points)


# run after the others on each case, each offered every plan made before it (the DP's
# too, to the optimiser): what the benchmark does, so that ``trajopt`` here is its best
# plan and no rival it starts from is planned twice
LATER = ("dp", "trajopt")


def _rollout_case(job: tuple):
    """One method on one case, its planner built afresh (a pure function of the job: a Ray
    task gives what this process would): ``(name, dp_points, pretrain, task)``, or with a
    fifth item, the plans offered to it first (a DP's or the optimiser's)."""
    name, dp_points, pretrain, task, *offered = job
    return _rollout(_method(name, dp_points, pretrain), task, *offered)


def _rollout(planner: Planner, task: Task, offered: dict | None = None):
    if offered and hasattr(planner, "offer"):
        planner.offer(task, offered)
    return rollout(planner, task)


def compare(methods: list[str], sets: list[str], env: dict, dp_points: int = 31,
            log=print, starts: int = 1, executor: Executor | None = None,
            pretrain=None) -> dict[str, dict[str, dict[str, float]]]:
    """``{method: {set: evaluate() metrics}}``: each method over each set's trajectories
    with the limits of environment options ``env`` (e.g. a training config's ``[env]``),
    each path from ``starts`` starts: the problem's own, then the benchmark's random ones
    of seeds 1, 2, ... (:func:`training.protocol.eval_sets.start_of`). ``dp_points``: the
    grid of the DP, greedy and the optimiser's rivals, the benchmark's by default.

    As in the benchmark, the DP and then ``trajopt`` run last on each case, offered every
    plan made before them (the policies' too): the optimiser starts from the best of its
    own rivals' plans and theirs, a rival compared here is not planned again, and its plan
    is at least as good as every method's. With an ``executor``
    (:mod:`training.base.parallel`) every (method, case) is one of its tasks, the DP's and
    the optimiser's after the others'; the numbers are the same.

    ``pretrain``: a training config's ``[pretrain]``, whose expert is the method
    ``"expert"`` (planned afresh on each case, offered nothing: the plans a run clones).
    """
    problem = EnvConfig.from_kwargs(dict(env)).problem  # resolved once, every set a case of it
    tasks = {s: with_starts(make_eval_tasks(expand_set(s), problem), problem, starts)
             for s in sets}
    planners = {m: _method(m, dp_points, pretrain) for m in methods}  # bad names fail first
    executor = executor or make_executor()
    cases = [t for ts in tasks.values() for t in ts]
    first = [m for m in methods if m not in LATER]
    later = [m for m in LATER if m in methods]
    done: dict[tuple[str, int], object] = {}
    total = len(methods) * len(cases)
    if executor.name != "serial":
        log(f"  {total} rollouts as {executor.name} tasks")
    step = progress_log(log, "rollouts", total)
    for group in [first, *([m] for m in later)]:  # a later method after what it is offered
        jobs = [(m, i) for m in group for i in range(len(cases))]
        if not jobs:
            continue
        offered = [{m: done[m, i].plan.q for m in methods if (m, i) in done}
                   for i in range(len(cases))]
        if executor.name == "serial":  # the planners built once (a policy file loads once)
            got = [_rollout(planners[m], cases[i], offered[i] if m in LATER else None)
                   for m, i in jobs]
        else:
            base = len(done)  # the progress counts over every group
            got = executor.map(
                _rollout_case,
                [(m, dp_points, pretrain, cases[i], *([offered[i]] if m in LATER else []))
                 for m, i in jobs],
                lambda i, finished, base=base: step(i, base + finished))
        done.update(zip(jobs, got))
    out: dict[str, dict[str, dict[str, float]]] = {}
    for m in methods:
        out[m] = {}
        k = 0
        for s, ts in tasks.items():
            r = out[m][s] = summarise([done[m, k + j] for j in range(len(ts))], ts, per_task=True)
            k += len(ts)
            what = "mean margin" if "feasible_fraction" in r else "mean TF"
            cases_ = f"{len(ts)} paths" if starts == 1 else f"{len(ts) // starts} paths x {starts} starts"
            log(f"  {m} on {s} ({cases_}): {what} {r['score']:.4f}")
    return out


def format_table(results: dict[str, dict[str, dict[str, float]]], unit: str = "path") -> str:
    """A markdown table of what the runs pick their policies by, per set, then the mean
    over sets: the mean TF (closure fraction), or on a loaded scenario the mean clipped
    capacity margin (feasible poses), the mean TF beside the mean over sets. ``unit``
    names what the paired table pairs: a path, or with several starts a case."""
    sets = list(next(iter(results.values())))
    loaded = "feasible_fraction" in next(iter(results.values()))[sets[0]]
    share = "feasible_fraction" if loaded else "closure_fraction"
    lines = [("mean clipped capacity margin (feasible poses)" if loaded
              else "mean TF (closure fraction)") + " per set:", "",
             "| method | " + " | ".join(sets) + " | mean over sets |",
             "|---|" + "---|" * (len(sets) + 1)]
    for m, row in results.items():
        cells = [f"{row[s]['score']:.4f} ({100 * row[s][share]:.1f}%)" for s in sets]
        mean = sum(row[s]["score"] for s in sets) / len(sets)
        tf = (f" (TF {sum(row[s]['mean_tf'] for s in sets) / len(sets):.4f})" if loaded else "")
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {mean:.4f}{tf} |")
    if len(results) > 1 and all("scores" in results[m][s] for m in results for s in sets):
        lines += ["", *_paired_table(results, sets, unit)]
    return "\n".join(lines)


def paired_difference(base: dict[str, list[float]], other: dict[str, list[float]]
                      ) -> tuple[float, float, int, int]:
    """``other``'s mean over sets minus ``base``'s, paired path by path: ``(difference,
    half-width of its 95% confidence interval, paths where other is higher, paths)``.

    Each argument maps a set to its paths' scores, in one order. The mean over sets weighs
    each set's mean equally, so the difference is ``mean_s mean_i d_si`` and its variance
    ``sum_s var_s(d) / n_s / S^2`` (the sets' paths are independent draws); the interval is
    Student's t with ``N - S`` degrees of freedom (``N`` paths in ``S`` sets), the paired
    t-test's own on one set, and 0 where every set has one path."""
    from scipy.stats import t as student

    sets = list(base)
    d = [np.asarray(other[s], dtype=float) - np.asarray(base[s], dtype=float) for s in sets]
    diff = float(np.mean([x.mean() for x in d]))
    n = sum(len(x) for x in d)
    dof = n - len(sets)
    var = sum(x.var(ddof=1) / len(x) for x in d if len(x) > 1) / len(sets) ** 2
    half = float(student.ppf(0.975, dof) * np.sqrt(var)) if dof > 0 else 0.0
    return diff, half, int(sum((x > 0).sum() for x in d)), n


def _paired_table(results: dict, sets: list[str], unit: str = "path") -> list[str]:
    """Every method against the first, paired on each path (what tells two recipes apart
    where their means are close: a difference inside its interval is not one)."""
    names = list(results)
    base = {s: results[names[0]][s]["scores"] for s in sets}
    lines = [f"against {names[0]}, paired on each {unit} (the mean over sets; ± a 95% "
             "confidence interval):", "",
             "| method | difference | higher on |", "|---|---|---|"]
    for m in names[1:]:
        diff, half, up, n = paired_difference(base, {s: results[m][s]["scores"] for s in sets})
        lines.append(f"| {m} | {diff:+.4f} ± {half:.4f} | {up} of {n} {unit}s |")
    return lines


def fraction_table(results: dict[str, dict[str, dict[str, float]]], reference: str,
                   bar: float = 0.9) -> str:
    """Each method's score over ``reference``'s, case by case over every set (cases where
    the reference scores > 0): the mean, the worst case and the cases under ``bar``, as
    issue 27's bars are read off the benchmark (95% of the best plan on the mean, 90% on
    every case)."""
    if reference not in results:
        raise ValueError(f"compare: reference {reference!r} is not one of the methods "
                         f"{list(results)}")
    sets = list(results[reference])
    ref = np.concatenate([results[reference][s]["scores"] for s in sets])
    keep = ref > 0
    lines = [f"of {reference}, case by case ({int(keep.sum())} cases where it scores > 0):", "",
             f"| method | mean | worst case | cases under {100 * bar:.0f}% |", "|---|---|---|---|"]
    for m, row in results.items():
        f = np.concatenate([row[s]["scores"] for s in sets])[keep] / ref[keep]
        lines.append(f"| {m} | {100 * f.mean():.1f}% | {100 * f.min():.1f}% | "
                     f"{int((f < bar).sum())} |")
    return "\n".join(lines)


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("compare", help="planners and policy files side by side on validation sets")
    p.add_argument("methods", nargs="+",
                   help="policy .zip files, planner names, and 'expert': the planner the "
                        "--config's [pretrain] clones")
    p.add_argument("--sets", nargs="+", default=["validation:4-19", "validation_hard:4-19"],
                   help="evaluation specs, with ranges: validation:4-19")
    p.add_argument("--config", default="ppo_bc",
                   help="training config whose [env] sets dt, v_max, length and pace (and "
                        "whose [pretrain] is the method 'expert')")
    p.add_argument("--dp-points", type=int, default=31,
                   help="DP / greedy / the optimiser's rivals' grid points per stroke (the "
                        "benchmark's)")
    p.add_argument("--reference", default=None,
                   help="one of the methods (e.g. trajopt, the best plan): every method's "
                        "fraction of it, mean and worst case")
    p.add_argument("--starts", type=int, default=1,
                   help="starts per path: the default one, then the benchmark's random starts "
                        "of seeds 1, 2, ... (2: as the benchmark's --seeds 2)")
    p.add_argument("--ray", action="store_true",
                   help="each method's rollout of each case as a Ray task (a local Ray)")
    p.add_argument("--address", default=None,
                   help="with --ray: an existing Ray cluster ('auto' or host:port)")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    if args.reference is not None and args.reference not in args.methods:
        raise ValueError(f"compare: --reference {args.reference!r} must be one of the methods "
                         f"{args.methods}")
    cfg = load_config(args.config)
    try:
        results = compare(args.methods, args.sets, dict(cfg.env), args.dp_points,
                          log=lambda msg: print(msg, file=sys.stderr, flush=True),
                          starts=args.starts,
                          executor=make_executor(args.ray, args.address),
                          pretrain=cfg.pretrain)
    except PolicyFileError as exc:
        raise ValueError(str(exc)) from None
    print(format_table(results, "path" if args.starts == 1 else "case"))
    if args.reference is not None:
        print("\n" + fraction_table(results, args.reference))
    return 0
