"""One problem definition (cable_envs.problem), the env step's named parts and reward
terms, and reset options that apply to one reset only."""

import gymnasium as gym
import numpy as np
import pytest

import cable_envs  # noqa: F401
from agents import make_task
from cable_envs.envs import GantryTransportEnv, GantryTransportVectorEnv
from cable_envs.envs.config import EnvConfig
from cable_envs.envs.rewards import REWARD_TERMS, register_reward_term, unregister_reward_term
from cable_envs.model.moves import move_toward
from cable_envs.multi import gantry_v0
from cable_envs.problem import DEFAULTS, Problem


def test_defaults_live_in_one_place():
    cfg, task = EnvConfig(), make_task("line")
    for k in ("dt", "v_max", "trajectory_length", "payload_max_speed", "hard_paths"):
        assert getattr(cfg, k) == DEFAULTS[k] == getattr(Problem(), k)
    assert (task.dt, task.v_max) == (DEFAULTS["dt"], DEFAULTS["v_max"])
    np.testing.assert_array_equal(task.q_start, Problem().start())


@pytest.mark.parametrize("field,value,msg", [
    ("dt", 0.0, "dt must be a positive number"),
    ("v_max", float("nan"), "v_max must be a positive number"),
    ("trajectory_length", 1, "trajectory_length must be an integer >= 2"),
    ("payload_max_speed", [2.0, 1.0], "payload_max_speed must be a positive number"),
    ("hard_paths", 1.5, r"hard_paths must be a number in \[0, 1\]"),
    ("initial_positions", [0.5, 0.5, 0.5, 2.0], "initial_positions"),
])
def test_the_problem_is_validated_once_for_envs_and_tasks(field, value, msg):
    with pytest.raises(ValueError, match=f"Problem: {msg}"):
        Problem(**{field: value})
    with pytest.raises(ValueError, match=f"CableTransport: {msg}"):
        EnvConfig(**{field: value})
    with pytest.raises(ValueError, match=f"GantryTransport: {msg}"):  # the env actually made
        EnvConfig.from_kwargs({field: value}, "GantryTransport")
    if field in ("dt", "v_max", "initial_positions"):
        with pytest.raises(ValueError, match=msg):
            make_task("line", **{field: value})


def test_the_move_is_the_envs_and_the_planners():
    """Task.toward and the env's position action move a carriage alike: by at most
    v_max dt toward the target, within the stroke (checked against plain numpy)."""
    rng = np.random.default_rng(0)
    task = make_task("line")
    q = rng.uniform(0, 1, (200, 4))
    target = rng.uniform(-0.5, 1.5, (200, 4))
    want = np.clip(q + np.clip(target - q, -0.05, 0.05), 0.0, 1.0)
    got = np.array([task.toward(a, b) for a, b in zip(q, target)])
    np.testing.assert_allclose(got, want, atol=1e-15)
    moved, dq = q.copy(), np.empty_like(q)
    move_toward(moved, target, task.vstep, *task.bounds, dq)
    np.testing.assert_array_equal(moved, got)
    np.testing.assert_allclose(dq, got - q, atol=1e-15)


def test_a_new_reward_term_is_one_function_and_one_entry():
    def centring(core):
        pose = core.poses()
        return -np.hypot(pose[:, 0], pose[:, 1])

    register_reward_term("centring", centring, "minus the COM's distance from the origin")
    try:
        with pytest.raises(ValueError, match="exists already"):
            register_reward_term("centring", centring)
        env = gym.make("cable_envs/GantryTransport-v0",
                       reward_weights={"tf": 1.0, "centring": 0.3, "motion": -0.2})
        plain = gym.make("cable_envs/GantryTransport-v0")
        env.reset(seed=4)
        plain.reset(seed=4)
        rng = np.random.default_rng(0)
        for _ in range(30):
            a = rng.uniform(-1, 1, 4).astype(np.float32)
            _, r, *_, info = env.step(a)
            _, r0, *_, info0 = plain.step(a)
            x, y, _ = env.unwrapped.core.poses()[0]
            assert r == pytest.approx(r0 + 0.3 * -np.hypot(x, y) - 0.2 * info["motion"], abs=1e-12)
            assert info["tf"] == info0["tf"]
    finally:
        unregister_reward_term("centring")
    assert "centring" not in REWARD_TERMS
    with pytest.raises(ValueError, match=r"unknown term\(s\) \['centring'\]; known: \['tf'"):
        EnvConfig(reward_weights={"centring": 1.0})


def test_reward_term_errors():
    with pytest.raises(ValueError, match="is built in"):
        unregister_reward_term("tf")
    with pytest.raises(ValueError, match=r"reward_weights\['motion'\] must be a finite number"):
        EnvConfig(reward_weights={"tf": 1.0, "motion": float("inf")})
    with pytest.raises(ValueError, match="must be an identifier"):
        register_reward_term("a b", lambda core: core.tf)


START = [0.1, 0.9, 0.2, 0.8]
LINE = np.column_stack([np.linspace(-0.2, 0.2, 30), np.zeros(30), np.zeros(30)])


def _single(opts):
    env = GantryTransportEnv()
    _, first = env.reset(seed=1, options=opts)
    _, again = env.reset(seed=1)
    return first, again, env.trajectory, GantryTransportEnv().reset(seed=1)[1]


@pytest.mark.parametrize("opts", [{"initial_positions": START}, {"trajectory": LINE}])
def test_reset_options_apply_to_that_reset_only_single(opts):
    first, again, traj, fresh = _single(opts)
    if "initial_positions" in opts:
        np.testing.assert_array_equal(first["gantry_positions"], START)
    else:
        assert first["step"] == 0
    # a later plain reset is what a fresh env's is: no option carried over
    np.testing.assert_array_equal(again["gantry_positions"], fresh["gantry_positions"])
    assert len(traj) == DEFAULTS["trajectory_length"]


@pytest.mark.parametrize("opts", [{"initial_positions": START}, {"trajectory": LINE}])
def test_reset_options_apply_to_that_reset_only_vector(opts):
    v = GantryTransportVectorEnv(3)
    _, info = v.reset(seed=2, options=opts)
    if "initial_positions" in opts:
        np.testing.assert_array_equal(info["gantry_positions"], np.tile(START, (3, 1)))
    else:
        np.testing.assert_array_equal(v.core.traj[:, :30], np.broadcast_to(LINE, (3, 30, 3)))
    # the autoresets after the episode start from the defaults, as a plain reset does
    for _ in range(len(LINE) if "trajectory" in opts else DEFAULTS["trajectory_length"]):
        v.step(np.zeros((3, 4), np.float32))
    np.testing.assert_array_equal(v.core.q_start, np.tile(v.core.q_default, (3, 1)))
    assert np.all(v.core.t_len == DEFAULTS["trajectory_length"])
    _, plain = v.reset(seed=2)
    fresh = GantryTransportVectorEnv(3)
    _, want = fresh.reset(seed=2)
    np.testing.assert_array_equal(plain["gantry_positions"], want["gantry_positions"])
    np.testing.assert_array_equal(v.core.traj, fresh.core.traj)


@pytest.mark.parametrize("opts", [{"initial_positions": START}, {"trajectory": LINE}])
def test_reset_options_apply_to_that_reset_only_parallel(opts):
    par = gantry_v0.parallel_env()
    _, infos = par.reset(seed=3, options=opts)
    got = [infos[a]["gantry_position"] for a in par.possible_agents]
    if "initial_positions" in opts:
        assert got == START
    _, again = par.reset(seed=3)
    fresh = gantry_v0.parallel_env()
    _, want = fresh.reset(seed=3)
    assert again == want
    np.testing.assert_array_equal(par.core.traj, fresh.core.traj)
