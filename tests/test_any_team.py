"""One policy for any team (issue 27.3): drawn teams, the team-describing observation, a
[teams] training run and its policy on teams it never saw."""

import math
import warnings

import numpy as np
import pytest
import tomllib

from cable_envs.envs.describe import DESCRIPTION_SIZE, description_names, robot_descriptions
from cable_envs.model import load_scenario
from cable_envs.model.random_team import random_team, random_team_table, random_team_toml
from cable_envs.multi import transport_v0

OBS = ["pose", "path", "q", "cables", "tf", "probe", "ahead"]


# ------------------------------------------------------------------ drawn teams
def test_a_drawn_team_is_a_pure_function_of_its_seed():
    a, b = random_team(7), load_scenario("random:7")
    assert a.fingerprint() == b.fingerprint()
    assert random_team(8).fingerprint() != a.fingerprint()


def test_drawn_teams_follow_the_documented_distribution():
    sizes, kinds = set(), {}
    for seed in range(60):
        s = random_team(seed)
        sizes.add(s.num_robots)
        for r in s.robots:
            kinds[r.kind] = kinds.get(r.kind, 0) + 1
        assert 4 <= s.num_robots <= 6
        assert sum(r.kind != "fixed" for r in s.robots) >= 2
        # accepted only where the team holds the payload at the centre, every robot mid-range
        assert s.tension_factor(np.zeros(3), s.q_mid)[0] >= 0.05
        # every winch on the frame (an edge: |x| = 1 or |y| = 1 for rails and fixed winches)
        w = s.winch_positions(s.q_mid)
        assert np.all(np.abs(w) <= 1.0 + 1e-9)
        assert len(np.unique(s.attachments.round(9), axis=0)) == s.num_robots  # one vertex each
    assert sizes == {4, 5, 6}
    # a kept team holds where the paths go: closure at mid-range or one of 511 fresh
    # configurations for most poses x, y in {-0.3, 0, 0.3}, phi in {-0.5, 0, 0.5} (the
    # generator asks 85% of its own 64 samples; fresh ones find a pose or two fewer where
    # the closed region is small)
    rng = np.random.default_rng(5)
    poses = np.array([(x, y, p) for x in (-0.3, 0, 0.3) for y in (-0.3, 0, 0.3)
                      for p in (-0.5, 0, 0.5)])
    for seed in range(8):
        s = random_team(seed)
        lo, hi = s.q_bounds
        q = np.vstack([s.q_mid, lo + (hi - lo) * rng.random((511, len(lo)))])
        held = [np.max(s.tension_factor(np.tile(p, (512, 1)), q)) > 0 for p in poses]
        assert np.mean(held) >= 0.75
    assert set(kinds) == {"gantry", "mobile", "fixed"}
    assert kinds["gantry"] > kinds["mobile"] > kinds["fixed"]  # 0.45 > 0.35 > 0.2


def test_a_drawn_team_saved_as_toml_loads_as_the_same_team(tmp_path):
    path = tmp_path / "team.toml"
    path.write_text(random_team_toml(11))
    assert tomllib.loads(path.read_text()) == random_team_table(11)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert load_scenario(path).fingerprint() == random_team(11).fingerprint()


def test_a_drawn_teams_tf_agrees_with_highs_and_its_pulling_map_with_the_winches():
    """The model on drawn teams (4 to 6 cables, every kind): the env kernels' TF against
    scipy's HiGHS, and each pulling-map column against the winch and attachment points."""
    from cable_envs.model import tension_factor

    from .conftest import random_configs

    for seed in (0, 1, 2, 3):
        s = random_team(seed)
        poses, base = random_configs(s, 300, seed=seed, spread=0.3)
        poses[:, 2] *= 0.3
        P = s.pulling_map(poses, base)
        ours, highs = tension_factor(P), tension_factor(P, method="highs")
        assert np.array_equal(ours > 0, highs > 0)
        np.testing.assert_allclose(ours, highs, atol=1e-7)
        ours_env = s.tension_factor(poses, base)
        np.testing.assert_allclose(ours_env, ours, atol=1e-9)
        # column j in the payload frame: the unit cable direction from the attachment to the
        # winch, and its moment about the COM (paper eq. 10-12)
        k = 5
        w = s.winch_positions(base[k])
        c, sn = np.cos(poses[k, 2]), np.sin(poses[k, 2])
        R = np.array([[c, -sn], [sn, c]])
        a = s.attachments
        u = (w - (poses[k, :2] + a @ R.T)) @ R  # world direction, then R^T
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        np.testing.assert_allclose(P[k, :2].T, u, atol=1e-9)
        np.testing.assert_allclose(P[k, 2], a[:, 0] * u[:, 1] - a[:, 1] * u[:, 0], atol=1e-9)


def test_the_first_familys_teams_are_the_ones_any_team_bc_trained_on():
    """``random:<seed>`` stays bit for bit what the shipped any_team_bc trained and was
    validated on (its training and validation teams, and two held-out ones), whatever other
    families are added: the digest of their tables, taken when the arm family came."""
    import hashlib
    import json

    seeds = [*range(64), *range(100_000, 100_008), 1_000_000, 1_000_001]
    text = json.dumps([random_team_table(s) for s in seeds], sort_keys=True)
    assert hashlib.sha256(text.encode()).hexdigest() == _RANDOM_TABLES_SHA256
    assert random_team_table(3) == random_team_table(3, "random")


_RANDOM_TABLES_SHA256 = "f7c806c9eb8c14742aa61881786270b999557f23b43b434697085adc035225e8"


def _tips(s, n=9):
    """Every arm's winch at n angles across its range, the others mid-range."""
    lo, hi = s.q_bounds
    out = []
    for i, r in enumerate(s.robots):
        if r.kind == "arm":
            j = s.robot_slices[i].start
            for a in np.linspace(lo[j], hi[j], n):
                q = s.q_mid.copy()
                q[j] = a
                out.append(s.winch_positions(q)[i])
    return np.array(out)


def test_the_arm_family_draws_arms_inside_the_frame_as_documented():
    from cable_envs.model.random_team import RANDOM_FAMILIES

    kinds, with_arm = {}, 0
    for seed in range(60):
        s = random_team(seed, "random_arms")
        assert s.name == f"random_arms{seed}"
        assert 4 <= s.num_robots <= 6 and sum(r.kind != "fixed" for r in s.robots) >= 2
        assert s.tension_factor(np.zeros(3), s.q_mid)[0] >= 0.05
        for r in s.robots:
            kinds[r.kind] = kinds.get(r.kind, 0) + 1
        if any(r.kind == "arm" for r in s.robots):
            with_arm += 1
            tips = _tips(s)
            assert np.all(np.abs(tips) <= 1.0 + 1e-9)  # every tip on its arc inside the frame
            w = s.winch_positions(s.q_mid)
            for i, r in enumerate(s.robots):
                if r.kind == "arm":  # mid-range: the link points at the centre
                    pivot = np.array([r.px, r.py])
                    assert np.linalg.norm(w[i]) < np.linalg.norm(pivot)
                    np.testing.assert_allclose(np.linalg.norm(w[i] - pivot), r.length)
                    assert 0.35 <= r.length <= 0.6
    assert set(kinds) == set(RANDOM_FAMILIES["random_arms"]) == {"gantry", "mobile", "arm", "fixed"}
    assert with_arm >= 40  # P(no arm in a team) is 0.75^m before the acceptance test
    # a team's numbers differ from its namesake in the first family (its own stream)
    assert random_team_table(5, "random_arms") != random_team_table(5)


def test_an_arm_teams_tf_agrees_with_highs_and_its_pulling_map_with_the_winches():
    """Drawn arm teams (a winch not affine in its variable) through the env kernels, against
    scipy's HiGHS on the pulling map built from the winch and attachment points."""
    from cable_envs.model import tension_factor

    from .conftest import random_configs

    for seed in (0, 1, 2):
        s = random_team(seed, "random_arms")
        assert any(r.kind == "arm" for r in s.robots)
        poses, base = random_configs(s, 300, seed=seed, spread=0.3)
        poses[:, 2] *= 0.3
        P = s.pulling_map(poses, base)
        np.testing.assert_allclose(tension_factor(P), tension_factor(P, method="highs"), atol=1e-7)
        np.testing.assert_allclose(s.tension_factor(poses, base), tension_factor(P), atol=1e-9)
        k = 7
        w = s.winch_positions(base[k])
        c, sn = np.cos(poses[k, 2]), np.sin(poses[k, 2])
        R = np.array([[c, -sn], [sn, c]])
        u = (w - (poses[k, :2] + s.attachments @ R.T)) @ R
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        np.testing.assert_allclose(P[k, :2].T, u, atol=1e-9)


def test_an_arm_team_loads_by_name_saves_as_toml_and_is_described(tmp_path, capsys):
    from cable_cli.main import main
    from training.evaluation.any_team import expand_teams

    a = load_scenario("random_arms:4")
    assert a.fingerprint() == random_team(4, "random_arms").fingerprint()
    path = tmp_path / "team.toml"
    path.write_text(random_team_toml(4, "random_arms"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert load_scenario(path).fingerprint() == a.fingerprint()
    assert main(["team", "random_arms:4"]) == 0
    assert tomllib.loads(capsys.readouterr().out) == random_team_table(4, "random_arms")
    assert expand_teams(["random_arms:3-5", "paper"]) == ["random_arms:3", "random_arms:4",
                                                          "random_arms:5", "paper"]
    with pytest.raises(ValueError, match="random_arms:<a>-<b>"):
        expand_teams(["random_arms:5-3"])
    # every arm is told as one: the arm one-hot, its winch at both ends of its range
    seed = next(k for k in range(20) if any(r.kind == "arm" for r in random_team(k, "random_arms").robots))
    s = random_team(seed, "random_arms")
    col = {n: i for i, n in enumerate(description_names())}
    d = robot_descriptions(s, 0.5)
    movable = [i for i, r in enumerate(s.robots) if r.kind != "fixed"]
    lo, hi = s.q_bounds
    for row, i in zip(d, movable):
        r = s.robots[i]
        assert row[col["kind_arm"]] == (r.kind == "arm")
        if r.kind == "arm":
            j = s.robot_slices[i].start
            for end, v in (("lo", lo[j]), ("hi", hi[j])):
                q = s.q_mid.copy()
                q[j] = v
                np.testing.assert_allclose(row[[col[f"reach0_{end}_x"], col[f"reach0_{end}_y"]]],
                                           s.winch_positions(q)[i], atol=1e-6)
    env = transport_v0.parallel_env(scenario=f"random_arms:{seed}", describe=True, obs_include=OBS)
    obs, _ = env.reset(seed=0)
    assert all(env.observation_space(k).contains(o) for k, o in obs.items())


@pytest.mark.parametrize("name", ["random_arms:x", "random_arms:", "random_arms:-2"])
def test_a_bad_arm_team_name_is_named(name):
    with pytest.raises(ValueError, match="'random_arms:<seed>'"):
        load_scenario(name)


def test_the_team_seed_ranges_never_meet():
    from training.protocol.seeds import TEAM_SEED_RANGES

    spans = sorted(TEAM_SEED_RANGES.values())
    assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:]))


@pytest.mark.parametrize("name, match", [("random:x", "random:<seed>"),
                                         ("random:-1", "random:<seed>"),
                                         ("random:", "random:<seed>")])
def test_a_bad_drawn_team_name_is_named(name, match):
    with pytest.raises(ValueError, match=match):
        load_scenario(name)


def test_the_team_command_prints_a_drawn_team_and_draws_teams(tmp_path, capsys):
    from cable_cli.main import main

    assert main(["team", "random:4"]) == 0
    assert tomllib.loads(capsys.readouterr().out) == random_team_table(4)
    assert main(["team", "mixed", "random:4", "--png", str(tmp_path / "t.png")]) == 0
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["team", "random:four"]) == 2
    assert "random:<seed>" in capsys.readouterr().err


# ------------------------------------------------------------------ the description
def test_the_description_holds_each_robots_geometry():
    s = load_scenario("mixed")
    d = robot_descriptions(s, 0.5)
    names = description_names()
    assert d.shape == (3, DESCRIPTION_SIZE) == (3, len(names))
    col = {n: i for i, n in enumerate(names)}
    a, b, c = d  # gantry A, mobile base B, gantry C (the fixed winch D is not an agent)
    assert a[col["kind_gantry"]] == 1 and a[col["kind_mobile"]] == 0
    assert b[col["kind_mobile"]] == 1
    # mixed.toml: A's rail from (-0.5, -1) along +x, 1 m; B's strip x in [0.8, 1], y in [-0.6, 0.6]
    np.testing.assert_allclose(a[[col["reach0_lo_x"], col["reach0_lo_y"], col["reach0_hi_x"],
                                  col["reach0_hi_y"]]], [-0.5, -1.0, 0.5, -1.0], atol=1e-6)
    assert np.all(a[[col[f"reach1_{e}"] for e in ("lo_x", "lo_y", "hi_x", "hi_y")]] == 0)
    np.testing.assert_allclose(b[[col["reach0_lo_x"], col["reach0_hi_x"], col["reach1_lo_y"],
                                  col["reach1_hi_y"]]], [0.8, 1.0, -0.6, 0.6], atol=1e-6)
    np.testing.assert_allclose(b[[col["reach0_lo_y"], col["reach1_lo_x"]]], [0.0, 0.9], atol=1e-6)
    np.testing.assert_allclose(a[[col["attach_x"], col["attach_y"]]], s.attachments[0], atol=1e-6)
    assert a[col["rate0"]] == 1 and a[col["rate1"]] == 0
    assert math.isclose(a[col["team_size"]], 4 / 6, rel_tol=1e-6)
    # A (bottom) sees, counter-clockwise: B (right), C (top), D (left, fixed), then nothing
    w = s.winch_positions(s.q_mid)
    for i, (j, movable) in enumerate([(1, 1), (2, 1), (3, 0)]):
        got = a[[col[f"other{i}_{e}"] for e in ("present", "movable", "winch_x", "winch_y",
                                                  "attach_x", "attach_y")]]
        np.testing.assert_allclose(got, [1, movable, *w[j], *s.attachments[j]], atol=1e-6)
    assert np.all(a[[col[n] for n in names if n.startswith("other3_")]] == 0)


def test_every_team_observes_one_size_and_the_padding_is_zero():
    sizes = set()
    for name in ("paper", "mixed", "mobile", "paper6", "random:3", "random:4"):
        env = transport_v0.parallel_env(scenario=name, describe=True, obs_include=OBS)
        obs, _ = env.reset(seed=1)
        plain = transport_v0.parallel_env(scenario=name, obs_include=OBS)
        ref, _ = plain.reset(seed=1)
        for a, o in obs.items():
            sizes.add(o.shape)
            assert env.observation_space(a).contains(o)
            names = env.observation_names[a]
            pads = [i for i, n in enumerate(names) if n == "pad"]
            assert np.all(o[pads] == 0)
            # the dynamic columns are the plain local observation's, in the same order
            kept = [n for n in names if n != "pad" and n not in description_names()]
            pn = plain.observation_names[a]
            np.testing.assert_array_equal(o[[names.index(n) for n in kept]],
                                          ref[a][[pn.index(n) for n in kept]])
        assert env.padded_sizes[1] == 2
    assert len(sizes) == 1


def test_the_described_batch_equals_the_parallel_env_step_for_step():
    batch = transport_v0.vector_env(2, scenario="random:5", describe=True, obs_include=OBS,
                                    trajectory_length=10)
    envs = [transport_v0.parallel_env(scenario="random:5", describe=True, obs_include=OBS,
                                      trajectory_length=10) for _ in range(2)]
    bo, _ = batch.reset(seed=3)
    pos = [e.reset(seed=3 + i)[0] for i, e in enumerate(envs)]
    rng = np.random.default_rng(0)
    for _ in range(5):
        for g, names in batch.groups.items():
            for j, a in enumerate(names):
                for i in range(2):
                    np.testing.assert_array_equal(bo[g][i, j], pos[i][a])
        acts = {g: rng.uniform(-1, 1, (2, *batch.action_spaces[g].shape)) for g in batch.groups}
        bo, *_ = batch.step(acts)
        for i, e in enumerate(envs):
            pos[i] = e.step({a: acts[g][i, j] for g, names in batch.groups.items()
                             for j, a in enumerate(names)})[0]


def test_the_described_env_passes_the_pettingzoo_suite():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(transport_v0.parallel_env(scenario="random:2", describe=True,
                                                trajectory_length=20), num_cycles=30)


@pytest.mark.parametrize("kw, match", [
    ({"describe": True, "obs_mode": "global"}, "describe applies to obs_mode='local'"),
    ({"describe": "yes"}, "describe must be True or False"),
    ({"describe": True, "scenario": "masts8"}, "planar"),
])
def test_bad_describe_options_are_named(kw, match):
    with pytest.raises(ValueError, match=match):
        transport_v0.parallel_env(**kw)


# ------------------------------------------------------------------ training on many teams
pytest.importorskip("stable_baselines3")


def _teams_cfg(**teams):
    from training.base.config import load_config

    cfg = load_config("teachers/any_team_bc", total_timesteps=256, n_envs=1)  # trajopt clone
    cfg.env["trajectory_length"] = 12
    cfg.eval.every = cfg.checkpoint.every = 128
    cfg.eval.trajectories = ["validation:0"]
    cfg.policy.net_arch, cfg.policy.actor_arch = [16, 16], [8]
    cfg.pretrain.demos, cfg.pretrain.hard_demos, cfg.pretrain.epochs = 2, 0, 2
    cfg.pretrain.expert, cfg.pretrain.expert_rivals = "greedy", []
    cfg.pretrain.plan_cache = ""
    cfg.teams.train, cfg.teams.validation = teams.get("train", [0, 2]), [100_000, 100_001]
    cfg.teams.family = "random"  # one family: two teams keep the run small
    cfg.algo_kwargs.update(n_steps=16, batch_size=32, n_epochs=2)
    return cfg


@pytest.mark.parametrize("edit, match", [
    ("[teams]\ntrain = [0, 2]\nvalidation = [0, 1]\n", r"teams.validation .*\[100000, 200000\)"),
    ("[teams]\ntrain = [100000, 100002]\nvalidation = [100000, 100001]\n", "teams.train"),
    ("[teams]\ntrain = [0, 2]\n", "needs both train and validation"),
])
def test_bad_teams_tables_are_named(tmp_path, edit, match):
    from training.base.config import CONFIG_DIR, ConfigError, load_config

    text = (CONFIG_DIR / "teachers" / "any_team_bc.toml").read_text()
    head, _, tail = text.partition("[teams]")
    tail = tail.split("[checkpoint]", 1)[1]
    path = tmp_path / "bad.toml"
    path.write_text(head + edit + "\n[checkpoint]" + tail)
    with pytest.raises(ConfigError, match=match):
        load_config(path)


def test_a_teams_family_names_its_teams_and_a_bad_one_is_named(tmp_path):
    from training.base.config import CONFIG_DIR, ConfigError, load_config

    cfg = load_config("teachers/any_team_bc")  # the shipped recipe: both families
    assert cfg.teams.families == ["random", "random_arms"]
    assert cfg.team_names("validation")[::8] == ["random:100000", "random_arms:100000"]
    text = (CONFIG_DIR / "teachers" / "any_team_bc.toml").read_text()
    text = "\n".join(x for x in text.split("\n") if not x.startswith("family ="))
    path = tmp_path / "arms.toml"
    path.write_text(text)
    assert load_config(path).teams.families == ["random"]  # the default
    for family, ok in (("random_arms", True), ("arms", False)):
        path.write_text(text.replace("[teams]\n", f'[teams]\nfamily = "{family}"\n', 1))
        if ok:
            names = load_config(path).team_names("train")
            assert names[:2] == ["random_arms:0", "random_arms:1"] and len(names) == 64
        else:
            with pytest.raises(ConfigError, match=r"teams.family .*random_arms.*'arms'"):
                load_config(path)
    # a list: each family's teams over the same seed ranges, family by family
    path.write_text(text.replace("[teams]\n", '[teams]\nfamily = ["random", "random_arms"]\n', 1))
    cfg = load_config(path)
    names = cfg.team_names("train")
    assert len(names) == 128 and names[63] == "random:63" and names[64] == "random_arms:0"
    assert cfg.team_names("validation")[8] == "random_arms:100000"
    for bad in ('[]', '["random", "random"]', '["random", "arms"]', '[1]'):
        path.write_text(text.replace("[teams]\n", f"[teams]\nfamily = {bad}\n", 1))
        with pytest.raises(ConfigError, match=r"teams.family .*a list of distinct"):
            load_config(path)


def test_teams_need_the_described_observation_and_no_scenario(tmp_path):
    from training.base.config import CONFIG_DIR, ConfigError, load_config

    text = (CONFIG_DIR / "teachers" / "any_team_bc.toml").read_text()
    line = "\ndescribe = true"
    for old, new, match in [(line, "\ndescribe = false", "needs env.describe"),
                            (line, line + '\nscenario = "paper"', "env.scenario must be unset"),
                            ('mode = "shared"', 'mode = "single"', "env.describe")]:
        path = tmp_path / "bad.toml"
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(ConfigError, match=match):
            load_config(path)


def test_the_demonstrations_are_dealt_out_over_the_teams():
    from training.runs.imitation import _demo_paths

    cfg = _teams_cfg()
    cfg.pretrain.demos, cfg.pretrain.hard_demos = 7, 3
    core = transport_v0.parallel_env(scenario="random:0", describe=True,
                                     trajectory_length=12).core
    whole = [seed for _, seed, _ in _demo_paths(cfg, core)]
    shares = [[seed for _, seed, _ in _demo_paths(cfg, core, (i, 3))] for i in range(3)]
    assert sorted(sum(shares, [])) == sorted(whole) and len(set(whole)) == 10


def test_a_teams_run_gives_one_policy_that_acts_for_teams_it_never_saw(tmp_path):
    from agents import make_task, rollout
    from cable_envs.multi.sb3 import SB3TeamsVecEnv
    from training.base.policy_file import load_bundle, planner_from_file
    from training.evaluation.benchmark import load_policies
    from training.runs.runners import RUNNERS
    from training.runs.train import train

    cfg = _teams_cfg()
    venv = RUNNERS["shared"].raw_env(cfg, "shared", None)
    assert isinstance(venv, SB3TeamsVecEnv)
    agents = [len(transport_v0.parallel_env(scenario=f"random:{s}").possible_agents)
              for s in (0, 1)]
    assert venv.num_envs == sum(agents)
    o = venv.reset()
    assert o.shape == (venv.num_envs, venv.observation_space.shape[0])
    train(cfg, tmp_path, progress=False, log=lambda *a: None)
    meta = load_bundle(tmp_path / "policy.zip").meta
    assert meta["teams"] == {"family": ["random"], "train": [0, 2], "validation": [100_000, 100_001]}
    assert meta["scenario_fingerprint"] is None and meta["env"]["describe"] is True
    for team in ("paper", "mixed", "mobile"):  # built-in teams, never trained on
        res = rollout(planner_from_file(tmp_path / "policy.zip"),
                      make_task("line", team, T=12))
        assert np.isfinite(res.metrics.mean_tf) and -1.0 <= res.metrics.mean_tf <= 1.0
    # the benchmark offers it on any planar team, not on a spatial one
    notes: list[str] = []
    assert "policy" in load_policies(tmp_path, load_scenario("mixed"), notes.append)
    assert load_policies(tmp_path, load_scenario("masts8"), notes.append) == {}
    assert any("planar" in n for n in notes)
    # the report, team by team: the policy beside cascaded, the team's own and the best plan
    import csv

    from training.evaluation.any_team import any_team_report, expand_teams

    assert expand_teams(["paper", "random:3-5"]) == ["paper", "random:3", "random:4", "random:5"]
    said: list[str] = []
    text = any_team_report(tmp_path / "policy.zip", ["mixed"], ["line"], out=tmp_path / "rep",
                           log=said.append)
    assert any(x.startswith("  case 1/1 line seed 0: policy ") for x in said)  # progress
    rows = list(csv.DictReader(open(tmp_path / "rep" / "any_team.csv")))
    tf = {r["method"]: float(r["mean_tf"]) for r in rows}
    assert set(tf) == {"policy", "cascaded", "mixed_ppo_bc", "mixed_ma_shared_bc", "trajopt"}
    assert tf["trajopt"] >= max(tf.values()) - 1e-12  # it starts from every plan
    line = next(x for x in text.splitlines() if x.startswith("| `mixed`"))
    assert f"| {tf['policy'] / tf['cascaded']:.2f} |" in line
    assert f"Mean over the 1 teams: `policy` {tf['policy']:.3f}, best plan {tf['trajopt']:.3f}." in text
    assert f"Above cascaded on {int(tf['policy'] > tf['cascaded'])} of 1 teams." in text
    # without cascaded: no column of it and no claim about it
    text = any_team_report(tmp_path / "policy.zip", ["mixed"], ["line"], methods=["static"],
                           out=tmp_path / "rep2", log=said.append)
    line = next(x for x in text.splitlines() if x.startswith("| `mixed`"))
    assert line.split(" | ")[2] == "-" and "Above cascaded" not in text
    assert "Cascaded was not run" in text


def test_teams_of_other_sizes_are_refused_side_by_side():
    from cable_envs.multi.sb3 import SB3ParallelVecEnv, SB3TeamsVecEnv

    with pytest.raises(ValueError, match="describe=True"):
        SB3TeamsVecEnv([SB3ParallelVecEnv.make(1, scenario="paper"),
                        SB3ParallelVecEnv.make(1, scenario="mixed")])


def test_a_ratio_over_a_reference_below_zero_is_left_out():
    from training.evaluation.any_team import _ratio

    assert _ratio(0.2, 0.4) == "0.50"
    assert _ratio(-0.1, 0.4) == "-0.25"  # below zero over a positive reference still reads
    # a policy further below zero than the best plan would read as 44.97x it (seen at stop 54)
    assert _ratio(-0.421, -0.009) == "-"
    assert _ratio(0.3, 0.0) == "-"  # and no ZeroDivisionError
