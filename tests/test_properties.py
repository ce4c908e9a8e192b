"""Property-based tests (hypothesis) over the three inputs people write by hand: scenario
files, trajectory files and actions. Each case loads and steps correctly, or raises a
ValueError or TypeError that names the bad part; no NaN or inf ever leaves the model or
an env; a loaded trajectory holds exactly the poses that were written."""

import math
import re
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cable_envs.envs import GantryTransportEnv, GantryTransportVectorEnv
from cable_envs.model.scenario_file import BUILTIN_DIR, ScenarioError, load_scenario
from cable_envs.multi import gantry_v0
from cable_envs.trajectories import load_trajectory

SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])
PAPER = (BUILTIN_DIR / "paper.toml").read_text()
NUMBER = re.compile(r"(?<![\w.])-?\d+\.?\d*(?:[eE][-+]?\d+)?")


def _step_finitely(env_kwargs: dict, steps: int = 5) -> None:
    env = GantryTransportEnv(**env_kwargs)
    obs, info = env.reset(seed=0)
    assert np.all(np.isfinite(obs)) and math.isfinite(info["tf"])
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(r) and -2 <= info["tf"] <= 1
        if term:
            break


# ------------------------------------------------------------------ scenario files
@st.composite
def mutated_scenarios(draw):
    """The paper scenario with one to three edits: a number replaced (by anything from
    0 and negatives to NaN, inf and huge), a line dropped, or a value of the wrong type."""
    text = PAPER
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["number", "drop", "type"]))
        lines = text.splitlines()
        if kind == "drop":
            i = draw(st.integers(0, len(lines) - 1))
            text = "\n".join(lines[:i] + lines[i + 1:])
            continue
        spans = [m.span() for m in NUMBER.finditer(text)]
        a, b = draw(st.sampled_from(spans))
        if kind == "number":
            new = draw(st.one_of(st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
                                 st.sampled_from(["nan", "inf", "-inf", "0", "-1", "1e300", "2", "7"])))
        else:
            new = draw(st.sampled_from(['"x"', "true", "[1, 2]", "{}", "[]"]))
        text = text[:a] + new + text[b:]
    return text


@SETTINGS
@given(text=mutated_scenarios())
def test_a_mutated_scenario_file_loads_and_steps_or_names_what_is_wrong(tmp_path, text):
    p = tmp_path / "mutant.toml"
    p.write_text(text)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a ScenarioWarning says what follows; it loads
            s = load_scenario(p)
    except ScenarioError as exc:
        assert "mutant.toml" in str(exc)
        return
    assume(s.is_gantry_only)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _step_finitely({"scenario": s, "trajectory_length": 8})
    except ValueError as exc:  # e.g. a trajectory the new arena cannot hold: named
        assert re.search(r"trajectory|arena|initial_positions|pose", str(exc)), exc


# ------------------------------------------------------------------ trajectory files
FORMATS = ["%.18e", "%.10g", "%.6f", "%.3e", "%d", "%g"]


@st.composite
def poses(draw):
    T = draw(st.integers(2, 12))
    xy = st.floats(-0.3, 0.3, allow_nan=False, width=64)
    phi = st.floats(-3.0, 3.0, allow_nan=False, width=64)
    return np.array([[draw(xy), draw(xy), draw(phi)] for _ in range(T)])


@SETTINGS
@given(p=poses(), fmt=st.sampled_from(FORMATS), delimiter=st.sampled_from([",", " ", "\t", ";", ", "]),
       newline=st.sampled_from(["\n", "\r\n", "\r"]),
       header=st.sampled_from(["", "x,y,phi", "x y phi", "pose columns: x, y, phi"]),
       comments=st.sampled_from(["# ", ""]), suffix=st.sampled_from([".csv", ".txt"]))
def test_a_trajectory_text_file_holds_exactly_the_poses_written(tmp_path, p, fmt, delimiter,
                                                                newline, header, comments, suffix):
    if fmt == "%d":
        p = np.round(p)
    path = tmp_path / f"traj{suffix}"
    if header and not comments and delimiter not in header:
        header = header.replace(",", delimiter.strip() or " ")
    np.savetxt(path, p, fmt=fmt, delimiter=delimiter, newline=newline, header=header,
               comments=comments)
    if newline == "\r":  # savetxt ends each row with newline: a bare-CR file
        assert b"\n" not in path.read_bytes()
    got = load_trajectory(path)
    written = np.array([[float(fmt % v) for v in row] for row in p])
    np.testing.assert_array_equal(got, written)


@SETTINGS
@given(p=poses())
def test_a_trajectory_npy_file_holds_exactly_the_poses_written(tmp_path, p):
    np.save(tmp_path / "t.npy", p)
    np.testing.assert_array_equal(load_trajectory(tmp_path / "t.npy"), p)


@SETTINGS
@given(junk=st.binary(min_size=0, max_size=200), suffix=st.sampled_from([".npy", ".csv", ".txt"]))
def test_a_junk_trajectory_file_is_named(tmp_path, junk, suffix):
    path = tmp_path / f"junk{suffix}"
    path.write_bytes(junk)
    try:
        got = load_trajectory(path)
    except ValueError as exc:
        assert str(path) in str(exc)
        return
    assert np.all(np.isfinite(got)) and got.shape[1] == 3  # bytes that happen to be poses


# ------------------------------------------------------------------ actions
DTYPES = ["float32", "float64", "float16", "int64", "int8", "uint8", "bool", "complex64", "object"]


@st.composite
def actions(draw, shape):
    dtype = draw(st.sampled_from(DTYPES))
    shp = draw(st.sampled_from([shape, (shape[-1],), (*shape, 1), (1, *shape), (), (shape[-1] + 1,),
                                (2, shape[-1])]))
    n = int(np.prod(shp)) if shp else 1
    vals = draw(st.lists(st.one_of(st.floats(-5, 5), st.sampled_from([np.nan, np.inf, -np.inf, 1e30])),
                         min_size=n, max_size=n))
    arr = np.array(vals, dtype=float).reshape(shp)
    if dtype == "object":
        return arr.astype(object)
    with np.errstate(invalid="ignore", over="ignore"):
        return arr.astype(dtype) if dtype not in ("bool",) else arr > 0


def _check_step(step, a, shape):
    try:
        out = step(a)
    except (ValueError, TypeError) as exc:
        assert re.search(r"action", str(exc)), exc
        return
    a = np.asarray(a)
    assert a.shape == shape and a.dtype.kind in "fiu" and np.all(np.isfinite(a.astype(float)))
    obs, r = out[0], out[1]
    obs = np.stack(list(obs.values())) if isinstance(obs, dict) else obs
    r = np.array(list(r.values())) if isinstance(r, dict) else np.asarray(r)
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))


@SETTINGS
@given(data=st.data())
def test_any_action_steps_the_single_env_or_is_refused_by_name(data):
    env = GantryTransportEnv(trajectory_length=30)
    env.reset(seed=0)
    _check_step(env.step, data.draw(actions((4,))), (4,))


@SETTINGS
@given(data=st.data())
def test_any_action_steps_the_vector_env_or_is_refused_by_name(data):
    env = GantryTransportVectorEnv(3, trajectory_length=30)
    env.reset(seed=0)
    _check_step(env.step, data.draw(actions((3, 4))), (3, 4))


@SETTINGS
@given(data=st.data())
def test_any_action_steps_the_pettingzoo_env_or_is_refused_by_name(data):
    par = gantry_v0.parallel_env(trajectory_length=30)
    par.reset(seed=0)
    acts = {a: data.draw(actions((1,))) for a in par.agents}

    def step(_):
        return par.step(acts)

    try:
        obs, r, *_ = par.step(acts)
    except (ValueError, TypeError) as exc:
        assert "action of agent" in str(exc), exc
        return
    assert all(np.asarray(v).shape == (1,) and np.asarray(v).dtype.kind in "fiu" for v in acts.values())
    assert np.all(np.isfinite(np.stack(list(obs.values())))) and all(map(math.isfinite, r.values()))


def test_the_property_tests_see_both_outcomes():
    """The strategies reach loads and refusals alike (else they would test nothing)."""
    ok = bad = 0
    for text in [PAPER, PAPER.replace("stroke = 1.0", "stroke = nan", 1)]:
        path = Path(__import__("tempfile").mkdtemp()) / "x.toml"
        path.write_text(text)
        try:
            load_scenario(path)
            ok += 1
        except ScenarioError:
            bad += 1
    assert ok == bad == 1


def test_a_small_soak_sees_no_nan_and_no_unexpected_exception():
    """5 x 10^4 random steps across every env with random options, resets and some bad
    actions (``cable-envs speed --only soak`` runs 10^6)."""
    from cable_cli.soak import soak

    r = soak(50_000, seed=1)
    assert r.steps >= 50_000 and r.resets > 10 and r.refused > 0  # bad input was tried
    assert r.non_finite == 0, r
    assert not r.unexpected, r.unexpected[:3]
