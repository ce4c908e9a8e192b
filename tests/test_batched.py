"""The natively batched multi-agent env equals transport_v0 step for step, on every team."""

import numpy as np
import pytest

from cable_envs.model import BUILTIN_SCENARIOS, load_scenario
from cable_envs.multi import transport_v0

#: the teams with a robot that moves (the envs refuse ipanema8 and suspended8)
TEAMS = [n for n in BUILTIN_SCENARIOS if load_scenario(n).dof > 0]


@pytest.mark.parametrize("obs_mode", ["local", "global"])
@pytest.mark.parametrize("name", TEAMS)
def test_the_batch_equals_transport_v0_step_for_step(name, obs_mode):
    n = 3
    vec = transport_v0.vector_env(n, scenario=name, obs_mode=obs_mode, trajectory_length=15)
    pars = [transport_v0.parallel_env(scenario=name, obs_mode=obs_mode, trajectory_length=15)
            for _ in range(n)]
    obs, _ = vec.reset(seed=[11, 12, 13])
    pobs = [p.reset(seed=11 + i)[0] for i, p in enumerate(pars)]
    rng = np.random.default_rng(0)
    for t in range(40):  # across two episode ends (autoreset of the ended envs)
        for i, p in enumerate(pars):
            for g, names in vec.groups.items():
                for j, a in enumerate(names):
                    np.testing.assert_array_equal(obs[g][i, j], pobs[i][a], err_msg=f"{t} {i} {a}")
            np.testing.assert_array_equal(vec.state()[i], p.state())
        acts = {g: rng.uniform(-1.2, 1.2, (n, *sp.shape)).astype(np.float32)
                for g, sp in vec.action_spaces.items()}
        obs, rew, term, trunc, info = vec.step(acts)
        for i, p in enumerate(pars):
            pa = {a: acts[g][i, j] for g, names in vec.groups.items() for j, a in enumerate(names)}
            pobs_i, prew, pterm, *_ = p.step(pa)
            for g, names in vec.groups.items():
                for j, a in enumerate(names):
                    assert rew[g][i, j] == prew[a] and term[g][i, j] == pterm[a]
            if pterm[p.possible_agents[0]]:
                assert info["_final"][i]
                for g, names in vec.groups.items():
                    for j, a in enumerate(names):
                        np.testing.assert_array_equal(info["final_observation"][g][i, j], pobs_i[a])
                pobs_i, _ = p.reset()  # the batch reset env i with its own generator
            pobs[i] = pobs_i


def test_groups_are_robot_kinds_with_stacked_agents():
    vec = transport_v0.vector_env(4, scenario="mixed")
    assert vec.groups == {"gantry": ["gantry_0", "gantry_1"], "mobile": ["mobile_0"]}
    obs, _ = vec.reset(seed=0)
    assert obs["gantry"].shape == (4, *vec.observation_spaces["gantry"].shape)
    assert vec.action_spaces["mobile"].shape == (1, 2)
    acts = {g: np.zeros((4, *sp.shape), np.float32) for g, sp in vec.action_spaces.items()}
    _, rew, term, trunc, _ = vec.step(acts)
    assert rew["gantry"].shape == (4, 2) and term["mobile"].shape == (4, 1)
    assert np.all(rew["gantry"][:, 0] == rew["mobile"][:, 0])  # one team reward


def test_a_partial_reset_touches_only_the_masked_envs():
    vec = transport_v0.vector_env(3, scenario="paper")
    vec.reset(seed=0)
    acts = {g: np.full((3, *sp.shape), 0.7, np.float32) for g, sp in vec.action_spaces.items()}
    for _ in range(5):
        vec.step(acts)
    before = vec.core.q.copy(), vec.core.k.copy()
    vec.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(vec.core.q[[0, 2]], before[0][[0, 2]])
    np.testing.assert_array_equal(vec.core.k, [before[1][0], 0, before[1][2]])
    with pytest.raises(ValueError, match=r"env_ids must be integers in 0..2, got \[5\]"):
        vec.reset(options={"env_ids": [1, 5]})


@pytest.mark.parametrize("bad,msg", [
    (lambda a: {**a, "gantry": a["gantry"][:, :1]}, r"group 'gantry': actions must have shape \(3, 2, 1\)"),
    (lambda a: {"mobile": a["mobile"]}, r"no actions for group\(s\) \['gantry'\]"),
    (lambda a: {**a, "crane": a["mobile"]}, r"unknown group\(s\) \['crane'\]"),
    (lambda a: {**a, "gantry": a["gantry"].astype(str)}, r"group 'gantry': actions must be numbers"),
])
def test_a_bad_action_batch_is_refused_naming_the_group(bad, msg):
    vec = transport_v0.vector_env(3, scenario="mixed")
    vec.reset(seed=0)
    acts = {g: np.zeros((3, *sp.shape), np.float32) for g, sp in vec.action_spaces.items()}
    with pytest.raises(ValueError, match=msg):
        vec.step(bad(acts))


def test_nan_in_one_envs_row_names_it_and_moves_no_env():
    vec = transport_v0.vector_env(3, scenario="mixed")
    vec.reset(seed=0)
    acts = {g: np.full((3, *sp.shape), 0.5, np.float32) for g, sp in vec.action_spaces.items()}
    acts["mobile"][2, 0, 1] = np.nan
    q, k = vec.core.q.copy(), vec.core.k.copy()
    with pytest.raises(ValueError, match=r"group 'mobile': env 2, agent 'mobile_0' has a "
                                         r"non-finite action \[0.5, nan\]"):
        vec.step(acts)
    np.testing.assert_array_equal(vec.core.q, q)
    np.testing.assert_array_equal(vec.core.k, k)


# ------------------------------------------------------------------ TorchRL
@pytest.mark.parametrize("name", TEAMS)
def test_torchrl_env_passes_check_env_specs_on_every_team(name):
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    from cable_envs.multi.torchrl import TorchTransportEnv

    env = TorchTransportEnv(num_envs=3, scenario=name, trajectory_length=12)
    assert env.batch_size == (3,)
    assert set(env.group_map) == set(env.batch.groups)
    check_env_specs(env, seed=0)


def test_torchrl_rolls_out_1024_envs_with_partial_resets_and_matches_the_batch():
    pytest.importorskip("torchrl")
    import torch

    from cable_envs.multi.torchrl import TorchTransportEnv

    env = TorchTransportEnv(num_envs=1024, scenario="mixed", trajectory_length=10)
    env.set_seed(5)
    td = env.rollout(25, break_when_any_done=False)  # two episode ends per env
    assert td["next", "gantry", "reward"].shape == (1024, 25, 2, 1)
    assert td["next", "done"].sum().item() == 2 * 1024
    # the rewards are the batch env's for the same seeds and actions
    ref = transport_v0.vector_env(1024, scenario="mixed", trajectory_length=10, autoreset=False)
    ref.reset(seed=5)
    acts = {g: td[g, "action"][:, 0].numpy() for g in ref.groups}
    _, rew, *_ = ref.step(acts)
    np.testing.assert_allclose(td["next", "mobile", "reward"][:, 0, :, 0].numpy(), rew["mobile"],
                               rtol=1e-6)
    # a partial reset starts over only the masked envs
    env.reset()
    env.rand_step()
    k_before = env.batch.core.k.copy()
    mask = torch.zeros(1024, 1, dtype=torch.bool)
    mask[3] = True
    from tensordict import TensorDict

    env.reset(TensorDict({"_reset": mask}, batch_size=[1024]))
    assert env.batch.core.k[3] == 0 and np.array_equal(np.delete(env.batch.core.k, 3),
                                                        np.delete(k_before, 3))


# ------------------------------------------------------------------ robot failure
def test_a_failed_robot_locks_its_winch_and_the_others_go_on():
    import gymnasium as gym

    env = gym.make("cable_envs/CableTransport-v0", scenario="mixed", failure_prob=1.0,
                   trajectory_length=30).unwrapped
    env.reset(seed=3)
    c = env.core
    at, robot = int(c.fail_at[0]), int(c.failed_robot[0])
    sl = c._movable_slices[robot]
    assert 0 <= at < 29
    rng = np.random.default_rng(0)
    prev = c.q[0].copy()
    for t in range(29):
        *_, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        q = info["q"]
        if t >= at:  # from its failure step on, its coordinates stay
            np.testing.assert_array_equal(q[sl], prev[sl])
            assert info["failed_robot"] == c.scenario.movable_robots[robot].name
        else:
            assert info["failed_robot"] is None
        prev = q
    others = [i for i in range(4) if i not in range(sl.start, sl.stop)]
    assert np.abs(q[others] - c.q_start[0][others]).max() > 0  # the rest still moved
    # the motion term counts no move of the locked robot
    assert info["motion"] == pytest.approx(np.abs(c.dq[0]).sum())


def test_failures_are_seeded_and_absent_by_default():
    import gymnasium as gym

    draws = []
    for _ in range(2):
        v = gym.make_vec("cable_envs/CableTransport-v0", num_envs=8, failure_prob=0.5,
                         vectorization_mode="vector_entry_point", scenario="paper")
        v.reset(seed=0)
        draws.append((v.unwrapped.core.fail_at.copy(), v.unwrapped.core.failed_robot.copy()))
    np.testing.assert_array_equal(draws[0][0], draws[1][0])
    assert 0 < (draws[0][0] >= 0).sum() < 8  # about half the episodes lose a robot
    plain = gym.make_vec("cable_envs/CableTransport-v0", num_envs=8, scenario="paper",
                         vectorization_mode="vector_entry_point")
    plain.reset(seed=0)
    assert np.all(plain.unwrapped.core.fail_at == -1)
    with pytest.raises(ValueError, match=r"CableTransport: failure_prob must be a number in \[0, 1\]"):
        gym.make("cable_envs/CableTransport-v0", failure_prob=1.5)


def test_the_batch_and_transport_v0_agree_with_failures():
    vec = transport_v0.vector_env(2, scenario="mixed", failure_prob=1.0, trajectory_length=12)
    pars = [transport_v0.parallel_env(scenario="mixed", failure_prob=1.0, trajectory_length=12)
            for _ in range(2)]
    obs, _ = vec.reset(seed=[4, 5])
    for i, p in enumerate(pars):
        p.reset(seed=4 + i)
    rng = np.random.default_rng(1)
    failed_any = False
    for _ in range(20):
        acts = {g: rng.uniform(-1, 1, (2, *sp.shape)).astype(np.float32)
                for g, sp in vec.action_spaces.items()}
        obs, rew, _, _, info = vec.step(acts)
        for i, p in enumerate(pars):
            pa = {a: acts[g][i, j] for g, names in vec.groups.items() for j, a in enumerate(names)}
            po, pr, pt, _, pinfo = p.step(pa)
            assert rew["gantry"][i, 0] == pr["gantry_0"]
            seen = info["final_observation"] if pt["gantry_0"] else obs  # the batch reset it
            for g, names in vec.groups.items():
                for j, a in enumerate(names):
                    np.testing.assert_array_equal(seen[g][i, j], po[a])
            if pt["gantry_0"]:
                p.reset()  # the batch reset env i already, from the same generator
            else:
                assert vec.core.fail_at[i] == p.core.fail_at[0]
            failed_any = failed_any or any(v.get("failed", False) for v in pinfo.values())
    assert failed_any  # a robot did fail (and the two agreed after it)


# ------------------------------------------------------------------ observation settings
def test_neighbours_see_the_nearest_robots_cables_and_the_batch_agrees():
    p = transport_v0.parallel_env(scenario="mobile", neighbours=2, trajectory_length=10)
    obs, _ = p.reset(seed=1)
    s = p.scenario
    w = s.winch_positions(s.q_mid)
    c = p.core
    for i, a in enumerate(p.possible_agents):
        names = p.observation_names[a]
        near = np.argsort([np.hypot(*(w[o] - w[i])) if o != i else np.inf for o in range(4)])[:2]
        for o in near:
            r = s.robots[o].name
            k = names.index(f"cable_length_{r}")
            assert obs[a][k] == np.float32(c.lengths[0, o])
        far = [o for o in range(4) if o != i and o not in near]
        assert all(f"cable_length_{s.robots[o].name}" not in names for o in far)
    vec = transport_v0.vector_env(1, scenario="mobile", neighbours=2, trajectory_length=10)
    vobs, _ = vec.reset(seed=[1])
    for j, a in enumerate(vec.groups["mobile"]):
        np.testing.assert_array_equal(vobs["mobile"][0, j], obs[a])
    with pytest.raises(ValueError, match="neighbours applies to obs_mode='local'"):
        transport_v0.parallel_env(obs_mode="global", neighbours=1)


# ------------------------------------------------------------------ random starts
def test_random_starts_are_the_benchmarks_draw_seeded_and_absent_by_default():
    """``random_starts`` starts a share of episodes from a configuration drawn as the
    benchmark's cases of seed s > 0 are (:meth:`Problem.draw_start`), from the episode's
    own generator; without it a reset draws nothing, and a reset's ``initial_positions``
    wins."""
    import gymnasium as gym

    env = gym.make("cable_envs/GantryTransport-v0", random_starts=1.0).unwrapped
    env.reset(seed=3)
    q = env.core.q[0].copy()
    # the same draw by hand: the reset's generator after its trajectory draw
    plain = gym.make("cable_envs/GantryTransport-v0").unwrapped
    plain.reset(seed=3)
    rng = np.random.default_rng(3)
    plain.core.draw_trajectories([rng])
    assert rng.random() < 1.0  # the share's draw
    np.testing.assert_array_equal(q, plain.core.problem.draw_start(rng))
    lo, hi = env.core.scenario.base_bounds
    assert np.all((q >= lo) & (q <= hi)) and not np.allclose(q, plain.core.q[0])
    np.testing.assert_array_equal(plain.core.q[0], plain.core.scenario.q_mid)
    env.reset(seed=3)
    np.testing.assert_array_equal(env.core.q[0], q)  # seeded
    env.reset(seed=3, options={"initial_positions": np.full(4, 0.25)})
    np.testing.assert_array_equal(env.core.q[0], np.full(4, 0.25))
    # a share: some of a batch's episodes start mid-stroke, some elsewhere
    v = gym.make_vec("cable_envs/GantryTransport-v0", num_envs=16, random_starts=0.5,
                     vectorization_mode="vector_entry_point")
    v.reset(seed=0)
    mid = np.all(v.unwrapped.core.q == v.unwrapped.core.scenario.q_mid, axis=1)
    assert 0 < mid.sum() < 16
    with pytest.raises(ValueError, match=r"GantryTransport: random_starts must be a number in \[0, 1\]"):
        gym.make("cable_envs/GantryTransport-v0", random_starts=1.5)
