import pickle

import gymnasium as gym
import numpy as np
import pytest

import cable_envs  # noqa: F401  (registers the env)
from cable_envs.envs import ENV_ID, GantryTransportEnv, GantryTransportVectorEnv
from cable_envs.multi import gantry_v0
from cable_envs.trajectories import NAMED, make_trajectory

CONFIGS = [
    {},
    {"trajectory": "paper"},
    {"action_mode": "velocity", "horizon": 2, "reward_weights": {"tf": 1.0, "motion": -0.1, "accel": -0.05}},
    {"obs_include": ("pose", "gantries", "tf"), "trajectory": "fast_circle", "trajectory_length": 30},
    {"obs_include": ("pose", "path", "tf", "probe"), "payload_max_speed": [0.3, 1.2],
     "payload_tempo": (1.0, 2.5)},
    {"hard_paths": 0.5, "obs_include": ("pose", "path", "tf", "ahead"), "trajectory_length": 60},
]


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_gymnasium_env_checker(kwargs):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_sb3_env_checker(kwargs):
    from stable_baselines3.common.env_checker import check_env

    check_env(GantryTransportEnv(**kwargs), warn=True)


def test_render_rgb_array():
    env = gym.make(ENV_ID, render_mode="rgb_array", trajectory="paper")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 1  # something was drawn
    env.close()


def test_action_zero_is_mid_stroke_and_velocity_limit_holds():
    env = GantryTransportEnv(trajectory="paper", v_max=0.3, dt=0.1)
    _, info = env.reset(seed=0, options={"initial_positions": [0.0, 1.0, 0.2, 0.9]})
    prev = info["gantry_positions"]
    for _ in range(40):
        _, _, _, _, info = env.step(np.zeros(4, np.float32))
        assert np.all(np.abs(info["gantry_positions"] - prev) <= 0.03 + 1e-12)
        prev = info["gantry_positions"]
    assert np.allclose(prev, 0.5)


def test_reward_is_tf_of_new_configuration(paper):
    env = GantryTransportEnv(trajectory="paper")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    traj = env.trajectory
    for t in range(1, 30):
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        tf = paper.tension_factor(traj[t][None], info["gantry_positions"][None])[0]
        assert r == pytest.approx(tf, abs=1e-12) and info["tf"] == pytest.approx(tf, abs=1e-12)
        assert info["closed"] == (tf > 0)
        assert not trunc


def test_episode_is_one_pass_along_trajectory():
    env = GantryTransportEnv(trajectory="line", trajectory_length=20)
    env.reset(seed=0)
    for t in range(19):
        _, _, term, _, _ = env.step(env.action_space.sample())
        assert term == (t == 18)


def test_random_trajectories_follow_the_seed():
    env = GantryTransportEnv()
    env.reset(seed=5)
    a = env.trajectory
    env.reset(seed=5)
    assert np.array_equal(a, env.trajectory)
    env.reset(seed=6)
    assert not np.allclose(a, env.trajectory)
    assert np.all(np.abs(a[:, :2]) < 0.71)


def test_user_trajectory_and_files(tmp_path):
    traj = make_trajectory("circle", 30)
    env = GantryTransportEnv()
    env.reset(options={"trajectory": traj})
    assert np.allclose(env.trajectory, traj)
    np.save(tmp_path / "t.npy", traj)
    np.savetxt(tmp_path / "t.csv", traj, delimiter=",", header="x,y,phi", comments="")
    for f in ("t.npy", "t.csv"):
        env.reset(options={"trajectory": str(tmp_path / f)})
        assert np.allclose(env.trajectory, traj)


@pytest.mark.parametrize("traj,msg", [
    (np.zeros((10, 2)), r"shape \(T >= 2, 3\)"),
    (np.array([[0, 0, 0], [np.nan, 0, 0]]), "non-finite value at pose 1"),
    (np.array([[0, 0, 0], [3.0, 0, 0]]), "leaves the arena"),
    ("spiral", "unknown trajectory 'spiral'"),
])
def test_bad_trajectory_raises(traj, msg):
    with pytest.raises(ValueError, match=msg):
        GantryTransportEnv().reset(options={"trajectory": traj})


def test_bad_actions_and_options():
    env = GantryTransportEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([0, np.nan, 0, 0], np.float32))
    with pytest.raises(ValueError, match=r"must have shape \(4,\) \(the action space.s\), got \(3,\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="unknown option"):
        env.reset(options={"speed": 3})
    # Python's wording, as a TypeError (TorchRL's GymEnv falls back on exactly that) that
    # is a ValueError too, naming the known options
    for exc in (TypeError, ValueError):
        with pytest.raises(exc, match=r"__init__\(\) got an unexpected keyword argument 'speed'; "
                                      r"known options: \['scenario'"):
            GantryTransportEnv(speed=3)
    with pytest.raises(ValueError, match="action_mode"):
        GantryTransportEnv(action_mode="torque")
    with pytest.raises(ValueError, match="obs_include"):
        GantryTransportEnv(obs_include=("pose", "wind"))
    with pytest.raises(ValueError, match="v_max"):
        GantryTransportEnv(v_max=-1)
    # out-of-range actions are clipped to the space
    _, _, _, _, info = env.step(np.full(4, 7.0, np.float32))
    env2 = GantryTransportEnv()
    env2.reset(seed=0)
    _, _, _, _, ref = env2.step(np.ones(4, np.float32))
    assert np.allclose(info["gantry_positions"], ref["gantry_positions"])


def test_fresh_objects_each_step():
    env = GantryTransportEnv()
    o1, i1 = env.reset(seed=0)
    o2, _, _, _, i2 = env.step(np.zeros(4, np.float32))
    assert o1 is not o2 and i1["tensions"] is not i2["tensions"]
    saved = o2.copy()
    env.step(np.ones(4, np.float32))
    assert np.array_equal(o2, saved)


def test_pickling_envs():
    env = GantryTransportEnv(trajectory="paper")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(4, 0.3, np.float32)
    assert env.step(a)[1] == clone.step(a)[1]
    p = gantry_v0.parallel_env()
    p.reset(seed=0)
    pickle.loads(pickle.dumps(p))


def rollout_single(seed, actions, **kw):
    env = GantryTransportEnv(**kw)
    env.reset(seed=seed)
    out = []
    for a in actions:
        o, r, term, _, _ = env.step(a)
        out.append((o, r, term))
        if term:
            break
    return out


def test_vector_env_matches_single_envs():
    n, steps = 6, 120  # longer than one episode: covers autoreset
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                       trajectory_length=50)
    assert isinstance(vec.unwrapped, GantryTransportVectorEnv)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.2, 1.2, (steps, n, 4)).astype(np.float32)
    obs, _ = vec.reset(seed=10)
    rewards, terms, all_obs = [], [], [obs]
    for t in range(steps):
        o, r, te, tr, _ = vec.step(actions[t])
        rewards.append(r)
        terms.append(te)
        all_obs.append(o)
        assert not tr.any()
    rewards, terms = np.array(rewards), np.array(terms)
    for i in range(n):
        single = rollout_single(10 + i, actions[:49, i], trajectory_length=50)
        assert len(single) == 49
        assert np.array_equal(rewards[:49, i], [s[1] for s in single])
        assert np.array_equal(np.array(all_obs[1:50])[:, i], np.array([s[0] for s in single]))
        assert terms[48, i] and not terms[:48, i].any()
        # NEXT_STEP autoreset: the step after the end returns reward 0 and a fresh episode
        assert rewards[49, i] == 0.0 and not terms[49, i]
    vec.close()


def test_vector_env_reset_errors():
    v = GantryTransportVectorEnv(4)
    with pytest.raises(ValueError, match="3 seeds for 4 envs"):
        v.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="unknown option"):
        v.reset(options={"foo": 1})
    v.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4, 4\)"):
        v.step(np.zeros((3, 4), np.float32))


def test_multi_agent_matches_single_agent():
    env = GantryTransportEnv()
    par = gantry_v0.parallel_env(obs_mode="global")
    o_s, _ = env.reset(seed=3)
    o_p, _ = par.reset(seed=3)
    assert np.array_equal(o_p["gantry_0"], o_s)
    rng = np.random.default_rng(1)
    for _ in range(99):
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        _, r_s, term, _, _ = env.step(a)
        _, r_p, terms, _, _ = par.step({n: a[i:i + 1] for i, n in enumerate(par.possible_agents)})
        assert all(v == r_s for v in r_p.values())
        if term:
            assert all(terms.values()) and par.agents == []
            break
    assert term


def test_parallel_env_multi_step_determinism():
    def run(seed):
        p = gantry_v0.parallel_env()
        obs, _ = p.reset(seed=seed)
        rng = np.random.default_rng(7)
        seq = [obs]
        for _ in range(60):
            acts = {a: rng.uniform(-1, 1, 1).astype(np.float32) for a in p.agents}
            obs, rew, *_ = p.step(acts)
            seq.append((obs, rew))
        return seq

    a, b, c = run(4), run(4), run(5)
    assert repr(a) == repr(b)
    assert repr(a) != repr(c)


def test_local_observations_are_local():
    p = gantry_v0.parallel_env(obs_mode="local", horizon=2)
    obs, _ = p.reset(seed=0)
    names = p.observation_names["gantry_1"]
    assert "l1_B" in names and "l1_A" not in names and "tf" not in names
    assert obs["gantry_1"][-4:].tolist() == [0, 1, 0, 0]
    assert obs["gantry_0"].shape == p.observation_space("gantry_0").shape


@pytest.mark.parametrize("kw", [{"scenario": "mixed"}, {"scenario": "mixed", "describe": True},
                                {"scenario": "paper", "obs_mode": "global"}])
def test_observation_batch_holds_each_agents_observation_padded_and_is_new_each_step(kw):
    from cable_envs.multi import transport_v0

    p = transport_v0.parallel_env(trajectory_length=8, **kw)
    obs, _ = p.reset(seed=1)
    widths = {p.observation_space(a).shape[0] for a in p.possible_agents}
    assert len(widths) > 1 or len(kw) > 1  # rows of different widths (describe pads them)
    for _ in range(3):
        batch = p.observation_batch
        assert batch.shape == (len(p.possible_agents), p.padded_sizes[0])
        for i, a in enumerate(p.possible_agents):
            w = obs[a].shape[0]
            assert obs[a] in p.observation_space(a)
            np.testing.assert_array_equal(batch[i, :w], obs[a])
            assert not batch[i, w:].any()
        kept = {a: o.copy() for a, o in obs.items()}
        obs, *_ = p.step({a: p.action_space(a).sample() for a in p.agents})
        assert p.observation_batch is not batch  # what a caller kept is not overwritten
        assert all(np.array_equal(kept[a], o) for a, o in obs.items()) is False
        assert all(np.array_equal(batch[i, :len(kept[a])], kept[a])
                   for i, a in enumerate(p.possible_agents))


def test_multi_agent_bad_input():
    p = gantry_v0.parallel_env()
    p.reset(seed=0)
    with pytest.raises(ValueError, match="unknown agent"):
        p.step({"gantry_0": [0], "gantry_1": [0], "gantry_2": [0], "gantry_3": [0], "gantry_9": [0]})
    with pytest.raises(ValueError, match="no action for agent"):
        p.step({"gantry_0": [0]})
    with pytest.raises(ValueError, match="NaN"):
        p.step({"gantry_0": [np.nan], "gantry_1": [0], "gantry_2": [0], "gantry_3": [0]})
    with pytest.raises(ValueError, match="obs_mode"):
        gantry_v0.parallel_env(obs_mode="telepathic")


@pytest.mark.parametrize("kw", [
    {"obs_mode": "local"}, {"obs_mode": "global", "trajectory": "paper"},
    {"obs_mode": "local", "obs_include": ["pose", "path", "gantries", "cables", "tf", "probe", "ahead"]},
])
def test_pettingzoo_conformance(kw):
    from pettingzoo.test import api_test, parallel_api_test, render_test, seed_test

    parallel_api_test(gantry_v0.parallel_env(**kw), num_cycles=200)
    api_test(gantry_v0.env(**kw), num_cycles=200)
    seed_test(lambda **k: gantry_v0.env(**kw, **k))
    render_test(lambda render_mode=None: gantry_v0.env(render_mode=render_mode, **kw))


def test_pettingzoo_max_cycles():
    from pettingzoo.test import max_cycles_test

    max_cycles_test(gantry_v0)


def test_named_trajectories_inside_arena(paper):
    from cable_envs.trajectories import validate_trajectory

    for name in NAMED:
        validate_trajectory(make_trajectory(name), paper.arena)
    # the paper's case starts outside the mid-stroke wrench-closure workspace
    start = make_trajectory("paper")[0]
    assert paper.tension_factor(start[None], paper.mid_base()[None])[0] == -1


def test_sb3_vecenv_adapter_trains_and_is_seeded():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv

    from cable_envs.envs.sb3 import SB3VecEnv

    def run():
        venv = SB3VecEnv(4, trajectory_length=20)
        assert isinstance(venv, VecEnv)
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=3,
                    device="cpu")
        model.learn(256)
        obs = venv.reset()
        return model.predict(obs, deterministic=True)[0], obs

    (a1, o1), (a2, o2) = run(), run()
    assert np.array_equal(o1, o2) and np.allclose(a1, a2)


def test_sb3_vecenv_same_step_reset_gives_terminal_observation():
    from cable_envs.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv(3, trajectory="line", trajectory_length=5)
    venv.seed(0)
    first = venv.reset()
    for _ in range(4):
        obs, rew, done, infos = venv.step(np.zeros((3, 4), np.float32))
    assert done.all() and all("terminal_observation" in i for i in infos)
    assert np.allclose(obs, first)  # reset to the start of the (fixed) trajectory
    assert not np.allclose(infos[0]["terminal_observation"], first[0])


def test_probe_is_the_tf_landscape_at_the_next_pose(paper):
    """The probe part against the model layer's own TF (an independent code path)."""
    from cable_envs.envs.core import PROBE_RADII

    env = GantryTransportEnv(obs_include=("gantries", "probe"), trajectory="paper",
                             action_mode="velocity")
    obs, _ = env.reset(seed=0)
    core = env.unwrapped.core
    names = env.observation_names
    assert names[4] == "probe_tf_next" and len(names) == 4 + 1 + 2 * len(PROBE_RADII) * 4
    rng = np.random.default_rng(3)
    step = core.vstep[0]
    for _ in range(30):
        l1, nxt = core.q[0].copy(), core.traj[0, min(core.k[0] + 1, core.t_len[0] - 1)]
        want = [paper.tension_factor(nxt[None], l1[None])[0]]
        for r in PROBE_RADII:
            for j in range(4):
                for sgn in (1, -1):
                    q = l1.copy()
                    q[j] = np.clip(q[j] + sgn * r * step, core.lo[j], core.hi[j])
                    want.append(paper.tension_factor(nxt[None], q[None])[0] - want[0])
        np.testing.assert_allclose(obs[4:], np.float32(want), atol=1e-6)
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(rng.uniform(-1, 1, 4))


def test_ahead_is_the_tf_of_staying_put_at_later_poses(paper):
    """The "ahead" part against the model layer's own TF, with and without the probe."""
    from cable_envs.envs.core import AHEAD_STEPS

    for parts, steps in ((("gantries", "ahead"), AHEAD_STEPS),
                         (("gantries", "probe", "ahead"), (1, 3, 8, 40))):
        env = GantryTransportEnv(obs_include=parts, trajectory="paper", action_mode="velocity",
                                 ahead_steps=steps)
        obs, _ = env.reset(seed=0)
        core = env.unwrapped.core
        names = env.observation_names
        assert names[-len(steps):] == [f"ahead_tf{h}" for h in steps]
        rng = np.random.default_rng(4)
        for _ in range(core.t_len[0] - 1):  # to the end: the lookahead clips to the last pose
            l1 = core.q[0].copy()
            poses = core.traj[0, np.minimum(core.k[0] + np.array(steps), core.t_len[0] - 1)]
            want = paper.tension_factor(poses, np.tile(l1, (len(poses), 1)))
            np.testing.assert_allclose(obs[-len(steps):], np.float32(want), atol=1e-6)
            assert env.observation_space.contains(obs)
            obs, *_ = env.step(rng.uniform(-1, 1, 4))


@pytest.mark.parametrize("steps", [(), (0, 5), (2.5,), "5", (True,)])
def test_bad_ahead_steps_are_named(steps):
    with pytest.raises(ValueError, match="ahead_steps must be a non-empty list"):
        GantryTransportEnv(obs_include=("pose", "ahead"), ahead_steps=steps)


def test_probe_is_optional_and_named_in_errors():
    assert "probe_tf_next" not in GantryTransportEnv().observation_names  # default obs unchanged
    with pytest.raises(ValueError, match="obs_include.*probe"):
        GantryTransportEnv(obs_include=("pose", "probes"))


def test_pace_ranges_draw_one_pace_per_episode():
    from cable_envs.trajectories import random_smooth

    kw = {"payload_max_speed": [0.3, 1.2], "payload_max_turn_rate": [0.6, 1.2],
          "payload_tempo": [1.0, 2.5], "trajectory_length": 60}
    env = GantryTransportEnv(**kw)
    speeds = []
    for seed in range(40):
        env.reset(seed=seed)
        tr = env.trajectory
        # the env's episode is random_smooth's trajectory for the same seed and ranges
        want = random_smooth(seed, 60, 0.1, env.unwrapped.core.scenario.arena, [0.3, 1.2],
                             [0.6, 1.2], tempo=[1.0, 2.5])
        np.testing.assert_array_equal(tr, want)
        v = np.hypot(*np.diff(tr[:, :2], axis=0).T) / 0.1
        assert v.max() <= 1.2 + 1e-9
        speeds.append(v.max())
    fixed = GantryTransportEnv(trajectory_length=60, payload_max_speed=0.3,
                               payload_max_turn_rate=0.6)
    slow = []
    for seed in range(40):
        fixed.reset(seed=seed)
        slow.append((np.hypot(*np.diff(fixed.trajectory[:, :2], axis=0).T) / 0.1).max())
    assert max(slow) <= 0.3 + 1e-9 and np.median(speeds) > 2 * np.median(slow)
    # fixed settings draw nothing extra: the same trajectories as before ranges existed
    np.testing.assert_array_equal(
        random_smooth(7, 60, 0.1, (-1, 1, -1, 1), 0.3, 0.6),
        random_smooth(7, 60, 0.1, (-1, 1, -1, 1), (0.3, 0.3), (0.6, 0.6)))


@pytest.mark.parametrize("value", [[1.0, 0.5], [0.0, 1.0], "fast", [1, 2, 3], float("nan")])
def test_bad_pace_is_named(value):
    with pytest.raises(ValueError, match="payload_tempo must be a positive number or a"):
        GantryTransportEnv(payload_tempo=value)


def test_local_observations_add_this_gantrys_probe_and_the_teams_tf_ahead():
    kw = dict(horizon=2, obs_include=["pose", "path", "gantries", "cables", "tf", "probe", "ahead"])
    p = gantry_v0.parallel_env(obs_mode="local", **kw)
    g = gantry_v0.parallel_env(obs_mode="global", **kw)
    obs, _ = p.reset(seed=3)
    full, _ = g.reset(seed=3)
    names_g = g.observation_names["gantry_0"]
    for a, robot in zip(p.possible_agents, p.scenario.robot_names):
        names = p.observation_names[a]
        want = ["probe_tf_next"] + [f"probe_d{s}{r:g}_{robot}" for r in (1.0, 0.25) for s in "+-"]
        want += [n for n in names_g if n.startswith("ahead_tf")]
        assert [n for n in names if n.startswith(("probe", "ahead"))] == want
        assert not any(n.startswith("probe") and not n.endswith(robot) and n != "probe_tf_next"
                       for n in names)
        # the same values as the global observation's entries of those names
        for n in want:
            np.testing.assert_allclose(obs[a][names.index(n)], full[a][names_g.index(n)])
        assert obs[a].shape == p.observation_space(a).shape
    # the default local observation is unchanged (what the shipped multi-agent policies read)
    assert gantry_v0.parallel_env(obs_mode="local", horizon=2).observation_space("gantry_0").shape == (
        3 + 3 * 2 + 3 + 4,)
    with pytest.raises(ValueError, match=r"obs_include can only add .* leaves out \['path'"):
        gantry_v0.parallel_env(obs_mode="local", obs_include=["pose", "gantries", "cables", "tf"])


def test_hard_paths_share_of_episodes_and_their_own_lengths():
    from cable_envs.envs.core import EnvConfig, TransportCore
    from cable_envs.trajectories import draw_hard

    T = 60
    plain = TransportCore(EnvConfig(trajectory_length=T))
    off = TransportCore(EnvConfig(trajectory_length=T, hard_paths=0.0))
    # 0 leaves the random stream as it was: the same paths as without the option
    np.testing.assert_array_equal(plain.draw_trajectories([np.random.default_rng(3)]),
                                  off.draw_trajectories([np.random.default_rng(3)]))
    half = TransportCore(EnvConfig(trajectory_length=T, hard_paths=0.5))
    paths = half.draw_trajectories([np.random.default_rng(s) for s in range(400)])
    hard = [p for p in paths if len(p) != T]
    assert 160 < len(hard) < 240  # about half, binomial(400, 0.5) within 4 sigma
    assert all(30 <= len(p) <= 45 for p in hard)
    # a hard path is fast: its peak speed is above every smooth one's at these paces
    speed = [np.hypot(*np.diff(p[:, :2], axis=0).T).max() / 0.1 for p in paths]
    smooth_peak = max(v for v, p in zip(speed, paths) if len(p) == T)
    assert min(v for v, p in zip(speed, paths) if len(p) != T) > smooth_peak
    # the drawn path is draw_hard's, from the generator where the env left it
    r = np.random.default_rng(7)
    got = TransportCore(EnvConfig(trajectory_length=T, hard_paths=1.0)).draw_trajectories([r])[0]
    r2 = np.random.default_rng(7)
    TransportCore(EnvConfig(trajectory_length=T)).draw_trajectories([r2])  # the smooth draws
    r2.random()
    np.testing.assert_array_equal(got, draw_hard(r2))
    # episodes run to each path's own end, and the vector env autoresets across lengths
    venv = GantryTransportVectorEnv(4, hard_paths=1.0, trajectory_length=T)
    venv.reset(seed=0)
    lengths = venv.core.t_len.copy()
    steps = np.zeros(4, int)
    done_at = np.zeros(4, int)
    for _ in range(50):
        _, _, term, trunc, _ = venv.step(np.zeros((4, 4), np.float32))
        steps += 1
        done_at = np.where((term | trunc) & (done_at == 0), steps, done_at)
    np.testing.assert_array_equal(done_at, lengths - 1)


@pytest.mark.parametrize("value", [1.5, -0.1, "half", True, float("nan")])
def test_bad_hard_paths_is_named(value):
    with pytest.raises(ValueError, match=r"hard_paths must be a number in \[0, 1\]"):
        GantryTransportEnv(hard_paths=value)
