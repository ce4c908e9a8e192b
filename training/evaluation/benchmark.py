"""``cable-envs benchmark``: every method on held-out
trajectories, against the best plan found and the velocity-free ceiling.

Methods: the planners (static, best static, greedy, cascaded optimiser, receding horizon,
the DP on a lattice where its grid fits, and the continuous trajectory optimiser started
from every other method's plan: the best plan found) and every trained policy found in
``--policies`` (single-agent and decentralised). Cases: each trajectory of
``--trajectories`` from ``--seeds`` starts (seed 0 starts at mid-stroke, the paper's Fig. 8
case; seed ``s > 0`` at team configurations drawn uniformly from the strokes with that
seed). No policy trained on any of them: they train on random trajectories of their own
seed streams, and ``test:<k>`` trajectories come from a reserved seed range
(:data:`training.protocol.seeds.SEED_BASES`).

Writes ``benchmark.md`` (a table overall, one by path kind, one per trajectory),
``benchmark.csv`` (one row per case and method) and plots (TF and team configurations over
time per trajectory, a bar chart of the overall fractions of the best plan) into ``--out``.
A path's kind (:func:`path_kind`): ``hard`` (:func:`is_hard`), ``fast``
(the payload's peak speed at least half the robots' speed limit) or ``slow``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents import Planner, Result, Task, make_planner, make_planner_on_grid, rollout
from agents.ceiling import velocity_free_ceiling
from agents.dp import RIVALS as DP_RIVALS
from agents.task import OBJECTIVES, default_objective
from cable_envs.envs.config import EnvConfig
from cable_envs.io import atomic_write_text, save_figure, write_csv
from cable_envs.model import Scenario, load_scenario
from training.base.parallel import make_executor, progress_log
from training.base.policy_file import POLICY_DIR, PolicyFileError, load_bundle, planner_from_file
from training.protocol.eval_sets import make_eval_tasks, start_of
from training.protocol.seeds import DEFAULT_SPATIAL_TRAJECTORIES, DEFAULT_TRAJECTORIES
from training.stop import STOP

__all__ = ["BEST", "DEFAULT_SPATIAL_TRAJECTORIES", "DEFAULT_TRAJECTORIES", "HARD", "PATH_KINDS",
           "POLICY_DIR", "path_kind", "run_benchmark"]

#: fast payload relative to v_max: a myopic method loses TF or closure there
HARD = ("fast_eight", "sprint_eight", "fast_waypoints", "fast_helix", "fast_zigzag")
PLANNER_METHODS = ("static", "best_static", "greedy", "cascaded", "receding", "dp", "trajopt")
#: the method whose plan is the best found (every ratio's reference)
BEST = "trajopt"
PATH_KINDS = ("slow", "fast", "hard")
#: the benchmark's row of the velocity-free ceiling (not a method: an upper bound)
CEILING = "ceiling"
MARGIN_NOTE = ("Objective: the capacity margin (the signed distance from the required "
               "wrench to the boundary of the wrench set the cables produce within their "
               "limits, docs/loads.md) over the largest tension limit, clipped to [-1, 1]; "
               "'mean margin' and the ratios are of it, 'feasible poses' is the share of "
               "decided poses whose required wrench the cables can produce. TF columns are "
               "for reference (-1 outside closure).")
_ENV = {"trajectory_length": 60, "payload_max_speed": 0.3, "payload_max_turn_rate": 0.6}


def is_hard(spec: str) -> bool:
    """A named hard path (:data:`HARD`) or a random one of the hard kind
    (``validation_hard:<k>``)."""
    return spec in HARD or spec.startswith("validation_hard:")


def path_kind(task: Task) -> str:
    """``"hard"`` for a hard path (:func:`is_hard`), ``"fast"`` where the payload's peak
    speed (of its centre, between poses) is at least half the robots' speed limit
    ``v_max``, else ``"slow"``."""
    if is_hard(task.name):
        return "hard"
    n = 2 if task.scenario.pose_dim == 3 else 3
    speed = np.linalg.norm(np.diff(task.trajectory[:, :n], axis=0), axis=1) / task.dt
    return "fast" if speed.size and speed.max() >= 0.5 * task.v_max else "slow"


@dataclass
class Case:
    trajectory: str
    seed: int
    task: Task


def make_cases(trajectories, seeds: int, scenario: Scenario, objective: str = "tf") -> list[Case]:
    """Held-out cases: every trajectory from ``seeds`` starting configurations, each a task
    on ``objective`` (:data:`agents.task.OBJECTIVES`)."""
    problem = EnvConfig.from_kwargs({**_ENV, "scenario": scenario}).problem
    base = make_eval_tasks(list(trajectories), problem)
    cases = []
    for spec, task in zip(trajectories, base):
        for s in range(seeds):
            start = start_of(problem, task.trajectory, s)
            cases.append(Case(spec, s, Task.of(problem, task.trajectory, spec, start, objective)))
    return cases


def load_policies(folder: Path, scenario: Scenario, log=print) -> dict[str, Path]:
    """Policy files in ``folder`` trained on ``scenario`` (others are skipped, with a note),
    by file stem: two files of one run (say, before and after fine-tuning) stay apart."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"--policies: {folder} is not a folder of policy files"
                         + (" (it does not exist)" if not folder.exists() else ""))
    found = {}
    want = scenario.fingerprint()
    for path in sorted(folder.glob("*.zip")):
        meta = load_bundle(path).meta  # a corrupt file raises, naming it
        if meta.get("env", {}).get("describe"):  # a policy for any planar team (27.3)
            if scenario.pose_dim != 3:
                log(f"  skipping {path.name}: a policy for planar teams, {scenario.name!r} is "
                    "spatial")
                continue
            found[path.stem] = path
            continue
        trained_on = meta.get("env", {}).get("scenario", "paper")
        theirs = meta.get("scenario_fingerprint") or _fingerprint_of(trained_on, path)
        if theirs != want:  # by content: a scenario file is known by what it holds
            log(f"  skipping {path.name}: trained on scenario {trained_on!r}, another scenario "
                f"than {scenario.name!r}")
            continue
        found[path.stem] = path
    if not found:
        log(f"  no policy files in {folder}: the planners only")
    return found


def _fingerprint_of(scenario: str, policy: Path) -> str | None:
    """The fingerprint of the scenario a policy names (a built-in name, or a file path
    as it was given: absolute, or relative to the working folder or to the policy file)."""
    for cand in (scenario, policy.parent / str(scenario)):
        try:
            return load_scenario(cand).fingerprint()
        except ValueError:
            continue
    return None


def _planners(methods, dp_points: int, policies: dict[str, Path]) -> dict[str, Planner]:
    out: dict[str, Planner] = {}
    for m in methods:
        if m in policies:
            out[m] = planner_from_file(policies[m], m)
        elif m == BEST:  # it starts from the plans of the methods run here, nothing else
            out[m] = make_planner(BEST, points=dp_points, rivals=tuple(
                x for x in methods if x in PLANNER_METHODS and x != BEST))
        elif m == "dp":  # likewise: a planner left out of the table is not planned inside it
            out[m] = make_planner("dp", points=dp_points,
                                  rivals=tuple(x for x in DP_RIVALS if x in methods))
        else:
            out[m] = make_planner_on_grid(m, dp_points)
    return out


def ci95(values) -> float:
    """Half-width of a 95% confidence interval of the mean (Student's t; 0 for one case)."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return 0.0
    from scipy.stats import t

    return float(t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))


def _summary(rows: list[dict], methods: list[str], key_rows, objective: str = "tf") -> list[list]:
    """One row per method; on the margin objective the ratios are of the mean clipped
    margin, and the feasible share comes second."""
    table = []
    for m in methods:
        r = [x for x in key_rows(rows) if x["method"] == m]
        if not r:
            continue
        tf = np.array([x["mean_tf"] for x in r])
        extra = []
        if objective == "margin":
            mg = np.array([x["mean_margin"] for x in r])
            extra = [f"{mg.mean():.4f} ± {ci95(mg):.4f}",
                     f"{np.mean([x['feasible_fraction'] for x in r]):.1%}"]
        ratio = np.array([x["best_fraction"] for x in r], dtype=float)
        cratio = np.array([x["ceiling_fraction"] for x in r], dtype=float)
        viol = [x["velocity_violations"] for x in r]
        ms = [x["ms_per_decision"] for x in r]
        # the margin's ceiling maximised the margin: it has no TF of its own to report
        no_tf = bool(np.isnan(tf).all())
        table.append([m, *extra, "-" if no_tf else f"{tf.mean():.4f} ± {ci95(tf):.4f}",
                      f"{np.nanmean(ratio):.1%}" if np.isfinite(ratio).any() else "n/a",
                      f"{np.nanmean(cratio):.1%}" if np.isfinite(cratio).any() else "n/a",
                      # issue 27's bar is per case too: the least fraction of the best plan
                      f"{np.nanmin(ratio):.1%}" if np.isfinite(ratio).any() else "n/a",
                      "-" if no_tf else f"{np.mean([x['closure_fraction'] for x in r]):.1%}",
                      "-" if no_tf else f"{np.mean([x['closure_fraction'] == 1.0 for x in r]):.0%}",
                      "-" if m == CEILING else str(int(np.sum(viol))),
                      "-" if m == CEILING else f"{np.mean(ms):.3f}"])
    return table


def _kind_table(rows: list[dict], methods: list[str], objective: str = "tf") -> str:
    """One row per method: for each path kind in the run, the mean objective and its
    fractions of the best plan's and the ceiling's (means over cases)."""
    key = "mean_margin" if objective == "margin" else "mean_tf"
    kinds = [k for k in PATH_KINDS if any(r["kind"] == k for r in rows)]
    head = ["method"]
    for k in kinds:
        n = len({(r["trajectory"], r["seed"]) for r in rows if r["kind"] == k})
        head += [f"{k} ({n}): mean", "of best", "of ceiling"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m in methods:
        cells = [m]
        for k in kinds:
            r = [x for x in rows if x["method"] == m and x["kind"] == k]
            v = np.array([x[key] for x in r], dtype=float)
            fb = np.array([x["best_fraction"] for x in r], dtype=float)
            fc = np.array([x["ceiling_fraction"] for x in r], dtype=float)
            cells += [f"{np.nanmean(v):.3f}" if np.isfinite(v).any() else "-",
                      f"{np.nanmean(fb):.1%}" if np.isfinite(fb).any() else "n/a",
                      f"{np.nanmean(fc):.1%}" if np.isfinite(fc).any() else "n/a"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _md_table(rows: list[list], objective: str = "tf") -> str:
    head = ["method", "mean TF (± 95% CI)", "of best plan", "of ceiling", "worst case", "closure",
            "full closure", "velocity violations", "ms / decision"]
    if objective == "margin":
        head = ["method", "mean margin (± 95% CI)", "feasible poses", *head[1:]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _plots(out: Path, results: dict[str, dict[str, Result]], summary: list[list],
           ceilings: dict | None = None, modes: dict[str, str] | None = None,
           objective: str = "tf") -> list[Path]:
    """Per trajectory (seed 0): TF over time in panels of a handful of lines (planners;
    centralised policies; decentralised ones), each with the best plan and the ceiling
    for reference, and the positions of the best plan, the cascaded optimiser and the best
    policy; overall: every method's fraction of the best plan."""
    from cable_envs.plotting import pyplot

    plt = pyplot()
    paths = []
    ceilings = ceilings or {}
    for traj, by_method in results.items():
        modes = modes or {}
        groups = [("planners", [m for m in by_method if m in PLANNER_METHODS]),
                  ("centralised policies", [m for m in by_method if m not in PLANNER_METHODS
                                            and modes.get(m, "single") == "single"]),
                  ("decentralised policies", [m for m in by_method if m not in PLANNER_METHODS
                                              and modes.get(m, "single") != "single"])]
        groups = [(g, ms) for g, ms in groups if ms]
        fig, axes = plt.subplots(1, len(groups), figsize=(5.6 * len(groups), 4.6), sharey=True,
                                 squeeze=False)
        for ax, (group, ms) in zip(axes[0], groups):
            for m in dict.fromkeys([*ms, *([BEST] if BEST in by_method else [])]):
                r = by_method[m]
                ax.plot(np.arange(r.task.T) * r.task.dt, r.tf, label=m, **_style(m, list(by_method)))
            if traj in ceilings:
                c = ceilings[traj]
                ax.plot(np.arange(len(c.tf)) * next(iter(by_method.values())).task.dt, c.tf, ":",
                        color="0.3",
                        lw=1.2, label="ceiling")
            ax.set_title(group, fontsize=10)
            ax.set_xlabel("t [s]")
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=4,
                      frameon=False)
        axes[0][0].set_ylabel("tension factor (-1: no closure)")
        fig.suptitle(f"TF over time, '{traj}' (seed 0)", fontsize=11)
        fig.tight_layout()
        paths.append(save_figure(fig, out / "plots" / f"tf_{_stem(traj)}.png"))
        plt.close(fig)
        policies = [m for m in by_method if m not in PLANNER_METHODS]
        shown = [BEST, "cascaded"] + ([max(policies, key=lambda m: by_method[m].metrics.mean_tf)]
                                      if policies else [])
        shown = [m for m in shown if m in by_method]
        any_r = next(iter(by_method.values()))
        from cable_envs.envs.core import coordinate_names

        names = coordinate_names(any_r.task.scenario)  # l1_A, x_B, y_B, ...
        fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), sharey=True,
                                 squeeze=False)
        for j, (ax, n) in enumerate(zip(axes[0], names)):
            for m in shown:
                r = by_method[m]
                ax.plot(np.arange(r.task.T) * r.task.dt, r.plan.q[:, j], label=m,
                        **_style(m, list(by_method)))
            ax.set_title(n, fontsize=9)
            ax.set_xlabel("t [s]")
        axes[0][0].set_ylabel("q [m]")
        axes[0][-1].legend(fontsize=7, loc="best")
        fig.suptitle(f"the team's configuration, '{traj}' (seed 0)", fontsize=11)
        fig.tight_layout()
        paths.append(save_figure(fig, out / "plots" / f"positions_{_stem(traj)}.png"))
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(9, 4.2))
    names = [r[0] for r in summary]
    def frac(cell: str) -> float:
        try:
            return float(cell.rstrip("%")) / 100
        except ValueError:
            return np.nan

    col = 4 if objective == "margin" else 2  # the "of best plan" column
    vals = [frac(r[col]) for r in summary]
    ref = "the best plan"
    if np.all(np.isnan(vals)):  # no plan above 0 on any case: the fraction of the ceiling
        vals, ref = [frac(r[col + 1]) for r in summary], "the ceiling"
    colours = ["0.25" if n == CEILING else "0.6" if n in PLANNER_METHODS else "tab:blue" for n in names]
    ax.bar(names, vals, color=colours)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylabel(f"mean {'margin' if objective == 'margin' else 'TF'} / {ref}'s")
    ax.set_title(f"fraction of {ref}, over all cases (grey: planners, dark: ceiling, blue: "
                 "policies)", fontsize=10)
    ax.tick_params(axis="x", rotation=35)
    for label in ax.get_xticklabels():
        label.set_ha("right")
    fig.tight_layout()
    paths.append(save_figure(fig, out / "plots" / "overall_fraction_of_best.png"))
    plt.close(fig)
    return paths


def _kind_plot(out: Path, rows: list[dict], methods: list[str], objective: str = "tf") -> Path:
    """Grouped bars: each method's mean fraction of the best plan, per path kind."""
    from cable_envs.plotting import pyplot

    plt = pyplot()
    kinds = [k for k in PATH_KINDS if any(r["kind"] == k for r in rows)]
    shown = [m for m in methods if m != BEST]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(shown) * len(kinds) / 2 + 3), 4.2))
    width = 0.8 / max(len(kinds), 1)
    x = np.arange(len(shown))
    for i, k in enumerate(kinds):
        vals = []
        for m in shown:
            f = np.array([r["best_fraction"] for r in rows if r["method"] == m
                          and r["kind"] == k], dtype=float)
            vals.append(float(np.nanmean(f)) if np.isfinite(f).any() else np.nan)
        ax.bar(x + (i - (len(kinds) - 1) / 2) * width, vals, width, label=k)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylim(-1.0, 2.0)  # a best plan near 0 makes huge ratios: they leave the axis
    ax.set_xticks(x, shown, rotation=35, ha="right")
    ax.set_ylabel(f"mean {'margin' if objective == 'margin' else 'TF'} / the best plan's")
    ax.set_title("fraction of the best plan found, by path kind (above 1: the ceiling; "
                 "axis cut at -1 and 2)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = save_figure(fig, out / "plots" / "fraction_by_kind.png")
    plt.close(fig)
    return path


def _load_metrics(task: Task, q: np.ndarray) -> dict[str, float]:
    """The margin objective's figures of a plan over its decided poses: the mean clipped
    margin (what the planners maximised) and the share of wrench-feasible poses."""
    q = task.admissible(np.asarray(q, dtype=float))
    score = task.path_score(q)[1:]
    feasible = task.scenario.feasible(task.trajectory, q, task.wrench)[1:]
    return {"mean_margin": float(score.mean()), "feasible_fraction": float(feasible.mean())}


def _style(method: str, methods: list[str]) -> dict:
    """Distinct colours for up to 20 methods; policies dashed, the best plan thick black."""
    import matplotlib

    if method == BEST:
        return {"color": "k", "lw": 2.0}
    colour = matplotlib.colormaps["tab20"](methods.index(method) % 20)
    return {"color": colour, "lw": 1.2, "ls": "-" if method in PLANNER_METHODS else "--"}


def _stem(spec: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in Path(spec).stem)


def run_case(job: tuple) -> dict[str, Result]:
    """Every method on one case: ``job = (case, methods, dp_points, policy files)``. The
    planners are built afresh for the case, so the result is a pure function of the job
    (a Ray task, or run here)."""
    case, methods, dp_points, pol = job
    return _run_methods(_planners(methods, dp_points, pol), methods, case.task)


def _run_methods(planners: dict[str, Planner], methods: list[str], task: Task,
                 ceiling: bool = True) -> dict[str, Result]:
    """Every method on ``task``; the DP and then the trajectory optimiser last, each
    starting from every plan made before it (the policies' too); and the velocity-free
    ceiling (under ``"ceiling"``, unless ``ceiling=False``)."""
    later = [m for m in ("dp", BEST) if m in methods]
    res: dict = {m: rollout(planners[m], task) for m in methods if m not in later}
    for m in later:
        p = planners[m]
        if hasattr(p, "offer"):
            p.offer(task, {k: r.plan.q for k, r in res.items()})
        res[m] = rollout(p, task)
    out = {m: res[m] for m in methods}
    if ceiling:
        # every method's configurations are candidates too: the bound holds pose by pose
        out["ceiling"] = velocity_free_ceiling(task, starts=[r.plan.q for r in res.values()])
    return out


def run_benchmark(out: str | Path = "results", trajectories=None, seeds: int = 3,
                  methods: list[str] | None = None, policies: str | Path | dict = POLICY_DIR,
                  scenario: str | Scenario = "paper", dp_points: int = 31, log=print,
                  executor=None, objective: str | None = None) -> Path:
    """Run the benchmark; returns the path of ``benchmark.md``. With an ``executor``
    (:mod:`training.base.parallel`) the cases run as its tasks; the numbers are the same.

    ``objective`` is what the planners maximise and the ratios compare: ``"tf"``, or
    ``"margin"`` (the capacity margin over the largest tension limit, clipped to [-1, 1]:
    a loaded scenario's default), which adds the mean margin and the share of
    wrench-feasible poses to every table. ``trajectories`` None: the defaults of the
    scenario's kind (:data:`DEFAULT_TRAJECTORIES`, :data:`DEFAULT_SPATIAL_TRAJECTORIES`)."""
    t_start = time.perf_counter()
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if trajectories is None:
        trajectories = DEFAULT_SPATIAL_TRAJECTORIES if scen.pose_dim == 6 else DEFAULT_TRAJECTORIES
    objective = objective or default_objective(scen)
    if objective not in OBJECTIVES:
        raise ValueError(f"benchmark: objective must be one of {OBJECTIVES}, got {objective!r}")
    out = Path(out)
    pol = policies if isinstance(policies, dict) else load_policies(Path(policies), scen, log)
    methods = list(methods or [*PLANNER_METHODS, *pol])
    unknown = [m for m in methods if m not in PLANNER_METHODS and m not in pol]
    if unknown:
        raise ValueError(f"benchmark: unknown method(s) {unknown}; planners: "
                         f"{list(PLANNER_METHODS)}, policies found: {list(pol)}")
    cases = make_cases(trajectories, seeds, scen, objective)
    from agents.dp import dp_refusal

    why = dp_refusal(cases[0].task, dp_points) if cases else None
    if why is not None:  # every method is still reported against the ceiling
        log(f"  no DP on {scen.name!r}: {why}")
        methods = [m for m in methods if m != "dp"]
    elif "dp" not in methods:
        methods.append("dp")  # the optimiser starts from its plan
    if BEST not in methods:
        methods.append(BEST)  # every ratio needs it
    planners = _planners(methods, dp_points, pol)
    rows: list[dict] = []
    seed0: dict[str, dict[str, Result]] = {}
    ceilings: dict = {}
    parallel = executor is not None and executor.name != "serial"
    if parallel:
        log(f"  {len(cases)} cases as {executor.name} tasks")
        every = executor.map(run_case, [(c, methods, dp_points, pol) for c in cases],
                             progress_log(log, "cases", len(cases), steps=len(cases),
                                          label=lambda i: f"{cases[i].trajectory} seed "
                                                          f"{cases[i].seed}"))
    for k, case in enumerate(cases, 1):
        t0 = time.perf_counter()
        if parallel:
            res = every[k - 1]
        else:
            res = _run_methods(planners, methods, case.task)
        ceil = res.pop("ceiling")
        kind = path_kind(case.task)
        margin = {m: _load_metrics(case.task, res[m].plan.q) for m in methods} \
            if objective == "margin" else {}
        # each method's figure on the objective (what the ratios compare)
        score = {m: margin[m]["mean_margin"] if margin else res[m].metrics.mean_tf for m in methods}
        best_tf = score[BEST]
        if not ceil.converged:
            log(f"  note: the ceiling's search on {case.trajectory} seed {case.seed} moved by more "
                f"than its tolerance at the last level: {ceil.level_means}")
        for m in methods:
            d = res[m].metrics.as_dict()
            rows.append({"trajectory": case.trajectory, "seed": case.seed, "method": m,
                         "hard": is_hard(case.trajectory), **d, **margin.get(m, {}),
                         "kind": kind,
                         "best_fraction": score[m] / best_tf if best_tf > 0 else float("nan"),
                         "ceiling_fraction": score[m] / ceil.mean_tf if ceil.mean_tf > 0
                         else float("nan")})
        row = {**{k: float("nan") for k in rows[-1]}, "trajectory": case.trajectory,
               "seed": case.seed, "method": CEILING, "hard": is_hard(case.trajectory),
               "velocity_violations": float("nan"), "ms_per_decision": float("nan"),
               "kind": kind,
               "best_fraction": ceil.mean_tf / best_tf if best_tf > 0 else float("nan"),
               "ceiling_fraction": 1.0}
        if margin:  # the ceiling of the margin: its TF is not what it maximised
            row.update(mean_margin=ceil.mean_tf,
                       feasible_fraction=float((ceil.tf[1:] >= 0).mean()))
        else:
            row.update(mean_tf=ceil.mean_tf, min_tf=float(ceil.tf[1:].min()),
                       final_tf=float(ceil.tf[-1]),
                       closure_fraction=float((ceil.tf[1:] > 0).mean()))
        rows.append(row)
        if case.seed == 0:
            seed0[case.trajectory] = {m: res[m] for m in methods}
            ceilings[case.trajectory] = ceil
        other = max((m for m in methods if m not in ("dp", BEST)), key=score.get)
        log(f"[{k}/{len(cases)}] {case.trajectory} seed {case.seed} ({kind}): best plan "
            f"{best_tf:.3f}, best other {other} {score[other]:.3f}, ceiling {ceil.mean_tf:.3f} "
            f"({time.perf_counter() - t0:.1f} s)")
    cols = list(rows[0])
    write_csv(out / "benchmark.csv", cols, [[r[c] for c in cols] for r in rows])
    methods = [*methods, CEILING]
    overall = _summary(rows, methods, lambda rs: rs, objective)
    hard = _summary(rows, methods, lambda rs: [r for r in rs if r["hard"]], objective)
    hard_specs = [t for t in trajectories if is_hard(t)]
    parts = ["# cable-envs benchmark", "",
             f"Scenario `{scen.name}`; {len(trajectories)} trajectories x {seeds} starts "
             f"(seed 0: mid-stroke). DP: the lattice DP on a grid of (at least) {dp_points} "
             "points on the longest stroke or region side, one spacing on every axis, "
             "refined, then the best of its plan and every other planner's, polished "
             "on the box of moves (where the grid fits); trajopt: projected gradient ascent "
             "on the whole plan in every robot's reachable set (a mobile base's speed disc), "
             "from the best plans of every other method run: the best plan found, not a proven "
             "optimum; ceiling: the best TF at each pose with no speed limit, an upper bound "
             "on every method. Mean TF counts "
             "-1 for every step outside wrench closure, ± a 95% confidence interval over cases; "
             "'of best plan' / 'of ceiling': the mean over cases of mean TF / theirs (cases "
             "where theirs > 0); 'worst case': the least case's mean TF / the best plan's; "
             "'full closure': the share of cases with closure at every step. "
             "ms / decision: wall time of one decision on one core (plan-ahead methods: "
             "their planning time spread over the steps; policies: the forward pass of "
             "their compiled actor, every robot together). Per-trajectory tables: std over "
             "the starts.", "",
             *([MARGIN_NOTE, ""] if objective == "margin" else []),
             "## Overall", "", _md_table(overall, objective), "",
             "## By path kind", "",
             "hard: the named hard paths and validation_hard:<k>; fast: the payload's peak "
             "speed at least half the robots' v_max; slow: the rest. Each kind: mean " +
             ("margin" if objective == "margin" else "TF") + ", its fraction of the best "
             "plan's and of the ceiling's.", "",
             _kind_table(rows, methods, objective), "",
             "## Hard trajectories" + (f" ({', '.join(hard_specs)})" if hard_specs else ""), "",
             _md_table(hard, objective) if hard else "(none in this run)", ""]
    for traj in dict.fromkeys(c.trajectory for c in cases):
        tab = _summary(rows, methods, lambda rs, tr=traj: [r for r in rs if r["trajectory"] == tr],
                       objective)
        parts += [f"## `{traj}`" + (" (hard)" if is_hard(traj) else ""), "",
                  _md_table(tab, objective), ""]
    parts += [f"Wall time of the whole benchmark: {time.perf_counter() - t_start:.0f} s.", ""]
    md = atomic_write_text(out / "benchmark.md", "\n".join(parts))
    modes = {m: load_bundle(p).meta.get("mode", "single") for m, p in pol.items() if m in methods}
    plots = _plots(out, seed0, overall, ceilings, modes, objective)
    plots.append(_kind_plot(out, rows, methods, objective))
    log(_md_table(overall, objective))
    log(f"wrote {md}, {out / 'benchmark.csv'} and {len(plots)} plots in {out / 'plots'} "
        f"({time.perf_counter() - t_start:.0f} s)")
    return md


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("benchmark", help="planners and trained policies vs the best plan found")
    p.add_argument("--out", default="results", help="output folder")
    p.add_argument("--trajectories", nargs="+", default=None,
                   help="named trajectories, test:<k> random ones, or .npy/.csv files (default: "
                        f"{' '.join(DEFAULT_TRAJECTORIES)}; on a spatial scenario "
                        f"{' '.join(DEFAULT_SPATIAL_TRAJECTORIES)})")
    p.add_argument("--seeds", type=int, default=3, help="starts per trajectory (seed 0: mid-stroke)")
    p.add_argument("--methods", nargs="+", default=None, help="default: every planner and policy")
    p.add_argument("--policies", default=str(POLICY_DIR), help="folder of policy .zip files")
    p.add_argument("--ray", action="store_true", help="the cases as Ray tasks (a local Ray)")
    p.add_argument("--address", default=None,
                   help="with --ray: an existing Ray cluster ('auto' or host:port)")
    p.add_argument("--scenario", default="paper", help="built-in name or scenario TOML path")
    p.add_argument("--dp-points", type=int, default=31, help="DP / greedy grid points per stroke")
    p.add_argument("--objective", choices=OBJECTIVES, default=None,
                   help="what the planners maximise and the ratios compare (default: 'margin' "
                        "for a loaded scenario, else 'tf')")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    if args.seeds < 1:
        raise ValueError("--seeds must be >= 1")
    policies: str | dict = args.policies  # a folder, or {name: file} (cable-envs benchmark --retrain)
    import signal

    # SIGINT too: a shell's background job inherits SIGINT ignored, and Python then keeps it
    # ignored; as the train command does, the benchmark listens to both
    previous = {sig: signal.signal(sig, STOP.handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:

        run_benchmark(args.out, args.trajectories, args.seeds, args.methods, policies,
                      args.scenario, args.dp_points, executor=make_executor(args.ray, args.address),
                      objective=args.objective)
    except PolicyFileError as exc:
        raise ValueError(str(exc)) from None
    except KeyboardInterrupt:
        # every result is written atomically at the end: an earlier run's files stay whole
        print(f"\ncable-envs benchmark: interrupted; nothing in {args.out} was changed "
              "(results are written at the end, atomically)", file=sys.stderr)
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0

