"""Distillation ([pretrain] teacher): labels, who drives, observation checks, the fit."""

from __future__ import annotations

import numpy as np
import pytest

from cable_envs.multi.transport_v0 import pad
from training.base.paths import POLICY_DIR, resolve_policy_file
from training.base.policy_file import load_bundle
from training.runs.distil import check_same_observation, teacher_rollouts
from training.runs.imitation import _demo_env, _demo_paths

from .test_training import tiny


def _paths(cfg, n=2):
    cfg.pretrain.demos = n
    return _demo_paths(cfg, _demo_env(cfg).core)


@pytest.mark.parametrize("config,teacher", [("ppo_bc", "ppo_bc"),
                                            ("ma_shared_bc", "ma_shared_bc"),
                                            ("ma_independent", "ma_independent")])
def test_labels_are_the_teachers_actions_on_the_states_it_visits(config, teacher):
    cfg = tiny(config)
    bundle = load_bundle(POLICY_DIR / f"{teacher}.zip")
    data = teacher_rollouts(cfg, bundle, _paths(cfg))
    T = cfg.env["trajectory_length"]
    agents = _demo_env(cfg).possible_agents if cfg.mode != "single" else ["shared"]
    keys = ["shared"] if cfg.mode != "independent" else agents
    assert sorted(data) == sorted(keys)
    teachers = dict(zip(keys, bundle.actors.values()))  # a file's actors are in agent order
    for key in keys:
        obs, act = data[key]
        per_path = 1 if cfg.mode == "independent" or cfg.mode == "single" else len(agents)
        assert obs.shape[0] == act.shape[0] == 2 * (T - 1) * per_path
        # the float64 numpy reference of the teacher's network, not the kernel that labelled
        actor = teachers[key]
        ref = actor.reference(pad(obs, actor.packed.obs_dim))
        np.testing.assert_allclose(act, ref[:, : act.shape[1]], atol=2e-5)
        assert np.abs(act).max() <= 1.0 and np.abs(act).max() > 0.05  # it does act


def test_a_student_equal_to_its_teacher_visits_its_states_and_another_does_not():
    cfg = tiny("ma_shared_bc")
    bundle = load_bundle(POLICY_DIR / "ma_shared_bc.zip")
    paths = _paths(cfg)
    driven = teacher_rollouts(cfg, bundle, paths)["shared"]
    same = teacher_rollouts(cfg, bundle, paths, {"shared": bundle.actors["shared"].packed})
    np.testing.assert_array_equal(same["shared"][0], driven[0])
    np.testing.assert_array_equal(same["shared"][1], driven[1])

    def still(obs):  # a student that never moves: other states, the teacher still labels
        return np.zeros((len(obs), 1), np.float32)

    obs, act = teacher_rollouts(cfg, bundle, paths, {"shared": still})["shared"]
    assert obs.shape == driven[0].shape and not np.allclose(obs, driven[0])
    np.testing.assert_allclose(act, bundle.actors["shared"].reference(obs), atol=2e-5)
    q_col = _demo_env(cfg).observation_names["gantry_0"].index("l1_A")  # its own carriage
    first = obs[0::4][:, q_col]  # stays where it started
    np.testing.assert_allclose(first[: cfg.env["trajectory_length"] - 1], first[0], atol=1e-6)


def test_a_centralised_teacher_labels_each_robot_with_its_share_of_the_team_action():
    cfg = tiny("ma_shared_bc")  # the same observation options as ppo_bc
    bundle = load_bundle(POLICY_DIR / "ppo_bc.zip")
    check_same_observation(bundle, cfg, bundle.path, "pretrain.teacher")
    obs, act = teacher_rollouts(cfg, bundle, _paths(cfg))["shared"]
    # the same paths in the single-agent env, driven by the same teacher: its observations
    # are the team's, its actions every robot's at once
    single = tiny("ppo_bc")
    single.env.update({k: cfg.env[k] for k in ("horizon", "obs_include", "action_mode",
                                                "random_starts")})  # the same paths and starts
    team_obs, team_act = teacher_rollouts(single, bundle, _paths(single))["shared"]
    np.testing.assert_array_equal(act.reshape(-1, 4), team_act)  # robot i: coordinate i
    np.testing.assert_allclose(team_act, bundle.actors["shared"].reference(team_obs), atol=2e-5)
    pose = [0, 1, 2]  # every robot's local observation starts with the payload's pose
    np.testing.assert_array_equal(obs[0::4][:, pose], team_obs[:, pose])


def test_a_teacher_that_sees_another_observation_is_refused():
    bundle = load_bundle(POLICY_DIR / "ma_shared_bc.zip")
    with pytest.raises(ValueError, match="is a 'shared' policy and the config trains mode "
                                         "'single': a single-agent policy sees the team's"):
        check_same_observation(bundle, tiny("ppo_bc"), bundle.path, "pretrain.teacher")
    bundle = load_bundle(POLICY_DIR / "ppo_bc.zip")
    cfg = tiny("ppo_bc")
    cfg.env["horizon"] = 7
    with pytest.raises(ValueError, match="pretrain.teacher: .*ppo_bc.zip was trained with env "
                                         "horizon = 20, the config has 7"):
        check_same_observation(bundle, cfg, bundle.path, "pretrain.teacher")


def test_a_shipped_policy_is_named_by_its_name():
    assert resolve_policy_file("ppo_bc") == POLICY_DIR / "ppo_bc.zip"
    assert resolve_policy_file("training/policies/ppo_bc.zip").samefile(POLICY_DIR / "ppo_bc.zip")
    with pytest.raises(FileNotFoundError, match=r"no policy file 'nope.zip' .*'ppo_bc'"):
        resolve_policy_file("nope.zip")


def test_a_policy_in_a_sub_folder_is_named_by_its_relative_path(tmp_path, monkeypatch):
    import training.base.paths as paths

    (tmp_path / "teachers").mkdir()
    (tmp_path / "teachers" / "big.zip").write_bytes(b"")
    (tmp_path / "top.zip").write_bytes(b"")
    monkeypatch.setattr(paths, "POLICY_DIR", tmp_path)
    monkeypatch.chdir(tmp_path.parent)  # no relative path from here names the files
    assert paths.resolve_policy_file("teachers/big") == tmp_path / "teachers" / "big.zip"
    assert paths.resolve_policy_file("training/policies/teachers/big.zip") == \
        tmp_path / "teachers" / "big.zip"
    assert paths.shipped_policy_names() == ["teachers/big", "top"]
    for bad in ("big", "../teachers/big", "teachers/../../x"):  # never outside the folder
        with pytest.raises(FileNotFoundError, match=r"'teachers/big', 'top'\]"):
            paths.resolve_policy_file(bad)


def test_distillation_fits_the_student_to_the_teacher_with_dagger(tmp_path):
    from training.base.algos import actor_of
    from training.base.policy_file import obs_norm_stats
    from training.runs.train import Trainer
    from training.runs.warm_start import warm_start

    cfg = tiny("ma_shared_bc")
    cfg.pretrain.teacher = "ma_shared_bc"
    cfg.pretrain.demos, cfg.pretrain.epochs, cfg.pretrain.dagger_rounds = 3, 40, 2
    cfg.policy.actor_arch = [16, 16]  # smaller than the shipped 48 x 48 teacher
    bundle = load_bundle(POLICY_DIR / "ma_shared_bc.zip")
    obs, act = teacher_rollouts(cfg, bundle, _paths(cfg, 3))["shared"]
    lines: list[str] = []
    t = Trainer(cfg, tmp_path, progress=False, log=lines.append)
    t.build_models()
    fresh = actor_of(t.models["shared"]).packed  # before any fit: no normalisation yet
    before = float(np.mean((fresh(obs) - act) ** 2))
    warm_start(t)
    student = actor_of(t.models["shared"], obs_norm_stats(t.vecnorms["shared"]))
    assert student.packed.dims[1:-1] == [16, 16]
    after = float(np.mean((student(obs) - act) ** 2))
    assert after < 0.5 * before, (before, after)
    assert any("distilling" in x and "48x48" in x for x in lines)
    rounds = [x for x in lines if "DAgger round" in x]
    T = cfg.env["trajectory_length"]
    assert len(rounds) == 2 and f"{3 * (T - 1) * 4} states of its own" in rounds[0]
    assert f"{3 * 3 * (T - 1) * 4} in all" in rounds[1]


def test_a_team_describing_teacher_is_checked_by_what_its_robots_see():
    bundle = load_bundle(POLICY_DIR / "any_team_bc.zip")
    assert bundle.env_config.horizon == 20  # its env options hold the multi-agent "describe"
    check_same_observation(bundle, tiny("any_team_bc"), bundle.path, "pretrain.teacher")
    with pytest.raises(ValueError, match="trained with env describe = True, the config has None"):
        check_same_observation(bundle, tiny("ma_shared_bc"), bundle.path, "pretrain.teacher")
