"""The RL clients users bring, with no glue: Gymnasium's vector conventions and wrappers,
TorchRL, PettingZoo's whole test suite, SB3 (single and parameter-shared) and SuperSuit."""

import os

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import cable_envs  # noqa: F401
from cable_envs.envs import ENV_ID, MAX_EPISODE_STEPS
from cable_envs.multi import gantry_v0

MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


def _native(mode, n=3, **kw):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **kw)


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_native_vector_env_steps_as_gymnasiums_own_sync_vector_env(mode):
    """Every autoreset mode against SyncVectorEnv over gym.make'd single envs (TimeLimit
    of the registration included): the same observations, rewards, flags and final obs."""
    kw = {"trajectory_length": 12, "max_episode_steps": 7}
    native = _native(mode, **kw)
    sync = SyncVectorEnv([lambda: gym.make(ENV_ID, **kw) for _ in range(3)], autoreset_mode=mode)
    assert native.autoreset_mode == mode == native.metadata["autoreset_mode"]
    assert native.unwrapped.max_episode_steps == 7
    o1, _ = native.reset(seed=4)
    o2, _ = sync.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(25):
        a = rng.uniform(-1, 1, (3, 4)).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        i1, i2 = r1[4], r2[4]
        np.testing.assert_allclose(i1["tf"], i2["tf"])
        if "final_obs" in i2:
            np.testing.assert_array_equal(i1["_final_obs"], i2["_final_obs"])
            for k in np.flatnonzero(i2["_final_obs"]):
                np.testing.assert_array_equal(i1["final_obs"][k], i2["final_obs"][k])
                assert i1["final_info"]["tf"][k] == pytest.approx(i2["final_info"]["tf"][k])
        done = r1[2] | r1[3]
        ended += int(done.sum())
        if mode == AutoresetMode.DISABLED and done.any():
            o1, _ = native.reset(options={"reset_mask": done})
            o2, _ = sync.reset(options={"reset_mask": done})
            np.testing.assert_array_equal(o1, o2)
    assert ended >= 6  # truncated at 7 steps: every sub-env ended at least twice


def test_disabled_autoreset_refuses_a_step_of_an_ended_env():
    v = _native(AutoresetMode.DISABLED, n=2, trajectory_length=3)
    v.reset(seed=0)
    for _ in range(2):
        v.step(np.zeros((2, 4), np.float32))
    with pytest.raises(ValueError, match=r"sub-env\(s\) \[0, 1\] ended and autoreset_mode is DISABLED"):
        v.step(np.zeros((2, 4), np.float32))
    with pytest.raises(ValueError, match="autoreset_mode must be"):
        _native("sometimes")


@pytest.mark.parametrize("env_id", [ENV_ID, "cable_envs/CableTransport-v0"])
@pytest.mark.parametrize("length", [12, 200])
def test_an_episode_lasts_as_long_as_its_trajectory_whatever_its_length(env_id, length):
    """No registered limit contradicts the trajectory: 200 poses run 199 steps (a limit of
    99 once cut them short without a word), and a longer reset trajectory runs to its end."""
    env = gym.make(env_id, trajectory_length=length)
    assert env.spec.max_episode_steps is None
    for poses in (None, np.column_stack([np.linspace(-0.2, 0.2, 250), np.zeros(250), np.zeros(250)])):
        env.reset(seed=0, options=None if poses is None else {"trajectory": poses})
        steps, term, trunc = 0, False, False
        while not (term or trunc):
            _, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
            steps += 1
        assert term and not trunc
        assert steps == (length if poses is None else len(poses)) - 1
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                       trajectory_length=length)
    vec.reset(seed=0)
    for k in range(length - 1):
        _, _, term, trunc, _ = vec.step(np.zeros(vec.action_space.shape, np.float32))
        assert term.all() == (k == length - 2) and not trunc.any()


def test_a_wrapper_that_needs_a_limit_gets_one_from_make():
    env = gym.make(ENV_ID, max_episode_steps=MAX_EPISODE_STEPS)
    assert env.spec.max_episode_steps == MAX_EPISODE_STEPS == 99
    timed = gym.wrappers.TimeAwareObservation(env)  # needs the limit
    obs, _ = timed.reset(seed=0)
    assert obs.shape == (env.observation_space.shape[0] + 1,)
    for _ in range(MAX_EPISODE_STEPS):
        obs, r, term, trunc, _ = timed.step(np.zeros(4, np.float32))
    assert term and trunc and obs[-1] == MAX_EPISODE_STEPS  # the episode's end, both ways


def test_vector_render_gives_one_frame_per_env_and_gymnasium_wrappers_run(tmp_path):
    from gymnasium.wrappers.vector import RecordEpisodeStatistics, RecordVideo

    v = _native(AutoresetMode.NEXT_STEP, n=2, trajectory_length=6, render_mode="rgb_array")
    v.reset(seed=0)
    frames = v.render()
    assert len(frames) == 2 and frames[0].ndim == 3 and not np.array_equal(frames[0], frames[1])
    pytest.importorskip("moviepy")
    rec = RecordVideo(RecordEpisodeStatistics(v), str(tmp_path / "videos"),
                      episode_trigger=lambda k: k == 0, video_length=4)
    rec.reset(seed=0)
    for _ in range(6):
        *_, info = rec.step(np.zeros((2, 4), np.float32))
    rec.close()
    assert list((tmp_path / "videos").glob("*.mp4"))


def test_vector_human_rendering_shows_every_env():
    pytest.importorskip("pygame")
    pytest.importorskip("cv2")  # Gymnasium's vector HumanRendering tiles the frames with it
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from gymnasium.wrappers.vector import HumanRendering

    v = HumanRendering(_native(AutoresetMode.NEXT_STEP, n=2, trajectory_length=6,
                               render_mode="rgb_array"))
    v.reset(seed=0)
    v.step(np.zeros((2, 4), np.float32))
    v.close()


def test_torchrl_gym_env_gym_wrapper_and_pettingzoo_wrapper_pass_check_env_specs():
    torchrl = pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv, GymWrapper, PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    del torchrl
    env = GymEnv(ENV_ID)  # TorchRL passes frameskip and falls back on the TypeError
    check_env_specs(env)
    assert env.rollout(5)["next", "reward"].shape == (5, 1)
    for mode in ("same_step", "disabled"):  # TorchRL takes these two
        w = GymWrapper(_native(mode, n=4, trajectory_length=6))
        check_env_specs(w)
        assert w.batch_size == (4,)
    p = PettingZooWrapper(gantry_v0.parallel_env(trajectory_length=6))
    assert p.group_map == {"gantry": ["gantry_0", "gantry_1", "gantry_2", "gantry_3"]}
    check_env_specs(p)


def test_pettingzoo_state_test_and_spaces_dicts():
    from pettingzoo.test import parallel_api_test, state_test

    par = gantry_v0.parallel_env(trajectory_length=8)
    assert set(par.observation_spaces) == set(par.action_spaces) == set(par.possible_agents)
    assert all(par.observation_spaces[a] is par.observation_space(a) for a in par.possible_agents)
    par.reset(seed=0)
    assert par.state_space.contains(par.state())
    parallel_api_test(par, num_cycles=20)
    state_test(gantry_v0.env(trajectory_length=8), gantry_v0.parallel_env(trajectory_length=8))


def test_sb3_episode_statistics_without_vec_monitor():
    from stable_baselines3 import PPO

    from cable_envs.envs.sb3 import SB3VecEnv
    from cable_envs.multi.sb3 import SB3ParallelVecEnv

    single = SB3VecEnv(4, trajectory_length=9)
    model = PPO("MlpPolicy", single, n_steps=16, batch_size=32, n_epochs=1, seed=0).learn(64)
    eps = list(model.ep_info_buffer)
    assert eps and all(e["l"] == 8 for e in eps)
    shared = SB3ParallelVecEnv.make(2, trajectory_length=9, max_cycles=5)
    model = PPO("MlpPolicy", shared, n_steps=16, batch_size=32, n_epochs=1, seed=0).learn(64)
    assert model.ep_info_buffer and all(e["l"] == 5 for e in model.ep_info_buffer)
    shared.seed(3)
    shared.reset()
    for _ in range(5):
        *_, infos = shared.step(np.zeros((8, 1), np.float32))
    # cut by max_cycles: a truncation, which SB3 bootstraps from the terminal observation
    assert all(i["TimeLimit.truncated"] and "terminal_observation" in i for i in infos)


def test_episode_statistics_are_the_rewards_summed():
    from cable_envs.envs.sb3 import SB3VecEnv

    v = SB3VecEnv(2, trajectory_length=5)
    v.seed(1)
    v.reset()
    total = np.zeros(2)
    for _ in range(4):
        _, r, done, infos = v.step(np.zeros((2, 4), np.float32))
        total += r
    assert done.all()
    for i in range(2):
        assert infos[i]["episode"]["r"] == pytest.approx(total[i], rel=1e-6)
        assert infos[i]["episode"]["l"] == 4


def test_supersuit_recipe_from_the_docs_trains_with_a_seed():
    """The recipe docs/clients.md gives for SuperSuit users: its SB3 vec env has no
    seed(), so PPO(seed=...) needs one; with it, the same seed gives the same run."""
    ss = pytest.importorskip("supersuit")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    def run() -> list[float]:
        venv = ss.pettingzoo_env_to_vec_env_v1(gantry_v0.parallel_env(trajectory_length=9))
        venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
        inner = venv.venv  # SuperSuit's ConcatVecEnv: its reset takes the seed
        venv.seed = lambda seed=None: [inner.reset(seed=seed), None][1]
        model = PPO("MlpPolicy", VecMonitor(venv), n_steps=16, batch_size=32, n_epochs=1,
                    seed=0)
        model.learn(64)
        return [e["r"] for e in model.ep_info_buffer]

    first = run()
    assert first and run() == first
