"""The speed benchmark: ``cable-envs speed`` (or ``python -m cable_cli.speed``) prints a table.

It times every layer (the model's TF kernels, the envs, the planners, the shipped policies'
decisions), so it lives on the top layer. The quality benchmark is ``cable-envs benchmark``.

Each figure is the best of several repeats (the machines are shared and noisy), and
where a reference is named it is timed in the same process and printed as a ratio.
Nothing here is asserted: this is a measurement, not a test.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from cable_cli.speed_marl import bench_marl
from cable_cli.speed_spatial import bench_spatial
from cable_cli.timing import best_of
from cable_envs.model import load_scenario, tension_factor
from cable_envs.model.reference import (
    numpy_pulling_maps,
    numpy_tf_closed_form,
    numpy_wrench_analysis4,
    random_configurations,
    ring_scenario,
)

if TYPE_CHECKING:
    from agents import Task
    from training.base.policy_file import PolicyBundle

__all__ = ["SECTIONS", "main"]


_best = best_of


def _bench_loads(n: int) -> list[tuple[str, str, str]]:
    """Feasibility, capacity margin and the tension distribution of a loaded four-cable
    team (``paper_vertical``), batched and compiled, against the same computation in plain
    numpy (:func:`cable_envs.model.reference.numpy_wrench_analysis4`) in the same run."""
    scen = load_scenario("paper_vertical")
    poses, base = random_configurations(scen, n, seed=2)
    poses[:, 2] *= 0.2  # a payload that hangs roughly level, so both answers occur
    rng = np.random.default_rng(3)
    w = np.column_stack([rng.normal(0, 8, n), 29.4 + rng.normal(0, 8, n), rng.normal(0, 0.5, n)])
    scen._wrench_batch(poses[:8], base[:8], w[:8], True)  # compile
    t_fast = _best(lambda: scen._wrench_batch(poses, base, w, True), 3)
    feas, margin, _ = scen._wrench_batch(poses, base, w, True)
    n_ref = min(n, 100_000)
    fmin, fmax = scen.tension_limits

    def reference():
        return numpy_wrench_analysis4(scen.pulling_map(poses[:n_ref], base[:n_ref]), w[:n_ref],
                                      fmin, fmax, scen.inverse_length_scale)

    t_ref = _best(reference, 3) * n / n_ref
    agree = float(np.mean(reference()[0] == feas[:n_ref]))
    return [(f"configs -> feasible, margin, tensions (paper_vertical, {n:.0e})",
             f"{n / t_fast / 1e6:.1f} M/s",
             f"{t_ref / t_fast:.0f}x plain numpy ({n / t_ref / 1e6:.2f} M/s); {feas.mean():.0%} "
             f"feasible, numpy agrees on {agree:.2%}")]


def bench_model(n: int) -> list[tuple[str, str, str]]:
    rows = []
    scen = load_scenario("paper")
    poses, base = random_configurations(scen, n)
    scen.tension_factor(poses[:8], base[:8])  # compile
    t_fast = _best(lambda: scen.tension_factor(poses, base))
    n_ref = min(n, 200_000)

    def reference():
        winches = scen.rail_frames[0] + base[:n_ref, :, None] * scen.rail_frames[1]
        return numpy_tf_closed_form(numpy_pulling_maps(poses[:n_ref], winches, scen.attachments))

    t_ref = _best(reference, 3) * n / n_ref
    rows.append((f"configs -> TF, paper scenario, {n:.0e} configs", f"{n / t_fast / 1e6:.1f} M/s",
                 f"{t_ref / t_fast:.0f}x plain numpy ({n / t_ref / 1e6:.2f} M/s)"))
    pose, b = poses[0], base[0]
    scen.evaluate(pose, b)
    k = 2000
    t1 = _best(lambda: [scen.tension_factor(poses[i:i + 1], base[i:i + 1]) for i in range(k)])
    rows.append(("one config -> TF (Scenario.tension_factor)", f"{t1 / k * 1e6:.2f} us", ""))
    t3 = _best(lambda: [scen.tf_and_closure(poses[i], base[i]) for i in range(k)])
    rows.append(("one config -> TF and closure (Scenario.tf_and_closure)",
                 f"{t3 / k * 1e6:.2f} us", ""))
    t2 = _best(lambda: [scen.evaluate(poses[i], base[i]) for i in range(k // 4)])
    rows.append(("one config -> TF, closure, tensions, geometry (evaluate)",
                 f"{t2 / (k // 4) * 1e6:.2f} us", ""))
    rows += _bench_loads(n)
    ring = ring_scenario(6)
    rp, rb = random_configurations(ring, 20_000, seed=1)
    P = ring.pulling_map(rp, rb)
    tension_factor(P[:4])
    t_lp = _best(lambda: tension_factor(P), 3)
    k_h = 500
    tension_factor(P[:2], method="highs")
    t_h = _best(lambda: tension_factor(P[:k_h], method="highs"), 3)
    closed = np.mean(tension_factor(P) > 0)
    rows.append(("exact max-min LP, 6 gantries (compiled simplex)",
                 f"{len(P) / t_lp:,.0f} solves/s",
                 f"{(t_h / k_h) / (t_lp / len(P)):.0f}x HiGHS reused model ({k_h / t_h:,.0f}/s);"
                 f" {closed:.0%} closed"))
    return rows


def print_table(rows: list[tuple[str, str, str]], title: str) -> None:
    w0 = max(len(r[0]) for r in rows + [("what", "", "")])
    w1 = max(len(r[1]) for r in rows + [("", "speed", "")])
    print(f"\n{title}")
    print(f"| {'what':<{w0}} | {'speed':>{w1}} | reference |")
    print(f"|{'-' * (w0 + 2)}|{'-' * (w1 + 2)}|-----------|")
    for a, b, c in rows:
        print(f"| {a:<{w0}} | {b:>{w1}} | {c} |")


def _steps_per_second(step, reset, n: int) -> float:
    reset()

    def run():
        for _ in range(n):
            if step():
                reset()

    return n / _best(run, 3)


def bench_envs(n: int) -> list[tuple[str, str, str]]:
    import gymnasium as gym

    from cable_envs.envs import GantryTransportEnv, GantryTransportVectorEnv
    from cable_envs.multi import gantry_v0

    steps = 20_000 if n >= 1_000_000 else 5_000
    rows = []
    cart = gym.make("CartPole-v1").unwrapped
    cart_rate = _steps_per_second(lambda: cart.step(0)[2], lambda: cart.reset(seed=0), steps)
    env = GantryTransportEnv()
    a = np.zeros(4, np.float32)
    rate = _steps_per_second(lambda: env.step(a)[2], lambda: env.reset(seed=0), steps)
    rows.append(("GantryTransport-v0 step (no wrappers)", f"{rate:,.0f} steps/s",
                 f"{rate / cart_rate:.2f}x CartPole-v1 raw step ({cart_rate:,.0f}/s)"))
    vec = GantryTransportVectorEnv(1024)
    vec.reset(seed=0)
    va = np.zeros((1024, 4), np.float32)
    k = 300 if n >= 1_000_000 else 100
    t = _best(lambda: [vec.step(va) for _ in range(k)], 3)
    rows.append(("batched VectorEnv, 1024 envs (incl. autoresets)",
                 f"{1024 * k / t / 1e6:.2f} M steps/s", ""))
    par = gantry_v0.parallel_env(obs_mode="local")
    acts = {ag: np.zeros(1, np.float32) for ag in par.possible_agents}
    prate = _steps_per_second(lambda: not par.step(acts)[0] or not par.agents,
                              lambda: par.reset(seed=0), steps // 2)
    rows.append(("PettingZoo parallel gantry_v0 step (4 agents, local obs)",
                 f"{prate:,.0f} steps/s", ""))
    rows += bench_teams(steps, k, cart_rate)
    return rows


def bench_teams(steps: int, k: int, cart_rate: float) -> list[tuple[str, str, str]]:
    """``CableTransport-v0`` on the "mixed", "mobile", "arms" teams and the loaded ones
    ("tow3", "paper_vertical"): the single step
    (against CartPole-v1's in the same run), the 1024-env VectorEnv and the PettingZoo env."""
    return [row for name in ("mixed", "mobile", "arms", "tow3", "paper_vertical")
            for row in _bench_team(name, steps, k, cart_rate)]


def _bench_team(name: str, steps: int, k: int, cart_rate: float) -> list[tuple[str, str, str]]:
    from cable_envs.envs import CableTransportEnv, CableTransportVectorEnv
    from cable_envs.multi import transport_v0

    env = CableTransportEnv(scenario=name)
    a = np.zeros(env.action_space.shape, np.float32)
    rate = _steps_per_second(lambda: env.step(a)[2], lambda: env.reset(seed=0), steps)
    rows = [(f"CableTransport-v0 step, {name!r} (no wrappers)", f"{rate:,.0f} steps/s",
             f"{rate / cart_rate:.2f}x CartPole-v1 raw step")]
    vec = CableTransportVectorEnv(1024, scenario=name)
    vec.reset(seed=0)
    va = np.zeros((1024, *env.action_space.shape), np.float32)
    t = _best(lambda: [vec.step(va) for _ in range(k)], 3)
    rows.append((f"batched VectorEnv, 1024 envs, {name!r}", f"{1024 * k / t / 1e6:.2f} M steps/s",
                 ""))
    mvec = transport_v0.vector_env(1024, scenario=name)
    mvec.reset(seed=0)
    ma = {g: np.zeros((1024, *sp.shape), np.float32) for g, sp in mvec.action_spaces.items()}
    tm = _best(lambda: [mvec.step(ma) for _ in range(k)], 3)
    rows.append((f"batched multi-agent transport_v0.vector_env, 1024 envs, {name!r}",
                 f"{1024 * k / tm / 1e6:.2f} M team steps/s",
                 f"{t / tm:.2f}x the single-agent VectorEnv"))
    par = transport_v0.parallel_env(scenario=name, obs_mode="local")
    acts = {ag: np.zeros(par.action_space(ag).shape, np.float32) for ag in par.possible_agents}
    prate = _steps_per_second(lambda: not par.step(acts)[0] or not par.agents,
                              lambda: par.reset(seed=0), steps // 2)
    rows.append((f"PettingZoo parallel transport_v0 step, {name!r} "
                 f"({len(par.possible_agents)} agents)", f"{prate:,.0f} steps/s", ""))
    return rows


def bench_planners(n: int) -> list[tuple[str, str, str]]:
    """DP configurations per second and the online planners' time per decision."""
    from agents import make_planner, make_task, rollout

    quick = n < 1_000_000
    points = 21 if quick else 41
    rows = []
    for traj, T in (("paper", 100), ("circle", 200 if not quick else 100)):
        task = make_task(traj, T=T)
        dp = make_planner("dp", points=points)
        rollout(dp, task)
        i = dp.info
        rows.append((f"DP optimum, {points}^4 grid, '{traj}' {T} poses",
                     f"{i['configs_per_s'] / 1e6:.1f} M configs/s",
                     f"{i['evaluations'] / 1e6:.0f} M configs, {i['seconds']:.1f} s in all"))
    task = make_task("paper")
    for name in ("cascaded", "receding", "greedy"):
        ms = _decision_ms(name, task)
        rows.append((f"{name}: time per decision, 'paper'", f"{ms.mean():.2f} ms",
                     f"median {np.median(ms):.2f} ms, max {ms.max():.2f} ms"))
    # the continuous trajectory optimiser on eight variables (the bar: <= 1 s a pose),
    # started from cheap plans: the optimiser's own time is what is timed
    T = 20 if quick else 60
    opt = make_planner("trajopt", rivals=("best_static", "static"))
    rollout(opt, make_task("paper", scenario="mobile", T=T))
    rows.append((f"trajopt's optimiser, 'mobile' (8 variables), 'paper' {T} poses",
                 f"{opt.info['optimiser_seconds_per_pose']:.3f} s a pose",
                 f"{opt.info['evaluations']:,} TF evaluations, {opt.info['seconds']:.1f} s in all"))
    return rows


def _decision_ms(planner: str, task) -> NDArray:
    """Milliseconds per decision of a planner over ``task`` (after a compile run on a short
    path of the same team)."""
    from agents import Task, make_planner, rollout

    rollout(make_planner(planner), Task(task.scenario, task.trajectory[:5], task.dt, task.v_max))
    return rollout(make_planner(planner), task).plan.decision_seconds * 1e3


def _reference_task(team: str, T: int) -> Task:
    """The path decisions are timed on: the team's 'paper' path (spatial: the helix)."""
    from agents import make_task

    traj = "helix" if load_scenario(team).pose_dim == 6 else "paper"
    return make_task(traj, scenario=team, T=T)


def _cascaded_reference(team: str, T: int) -> tuple[float, str]:
    """The cascaded optimiser's mean seconds per decision on ``team`` (on
    :func:`_reference_task`), and a note saying where it was timed.

    The best of three runs' means, as a policy's loop figure is
    (:func:`_loop_decision_seconds`): one run against the best of three overstated every
    ratio (cascaded's mean moved from 0.42 to 0.71 ms between runs on ``mixed``). Teams
    where one run takes over 2 s (its decisions are too long for a preemption to matter)
    are run once."""
    task = _reference_task(team, T)
    means = [float(_decision_ms("cascaded", task).mean())]
    while len(means) < 3 and means[0] * (T - 1) < 2e3:
        means.append(float(_decision_ms("cascaded", task).mean()))
    ms = min(means)
    runs = f"best of {len(means)} runs" if len(means) > 1 else "one run"
    return ms * 1e-3, (f"cascaded on {team!r} ({task.name!r}, {T} poses): "
                       f"{ms * 1e3:.0f} us a decision, {runs}")


def bench_decisions(n: int) -> list[tuple[str, str, str]]:
    """Each shipped policy's decision against the cascaded optimiser's on the policy's own
    team, in this process (the issue's bar: a policy decides >= 100x faster).

    A policy decision is its actor's forward pass from an observation (the compiled
    kernel, and for comparison the float64 numpy reference) for the whole team: a
    decentralised policy runs once per robot (shared: one call on every robot's local
    observation; independent: every robot's actor in one stacked call, as
    :class:`agents.LearnedPlanner` runs them). A cascaded decision is one call
    of its ``act``; a policy for any team is timed on 'paper', where cascaded is cheapest.

    Three rows a policy: one decision hot (the same observation again and again), 1024 in
    one call, and in the env's loop, as ``cable-envs benchmark`` times it (an env step
    between decisions leaves the actor's weights and code out of cache: the bar's figure).
    """
    from training.base.policy_file import POLICY_DIR

    T = 12 if n < 1_000_000 else 60  # quick: the first steps' global searches weigh more
    refs: dict[str, tuple[float, str]] = {}
    rows = []
    for path in sorted(POLICY_DIR.glob("*.zip")):
        rows += _policy_decision_rows(path, refs, T)
    return rows


def _policy_decision_rows(path, refs: dict, T: int) -> list[tuple[str, str, str]]:
    from agents.actor_kernel import PackedMLPStack
    from cable_envs.multi import transport_v0
    from training.base.policy_file import PolicyFileError, load_bundle

    try:
        bundle = load_bundle(path)
    except PolicyFileError as exc:
        return [(path.stem, "unreadable", str(exc))]
    env = bundle.meta.get("env", {})
    team = "paper" if env.get("describe") else str(env.get("scenario", "paper"))
    if team not in refs:
        refs[team] = _cascaded_reference(team, T)
    casc, where = refs[team]
    loop = _loop_decision_seconds(bundle, team, T)
    actors = list(bundle.actors.values())
    d = actors[0].packed.obs_dim
    width = "x".join(str(w) for w in actors[0].packed.dims[1:-1])
    robots = 1 if bundle.mode == "single" else \
        len(transport_v0.parallel_env(scenario=team).possible_agents)
    per_call = robots if bundle.mode == "shared" else 1
    obs1 = np.zeros((per_call, d), np.float32)
    if actors[0].obs_mean is not None:
        obs1[:] = actors[0].obs_mean
    # what LearnedPlanner calls: one kernel for the team (independent: the robots' actors
    # stacked, where they share an architecture) through its entry point, into a kept
    # buffer; actors that do not stack are called in turn, checked
    kernels = [a.packed for a in actors]
    if bundle.mode != "independent" or PackedMLPStack.fits(kernels):
        team_obs = obs1  # independent: row i is robot i's observation
        if bundle.mode == "independent":
            kernels, team_obs = [PackedMLPStack(kernels)], np.repeat(obs1, len(kernels), axis=0)
        entry, params = kernels[0].entry, kernels[0].params
        out = np.empty((len(team_obs), kernels[0].dims[-1]), np.float32)

        def decide() -> None:
            for _ in range(1000):
                entry(team_obs, *params, out)
    else:
        def decide() -> None:
            for _ in range(1000):
                for kernel in kernels:
                    kernel(obs1)

    def decide_numpy() -> None:
        for _ in range(1000):
            for a in actors:
                a.reference(obs1)

    one = _best(decide, 5) / 1000
    ref = _best(decide_numpy, 3) / 1000
    obs_n = np.repeat(obs1[:1], 1024, axis=0)
    batch = _best(lambda: actors[0].packed(obs_n), 5) / 1024 * robots
    label = f"{path.stem} ({bundle.mode}, {width}, {team!r})"
    return [(f"{label}: one decision", f"{one * 1e6:.2f} us",
             f"{casc / one:.0f}x faster than cascaded (numpy actor: {ref * 1e6:.1f} us, "
             f"{casc / ref:.0f}x; {where})"),
            (f"{label}: 1024 decisions per call", f"{batch * 1e6:.2f} us each",
             f"{casc / batch:.0f}x faster than cascaded"),
            (f"{label}: in the env's loop", f"{loop * 1e6:.2f} us",
             f"{casc / loop:.0f}x faster than cascaded (the benchmark's figure: caches "
             f"cold from the env step; {one * 1e6:.1f} us hot above)")]


def _loop_decision_seconds(bundle: PolicyBundle, team: str, T: int) -> float:
    """Mean seconds of a policy's decision as the benchmark times it: driven along the
    same path as cascaded's reference, an env step between decisions. The best of three
    runs' means (a path of 12 poses is 11 decisions: one preempted decision would set the
    mean); a first run compiles everything and is not counted."""
    from agents import rollout
    from training.base.policy_file import planner_from_file

    task = _reference_task(team, T)
    rollout(planner_from_file(bundle), task)
    return min(float(rollout(planner_from_file(bundle), task).plan.decision_seconds.mean())
               for _ in range(3))


def bench_soak(n: int) -> list[tuple[str, str, str]]:
    """10^6 random steps (10^5 with --quick) across every env, scenario and option."""
    from .soak import soak

    r = soak(n, seed=0, log=lambda msg: print(msg, flush=True))
    rows = [(f"soak: {r.steps:,} random steps, {r.resets:,} resets (single, vector, parallel)",
             f"{r.steps / r.seconds:,.0f} steps/s",
             f"NaN/inf: {r.non_finite}; bad input refused by name: {r.refused:,}; "
             f"other exceptions: {len(r.unexpected)}")]
    rows += [("  unexpected", e[:80], "") for e in r.unexpected[:5]]
    return rows


SECTIONS: dict[str, Callable[[int], list[tuple[str, str, str]]]] = {
    "model": bench_model, "envs": bench_envs, "planners": bench_planners,
    "decisions": bench_decisions, "soak": bench_soak, "marl": bench_marl,
    "spatial": bench_spatial,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="cable-envs speed", description=__doc__)
    p.add_argument("--quick", action="store_true", help="1e5 instead of 1e6 configurations")
    p.add_argument("--only", nargs="*", choices=list(SECTIONS), help="sections to run")
    args = p.parse_args(argv)
    n = 100_000 if args.quick else 1_000_000
    for name in args.only or list(SECTIONS):
        print_table(SECTIONS[name](n), f"cable-envs speed: {name} (best of repeats; one core, "
                                       "except numba threads in the DP's running maximum)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
