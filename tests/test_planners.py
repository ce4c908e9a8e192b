"""Planners: DP against brute force, lattice kernels against numpy, limits, ordering."""

import itertools

import gymnasium as gym
import numpy as np
import pytest

from agents import PLANNERS, Task, make_planner, make_task, path_metrics, rollout
from agents.drive import run_in_env, run_in_parallel_env
from agents.grid import StrokeGrid
from agents.lattice import refine_in_tube, running_box_max, solve_lattice_dp
from cable_envs.multi import gantry_v0
from cable_envs.trajectories import make_trajectory


# ------------------------------------------------------------------ lattice kernels
@pytest.mark.parametrize("shift", [None, (0, 0, 0), (1, -2, 3), (-4, 0, 5)])
def test_running_box_max_matches_brute_force(shift):
    rng = np.random.default_rng(1)
    V = rng.random((6, 5, 7))
    V[2, 1, 3] = -np.inf
    r = np.array([1, 2, 1])
    sh = np.zeros(3, int) if shift is None else np.array(shift)
    got = running_box_max(V, r, None if shift is None else sh)
    want = np.full(V.shape, -np.inf)
    for s in itertools.product(*[range(n) for n in V.shape]):
        lo = np.maximum(np.array(s) + sh - r, 0)
        hi = np.minimum(np.array(s) + sh + r, np.array(V.shape) - 1)
        if np.all(lo <= hi):
            want[s] = V[tuple(slice(a, b + 1) for a, b in zip(lo, hi))].max()
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("threads", ["serial", "parallel"])
def test_running_box_max_is_the_same_on_one_thread_and_many(threads, monkeypatch):
    """Small arrays take the serial compilation, large ones the parallel one: both are the
    brute-force maximum (forced either way here by moving the threshold)."""
    import agents.lattice as lattice

    monkeypatch.setattr(lattice, "PARALLEL_MIN_ELEMENTS", 0 if threads == "parallel" else 10**12)
    rng = np.random.default_rng(2)
    V = rng.random((9, 8, 7, 6))
    r = np.array([2, 1, 3, 1])
    got = running_box_max(V, r)
    want = np.full(V.shape, -np.inf)
    for s in itertools.product(*[range(n) for n in V.shape]):
        lo, hi = np.maximum(np.array(s) - r, 0), np.minimum(np.array(s) + r, np.array(V.shape) - 1)
        want[s] = V[tuple(slice(a, b + 1) for a, b in zip(lo, hi))].max()
    np.testing.assert_array_equal(got, want)


def _brute_force(task, grid):
    """Enumerate every feasible lattice path from the start: the best TF sum."""
    states = np.array(list(itertools.product(*[range(n) for n in grid.shape])))
    pos = grid.positions(states)
    tf = np.array([task.tf(t, pos) for t in range(1, task.T)])  # (T-1, S)
    moves = np.abs(states[:, None] - states[None])
    feasible = np.all(moves <= grid.radius, axis=2)  # (S, S)
    start = int(np.flatnonzero(np.all(states == grid.start, axis=1))[0])
    best = -np.inf
    for seq in itertools.product(range(len(states)), repeat=task.T - 1):
        prev, total = start, 0.0
        for t, s in enumerate(seq):
            if not feasible[prev, s]:
                break
            total += tf[t, s]
            prev = s
        else:
            best = max(best, total)
    return best


@pytest.mark.parametrize("points,v_max,T", [(3, 5.0, 4), (5, 2.5, 3), (5, 5.0, 3)])
def test_dp_matches_brute_force(paper, points, v_max, T):
    # the paper's start is outside closure at mid-stroke: -1 values are in play
    task = Task(paper, make_trajectory("paper")[:T], v_max=v_max)
    grid = StrokeGrid.for_task(task, points)
    dp = make_planner("dp", points=points, refine=0, rivals=None)  # the lattice DP alone
    res = rollout(dp, task)
    want = _brute_force(task, grid)
    assert dp.info["grid_value"] == pytest.approx(want, abs=1e-12)
    # the plan realises the value it claims
    assert res.tf[1:].sum() == pytest.approx(want, abs=1e-12)
    assert res.metrics.velocity_violations == 0
    # the full DP polishes the best plan off the lattice: never below the lattice optimum
    full = make_planner("dp", points=points, refine=0)
    res = rollout(full, task)
    assert res.tf[1:].sum() == pytest.approx(full.info["value"], abs=1e-12)
    assert full.info["value"] >= want - 1e-12 and res.metrics.velocity_violations == 0


def test_dp_checkpointing_gives_the_same_plan(paper):
    task = make_task("sprint_eight", paper, v_max=1.0)
    a = make_planner("dp", points=11, refine=0)
    b = make_planner("dp", points=11, refine=0, memory_mb=0.2)  # forces recomputation
    pa, pb = a.plan(task), b.plan(task)
    np.testing.assert_array_equal(pa.q, pb.q)
    assert a.info["grid_value"] == b.info["grid_value"]
    assert b.info["evaluations"] > a.info["evaluations"]


def test_tube_refinement_equals_dp_on_the_fine_lattice_when_it_covers_it(paper):
    # a tube wide enough to hold the whole fine lattice is the fine-lattice DP
    task = Task(paper, make_trajectory("paper")[:5], v_max=2.5)  # vstep 0.25
    fine = StrokeGrid.for_task(task, 5)  # spacing 0.25, radius 1
    sol = solve_lattice_dp(task.tf, list(fine.axes), fine.start, fine.radius, task.T - 1)
    centre = np.tile(task.q_start, (task.T, 1))  # a path staying at mid-stroke
    _, value, _ = refine_in_tube(task.tf, centre, fine.spacing, fine.radius, *task.bounds,
                                 half_cells=2)
    assert value == pytest.approx(sol.value, abs=1e-12)


def test_a_grid_too_coarse_for_the_velocity_bound_grows_to_what_a_step_needs(paper):
    task = make_task("line", paper, T=5)  # strokes 1 m, v_max dt = 0.05 m: 21 points
    g = StrokeGrid.for_task(task, 11)
    assert g.shape == (21,) * 4 and np.all(g.spacing <= task.vstep + 1e-12)
    assert np.all(g.radius == 1)
    assert StrokeGrid.for_task(task, 31).shape == (31,) * 4  # enough already: as asked


def test_grid_contains_an_off_centre_start(paper):
    task = make_task("line", paper, T=5, initial_positions=[0.13, 0.5, 0.5, 0.9])
    g = StrokeGrid.for_task(task, 41)
    np.testing.assert_allclose(g.positions(g.start), [0.13, 0.5, 0.5, 0.9])
    assert all(a.min() >= 0 and a.max() <= 1 for a in g.axes)


# ------------------------------------------------------------------ every method
METHOD_OPTIONS = {"dp": {"points": 21}, "greedy": {"points": 21}}


@pytest.mark.parametrize("name", list(PLANNERS))
@pytest.mark.parametrize("traj", ["paper", "sprint_eight", "fast_circle"])
def test_no_method_breaks_the_velocity_limit(paper, name, traj):
    task = make_task(traj, paper)
    res = rollout(make_planner(name, **METHOD_OPTIONS.get(name, {})), task)
    d = np.abs(np.diff(res.plan.q, axis=0))
    assert d.max() <= task.v_max * task.dt + 1e-9
    lo, hi = task.bounds
    assert np.all(res.plan.q >= lo) and np.all(res.plan.q <= hi)
    assert res.metrics.velocity_violations == 0
    assert res.metrics.ms_per_decision > 0
    np.testing.assert_array_equal(res.plan.q[0], task.q_start)


def test_velocity_violations_are_counted(paper):
    task = make_task("line", paper, T=4)
    l1 = np.tile(task.q_start, (4, 1))
    l1[2, 1] += 0.2  # too fast in, and out again
    l1[3, 0] = 1.5  # off the stroke and too fast
    m, _ = path_metrics(task, np.clip(l1, -5, 5), 0.0)
    assert m.velocity_violations == 2 + 2


def test_metrics_against_a_hand_computation(paper):
    task = make_task("paper", paper, T=10)
    l1 = np.tile(task.q_start, (10, 1))
    l1[1:, 0] += 0.05 * np.minimum(np.arange(1, 10), 3)[:, None].ravel()
    m, tf = path_metrics(task, l1, np.full(9, 0.002))
    want = paper.tension_factor(task.trajectory, l1)
    np.testing.assert_array_equal(tf, want)
    assert m.mean_tf == pytest.approx(want[1:].mean())
    assert m.min_tf == want[1:].min() and m.final_tf == want[-1]
    assert m.closure_fraction == pytest.approx((want[1:] > 0).mean())
    first = np.flatnonzero(want > 0)
    assert m.steps_to_closure == (int(first[0]) if len(first) else None)
    assert m.total_motion == pytest.approx(0.15)
    assert m.peak_speed == pytest.approx(0.5)
    assert m.ms_per_decision == pytest.approx(2.0)


def test_planners_are_deterministic(paper):
    task = make_task("sprint_eight", paper)
    for name in PLANNERS:
        a = make_planner(name, **METHOD_OPTIONS.get(name, {})).plan(task).q
        b = make_planner(name, **METHOD_OPTIONS.get(name, {})).plan(task).q
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_cascaded_recovers_from_a_start_outside_closure(paper):
    task = make_task("paper", paper)
    assert paper.tension_factor(task.trajectory[:1], task.q_start[None])[0] == -1.0
    for recovery in ("explore", "global"):
        p = make_planner("cascaded", recovery=recovery)
        res = rollout(p, task)
        assert p.info["recovery_steps"] >= 1
        assert res.metrics.steps_to_closure is not None and res.metrics.steps_to_closure <= 5
        assert res.metrics.closure_fraction > 0.95
    # without a recovery the gantries wait for closure to come into reach
    stay = rollout(make_planner("cascaded", recovery="none"), task)
    assert stay.metrics.steps_to_closure >= rollout(make_planner("cascaded"), task).metrics.steps_to_closure


def test_best_static_beats_mid_stroke_held_still(paper):
    task = make_task("figure_eight", paper)
    p = make_planner("best_static")
    p.reset(task)
    mid_mean = paper.tension_factor(task.trajectory, np.tile(task.q_start, (task.T, 1))).mean()
    assert p.info["static_mean_tf"] >= mid_mean
    held = paper.tension_factor(task.trajectory, np.tile(p.target, (task.T, 1))).mean()
    assert held == pytest.approx(p.info["static_mean_tf"])


def test_dp_bounds_greedy_on_its_grid(paper):
    for traj in ("paper", "fast_eight"):
        task = make_task(traj, paper)
        dp = rollout(make_planner("dp", points=21, refine=0), task)
        gr = rollout(make_planner("greedy", points=21), task)
        assert dp.tf[1:].sum() >= gr.tf[1:].sum() - 1e-9


# ------------------------------------------------------------------ expected ordering
# mean TF must satisfy DP >= receding >= cascaded >= static. On the smooth, slow named
# trajectories the one-step optimum already tracks the ridge of TF, and DP / receding
# horizon work on lattices (1.6 mm and 3 mm after refinement), so the three are equal
# to within TOL there; on the fast ones anticipation wins by a wide margin.
TOL = 2e-3


@pytest.mark.parametrize("traj", ["paper", "line", "circle", "figure_eight", "waypoints"])
def test_ordering_on_easy_trajectories(paper, traj):
    task = make_task(traj, paper)
    m = {n: rollout(make_planner(n, **o), task).metrics.mean_tf for n, o in
         [("static", {}), ("cascaded", {}), ("receding", {}), ("dp", {"points": 21, "refine": 4})]}
    assert m["dp"] >= m["receding"] - TOL
    assert m["receding"] >= m["cascaded"] - TOL
    assert m["cascaded"] > m["static"]


@pytest.mark.parametrize("traj", ["fast_eight", "sprint_eight", "fast_waypoints"])
def test_ordering_on_hard_trajectories(paper, traj):
    task = make_task(traj, paper)
    m = {n: rollout(make_planner(n, **o), task).metrics for n, o in
         [("static", {}), ("cascaded", {}), ("receding", {}), ("dp", {"points": 21, "refine": 4})]}
    assert m["dp"].mean_tf > m["receding"].mean_tf + 0.02
    assert m["receding"].mean_tf > m["cascaded"].mean_tf + 0.02
    assert m["cascaded"].mean_tf > m["static"].mean_tf
    assert m["dp"].closure_fraction == 1.0


def test_sprint_eight_needs_anticipation(paper):
    # the myopic optimiser loses closure; the DP optimum keeps it at every step
    task = make_task("sprint_eight", paper)
    assert rollout(make_planner("cascaded"), task).metrics.closure_fraction < 0.9
    assert rollout(make_planner("dp", points=21), task).metrics.closure_fraction == 1.0


# ------------------------------------------------------------------ drivers
@pytest.mark.parametrize("mode", ["position", "velocity"])
def test_planner_in_gym_env_matches_the_model_rollout(paper, mode):
    task = make_task("sprint_eight", paper)
    want = rollout(make_planner("cascaded"), task)
    env = gym.make("cable_envs/GantryTransport-v0", trajectory="sprint_eight",
                   trajectory_length=task.T, action_mode=mode)
    rewards, l1 = run_in_env(make_planner("cascaded"), env, seed=0)
    assert len(rewards) == task.T - 1
    np.testing.assert_allclose(l1, want.plan.q, atol=1e-9)
    np.testing.assert_allclose(rewards, want.tf[1:], atol=1e-7)


def test_planner_in_parallel_env_matches_the_model_rollout(paper):
    task = make_task("fast_eight", paper)
    want = rollout(make_planner("dp", points=21), task)
    env = gantry_v0.parallel_env(obs_mode="local")
    rewards, l1 = run_in_parallel_env(make_planner("dp", points=21), env, seed=0,
                                      options={"trajectory": task.trajectory})
    np.testing.assert_allclose(l1, want.plan.q, atol=1e-9)
    np.testing.assert_allclose(rewards, want.tf[1:], atol=1e-7)


def test_make_planner_on_grid_gives_points_only_to_the_grid_planners():
    from agents import GRID_PLANNERS, make_planner_on_grid

    assert set(GRID_PLANNERS) == {"dp", "greedy", "trajopt"}  # trajopt: its DP start
    for name in GRID_PLANNERS:
        assert make_planner_on_grid(name, 13).points == 13
    assert type(make_planner_on_grid("cascaded", 13)) is PLANNERS["cascaded"]  # no points option
    with pytest.raises(ValueError, match="unknown planner 'sqp'"):
        make_planner_on_grid("sqp", 13)


# ------------------------------------------------------------------ errors and CLI
def test_bad_inputs_give_clear_errors(paper, tmp_path):
    with pytest.raises(ValueError, match="unknown planner 'sqp'"):
        make_planner("sqp")
    with pytest.raises(ValueError, match="planner 'dp': bad option"):
        make_planner("dp", horizon=3)
    with pytest.raises(ValueError, match="recovery must be one of"):
        make_planner("cascaded", recovery="teleport")
    with pytest.raises(ValueError, match="horizon must be an integer >= 1"):
        make_planner("receding", horizon=0)
    with pytest.raises(ValueError, match=r"shape \(T >= 2, 3\)"):
        make_task(np.zeros((5, 2)), paper)
    with pytest.raises(ValueError, match="non-finite value at pose 1"):
        make_task(np.array([[0, 0, 0], [np.nan, 0, 0]]), paper)
    with pytest.raises(ValueError, match="does not exist"):
        make_task(str(tmp_path / "nope.npy"), paper)
    with pytest.raises(ValueError, match="v_max must be a positive number"):
        make_task("line", paper, v_max=0.0)
    with pytest.raises(ValueError, match="a plan must have shape"):
        path_metrics(make_task("line", paper, T=5), np.zeros((4, 4)), 0.0)


def test_plan_cli_with_a_trajectory_file_and_scenario_toml(tmp_path, capsys):
    from cable_cli.main import main
    from cable_envs.model.scenario_file import BUILTIN_DIR

    traj = tmp_path / "mine.csv"
    np.savetxt(traj, make_trajectory("line", 12), delimiter=",", header="x,y,phi", comments="")
    rc = main(["plan", "--method", "static", "cascaded", "dp", "--dp-points", "21", "--trajectory",
               str(traj), "--scenario", str(BUILTIN_DIR / "paper.toml"), "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "| cascaded |" in out and "| dp |" in out
    import json

    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["trajectory"] == "mine" and set(data["methods"]) == {"static", "cascaded", "dp"}
    assert (tmp_path / "positions.csv").read_text().count("\n") == 1 + 3 * 12


def test_plan_cli_bad_trajectory_file(tmp_path, capsys):
    from cable_cli.main import main

    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n3,4\n")
    assert main(["plan", "--trajectory", str(bad)]) == 2
    assert "bad.csv" in capsys.readouterr().err


# ------------------------------------------------------------------ a mobile base's disc
@pytest.mark.parametrize("shift", [None, (1, -2, 0), (-1, 1, 2)])
def test_the_disc_running_max_matches_brute_force(shift):
    """Axes 0, 1 reach a disc of 2.3 cells (a mobile base), axis 2 a box of 1."""
    rng = np.random.default_rng(2)
    V = rng.random((7, 6, 5))
    V[3, 2, 1] = -np.inf
    R, r = 2.3, np.array([9, 9, 1])  # the disc's box radius is unused
    sh = np.zeros(3, int) if shift is None else np.array(shift)
    got = running_box_max(V, r, None if shift is None else sh, {0: R})
    want = np.full(V.shape, -np.inf)
    for s in itertools.product(*[range(n) for n in V.shape]):
        for d in itertools.product(range(-3, 4), range(-3, 4), range(-1, 2)):
            if d[0] ** 2 + d[1] ** 2 > R * R:
                continue
            k = np.array(s) + sh + np.array(d)
            if np.all(k >= 0) and np.all(k < V.shape):
                want[s] = max(want[s], V[tuple(k)])
    np.testing.assert_array_equal(got, want)


def test_the_lattice_dp_in_a_disc_matches_brute_force():
    """A synthetic stage value on a (5, 4, 3) lattice whose axes 0, 1 move in a disc of
    1.5 cells: the DP's value and path are those of enumerating every path."""
    rng = np.random.default_rng(3)
    shape, T, R = (5, 4, 3), 3, 1.5
    table = rng.random((T + 1, *shape))
    axes = [np.arange(n, dtype=float) for n in shape]

    def stage(t, pts):
        i = pts.astype(int)
        return table[t][i[:, 0], i[:, 1], i[:, 2]]

    start = np.array([2, 1, 1])
    sol = solve_lattice_dp(stage, axes, start, np.array([0, 0, 1]), T, discs={0: R})
    states = list(itertools.product(*[range(n) for n in shape]))

    def ok(a, b):
        d = np.subtract(b, a)
        return d[0] ** 2 + d[1] ** 2 <= R * R and abs(d[2]) <= 1

    best = -np.inf
    for seq in itertools.product(states, repeat=T):
        prev, total = tuple(start), 0.0
        for t, s in enumerate(seq, 1):
            if not ok(prev, s):
                break
            total += table[t][s]
            prev = s
        else:
            best = max(best, total)
    assert sol.value == pytest.approx(best, abs=1e-12)
    assert sum(table[t][tuple(sol.path[t])] for t in range(1, T + 1)) == pytest.approx(best)
    for a, b in zip(sol.path[:-1], sol.path[1:]):
        assert ok(a, b)


def test_the_dp_plans_a_mobile_base_in_its_disc():
    """On ``mixed`` (a mobile base among gantries) the disc's lattice holds the box's, so its
    optimum is at least the box's; the plan is feasible, and on a fast path some move of the
    base is longer along an axis than the box inscribed in the disc allows."""
    task = make_task("fast_eight", "mixed", T=20)
    disc = StrokeGrid.for_task(task, 21, disc=True)
    box = StrokeGrid.for_task(task, 21)
    a = solve_lattice_dp(task.tf, list(disc.axes), disc.start, disc.radius, task.T - 1,
                         discs=disc.discs)
    b = solve_lattice_dp(task.tf, list(box.axes), box.start, box.radius, task.T - 1)
    assert a.value >= b.value - 1e-12
    dp = make_planner("dp", points=21, refine=2, rivals=None)  # a finer lattice: R 5.7 cells
    r = rollout(dp, task)
    assert r.metrics.velocity_violations == 0
    j = task.disc_axes[0]
    step = np.abs(np.diff(r.plan.q[:, j:j + 2], axis=0))
    assert (step > task.box_vstep[j] * (1 + 1e-6)).any()
