"""Training (every algorithm and both multi-agent modes), policy files, resume, benchmark."""

import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents import make_task, rollout  # noqa: E402
from training.base.config import ConfigError, dump_config, load_config  # noqa: E402
from training.base.policy_file import PolicyFileError, load_bundle, planner_from_file  # noqa: E402
from training.runs.train import Trainer, train  # noqa: E402


def tiny(name: str, **over):
    """A shipped config shrunk to a few hundred steps on short trajectories."""
    cfg = load_config(name, total_timesteps=over.pop("total_timesteps", 400), n_envs=2, **over)
    cfg.env["trajectory_length"] = 12
    cfg.eval.every = cfg.checkpoint.every = 200
    cfg.eval.trajectories = ["validation:0"]
    cfg.policy.net_arch = [16, 16]
    cfg.pretrain.hard_demos = cfg.pretrain.family_demos = 0  # the tests that want them ask for a few
    cfg.pretrain.plan_cache = ""  # the shipped configs' results/plan_cache: not in the tests' cwd
    if cfg.pretrain.teacher:  # a distilled config: a few of the teacher's paths, one round
        cfg.pretrain.demos, cfg.pretrain.dagger_rounds = 4, min(cfg.pretrain.dagger_rounds, 1)
    if cfg.algo == "ppo":
        cfg.algo_kwargs.update(n_steps=16, batch_size=32, n_epochs=2)
    else:
        cfg.algo_kwargs.update(learning_starts=50, buffer_size=2000, batch_size=32)
    return cfg


@pytest.mark.parametrize("name", ["ppo", "sac", "td3", "ma_shared", "ma_independent"])
def test_train_save_load_same_actions(tmp_path, name):
    cfg = tiny(name, rounds=2) if name == "ma_independent" else tiny(name)
    trainer = Trainer(cfg, tmp_path, progress=False, log=lambda *a: None)
    trainer.setup(resume=False)
    path = trainer.train()
    assert trainer.timesteps() >= cfg.total_timesteps
    for f in ("policy.zip", "final.zip", "checkpoint.zip", "config.toml", "eval.csv"):
        assert (tmp_path / f).exists(), f
    assert list((tmp_path / "logs").glob("*/progress.csv"))
    final = load_bundle(tmp_path / "final.zip")
    meta = final.meta
    assert meta["algo"] == cfg.algo and meta["mode"] == cfg.mode and meta["project_version"]
    assert "total_timesteps" in meta["config_toml"]
    eff = meta["algo_kwargs_effective"]  # every SB3 hyperparameter, given or default
    assert all(eff[k] == v for k, v in cfg.algo_kwargs.items())
    assert len(eff) > len(cfg.algo_kwargs) and "seed" not in eff
    # the numpy actor and the reloaded SB3 model act exactly as the trained model did
    reloaded = final.sb3_models()
    rng = np.random.default_rng(0)
    for key, model in trainer.models.items():
        space = model.observation_space
        obs = rng.uniform(np.maximum(space.low, -2), np.minimum(space.high, 2), (7, *space.shape))
        vn = trainer.vecnorms[key]
        x = vn.normalize_obs(obs) if vn is not None else obs
        want = model.predict(x, deterministic=True)[0]
        np.testing.assert_allclose(final.actors[key](obs), want, atol=1e-5)
        np.testing.assert_allclose(reloaded[key].predict(x, deterministic=True)[0], want, atol=1e-6)
    # the saved policy drives a planner task and never breaks the velocity limit
    res = rollout(planner_from_file(path), make_task("sprint_eight"))
    assert res.metrics.velocity_violations == 0 and res.tf.shape == (35,)


def test_training_is_reproducible(tmp_path):
    a = train(tiny("ppo"), tmp_path / "a", progress=False, log=lambda *a: None)
    b = train(tiny("ppo"), tmp_path / "b", progress=False, log=lambda *a: None)
    pa, pb = load_bundle(a).actors["shared"], load_bundle(b).actors["shared"]
    obs = np.random.default_rng(1).normal(size=(5, pa.layers[0][1][0].shape[0]))
    np.testing.assert_array_equal(pa(obs), pb(obs))


@pytest.mark.parametrize("name", ["ppo", "sac", "ma_independent"])
def test_resume_continues_from_the_checkpoint(tmp_path, name):
    quiet = {"progress": False, "log": lambda *a: None}
    extra = {"rounds": 4} if name == "ma_independent" else {}
    first = tiny(name, total_timesteps=400, **extra)
    train(first, tmp_path, **quiet)
    ck = load_bundle(tmp_path / "checkpoint.zip").meta
    assert ck["timesteps"] >= 400
    more = tiny(name, total_timesteps=800, **extra)
    t = Trainer(more, tmp_path, **quiet)
    t.setup(resume=True)
    assert t.timesteps() == ck["timesteps"]  # picked up where it stopped
    if name == "sac":
        assert t.models["shared"].replay_buffer.size() > 0  # the buffer came back too
    t.train()
    assert t.timesteps() >= 800
    evals = (tmp_path / "eval.csv").read_text().splitlines()
    steps = [int(r.split(",")[0]) for r in evals[1:]]
    assert steps == sorted(steps) and steps[0] < 400 < steps[-1]  # old rows kept
    assert len(list((tmp_path / "logs").glob("*_1"))) >= 1  # a new log segment


def test_resume_without_a_checkpoint_is_a_clear_error(tmp_path):
    t = Trainer(tiny("ppo"), tmp_path, progress=False)
    with pytest.raises(ValueError, match="--resume: no checkpoint at"):
        t.setup(resume=True)


def test_bad_policy_files_name_the_file(tmp_path):
    with pytest.raises(PolicyFileError, match="nope.zip does not exist"):
        load_bundle(tmp_path / "nope.zip")
    bad = tmp_path / "corrupt.zip"
    bad.write_bytes(b"this is not a zip file")
    with pytest.raises(PolicyFileError, match="corrupt.zip is corrupt"):
        load_bundle(bad)
    foreign = tmp_path / "foreign.zip"
    with zipfile.ZipFile(foreign, "w") as z:
        z.writestr("hello.txt", "hi")
    with pytest.raises(PolicyFileError, match="foreign.zip is not a cable-envs policy"):
        load_bundle(foreign)
    half = tmp_path / "half.zip"
    with zipfile.ZipFile(half, "w") as z:
        z.writestr("meta.json", json.dumps({"format": 1, "models": ["shared"], "mode": "single"}))
    with pytest.raises(PolicyFileError, match="half.zip is corrupt or incomplete"):
        load_bundle(half)


def test_benchmark_cli_reports_a_corrupt_policy(tmp_path, capsys):
    from cable_cli.main import main

    (tmp_path / "pols").mkdir()
    (tmp_path / "pols" / "broken.zip").write_bytes(b"\x00" * 10)
    rc = main(["benchmark", "--out", str(tmp_path), "--trajectories", "line", "--seeds", "1",
               "--policies", str(tmp_path / "pols")])
    assert rc == 2 and "broken.zip" in capsys.readouterr().err


def test_benchmark_end_to_end(tmp_path, capsys):
    from cable_cli.main import main
    from cable_envs.trajectories import make_trajectory

    pol = train(tiny("ppo"), tmp_path / "run", progress=False, log=lambda *a: None)
    (tmp_path / "pols").mkdir()
    (tmp_path / "pols" / "ppo.zip").write_bytes(pol.read_bytes())
    traj = tmp_path / "short.npy"
    np.save(traj, make_trajectory("sprint_eight", 10))
    rc = main(["benchmark", "--out", str(tmp_path / "res"), "--trajectories", str(traj),
               "--seeds", "2", "--policies", str(tmp_path / "pols"), "--dp-points", "21"])
    out = capsys.readouterr().out
    assert rc == 0 and "[2/2]" in out
    md = (tmp_path / "res" / "benchmark.md").read_text()
    for m in ("static", "best_static", "greedy", "cascaded", "receding", "dp", "trajopt", "ppo"):
        assert f"| {m} |" in md
    rows = (tmp_path / "res" / "benchmark.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * (8 + 1)  # 2 cases x (8 methods + the ceiling)
    header = rows[0].split(",")
    table = [r.split(",") for r in rows[1:]]
    col = header.index
    best = [r for r in table if r[col("method")] == "trajopt"]
    for r in best:  # 1 by definition; undefined (nan) where the best plan itself is <= 0
        frac, tf = float(r[col("best_fraction")]), float(r[col("mean_tf")])
        assert frac == 1.0 if tf > 0 else np.isnan(frac)
    for seed in ("0", "1"):  # the ceiling bounds every method, the DP beats every planner,
        # and the best plan every method (the policy's too: it starts from its plan)
        case = [r for r in table if r[col("seed")] == seed]
        ceiling = next(float(r[col("mean_tf")]) for r in case if r[col("method")] == "ceiling")
        dp_tf = next(float(r[col("mean_tf")]) for r in case if r[col("method")] == "dp")
        best_tf = next(float(r[col("mean_tf")]) for r in case if r[col("method")] == "trajopt")
        for r in case:
            assert float(r[col("mean_tf")]) <= ceiling + 1e-9
            if r[col("method")] in ("static", "best_static", "greedy", "cascaded", "receding"):
                assert float(r[col("mean_tf")]) <= dp_tf + 1e-12
            if r[col("method")] != "ceiling":
                assert float(r[col("mean_tf")]) <= best_tf + 1e-12
    assert "| ceiling |" in md and "95% CI" in md and "full closure" in md
    overall = md.split("## Overall")[1].split("##")[0].strip().splitlines()
    worst = overall[0].split(" | ").index("worst case")
    for line in overall[2:]:  # the least case's fraction of the best plan, from the CSV
        cells = line.strip("| ").split(" | ")
        fr = [float(r[col("best_fraction")]) for r in table if r[col("method")] == cells[0]]
        fr = [f for f in fr if np.isfinite(f)]
        assert cells[worst] == (f"{min(fr):.1%}" if fr else "n/a"), cells
    for png in ("tf_short.png", "positions_short.png", "overall_fraction_of_best.png"):
        assert (tmp_path / "res" / "plots" / png).read_bytes()[:4] == b"\x89PNG"


def test_benchmark_dp_plans_no_method_left_out_of_the_table(tmp_path, monkeypatch):
    """The DP (added for the optimiser's start) polishes the best plan of the methods run,
    so a planner left out of ``--methods`` is never planned inside it (the receding
    horizon cost 681 ms a decision on ``mixed`` that way), and it still beats each one."""
    from agents.receding import RecedingHorizonPlanner
    from cable_envs.trajectories import make_trajectory
    from training.evaluation.benchmark import run_benchmark

    def refuse(*a, **k):
        raise AssertionError("the receding horizon ran")

    monkeypatch.setattr(RecedingHorizonPlanner, "reset", refuse)
    traj = tmp_path / "short.npy"
    np.save(traj, make_trajectory("sprint_eight", 10))
    run_benchmark(tmp_path / "res", [str(traj)], seeds=1, methods=["static", "greedy"],
                  policies={}, dp_points=21, log=lambda *a: None)
    rows = [r.split(",") for r in (tmp_path / "res" / "benchmark.csv").read_text().splitlines()]
    col = rows[0].index
    tf = {r[col("method")]: float(r[col("mean_tf")]) for r in rows[1:]}
    assert set(tf) == {"static", "greedy", "dp", "trajopt", "ceiling"}
    assert tf["dp"] >= max(tf["static"], tf["greedy"]) - 1e-12


def test_benchmark_names_a_policy_folder_that_does_not_exist(tmp_path, capsys):
    from cable_cli.main import main

    rc = main(["benchmark", "--out", str(tmp_path), "--trajectories", "line", "--seeds", "1",
               "--policies", str(tmp_path / "nope")])
    err = capsys.readouterr().err
    assert rc == 2 and "nope is not a folder of policy files (it does not exist)" in err
    assert not (tmp_path / "benchmark.md").exists()


def test_benchmark_unknown_method(tmp_path, capsys):
    from cable_cli.main import main

    rc = main(["benchmark", "--out", str(tmp_path), "--trajectories", "line", "--methods", "magic",
               "--policies", str(tmp_path)])
    assert rc == 2 and "unknown method(s) ['magic']" in capsys.readouterr().err


# ------------------------------------------------------------------ configs
def test_config_round_trip(tmp_path):
    from training.runs.retrain import SHIPPED_CONFIGS

    for name in SHIPPED_CONFIGS:
        cfg = load_config(name)
        p = tmp_path / f"{name.replace('/', '_')}.toml"
        p.write_text(dump_config(cfg))
        assert load_config(p).as_dict() == cfg.as_dict()


#: shipped files trained with [pretrain] options removed since (bc_steps, slow_demos, ...):
#: their configs no longer reproduce them (`cable-envs retrain` would give other policies)
_STALE_CONFIGS = {"teachers/ma_independent", "teachers/ma_shared"}


def test_every_shipped_policy_was_trained_with_its_shipped_config():
    """Each policy file's recorded config is the shipped config of its name, so that
    ``cable-envs train --config <name>`` is the recipe of the file the docs measure (a
    policy trained from a working copy of the config and shipped without it fails here)."""
    import tomllib

    from cable_envs.envs.observations import DEPRECATED_PARTS
    from training.base.config import CONFIG_DIR
    from training.base.paths import POLICY_DIR, shipped_policy_names

    checked = 0
    for name in shipped_policy_names():
        with zipfile.ZipFile(POLICY_DIR / f"{name}.zip") as z:
            if "config.toml" not in z.namelist():  # BenchMARL's ma_mappo: its own trainer
                continue
            recorded = tomllib.loads(z.read("config.toml").decode())
        inc = recorded.get("env", {}).get("obs_include", [])
        recorded.get("env", {})["obs_include"] = [DEPRECATED_PARTS.get(p, p) for p in inc]
        if name in _STALE_CONFIGS:
            with pytest.raises(ConfigError, match="unknown key"):
                load_config(recorded)
            continue
        assert load_config(recorded).as_dict() == load_config(CONFIG_DIR / f"{name}.toml").as_dict(), name
        checked += 1
    assert checked >= 20

@pytest.mark.parametrize("text,match", [
    ('algo = "dqn"', "algo must be one of"),
    ('colour = "red"', r"unknown key\(s\) \['colour'\]"),
    ('seed = "zero"', "seed must be int"),
    ('[policy]\nwidth = 3', r"unknown key\(s\) \['policy.width'\]"),
    ('[algo_kwargs]\nlearning_rat = 0.1', r"\['learning_rat'\] not accepted by PPO"),
    ('[algo_kwargs]\nseed = 3', r"\['seed'\] not accepted by PPO \(set by the trainer"),
    ('[env]\nv_maxx = 1.0',
     r"\[env\]: CableTransport.__init__\(\) got an unexpected keyword argument 'v_maxx'"),
    ('[env]\ntrajectory = "circle"', "env.trajectory must be unset"),
    ('[eval]\ntrajectories = ["spiral"]', "unknown evaluation trajectory 'spiral'"),
    ('mode = "shared"\nalgo = "sac"', r"the multi-agent modes train \[.ppo., .a2c.\] only"),
    ('[pretrain]\ndagger_rounds = 2', "dagger_rounds needs pretrain.demos > 0"),
    ('mode = "shared"\n[pretrain]\ndemos = 2\ndagger_rounds = 1',
     "mode = 'single' unless the expert is a pretrain.teacher"),
    ('[pretrain]\ndemos = 2\nteacher = "no_such_policy"', r"pretrain.teacher is not a policy "
     r"file: no policy file 'no_such_policy' \(a path, or one of the shipped policies: .*'ppo_bc'"),
    ('[pretrain]\ndemos = 2\nteacher = "ppo_bc"\ninit_from = "x.zip"',
     "set neither expert_rivals nor init_from with it"),
    ('[pretrain]\nteacher = "ppo_bc"', r"pretrain.teacher needs pretrain.demos > 0"),
    ('[pretrain]\ninit_from = "no_such_policy"', r"pretrain.init_from is not a policy "
     r"file: no policy file 'no_such_policy' \(a path, or one of the shipped policies"),
    ('[pretrain]\ndemos = 2\ndagger_rounds = -1', "dagger_rounds must be >= 0"),
    ('[pretrain]\ndemos = 2\ndagger_rounds = 1\ndagger_labels = "policy"',
     r"pretrain.dagger_labels must be one of \['plan', 'refined'\], got 'policy'"),
    ('[pretrain]\ndemos = 2\ndagger_labels = "refined"',
     "dagger_labels applies to a planner expert's DAgger rounds: it needs"),
    ('[pretrain]\nexpert_rivals = ["static"]', r"expert_rivals are the trajopt expert's starts "
     r"only, got \['static'\] with expert 'dp'"),
    ('[pretrain]\nexpert = "trajopt"\nexpert_rivals = ["trajopt"]', r"expert_rivals must be a "
     r"list of other planners"),
    ("seed = ", "not valid TOML"),
    # hard demonstrations and the soup
    ("[pretrain]\ndemos = 6000", r"pretrain.demos must be <= 5000"),
    ("[pretrain]\nhard_demos = 2", r"hard_demos.*needs pretrain.demos > 0"),
    ("[pretrain]\ndemos = 2\nhard_demos = -1", r"hard_demos must be >= 0"),
    ("[pretrain]\ndemos = 2\nhard_demos = 5001", r"pretrain.hard_demos must be <= 5000"),
    ("[soup]\nruns = 0", "needs runs >= 1"),
    ("[pretrain]\ndemos = 2\n[soup]\nruns = 2\nclone_weight = 1.0", "clone_weight < 1"),
    ("[soup]\nruns = 3", "needs pretrain.demos > 0 or pretrain.init_from"),
    ("[pretrain]\ndemos = 2\n[soup]\nruns = 2\nenv = {horizon = 3}",
     r"soup.env cannot change \['horizon'\]: the fine-tunes' policy reads and writes"),
    ("[pretrain]\ndemos = 2\n[soup]\nruns = 2\nenv = {hard_paths = 2.0}",
     r"soup.env is not a valid env: .*hard_paths must be a number in \[0, 1\]"),
    ("[soup]\nenv = {hard_paths = 0.5}", r"soup.env sets the fine-tunes' env: it needs a soup"),
    # SB3 would fail deep inside on these (a raw TypeError, or nothing at all)
    ('[algo_kwargs]\nbatch_size = "x"', r"\[algo_kwargs\] batch_size must be an integer"),
    ("[algo_kwargs]\nlearning_rate = -0.1", r"\[algo_kwargs\] learning_rate must be in \(0.0, inf\)"),
    ("[algo_kwargs]\ngamma = 1.5", r"\[algo_kwargs\] gamma must be in \(0.0, 1.0\], got 1.5"),
    ("[algo_kwargs]\nn_steps = 0", r"\[algo_kwargs\] n_steps must be in \[1, inf\)"),
])
def test_config_errors_name_the_file_and_key(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text + "\n")
    with pytest.raises(ConfigError, match=match) as err:
        load_config(p)
    assert "bad.toml" in str(err.value)


def test_command_line_overrides_are_blamed_on_the_command_line():
    with pytest.raises(ConfigError, match=r"^command line: --total-timesteps must be an integer "
                                          r">= 1, got -5$"):
        load_config("ppo", total_timesteps=-5)
    with pytest.raises(ConfigError, match="--seed must be an integer >= 0"):
        load_config("ppo", seed=-1)


def test_missing_config_lists_the_shipped_ones():
    with pytest.raises(ConfigError, match=r"does not exist \(shipped: \[.*'ppo'"):
        load_config("no_such_config")


# ------------------------------------------------------------------ imitation warm start
@pytest.mark.parametrize("mode", ["position", "velocity"])
def test_demonstrations_replay_the_expert_and_cloning_fits_them(mode):
    import gymnasium as gym

    from agents import Task, make_planner
    from training.protocol.seeds import DEMO_SEED_BASE
    from training.runs.imitation import collect_demos, pretrain_policy

    cfg = tiny("ppo")
    cfg.env["action_mode"] = mode
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.epochs = 3, "cascaded", 60
    obs, act = collect_demos(cfg, log=lambda *a: None)["shared"]
    T = cfg.env["trajectory_length"]
    assert obs.shape[0] == act.shape[0] == 3 * (T - 1)
    # replaying the labelled actions in the env reproduces the expert's own plan
    env = gym.make("cable_envs/GantryTransport-v0", **cfg.env)
    core = env.unwrapped.core
    from cable_envs.trajectories import random_smooth

    traj = random_smooth(DEMO_SEED_BASE, T, 0.1, core.scenario.arena,
                         cfg.env["payload_max_speed"], cfg.env["payload_max_turn_rate"],
                         tempo=cfg.env.get("payload_tempo", 1.0))
    env.reset(options={"trajectory": traj})
    l1 = [core.q[0].copy()]
    for a in act[: T - 1]:
        env.step(a)
        l1.append(core.q[0].copy())
    want = make_planner("cascaded").plan(Task(core.scenario, traj)).q
    np.testing.assert_allclose(np.array(l1), want, atol=1e-6)
    # cloning brings the policy's mean action much closer to the expert's
    t = Trainer(cfg, "/nonexistent-unused", progress=False)  # only builds envs, writes nothing
    import torch

    from training.base.algos import build_model

    venv = t.vec_env("shared")
    model = build_model(cfg, venv, None)
    x = torch.as_tensor(venv.normalize_obs(obs), dtype=torch.float32)

    def mse():
        with torch.no_grad():
            return float(((model.policy.get_distribution(x).distribution.mean
                           - torch.as_tensor(act)) ** 2).mean())

    before = mse()
    after = pretrain_policy(model, venv, obs, act, cfg, log=lambda *a: None)
    x = torch.as_tensor(venv.normalize_obs(obs), dtype=torch.float32)  # stats now include demos
    # velocity labels saturate at +-1 often, which a 16x16 net fits less closely
    assert after < (0.3 if mode == "position" else 0.7) * before
    assert mse() == pytest.approx(after, rel=0.5)


def test_pretrained_run_logs_the_cloned_policy_first(tmp_path):
    cfg = tiny("ppo_bc")
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.epochs = 2, "cascaded", 5
    t = Trainer(cfg, tmp_path, progress=False, log=lambda *a: None)
    t.setup(resume=False)
    t.train()
    rows = (tmp_path / "eval.csv").read_text().splitlines()
    assert rows[1].startswith("0,")
    assert "pretrain_mse" in load_bundle(tmp_path / "checkpoint.zip").meta["state"]


def test_dagger_labels_the_policys_own_states_with_moves_toward_the_plan():
    import gymnasium as gym

    from training.runs.imitation import collect_demos, dagger_round

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.expert = 2, "cascaded"
    plans: list = []
    obs, act = collect_demos(cfg, log=lambda *a: None, plans=plans)["shared"]
    T = cfg.env["trajectory_length"]
    assert len(plans) == 2 and plans[0][1].shape == (T, 4)
    t = Trainer(cfg, "/nonexistent-unused", progress=False)
    from training.base.algos import build_model

    venv = t.vec_env("shared")
    model = build_model(cfg, venv, None)  # untrained: it strays from the expert's plan
    got_obs, got_act, got_own = dagger_round(cfg, model, venv, plans)
    assert got_obs.shape == obs.shape and got_act.shape == act.shape == got_own.shape
    env = gym.make("cable_envs/GantryTransport-v0", **cfg.env)
    core = env.unwrapped.core
    vstep = cfg.env["v_max"] * cfg.env["dt"]
    k = 0
    strayed = 0.0
    for traj, track, _ in plans:
        o, _ = env.reset(options={"trajectory": traj})
        for t_ in range(T - 1):
            np.testing.assert_allclose(got_obs[k], o, atol=1e-6)  # the policy's own state
            want = np.clip((track[t_ + 1] - core.q[0]) / vstep, -1, 1)  # velocity mode
            np.testing.assert_allclose(got_act[k], want, atol=1e-5)
            strayed = max(strayed, float(np.abs(core.q[0] - track[t_]).max()))
            a, _ = model.predict(venv.normalize_obs(o[None]), deterministic=True)
            # what it did there (its compiled float32 actor: within 1e-5 of SB3's predict)
            np.testing.assert_allclose(got_own[k], a[0], atol=2e-5)
            o, *_ = env.step(got_own[k])
            k += 1
    assert strayed > 0.01  # the states are the student's, not the expert's


@pytest.mark.parametrize("labels", ["plan", "refined"])
def test_dagger_rollouts_start_where_their_plans_start_under_random_starts(labels):
    """With ``[env] random_starts`` each plan starts where its episode was drawn to; a
    DAgger rollout of that plan starts there too (not at one draw for every rollout), so
    its first state is the plan's and its labels head for the plan from it."""
    from training.base.algos import build_model
    from training.runs.imitation import collect_demos, dagger_round

    cfg = tiny("ppo")
    cfg.env["random_starts"] = 1.0  # every demonstration from a random start
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.dagger_rounds = 2, "cascaded", 1
    plans: list = []
    obs, act = collect_demos(cfg, log=lambda *a: None, plans=plans)["shared"]
    starts = [track[0] for _, track, _ in plans]
    assert np.abs(starts[0] - starts[1]).max() > 1e-3  # two draws, two starts
    venv = Trainer(cfg, "/nonexistent-unused", progress=False).vec_env("shared")
    model = build_model(cfg, venv, None)
    cfg.pretrain.dagger_labels = labels
    got_obs, got_act, _ = dagger_round(cfg, model, venv, plans)
    steps = cfg.env["trajectory_length"] - 1
    vstep = cfg.env["v_max"] * cfg.env["dt"]
    for i, (_, track, _) in enumerate(plans):
        np.testing.assert_array_equal(got_obs[i * steps], obs[i * steps])  # the plan's start
        if labels == "plan":  # the expert's first move, from the same state
            want = np.clip((track[1] - track[0]) / vstep, -1, 1)
            np.testing.assert_allclose(got_act[i * steps], want, atol=1e-5)
            np.testing.assert_allclose(got_act[i * steps], act[i * steps], atol=1e-6)


def test_refined_dagger_labels_head_for_the_optimised_version_of_the_policys_own_path():
    import gymnasium as gym

    from agents.drive import task_of_core
    from agents.polish import plan_value
    from agents.trajopt import optimise_plan
    from training.base.algos import build_model
    from training.runs.imitation import collect_demos, dagger_round

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.dagger_rounds = 2, "cascaded", 1
    plans: list = []
    collect_demos(cfg, log=lambda *a: None, plans=plans)
    venv = Trainer(cfg, "/nonexistent-unused", progress=False).vec_env("shared")
    model = build_model(cfg, venv, None)  # untrained: its own paths are poor
    plan_obs, plan_act, plan_own = dagger_round(cfg, model, venv, plans)
    cfg.pretrain.dagger_labels = "refined"
    lines: list[str] = []
    got_obs, got_act, got_own = dagger_round(cfg, model, venv, plans, log=lines.append)
    assert [m.split(" (")[0] for m in lines] == ["  1/2 own paths optimised done",
                                                 "  2/2 own paths optimised done"]
    np.testing.assert_array_equal(got_obs, plan_obs)  # the same states: the policy's own
    np.testing.assert_array_equal(got_own, plan_own)
    assert not np.allclose(got_act, plan_act)  # ... labelled otherwise
    env = gym.make("cable_envs/GantryTransport-v0", **cfg.env)
    core = env.unwrapped.core
    T, vstep, k = cfg.env["trajectory_length"], cfg.env["v_max"] * cfg.env["dt"], 0
    for traj, _, _ in plans:
        env.reset(options={"trajectory": traj})
        task = task_of_core(core)
        path = [core.q[0].copy()]
        for a in got_own[k: k + T - 1]:
            env.step(a)
            path.append(core.q[0].copy())
        path = np.array(path)
        better, value, _ = optimise_plan(task, path)
        assert value > plan_value(task, path) + 1e-3  # the optimiser improved the policy's path
        want = np.clip((better[1:] - path[:-1]) / vstep, -1, 1)  # velocity mode, from its states
        np.testing.assert_allclose(got_act[k: k + T - 1], want, atol=1e-6)
        k += T - 1


def test_a_loaded_policy_improves_on_its_own_optimised_paths_without_an_expert_plan(tmp_path):
    from training.base.algos import actor_of
    from training.base.policy_file import load_bundle, obs_norm_stats
    from training.runs.imitation import dagger_round, demo_paths

    first = Trainer(tiny("ppo"), tmp_path / "a", progress=False, log=lambda *a: None)
    first.setup(resume=False)
    start = first.train()
    cfg = tiny("ppo")  # set up only: the warm start, no RL
    cfg.pretrain.init_from, cfg.pretrain.demos = str(start), 2
    cfg.pretrain.dagger_rounds, cfg.pretrain.dagger_labels = 1, "refined"
    lines: list[str] = []
    t = Trainer(cfg, tmp_path / "b", progress=False, log=lines.append)
    t.setup(resume=False)
    T = cfg.env["trajectory_length"]
    assert any(f"improving {start} on 2 paths of its own" in x for x in lines)
    assert not any("behaviour cloning from" in x for x in lines)  # no expert plan is made
    assert any(f"DAgger round 1/1: {2 * (T - 1)} states of its own" in x for x in lines)
    # the refit moved the loaded policy toward the labels on the states it met
    loaded = load_bundle(start).actors["shared"]
    plans = [(traj, None, None) for _, _, traj in demo_paths(cfg)]
    model, vn = t.models["shared"], t.vecnorms["shared"]
    obs, labels, _ = dagger_round(cfg, model, vn, plans)
    after = actor_of(model, obs_norm_stats(vn)).packed(obs)
    before = loaded(obs)
    assert np.mean((after - labels) ** 2) < np.mean((before - labels) ** 2)


def test_dagger_run_logs_its_rounds(tmp_path):
    cfg = tiny("ppo_bc")
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.epochs = 2, "cascaded", 3
    cfg.pretrain.dagger_rounds = 2
    lines: list[str] = []
    t = Trainer(cfg, tmp_path, progress=False, log=lines.append)
    t.setup(resume=False)
    rounds = [x for x in lines if "DAgger round" in x]
    T = cfg.env["trajectory_length"]
    assert len(rounds) == 2 and f"{2 * (T - 1)} states of its own" in rounds[0]
    assert f"{3 * 2 * (T - 1)} in all" in rounds[1]


# ------------------------------------------------------------------ multi-agent VecEnv adapters
def test_parallel_env_vec_env_matches_the_pettingzoo_env():
    from cable_envs.multi import gantry_v0
    from training.runs.vec_envs import AgentViewVecEnv, ParallelEnvVecEnv, make_parallel_envs

    kw = {"trajectory_length": 6}
    venv = ParallelEnvVecEnv(make_parallel_envs(2, kw))
    assert venv.num_envs == 2 * 4
    venv.seed(7)
    obs = venv.reset()
    ref = gantry_v0.parallel_env(obs_mode="local", **kw)
    ref_obs, _ = ref.reset(seed=8)  # copy 1 is seeded 7 + 1
    np.testing.assert_array_equal(obs[4:8], np.stack([ref_obs[a] for a in ref.possible_agents]))
    acts = np.linspace(-0.5, 0.5, 8).reshape(8, 1)
    for _ in range(5):
        obs, rew, done, infos = venv.step(acts)
        ref_obs, r, *_ = ref.step({a: acts[4 + i] for i, a in enumerate(ref.possible_agents)})
        assert np.all(rew[4:8] == r["gantry_0"])
    assert done.all() and all("terminal_observation" in i for i in infos)
    np.testing.assert_array_equal(infos[5]["terminal_observation"], ref_obs["gantry_1"])
    # one agent's view: the others act through the callback
    seen = []
    view = AgentViewVecEnv(make_parallel_envs(2, kw), "gantry_2",
                           lambda a, o: seen.append(a) or np.zeros((len(o), 1)))
    view.reset()
    view.step(np.ones((2, 1)))
    assert seen == ["gantry_0", "gantry_1", "gantry_3"]
    assert np.all(view.team.batch.core.q[:, 2] > 0.5) and np.all(view.team.batch.core.q[:, 0] == 0.5)


def test_without_tensorboard_or_tqdm_it_logs_csv_and_prints_progress(tmp_path, monkeypatch, capsys):
    import importlib.util

    import training.runs.run as tt

    real = importlib.util.find_spec
    monkeypatch.setattr(tt.importlib.util, "find_spec",
                        lambda name, *a: None if name in ("tensorboard", "tqdm") else real(name, *a))
    notes = []
    t = Trainer(tiny("ppo"), tmp_path, progress=True, log=notes.append)
    t.setup(resume=False)
    t.train()
    assert any("CSV logs only" in n for n in notes)
    assert not list((tmp_path / "logs").glob("*/events.out.tfevents*"))
    assert list((tmp_path / "logs").glob("*/progress.csv"))
    assert "ppo (ppo, single): " in capsys.readouterr().out


def test_tensorboard_events_are_written(tmp_path):
    pytest.importorskip("tensorboard")
    train(tiny("ppo"), tmp_path, progress=True, log=lambda *a: None)
    assert list((tmp_path / "logs").glob("*/events.out.tfevents*"))


def test_plan_cache_replays_the_same_demonstrations_without_planning(tmp_path, monkeypatch):
    import training.runs.imitation as imitation
    from training.runs.plan_cache import PlanCache

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.expert = 3, "cascaded"
    cfg.pretrain.plan_cache = str(tmp_path / "plans")
    fresh = imitation.collect_demos(cfg, log=lambda *a: None)["shared"]
    cache = PlanCache(cfg.pretrain.plan_cache, cfg)
    assert cache.loaded == 3 and cache.path.exists()

    class NoPlanning:  # a second run must not call the expert at all
        def reset(self, task):
            raise AssertionError("the expert planned although its plans were cached")

    monkeypatch.setattr(imitation, "_planner", lambda cfg: NoPlanning())
    # a different observation (and action mode) reuses the plans: they do not depend on it
    cfg.env["horizon"] = 3
    again = imitation.collect_demos(cfg, log=lambda *a: None)["shared"]
    assert again[0].shape[1] < fresh[0].shape[1]
    np.testing.assert_allclose(again[1], fresh[1], atol=1e-9)
    # one more demonstration plans only the new one
    monkeypatch.undo()
    cfg.pretrain.demos = 4
    more = imitation.collect_demos(cfg, log=lambda *a: None)["shared"]
    np.testing.assert_allclose(more[1][: len(fresh[1])], fresh[1], atol=1e-9)
    assert PlanCache(cfg.pretrain.plan_cache, cfg).loaded == 4
    # a setting the plans depend on is another cache file
    cfg.env["v_max"] = 0.4
    assert PlanCache(cfg.pretrain.plan_cache, cfg).loaded == 0


def test_a_corrupt_plan_cache_is_named(tmp_path):
    from training.runs.plan_cache import PlanCache

    cfg = tiny("ppo")
    cfg.pretrain.expert = "cascaded"
    path = PlanCache(tmp_path, cfg).path
    path.write_bytes(b"not an npz")
    with pytest.raises(ValueError, match="plan cache .* unreadable"):
        PlanCache(tmp_path, cfg)


@pytest.mark.parametrize("name", ["ppo", "sac", "td3"])
def test_actor_arch_sets_the_actor_only(tmp_path, name):
    cfg = tiny(name, total_timesteps=100)
    cfg.policy.actor_arch = [8]
    model = Trainer(cfg, tmp_path, progress=False, log=lambda *a: None)
    model.setup(resume=False)
    sb3 = model.models["shared"]
    from training.base.algos import actor_of

    actor = actor_of(sb3)
    assert actor.packed.dims[1:-1] == [8]  # the actor's one hidden layer
    critic = [m for n, m in sb3.policy.named_modules()
              if n.endswith(("value_net", "qf0")) or n == "critic.qf0"]
    widths = [p.shape[0] for n, p in sb3.policy.named_parameters()
              if ("value" in n or "critic" in n or "qf" in n) and n.endswith("weight")]
    assert critic and 16 in widths  # the critic keeps net_arch = [16, 16]
    toml = tmp_path / "c.toml"
    toml.write_text(dump_config(cfg))
    assert load_config(toml).policy.actor_arch == [8]


def test_a_bad_actor_arch_is_named(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('algo = "ppo"\n[policy]\nactor_arch = [64, 0]\n')
    with pytest.raises(ConfigError, match="policy.actor_arch"):
        load_config(p)


def test_benchmark_names_policies_by_file_stem(tmp_path):
    import shutil

    from cable_envs.model import load_scenario
    from training.evaluation.benchmark import POLICY_DIR, load_policies

    for stem in ("before", "after"):  # one run's two files: the same name inside
        shutil.copy(POLICY_DIR / "ppo.zip", tmp_path / f"{stem}.zip")
    found = load_policies(tmp_path, load_scenario("paper"), log=lambda *a: None)
    assert sorted(found) == ["after", "before"]


def test_init_from_starts_where_a_policy_file_left_off(tmp_path):
    from training.base.policy_file import load_bundle

    first = tiny("ppo")
    path = train(first, tmp_path / "a", progress=False, log=lambda *a: None)
    src = load_bundle(path).actors["shared"]
    second = tiny("ppo", total_timesteps=100)
    second.pretrain.init_from = str(path)
    t = Trainer(second, tmp_path / "b", progress=False, log=lambda *a: None)
    t.setup(resume=False)
    from training.base.algos import actor_of
    from training.base.policy_file import obs_norm_stats

    now = actor_of(t.models["shared"], obs_norm_stats(t.vecnorms["shared"]))
    obs = np.random.default_rng(0).normal(size=(20, src.packed.obs_dim)).astype(np.float32)
    np.testing.assert_array_equal(now(obs), src(obs))  # same weights, same normalisation
    # and the statistics weigh exactly as many observations as the run that wrote the file
    count = load_bundle(path).meta["obs_count"]["shared"]
    assert count > 1 and t.vecnorms["shared"].obs_rms.count == count
    # RL keeps the loaded statistics (the actor was fit to them), resumed runs too
    vn = t.vecnorms["shared"]
    mean0, var0 = vn.obs_rms.mean.copy(), vn.obs_rms.var.copy()
    t.train()
    assert t.models["shared"].num_timesteps >= 100
    np.testing.assert_array_equal(vn.obs_rms.mean, mean0)
    np.testing.assert_array_equal(vn.obs_rms.var, var0)
    assert vn.obs_rms.count == count
    from training.base.policy_file import load_checkpoint

    assert load_checkpoint(tmp_path / "b" / "checkpoint.zip")[1]["shared"].training is False
    # exploration is the new run's own: PPO's action std restarts at its log_std_init
    assert second.policy.log_std_init == first.policy.log_std_init == 0.0
    other = tiny("ppo", total_timesteps=100)
    other.policy.log_std_init = -1.7
    other.pretrain.init_from = str(path)
    t2 = Trainer(other, tmp_path / "g", progress=False, log=lambda *a: None)
    t2.setup(resume=False)
    np.testing.assert_allclose(t2.models["shared"].policy.log_std.detach().numpy(), -1.7)
    np.testing.assert_array_equal(
        actor_of(t2.models["shared"], obs_norm_stats(t2.vecnorms["shared"]))(obs),
        src(obs))  # the mean action is still the file's
    # a policy of another observation is named
    third = tiny("ppo")
    third.env["horizon"] = 3
    third.pretrain.init_from = str(path)
    with pytest.raises(ValueError, match="init_from: .* horizon"):
        Trainer(third, tmp_path / "c", progress=False, log=lambda *a: None).setup(resume=False)
    # the same number of "ahead" entries at other poses is another observation too
    ahead = tiny("ppo")
    ahead.env["obs_include"] = ["pose", "gantries", "ahead"]
    src_path = train(ahead, tmp_path / "e", progress=False, log=lambda *a: None)
    moved = tiny("ppo")
    moved.env["obs_include"] = ["pose", "gantries", "ahead"]
    moved.env["ahead_steps"] = [1, 2, 3, 4]
    moved.pretrain.init_from = str(src_path)
    with pytest.raises(ValueError, match="init_from: .* ahead_steps"):
        Trainer(moved, tmp_path / "f", progress=False, log=lambda *a: None).setup(resume=False)
    fourth = tiny("sac")
    fourth.pretrain.init_from = str(path)
    with pytest.raises(ValueError, match="init_from: .* ppo/single policy"):
        Trainer(fourth, tmp_path / "d", progress=False, log=lambda *a: None).setup(resume=False)


def test_fast_validation_trajectories_take_the_top_of_the_pace_ranges():
    from cable_envs.trajectories import random_smooth
    from training.protocol.eval_sets import make_eval_tasks, parse_eval_trajectory
    from training.protocol.seeds import SEED_BASES

    env = {"payload_max_speed": [0.3, 1.2], "payload_max_turn_rate": [0.6, 1.2],
           "payload_tempo": [1.0, 2.5], "trajectory_length": 60}
    slow, fast = make_eval_tasks(["validation:0", "validation_fast:0"], env)
    want = random_smooth(SEED_BASES["validation_fast"], 60, 0.1, fast.scenario.arena, 1.2, 1.2,
                         tempo=2.5)
    np.testing.assert_array_equal(fast.trajectory, want)
    assert len(set(SEED_BASES.values())) == len(SEED_BASES)  # no two kinds share seeds
    speed = np.hypot(*np.diff(fast.trajectory[:, :2], axis=0).T).max() / 0.1
    assert 0.3 < speed <= 1.2 + 1e-9
    assert parse_eval_trajectory("validation_fast:3") == ("validation_fast", 3)
    with pytest.raises(ValueError, match="validation_fast:<non-negative integer>"):
        parse_eval_trajectory("validation_fast:x")


def test_hard_validation_paths_are_seeded_and_cost_a_myopic_method_closure():
    from agents import make_planner
    from cable_envs.trajectories import random_hard
    from training.protocol.eval_sets import evaluate, make_eval_tasks

    np.testing.assert_array_equal(random_hard(5), random_hard(5))
    assert not np.array_equal(random_hard(5), random_hard(7))
    tasks = make_eval_tasks([f"validation_hard:{k}" for k in range(8)], {"v_max": 0.5})
    xmin, xmax, ymin, ymax = tasks[0].scenario.arena
    for t in tasks:
        tr = t.trajectory
        assert 30 <= len(tr) <= 45 and np.all(np.isfinite(tr))
        assert xmin < tr[:, 0].min() and tr[:, 0].max() < xmax
        assert ymin < tr[:, 1].min() and tr[:, 1].max() < ymax
    # what they are for: random paths keep every method in closure, these do not
    assert evaluate(make_planner("cascaded"), tasks)["closure_fraction"] < 0.99


def test_slow_validation_paths_are_as_slow_as_the_named_ones_whatever_the_env_pace():
    from cable_envs.trajectories import random_smooth
    from training.protocol.eval_sets import make_eval_tasks
    from training.protocol.seeds import DEMO_SEED_BASE, SEED_BASES, SLOW_LENGTH, SLOW_PACE

    env = {"payload_max_speed": [0.3, 1.2], "payload_tempo": [1.0, 2.5], "trajectory_length": 60}
    a, b = make_eval_tasks(["validation_slow:2", "validation_slow:3"], env)
    again = make_eval_tasks(["validation_slow:2"], {"payload_max_speed": 0.9})[0]
    np.testing.assert_array_equal(a.trajectory, again.trajectory)  # the env's pace is ignored
    np.testing.assert_array_equal(a.trajectory, random_smooth(
        SEED_BASES["validation_slow"] + 2, SLOW_LENGTH, 0.1, a.scenario.arena, *SLOW_PACE[:2],
        tempo=SLOW_PACE[2]))
    assert not np.array_equal(a.trajectory, b.trajectory)
    assert len(a.trajectory) == SLOW_LENGTH == 100
    speed = np.hypot(*np.diff(a.trajectory[:, :2], axis=0).T) / 0.1
    assert speed.max() <= SLOW_PACE[0] + 1e-9
    # no evaluation seed is a demonstration's (DEMO_SEED_BASE + 10_000 * seed + k)
    # the evaluation streams below the demonstrations (the held-out family lies above them all)
    assert max(v for k, v in SEED_BASES.items() if k != "heldout") + 100_000 < DEMO_SEED_BASE
    with pytest.raises(ValueError, match="'validation_slow:<k>'"):
        make_eval_tasks(["slow:1"], env)


# ------------------------------------------------------------------ compare
def test_compare_scores_each_method_on_each_set_like_separate_rollouts(capsys):
    from agents import make_planner
    from cable_cli.main import main
    from training.evaluation.compare import compare, expand_set, format_table, paired_difference
    from training.protocol.eval_sets import make_eval_tasks

    assert expand_set("validation:2-4") == ["validation:2", "validation:3", "validation:4"]
    assert expand_set("circle") == ["circle"]
    env = dict(load_config("ppo_bc").env, trajectory_length=15)
    policy = "training/policies/ppo_bc.zip"
    res = compare([policy, "cascaded"], ["validation:0-1", "validation_hard:0"], env,
                  log=lambda *a: None)
    # each cell is the mean over that set's paths of a rollout run on its own
    tasks = make_eval_tasks(["validation:0", "validation:1"], env)
    want = np.mean([rollout(make_planner("cascaded"), t).metrics.mean_tf for t in tasks])
    assert res["cascaded"]["validation:0-1"]["mean_tf"] == pytest.approx(want, abs=1e-12)
    hard = make_eval_tasks(["validation_hard:0"], env)[0]
    want = rollout(planner_from_file(policy), hard).metrics
    assert res[policy]["validation_hard:0"]["mean_tf"] == pytest.approx(want.mean_tf, abs=1e-12)
    table = format_table(res)
    assert "| method | validation:0-1 | validation_hard:0 | mean over sets |" in table
    mean = (res["cascaded"]["validation:0-1"]["mean_tf"]
            + res["cascaded"]["validation_hard:0"]["mean_tf"]) / 2
    assert "| cascaded | " in table and f"| {mean:.4f} |" in table
    assert table.startswith("mean TF (closure fraction) per set:")
    # the paired table: cascaded against the policy, path by path
    per_path = [rollout(make_planner("cascaded"), t).metrics.mean_tf for t in tasks]
    assert res["cascaded"]["validation:0-1"]["scores"] == pytest.approx(per_path, abs=1e-12)
    diff, half, up, n = paired_difference(
        {s: res[policy][s]["scores"] for s in res[policy]},
        {s: res["cascaded"][s]["scores"] for s in res["cascaded"]})
    assert n == 3 and diff == pytest.approx(
        mean - sum(res[policy][s]["score"] for s in res[policy]) / 2, abs=1e-12)
    assert f"against {policy}, paired on each path" in table
    assert f"| cascaded | {diff:+.4f} ± {half:.4f} | {up} of 3 paths |" in table
    # the command line names what is wrong
    assert main(["compare", "no_such_planner", "--sets", "validation:0"]) == 2
    assert "neither a policy file (.zip), a planner" in capsys.readouterr().err
    assert main(["compare", "cascaded", "--sets", "validation:5-3"]) == 2
    assert "'validation:<first>-<last>'" in capsys.readouterr().err
    assert main(["compare", "cascaded", "--sets", "nowhere:1"]) == 2
    assert "unknown evaluation trajectory 'nowhere:1'" in capsys.readouterr().err


def test_compare_offers_the_optimiser_every_plan_made_before_it_as_the_benchmark_does(
        monkeypatch):
    """``trajopt`` in ``compare`` runs last on each case, offered the other methods' plans
    (a policy's too): it is the optimiser offered them by hand, on every case at least as
    good as each of them, and a rival compared beside it is not planned again inside it."""
    import agents
    from agents import make_planner
    from training.evaluation.compare import compare
    from training.protocol.eval_sets import make_eval_tasks

    env = {"scenario": "paper", "trajectory_length": 10}
    policy = "training/policies/ppo_bc.zip"
    made: list[str] = []  # the planners the optimiser (and the DP inside it) build

    def counted(name, points):
        made.append(name)
        return make_planner_on_grid(name, points)

    make_planner_on_grid = agents.make_planner_on_grid
    monkeypatch.setattr(agents, "make_planner_on_grid", counted)
    res = compare([policy, "trajopt", "cascaded"], ["validation:0", "validation_hard:0"], env,
                  log=lambda *a: None)
    monkeypatch.undo()
    assert "cascaded" not in made and made.count("receding") == 2  # once a case: not compared
    for s in ("validation:0", "validation_hard:0"):
        task = make_eval_tasks([s], env)[0]
        plans = {policy: rollout(planner_from_file(policy), task).plan.q,
                 "cascaded": rollout(make_planner("cascaded"), task).plan.q}
        opt = make_planner("trajopt", points=31)
        opt.offer(task, plans)
        want = rollout(opt, task).metrics.mean_tf
        assert policy in opt.info["start_values"]  # the policy's plan was a start
        assert res["trajopt"][s]["scores"] == pytest.approx([want], abs=1e-12)
        for m in (policy, "cascaded"):
            assert res["trajopt"][s]["scores"][0] >= res[m][s]["scores"][0] - 1e-9


def test_compare_expert_is_the_configs_pretrain_planner_offered_nothing(capsys):
    """``expert`` in ``compare`` is what a run clones: the ``--config``'s ``[pretrain]``
    planner with its own rivals and grid, rolled out afresh (not offered the other methods'
    plans, as ``trajopt`` is), the same on the command line and through a Ray-like executor;
    without a ``[pretrain]`` it is a clear error."""
    from agents import make_planner
    from cable_cli.main import main
    from training.base.config import expert_planner, load_config
    from training.base.parallel import SerialExecutor
    from training.evaluation.compare import compare
    from training.protocol.eval_sets import make_eval_tasks

    class Pickled(SerialExecutor):  # each job through pickle, as a Ray task gets it
        name = "pickled"

        def map(self, fn, items, done=None):
            return super().map(lambda x: fn(pickle.loads(pickle.dumps(x))), items, done)

    cfg = load_config("mobile_ppo_bc", pretrain={"expert": "trajopt", "dp_points": 11,
                                                  "expert_rivals": ["static"]})
    env = {"scenario": "paper", "trajectory_length": 10}
    sets = ["validation:0", "validation_hard:0"]
    res = compare(["expert", "trajopt", "cascaded"], sets, env, log=lambda *a: None,
                  pretrain=cfg.pretrain)
    threaded = compare(["expert"], sets, env, log=lambda *a: None, pretrain=cfg.pretrain,
                       executor=Pickled())
    for s in sets:
        task = make_eval_tasks([s], env)[0]
        # an independent build of the same planner: the optimiser from the static plan alone
        opt = make_planner("trajopt", rivals=("static",), points=11)
        want = rollout(opt, task).metrics.mean_tf
        assert opt.info["from"] == "static" and list(opt.info["start_values"]) == ["static"]
        assert res["expert"][s]["scores"] == pytest.approx([want], abs=1e-12)
        assert threaded["expert"][s]["scores"] == pytest.approx([want], abs=1e-12)
        assert res["trajopt"][s]["scores"][0] >= want - 1e-9  # offered the cascaded plan too
    assert res["trajopt"]["validation_hard:0"]["scores"][0] > res["expert"]["validation_hard:0"]["scores"][0]
    assert type(expert_planner(load_config("ppo_bc").pretrain)).__name__ == "DPPlanner"
    with pytest.raises(ValueError, match="'expert' is a training config's \\[pretrain\\] expert"):
        compare(["expert"], sets, env, log=lambda *a: None)
    with pytest.raises(ValueError, match="nor 'expert'"):
        compare(["expret"], sets, env, log=lambda *a: None)
    assert main(["compare", "expert", "static", "--sets", "validation:0", "--config", "ppo_bc"]) == 0
    out = capsys.readouterr().out
    assert "| expert |" in out and "| static |" in out


def test_compare_with_starts_scores_the_benchmarks_cases_of_each_seed():
    """``starts=2`` scores each path from its default start and from the start the
    benchmark gives its case of seed 1, so that a recipe can be validated on the starts it
    is held out on."""
    from agents import make_planner
    from cable_envs import load_scenario
    from training.evaluation.benchmark import make_cases
    from training.evaluation.compare import compare
    from training.protocol.eval_sets import make_eval_tasks, start_of, with_starts

    env = {"scenario": "paper", "trajectory_length": 12}
    res = compare(["cascaded"], ["validation:0-1"], env, log=lambda *a: None, starts=2)
    tasks = make_eval_tasks(["validation:0", "validation:1"], env)
    started = with_starts(tasks, tasks[0].problem, 2)
    assert [t.name for t in started] == ["validation:0"] * 2 + ["validation:1"] * 2
    assert started[0] is tasks[0] and started[2] is tasks[1]
    # the benchmark's case of seed 1 of a path starts where start_of draws for it
    scen = load_scenario("paper")
    for case in make_cases(["validation:0", "heldout:3"], 2, scen):
        want = case.task.problem.replace(initial_positions=None).start() if case.seed == 0 \
            else start_of(case.task.problem, case.task.trajectory, 1)
        np.testing.assert_array_equal(case.task.q_start, want)
    for k in (1, 3):
        np.testing.assert_array_equal(started[k].q_start,
                                      start_of(tasks[0].problem, started[k].trajectory, 1))
    assert not np.allclose(started[1].q_start, started[3].q_start)  # seeded by the path
    want = [rollout(make_planner("cascaded"), t).metrics.mean_tf for t in started]
    assert res["cascaded"]["validation:0-1"]["scores"] == pytest.approx(want, abs=1e-12)
    assert want[0] != want[1]  # another start, another score
    with pytest.raises(ValueError, match="starts must be an integer >= 1, got 0"):
        with_starts(tasks, tasks[0].problem, 0)


def test_compare_reads_each_method_as_a_fraction_of_a_reference_case_by_case(capsys):
    """``--reference``: the mean and the worst of each method's score over the reference's
    on each case (where the reference scores > 0), and the cases under 90%."""
    from cable_cli.main import main
    from training.evaluation.compare import fraction_table

    res = {"a": {"x": {"scores": [0.5, 0.8, -0.2]}, "y": {"scores": [0.9]}},
           "b": {"x": {"scores": [0.4, 0.8, 0.3]}, "y": {"scores": [0.9]}}}
    table = fraction_table(res, "a")
    f = np.array([0.4 / 0.5, 1.0, 1.0])  # the third case is left out (a scores -0.2)
    assert "of a, case by case (3 cases where it scores > 0):" in table
    assert f"| b | {100 * f.mean():.1f}% | 80.0% | 1 |" in table
    assert "| a | 100.0% | 100.0% | 0 |" in table
    with pytest.raises(ValueError, match="reference 'c' is not one of the methods"):
        fraction_table(res, "c")
    assert main(["compare", "cascaded", "--sets", "validation:0", "--reference", "dp"]) == 2
    assert "--reference 'dp' must be one of the methods ['cascaded']" in capsys.readouterr().err


def test_a_paired_difference_is_the_paired_t_tests_on_one_set_and_weighs_sets_equally():
    from scipy.stats import t as student
    from scipy.stats import ttest_rel

    from training.evaluation.compare import paired_difference

    rng = np.random.default_rng(3)
    a = rng.normal(0.6, 0.1, 12)
    b = a + rng.normal(0.01, 0.02, 12)
    diff, half, up, n = paired_difference({"s": list(a)}, {"s": list(b)})
    lo, hi = ttest_rel(b, a).confidence_interval(0.95)
    assert diff == pytest.approx((lo + hi) / 2, abs=1e-12)
    assert half == pytest.approx((hi - lo) / 2, abs=1e-12)
    assert (up, n) == (int((b > a).sum()), 12)
    # two sets: each set's mean difference counts once, whatever its size
    diff, half, up, n = paired_difference({"x": [0.0, 0.0, 0.0], "y": [0.0, 0.0]},
                                          {"x": [1.0, 2.0, 3.0], "y": [1.0, 1.0]})
    assert diff == pytest.approx((2.0 + 1.0) / 2)
    # variance of the mean over sets: (var_x / 3 + var_y / 2) / 4 = (1 / 3 + 0) / 4
    assert half == pytest.approx(student.ppf(0.975, 5 - 2) * np.sqrt(1 / 12))
    assert (up, n) == (5, 5)
    assert paired_difference({"x": [0.5]}, {"x": [0.7]})[:2] == pytest.approx((0.2, 0.0))


def test_compare_reports_the_margin_on_a_loaded_scenario():
    """On a loaded scenario the table is what runs pick their policies by: the mean clipped
    capacity margin and the feasible share, recomputed here from the model."""
    from agents import make_planner
    from training.evaluation.compare import compare, format_table
    from training.protocol.eval_sets import make_eval_tasks

    env = {"scenario": "paper_vertical", "trajectory_length": 12}
    res = compare(["cascaded"], ["validation:0-1"], env, log=lambda *a: None)
    tasks = make_eval_tasks(["validation:0", "validation:1"], env)
    plans = [make_planner("cascaded").plan(t).q for t in tasks]
    score = np.mean([np.clip(t.scenario.capacity_margin(t.trajectory, q, t.wrench) / 100.0,
                             -1, 1)[1:].mean() for t, q in zip(tasks, plans)])
    feasible = np.mean([t.scenario.feasible(t.trajectory, q, t.wrench)[1:].mean()
                        for t, q in zip(tasks, plans)])
    cell = res["cascaded"]["validation:0-1"]
    assert cell["score"] == pytest.approx(score, abs=1e-12)
    table = format_table(res)
    assert table.startswith("mean clipped capacity margin (feasible poses) per set:")
    assert f"| cascaded | {score:.4f} ({100 * feasible:.1f}%) | {score:.4f} (TF " in table


def _assert_demonstration(env, expert, seed, path, obs, act, k: int) -> int:
    """Rows ``k...`` of a demonstration's ``(obs, act)`` are ``expert`` driving ``env`` along
    ``path`` from its reset with ``seed``; returns the row after them."""
    from agents.drive import action_for, task_of_core

    core = env.core
    o, _ = env.reset(seed=seed, options={"trajectory": path})
    expert.reset(task_of_core(core))
    for t_ in range(len(path) - 1):
        want = action_for(core, expert.act(t_, core.q[0].copy()))
        np.testing.assert_allclose(obs[k], o, atol=1e-6)
        np.testing.assert_allclose(act[k], want, atol=1e-6)
        o, *_ = env.step(want)
        k += 1
    return k


def test_hard_demos_are_the_experts_plans_on_random_hard_paths_cached_at_their_lengths(
        tmp_path, monkeypatch):
    from agents import make_planner
    from cable_envs.envs import GantryTransportEnv
    from cable_envs.trajectories import random_hard
    from training.protocol.seeds import SEED_BASES
    from training.runs import imitation as im
    from training.runs.plan_cache import PlanCache

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.hard_demos, cfg.pretrain.expert = 1, 2, "cascaded"
    cfg.pretrain.plan_cache = str(tmp_path / "plans")
    T = cfg.env["trajectory_length"]
    plans: list = []
    obs, act = im.collect_demos(cfg, log=lambda *a: None, plans=plans)["shared"]
    seeds = im.hard_demo_seeds(0, 2)
    hard = [random_hard(seed) for seed in seeds]
    assert len(hard[0]) != len(hard[1])  # the cache must keep two lengths apart
    assert len(plans) == 3 and len(obs) == len(act) == T - 1 + sum(len(h) - 1 for h in hard)
    # each hard demonstration: the seeded hard path, and the expert's moves along it
    env = GantryTransportEnv(**cfg.env)
    k = T - 1
    for j, path in enumerate(hard):
        np.testing.assert_array_equal(plans[j + 1][0], path)
        k = _assert_demonstration(env, make_planner("cascaded"), seeds[j], path, obs, act, k)
    # the cache holds both lengths, and a rerun replays them without planning
    cache = PlanCache(cfg.pretrain.plan_cache, cfg)
    assert cache.loaded == 3
    assert [len(cache.get(seed)[0]) for seed in seeds] == [len(h) for h in hard]

    class NoPlanning:
        def reset(self, task):
            raise AssertionError("the expert planned although its plans were cached")

    monkeypatch.setattr(im, "_planner", lambda cfg: NoPlanning())
    again = im.collect_demos(cfg, log=lambda *a: None)["shared"]
    np.testing.assert_allclose(again[1], act, atol=1e-9)
    # the stream stays apart from the others and from the evaluation seeds
    assert im.HARD_DEMO_SEED_BASE >= im.DEMO_SEED_BASE + 10_000 * 99 + im.MAX_DEMOS
    assert max(v for k, v in SEED_BASES.items() if k != "heldout") + 100_000 < im.HARD_DEMO_SEED_BASE


def test_family_demos_are_the_experts_plans_on_paths_of_the_held_out_familys_kinds(tmp_path):
    from agents import make_planner_on_grid
    from cable_envs.envs import GantryTransportEnv
    from training.protocol.heldout import HELDOUT_KINDS, family_path, heldout_path
    from training.protocol.seeds import FAMILY_DEMO_SEED_BASE
    from training.runs import imitation as im

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.family_demos, cfg.pretrain.expert = 1, 4, "greedy"
    cfg.seed = 3
    plans: list = []
    said: list[str] = []
    obs, act = im.collect_demos(cfg, log=said.append, plans=plans)["shared"]
    base = FAMILY_DEMO_SEED_BASE + 10_000 * 3
    paths = [family_path(k, base) for k in range(4)]  # one of each kind, in HELDOUT_KINDS order
    assert len(HELDOUT_KINDS) == 4 and any(s.startswith("  family demonstrations: 4/4") for s in said)
    assert [len(p) for p in paths] != [len(p) for p in paths[:1]] * 4  # lengths of their own
    assert len(plans) == 5 and len(obs) == len(act) == 11 + sum(len(p) - 1 for p in paths)
    for j, path in enumerate(paths):  # the seeded family path, the expert's moves along it
        np.testing.assert_array_equal(plans[j + 1][0], path)
        assert not np.array_equal(path[:40], heldout_path(j)[:40])  # not the held-out draw
    env = GantryTransportEnv(**cfg.env)
    k, path = 11 + len(paths[0]) - 1, paths[1]
    expert = make_planner_on_grid("greedy", cfg.pretrain.dp_points)  # the expert, as configured
    _assert_demonstration(env, expert, base + 1, path, obs, act, k)
    for bad in (-1, 5_001):
        with pytest.raises(ConfigError, match="pretrain.family_demos"):
            load_config("ppo_bc", pretrain={"demos": 10, "family_demos": bad})
    with pytest.raises(ConfigError, match="family_demos.*needs pretrain.demos > 0"):
        load_config("ppo", pretrain={"family_demos": 2})


def test_hard_demos_skip_paths_near_the_benchmarks():
    from cable_envs.trajectories import make_trajectory, random_hard
    from training.protocol.seeds import DEFAULT_TRAJECTORIES
    from training.runs import imitation as im

    # the distance: a copy shifted by (0.03, 0.04) m is 0.05 m away; the common length counts
    p = make_trajectory("circle", 50)
    q = p.copy()
    q[:, :2] += [0.03, 0.04]
    assert im.rms_distance(p, [q, p[:10] + 1.0]) == pytest.approx(0.05)
    assert im.rms_distance(p, []) == np.inf
    named = [make_trajectory(t) for t in DEFAULT_TRAJECTORIES if ":" not in t]
    seeds = im.hard_demo_seeds(1, 60)
    assert len(seeds) == 60 and seeds == sorted(seeds)
    assert seeds[0] >= im.HARD_DEMO_SEED_BASE + 10_000
    # every kept path is clear of them, every skipped one in between is near one
    for seed in range(seeds[0], seeds[-1] + 1):
        near = im.rms_distance(random_hard(seed), named) < im.HARD_DEMO_MIN_RMS
        assert near == (seed not in seeds)
    assert seeds[-1] - seeds[0] + 1 > 60  # the stream does hold near copies: some skipped
    with pytest.raises(ValueError, match="hard_demos: only .* clear of the benchmark"):
        im.hard_demo_seeds(0, im.MAX_DEMOS)


# ------------------------------------------------------------------ soup
def test_average_state_dicts_weights_every_float_tensor():
    import torch

    from training.runs.soup import average_state_dicts, soup_weights

    a = {"w": torch.tensor([1.0, 2.0]), "n": torch.tensor(3)}
    b = {"w": torch.tensor([3.0, 6.0]), "n": torch.tensor(9)}
    out = average_state_dicts([a, b], [0.25, 0.75])
    torch.testing.assert_close(out["w"], torch.tensor([2.5, 5.0]))
    assert int(out["n"]) == 3  # not a float: the first model's
    assert soup_weights(4, 0.2) == pytest.approx([0.2, 0.2, 0.2, 0.2, 0.2])
    with pytest.raises(ValueError, match="sum to 1"):
        average_state_dicts([a, b], [0.5, 0.6])
    with pytest.raises(ValueError, match="differ in architecture"):
        average_state_dicts([a, {"w": torch.zeros(3), "n": torch.tensor(1)}], [0.5, 0.5])


def _actor_layers(path):
    actor = load_bundle(path).actors["shared"]
    return [p for kind, p in actor.layers if kind == "linear"], actor


def test_a_soup_run_averages_its_fine_tunes_and_resumes_the_unfinished_one(tmp_path):
    cfg = tiny("ppo", total_timesteps=64)
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.epochs = 2, "cascaded", 2
    cfg.soup.runs, cfg.soup.clone_weight = 2, 0.5
    train(cfg, tmp_path, progress=False, log=lambda *a: None)
    for name in ("clone.zip", "soup_0.zip", "soup_1.zip", "policy.zip", "final.zip"):
        assert (tmp_path / name).exists(), name
    (c, ca), (s0, a0), (s1, a1), (got, ga) = (_actor_layers(tmp_path / n) for n in
                                              ("clone.zip", "soup_0.zip", "soup_1.zip", "policy.zip"))
    assert not np.allclose(s0[0][0], s1[0][0])  # two seeds, two fine-tunes
    assert not np.allclose(s0[0][0], c[0][0])  # RL moved them off the clone
    for (W, b), (Wc, bc), (W0, b0), (W1, b1) in zip(got, c, s0, s1):
        np.testing.assert_allclose(W, 0.5 * Wc + 0.25 * W0 + 0.25 * W1, atol=1e-6)
        np.testing.assert_allclose(b, 0.5 * bc + 0.25 * b0 + 0.25 * b1, atol=1e-6)
    np.testing.assert_allclose(ga.obs_mean, 0.5 * ca.obs_mean + 0.25 * a0.obs_mean
                               + 0.25 * a1.obs_mean, atol=1e-6)
    meta = load_bundle(tmp_path / "policy.zip").meta
    assert meta["soup"]["weights"] == pytest.approx([0.5, 0.25, 0.25])
    assert meta["timesteps"] == 128
    # a run stopped during the second fine-tune: --resume keeps the first, redoes the second
    before = got
    (tmp_path / "soup_1.zip").unlink()
    (tmp_path / "policy.zip").unlink()
    lines: list[str] = []
    train(cfg, tmp_path, resume=True, progress=False, log=lines.append)
    assert any("1 of 2 fine-tunes done" in m for m in lines)
    assert any("fine-tune 2/2" in m for m in lines) and not any("fine-tune 1/2" in m for m in lines)
    again, _ = _actor_layers(tmp_path / "policy.zip")
    for (W, b), (W2, b2) in zip(before, again):  # the same seed gives the same fine-tune
        np.testing.assert_allclose(W, W2, atol=1e-6)
        np.testing.assert_allclose(b, b2, atol=1e-6)
    # more runs reuse the finished fine-tunes; another RL setting does not
    cfg.soup.runs = 3
    lines.clear()
    train(cfg, tmp_path, resume=True, progress=False, log=lines.append)
    assert any("2 of 3 fine-tunes done" in m for m in lines) and (tmp_path / "soup_2.zip").exists()
    cfg.algo_kwargs["learning_rate"] = 1e-3
    with pytest.raises(ValueError, match="soup_0.zip is a fine-tune of another config"):
        train(cfg, tmp_path, resume=True, progress=False, log=lambda *a: None)


def test_a_soups_env_is_its_fine_tunes_own_and_part_of_their_key(tmp_path):
    """``[soup] env``: the fine-tunes learn on [env] with it over (here every path hard),
    the warm start and the evaluations keep [env], and finished fine-tunes of another soup
    env are not reused."""
    from training.runs.soup import soup_key

    cfg = tiny("ppo", total_timesteps=64)
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.epochs = 2, "cascaded", 2
    cfg.soup.runs, cfg.soup.clone_weight = 2, 0.5
    cfg.soup.env = {"hard_paths": 1.0}
    trainer = Trainer(cfg, tmp_path, progress=False, log=lambda *a: None)
    trainer.setup(resume=False)
    trainer.train()
    fine_tune_env = trainer.models["shared"].get_env().venv.venv.core.config
    assert fine_tune_env.hard_paths == 1.0 and cfg.env_config.hard_paths == 0.0
    assert fine_tune_env.trajectory_length == cfg.env_config.trajectory_length
    assert soup_key(cfg) != soup_key(load_config(dict(cfg.as_dict(), soup={"runs": 2})))
    again = load_config(dict(cfg.as_dict(), soup={"runs": 3, "env": {"hard_paths": 1.0}}))
    assert soup_key(cfg) == soup_key(again)  # more runs reuse the finished fine-tunes
    assert "env = {hard_paths = 1.0}" in dump_config(cfg)


def test_a_shared_decentralised_run_clones_hard_demos_and_soups(tmp_path):
    """ma_shared_bc's recipe, tiny: each gantry's local observation labelled with its own
    share of the DP's move (hard paths too), then a soup of PPO fine-tunes."""
    from training.runs.imitation import collect_demos

    cfg = tiny("ma_shared_bc", total_timesteps=64)
    cfg.pretrain.demos, cfg.pretrain.hard_demos = 1, 1
    cfg.pretrain.expert, cfg.pretrain.epochs = "cascaded", 2
    cfg.soup.runs, cfg.soup.clone_weight = 2, 0.5
    T = cfg.env["trajectory_length"]
    obs, act = collect_demos(cfg, log=lambda *a: None)["shared"]
    from cable_envs.trajectories import random_hard
    from training.runs.imitation import hard_demo_seeds

    steps = (T - 1) + len(random_hard(hard_demo_seeds(0, 1)[0])) - 1
    assert act.shape == (4 * steps, 1)  # one row per gantry and step, each its own move
    train(cfg, tmp_path, progress=False, log=lambda *a: None)
    (c, ca), (s0, _), (s1, _), (got, _) = (_actor_layers(tmp_path / n) for n in
                                           ("clone.zip", "soup_0.zip", "soup_1.zip", "policy.zip"))
    for (W, b), (Wc, bc), (W0, b0), (W1, b1) in zip(got, c, s0, s1):
        np.testing.assert_allclose(W, 0.5 * Wc + 0.25 * W0 + 0.25 * W1, atol=1e-6)
        np.testing.assert_allclose(b, 0.5 * bc + 0.25 * b0 + 0.25 * b1, atol=1e-6)
    # the file acts as a decentralised team in the benchmark's loop
    from agents import make_task, rollout
    from training.base.policy_file import planner_from_file

    res = rollout(planner_from_file(tmp_path / "policy.zip"), make_task("line", T=T))
    assert np.isfinite(res.metrics.mean_tf) and -1.0 <= res.metrics.mean_tf <= 1.0


def test_soup_cli_averages_policy_files_and_names_what_does_not_fit(tmp_path, capsys):
    from cable_cli.main import main

    a = train(tiny("ppo"), tmp_path / "a", progress=False, log=lambda *x: None)
    b = train(tiny("ppo", seed=1), tmp_path / "b", progress=False, log=lambda *x: None)
    out = tmp_path / "soup.zip"
    assert main(["soup", str(out), str(a), str(b), "--weights", "1", "3"]) == 0
    (la, _), (lb, _), (got, actor) = (_actor_layers(p) for p in (a, b, out))
    for (W, bias), (Wa, ba), (Wb, bb) in zip(got, la, lb):
        np.testing.assert_allclose(W, 0.25 * Wa + 0.75 * Wb, atol=1e-6)
        np.testing.assert_allclose(bias, 0.25 * ba + 0.75 * bb, atol=1e-6)
    bundle = load_bundle(out)
    assert bundle.meta["soup"]["weights"] == pytest.approx([0.25, 0.75])
    # the SB3 model inside is the same average (what init_from would fine-tune)
    sb3 = bundle.sb3_models()["shared"].policy.state_dict()
    pa = load_bundle(a).sb3_models()["shared"].policy.state_dict()
    pb = load_bundle(b).sb3_models()["shared"].policy.state_dict()
    for k in ("value_net.weight", "log_std"):
        np.testing.assert_allclose(sb3[k].numpy(), 0.25 * pa[k].numpy() + 0.75 * pb[k].numpy(),
                                   atol=1e-6)
    assert rollout(planner_from_file(out), make_task("line")).metrics.velocity_violations == 0
    # what does not fit is named
    s = train(tiny("sac"), tmp_path / "s", progress=False, log=lambda *x: None)
    capsys.readouterr()
    for args, match in ([[str(out), str(a)], "at least two policy files"],
                        [[str(out), str(a), str(b), "--weights", "1"], "one weight >= 0 per file"],
                        [[str(out), str(a), str(b), "--weights", "1", "-1"], "one weight >= 0"],
                        [[str(out), str(a), str(s)], "s/policy.zip is a sac/single policy"],
                        [[str(out), str(a), str(tmp_path / "missing.zip")], "missing.zip does not exist"]):
        assert main(["soup", *args]) == 2
        err = capsys.readouterr().err
        assert err.startswith("cable-envs soup: error:") and match in err, err


def test_a_new_algorithm_is_one_registry_entry_a2c(tmp_path, capsys):
    """A2C is one entry of training.base.algos.ALGORITHMS: config validation, training, the
    policy file, the numpy actor, loading and the benchmark all take it from there."""
    from cable_cli.main import main
    from training.base.algos import ALGORITHMS

    assert "a2c" in ALGORITHMS and ALGORITHMS["a2c"].multi_agent
    toml = (tmp_path / "a2c.toml")
    toml.write_text(dump_config(tiny("ppo")).replace('algo = "ppo"', 'algo = "a2c"')
                    .replace('name = "ppo"', 'name = "a2c"'))
    text = toml.read_text()
    start = text.index("[algo_kwargs]")
    end = text.index("\n[", start + 1)
    toml.write_text(text[:start] + "[algo_kwargs]\nlearning_rate = 0.0007\nn_steps = 8\ngamma = 0.9\n"
                    + text[end:])
    cfg = load_config(toml)
    assert cfg.algo == "a2c"
    path = train(cfg, tmp_path / "run", progress=False, log=lambda *a: None)
    bundle = load_bundle(path)
    assert bundle.meta["algo"] == "a2c"
    sb3 = bundle.sb3_models()["shared"]
    assert type(sb3).__name__ == "A2C"
    obs = np.random.default_rng(1).normal(size=(5, bundle.actors["shared"].packed.obs_dim))
    vn = load_bundle(path).actors["shared"]
    x = np.clip((obs - vn.obs_mean) / np.sqrt(vn.obs_var + vn.epsilon), -vn.clip_obs, vn.clip_obs)
    np.testing.assert_allclose(bundle.actors["shared"](obs.astype(np.float32)),
                               sb3.predict(x, deterministic=True)[0], atol=1e-5)
    (tmp_path / "pols").mkdir()
    (tmp_path / "pols" / "a2c.zip").write_bytes(path.read_bytes())
    rc = main(["benchmark", "--out", str(tmp_path / "res"), "--trajectories", "line",
               "--seeds", "1", "--policies", str(tmp_path / "pols"), "--methods", "static", "a2c",
               "--dp-points", "21"])
    assert rc == 0, capsys.readouterr().err
    assert "| a2c |" in (tmp_path / "res" / "benchmark.md").read_text()
    with pytest.raises(ConfigError, match=r"\['n_epochs'\] not accepted by A2C"):
        toml.write_text(toml.read_text().replace("n_steps = 8", "n_steps = 8\nn_epochs = 3"))
        load_config(toml)


def _plan_train_draw_benchmark(tmp_path, capsys, scenario: str, cfg, policy: str,
                               others: dict | None = None):
    """In ``tmp_path`` (the cwd): plan, train ``cfg`` on ``scenario``, draw Fig. 8 and
    benchmark with the new policy (saved as ``pols/<policy>.zip``, beside ``others``:
    name -> bytes); returns the benchmark's exit code and the captured output."""
    from cable_cli.main import main
    from cable_envs.trajectories import make_trajectory

    np.save(tmp_path / "short.npy", make_trajectory("sprint_eight", 10))
    assert main(["plan", "--method", "cascaded", "dp", "--scenario", scenario,
                 "--trajectory", "short.npy"]) == 0
    cfg.env["scenario"] = scenario
    pol = train(cfg, tmp_path / "run", progress=False, log=lambda *a: None)
    (tmp_path / "pols").mkdir()
    (tmp_path / "pols" / f"{policy}.zip").write_bytes(pol.read_bytes())
    for name, data in (others or {}).items():
        (tmp_path / "pols" / f"{name}.zip").write_bytes(data)
    assert main(["figures", "--out", "figs", "--only", "8", "--scenario", scenario,
                 "--trajectory", "short.npy"]) == 0
    rc = main(["benchmark", "--scenario", scenario, "--policies", "pols", "--out", "res",
               "--trajectories", "short.npy", "--seeds", "1"])
    return rc, capsys.readouterr()


def test_a_users_own_scenario_file_end_to_end(tmp_path, capsys, monkeypatch):
    """A copy of paper.toml with 1.6 m horizontal rails (wide.toml): plan, train, draw and
    benchmark on it, the policy just trained included (matched by the scenario's content,
    not its name; the default grid follows the longer strokes)."""
    import warnings

    from cable_envs.model.scenario_file import BUILTIN_DIR, ScenarioWarning
    from training.base.policy_file import POLICY_DIR

    text = (BUILTIN_DIR / "paper.toml").read_text()
    text = text.replace('start = [-0.5, -1.0]\nangle_deg = 0.0\nstroke = 1.0',
                        'start = [-0.8, -1.0]\nangle_deg = 0.0\nstroke = 1.6')
    text = text.replace('start = [0.5, 1.0]\nangle_deg = 180.0\nstroke = 1.0',
                        'start = [0.8, 1.0]\nangle_deg = 180.0\nstroke = 1.6')
    monkeypatch.chdir(tmp_path)
    (tmp_path / "wide.toml").write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        rc, out = _plan_train_draw_benchmark(
            tmp_path, capsys, "wide.toml", tiny("ppo", total_timesteps=200), "wide_ppo",
            {"paper_ppo": (POLICY_DIR / "ppo.zip").read_bytes()})
    assert rc == 0, out.err
    md = (tmp_path / "res" / "benchmark.md").read_text()
    assert "| wide_ppo |" in md and "| dp |" in md and "| paper_ppo |" not in md
    assert "skipping paper_ppo.zip: trained on scenario 'paper'" in out.out
    assert "skipping wide_ppo.zip" not in out.out


@pytest.mark.parametrize("config", ["mixed_ppo_bc", "mixed_ma_shared_bc"])
def test_a_users_own_team_end_to_end(tmp_path, capsys, monkeypatch, config):
    """A scenario file of the user's own with another team (mixed.toml with a 1.4 m rail
    for A and a triangular region for the mobile base B): plan, train a few hundred steps
    (centralised, and decentralised with one shared policy for both action sizes), draw
    Fig. 8 and benchmark on it, the policy just trained included."""
    from cable_envs.model.scenario_file import BUILTIN_DIR

    text = (BUILTIN_DIR / "mixed.toml").read_text().replace('name = "mixed"', 'name = "mine"')
    text = text.replace('start = [-0.5, -1.0]\nangle_deg = 0.0\nstroke = 1.0',
                        'start = [-0.7, -1.0]\nangle_deg = 0.0\nstroke = 1.4')
    text = text.replace('x_range = [0.8, 1.0]\ny_range = [-0.6, 0.6]',
                        'region = [[0.7, -0.7], [1.0, -0.7], [1.0, 0.7]]')
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text(text)
    cfg = tiny(config, total_timesteps=300)
    cfg.pretrain.demos = 3
    rc, out = _plan_train_draw_benchmark(tmp_path, capsys, "mine.toml", cfg, "mine")
    assert rc == 0, out.err
    md = (tmp_path / "res" / "benchmark.md").read_text()
    assert "| mine |" in md and "| dp |" in md and "| cascaded |" in md
    import csv

    rows = list(csv.DictReader(open(tmp_path / "res" / "benchmark.csv")))
    assert {r["method"] for r in rows} >= {"mine", "dp", "cascaded", "static"}
    v = [float(r["velocity_violations"]) for r in rows if r.get("velocity_violations")]
    v = [x for x in v if x == x]  # the ceiling has none (NaN): it is not a plan
    assert v and all(x == 0 for x in v)


def test_a_shared_policy_acts_for_agents_of_every_size_as_padding_each_gives():
    """The shipped ``mixed_ma_shared_bc`` (gantries and a mobile base: observations of two
    sizes, one network): the planner's batched decision equals padding every agent's
    observation and acting on each alone, step by step along a path."""
    from agents import make_task, rollout
    from cable_envs.multi import transport_v0
    from cable_envs.multi.transport_v0 import pad
    from training.base.policy_file import POLICY_DIR, planner_from_file

    p = planner_from_file(POLICY_DIR / "mixed_ma_shared_bc.zip", "m")
    task = make_task("figure_eight", "mixed", T=25)
    got = rollout(p, task).plan.q
    actor = p._policies["shared"]
    env = transport_v0.parallel_env(obs_mode="local", **p._env_kwargs(task))
    obs, _ = env.reset(seed=0, options={"trajectory": task.trajectory,
                                        "initial_positions": task.q_start})
    sizes = {a: sl.stop - sl.start for a, sl in env.agent_slices.items()}
    assert len(set(len(o) for o in obs.values())) > 1  # the sizes do differ
    want = [env.core.q[0].copy()]
    while env.agents:
        acts = {a: actor(pad(obs[a], actor.packed.obs_dim)[None])[0][: sizes[a]]
                for a in env.possible_agents}
        obs, *_ = env.step(acts)
        want.append(env.core.q[0].copy())
    np.testing.assert_array_equal(got, np.array(want))


def test_the_trajopt_experts_starts_reach_the_planner_and_the_plan_cache_key():
    from agents.trajopt import TRAJOPT_RIVALS
    from training.base.config import load_config
    from training.runs.imitation import _planner
    from training.runs.plan_cache import _key

    cfg = load_config("ppo_bc")
    cfg.pretrain.expert = "trajopt"
    assert _planner(cfg).rivals == TRAJOPT_RIVALS and "expert_rivals" not in _key(cfg)
    cfg.pretrain.expert_rivals = ["cascaded", "static"]
    assert _planner(cfg).rivals == ("cascaded", "static")
    assert _key(cfg)["expert_rivals"] == ["cascaded", "static"]  # another cache


def test_remote_demonstrations_come_in_batches_each_cached_before_the_next(tmp_path, monkeypatch):
    """Planned as tasks, demonstrations arrive a batch at a time: a progress line each, and
    the plan cache saved each time, so a run stopped in the second batch keeps the first."""
    from training.runs import imitation
    from training.runs.plan_cache import PlanCache

    class Pool:  # an executor that is not the serial one, run here
        name, calls = "pool", 0

        def map(self, fn, items):
            Pool.calls += 1
            if Pool.calls == 2:
                raise KeyboardInterrupt
            return [fn(x) for x in items]

    monkeypatch.setattr(imitation, "REMOTE_BATCH", 2)
    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.hard_demos = 3, 1
    cfg.pretrain.plan_cache = str(tmp_path / "plans")
    lines: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        imitation.collect_demos(cfg, lines.append, None, Pool())
    assert "  planned 2/4 as tasks" in lines
    assert PlanCache(cfg.pretrain.plan_cache, cfg).loaded == 2
    Pool.calls = 2  # no more interruptions: the rest is planned, the first two are not again
    lines.clear()
    imitation.collect_demos(cfg, lines.append, None, Pool())
    assert any("planning 2 demonstrations as pool tasks" in m for m in lines)
    assert PlanCache(cfg.pretrain.plan_cache, cfg).loaded == 4


def test_retrain_distils_a_student_from_its_teacher_as_retrained(tmp_path, monkeypatch):
    import types

    import training.runs.retrain as retrain_mod

    seen = {}

    def fake_train(cfg, run_dir):  # records what each run was given; trains nothing
        seen[cfg.name, str(run_dir)] = cfg.pretrain.teacher
        return Path(run_dir) / "policy.zip"

    monkeypatch.setattr(retrain_mod, "train", fake_train)
    monkeypatch.setattr(retrain_mod, "load_bundle",
                        lambda p: types.SimpleNamespace(meta={"name": Path(p).parent.name}))
    out = retrain_mod.retrain(("teachers/ma_independent", "ma_independent"), runs=tmp_path,
                              log=lambda *a: None)
    teacher_run = tmp_path / "teachers" / "ma_independent"
    assert seen == {("ma_independent", str(teacher_run)): "",
                    ("ma_independent", str(tmp_path / "ma_independent")):
                        str(teacher_run / "policy.zip")}
    assert out == {"ma_independent": tmp_path / "ma_independent" / "policy.zip"}  # no teacher


def test_benchmarl_run_passes_its_network_sizes_and_task_options_on(monkeypatch, capsys):
    import types

    import training.runs.benchmarl_run as bm

    got = {}

    def fake_train(algorithm, task, frames, **kw):  # BenchMARL is not needed to check the CLI
        got.update(kw, algorithm=algorithm, task=task, frames=frames)
        meta = {"name": "x", "timesteps": frames, "wall_s": 1.0,
                "validation": {"mean_tf": 0.5, "closure_fraction": 1.0}}
        return types.SimpleNamespace(meta=meta, path=None)

    monkeypatch.setattr(bm, "train", fake_train)
    bm.main(["--frames", "600", "--cells", "64", "32"])
    assert got["cells"] == (64, 32) and got["frames"] == 600 and got["task_config"] is None
    bm.main(["--frames", "600"])
    assert got["cells"] == (256, 256)  # BenchMARL's own default MLP
    assert "x: 600 team steps" in capsys.readouterr().out


def test_a_serial_map_reports_each_item_in_order_and_progress_logs_about_ten_times():
    from training.base.parallel import SerialExecutor, progress_log

    seen: list[tuple[int, int]] = []
    assert SerialExecutor().map(str, [3, 1, 2], lambda i, k: seen.append((i, k))) == \
        ["3", "1", "2"]
    assert seen == [(0, 1), (1, 2), (2, 3)]
    lines: list[str] = []
    SerialExecutor().map(abs, list(range(-25, 0)), progress_log(lines.append, "paths", 25))
    # every 25 // 10 = 2 items, and the last
    assert [m.split(" (")[0] for m in lines] == \
        [f"  {k}/25 paths done" for k in (*range(2, 25, 2), 25)]
    lines.clear()
    done = progress_log(lines.append, "cases", 2, steps=2, label=lambda i: f"case {i}")
    done(1, 1)
    assert lines[0].startswith("  1/2 cases done (") and lines[0].endswith(" s, last case 1)")
