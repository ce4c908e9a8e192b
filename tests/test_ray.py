"""Ray: a sweep on a local Ray with 2 CPUs and on a simulated two-node cluster, and the
parallel parts (the experts' demonstrations, the refined DAgger rounds' optimisations,
benchmark cases, a soup's fine-tunes) giving exactly what a serial run gives."""

import numpy as np
import pytest

pytest.importorskip("ray")
pytest.importorskip("stable_baselines3")

import ray  # noqa: E402

from training.base.config import dump_config  # noqa: E402
from training.base.parallel import RayExecutor, SerialExecutor  # noqa: E402
from training.base.policy_file import load_bundle  # noqa: E402

from .test_training import tiny  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    if ray.is_initialized():
        ray.shutdown()
    ex = RayExecutor(num_cpus=2)
    yield ex
    ray.shutdown()


def test_a_ray_map_reports_each_item_as_it_arrives_and_keeps_the_order(local_ray):
    seen: list[tuple[int, int]] = []
    out = local_ray.map(lambda x: x * x, list(range(7)), lambda i, k: seen.append((i, k)))
    assert out == [x * x for x in range(7)]
    assert sorted(i for i, _ in seen) == list(range(7))  # each item once, any order
    assert [k for _, k in seen] == list(range(1, 8))  # counted as they arrive


def _actor(path):
    return [p for k, p in load_bundle(path).actors["shared"].layers if k == "linear"]


def test_demonstrations_as_ray_tasks_are_the_serial_ones(local_ray, tmp_path):
    from training.runs.imitation import collect_demos

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.hard_demos = 3, 1
    plans_s, plans_r = [], []
    serial = collect_demos(cfg, lambda *a: None, plans_s, SerialExecutor())
    cfg.pretrain.plan_cache = str(tmp_path / "plans")  # and the tasks fill the shared cache
    remote = collect_demos(cfg, lambda *a: None, plans_r, local_ray)
    for key in serial:
        for a, b in zip(serial[key], remote[key]):
            np.testing.assert_array_equal(a, b)
    for (t1, k1, _), (t2, k2, _) in zip(plans_s, plans_r):
        np.testing.assert_array_equal(t1, t2)
        np.testing.assert_array_equal(k1, k2)
    from training.runs.plan_cache import PlanCache

    assert PlanCache(cfg.pretrain.plan_cache, cfg).loaded == 4  # no trial plans these again


def test_refined_dagger_rounds_optimised_as_ray_tasks_are_the_serial_ones(local_ray):
    from training.base.algos import build_model
    from training.runs.imitation import collect_demos, dagger_round
    from training.runs.train import Trainer

    cfg = tiny("ppo")
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.dagger_rounds = 3, "cascaded", 1
    cfg.pretrain.dagger_labels = "refined"
    plans: list = []
    collect_demos(cfg, log=lambda *a: None, plans=plans)
    venv = Trainer(cfg, "/nonexistent-unused", progress=False).vec_env("shared")
    model = build_model(cfg, venv, None)
    serial = dagger_round(cfg, model, venv, plans)
    remote = dagger_round(cfg, model, venv, plans, local_ray)
    assert len(serial[0]) == 3 * (cfg.env["trajectory_length"] - 1)
    for a, b in zip(serial, remote):  # states, labels, own actions
        np.testing.assert_array_equal(a, b)


def test_benchmark_cases_as_ray_tasks_give_the_serial_table(local_ray, tmp_path):
    from training.evaluation.benchmark import run_benchmark

    kw = dict(trajectories=["line", "sprint_eight"], seeds=2, methods=["static", "cascaded", "dp"],
              policies={}, dp_points=21, log=lambda *a: None)
    run_benchmark(tmp_path / "s", executor=SerialExecutor(), **kw)
    lines: list[str] = []
    run_benchmark(tmp_path / "r", executor=local_ray, **{**kw, "log": lines.append})
    # progress as the cases finish, not only once all of them have
    done = [m for m in lines if " cases done (" in m]
    assert len(done) == 4 and done[-1].startswith("  4/4 cases done (")
    assert lines.index(done[-1]) < next(k for k, m in enumerate(lines) if m.startswith("[1/4]"))

    def rows(p):
        import csv

        return [{k: v for k, v in r.items() if k != "ms_per_decision"}
                for r in csv.DictReader(open(p / "benchmark.csv"))]

    assert rows(tmp_path / "s") == rows(tmp_path / "r") and len(rows(tmp_path / "s")) == 4 * (4 + 1)


def test_compare_rollouts_as_ray_tasks_give_the_serial_scores(local_ray):
    from training.evaluation.compare import compare

    env = {"scenario": "paper", "trajectory_length": 12}
    methods = ["training/policies/ppo_bc.zip", "cascaded", "trajopt"]
    sets = ["validation:0-1", "validation_hard:0"]
    serial = compare(methods, sets, env, log=lambda *a: None, starts=2)
    lines: list[str] = []
    remote = compare(methods, sets, env, log=lines.append, starts=2, executor=local_ray)
    assert lines[0] == "  18 rollouts as ray tasks"  # 3 methods x 3 paths x 2 starts
    assert any(m.startswith("  18/18 rollouts done (") for m in lines)
    for m in methods:
        for s in sets:
            assert remote[m][s] == serial[m][s]  # every figure, each case's score included
    assert len(serial["cascaded"]["validation:0-1"]["scores"]) == 4


def test_a_soups_fine_tunes_as_ray_tasks_give_the_serial_soup(local_ray, tmp_path):
    from training.runs.train import train

    cfg = tiny("ppo", total_timesteps=64)
    cfg.pretrain.demos, cfg.pretrain.expert, cfg.pretrain.epochs = 2, "cascaded", 2
    cfg.soup.runs, cfg.soup.clone_weight = 2, 0.5
    a = train(cfg, tmp_path / "serial", progress=False, log=lambda *a: None)
    lines: list[str] = []
    b = train(cfg, tmp_path / "ray", progress=False, log=lines.append, executor=local_ray)
    assert any("2 fine-tunes as ray tasks" in m for m in lines)
    assert any(m.startswith("  2/2 fine-tunes done (") for m in lines)
    for (W1, b1), (W2, b2) in zip(_actor(a), _actor(b)):
        np.testing.assert_array_equal(W1, W2)
        np.testing.assert_array_equal(b1, b2)
    import csv

    ev = lambda p: [r["timesteps"] for r in csv.DictReader(open(p / "eval.csv"))]  # noqa: E731
    assert ev(tmp_path / "serial") == ev(tmp_path / "ray")


def test_a_sweep_on_a_local_ray(local_ray, tmp_path):
    from training.sweeps.sweep import parse_param, parse_seeds, sweep

    (tmp_path / "tiny.toml").write_text(dump_config(tiny("ppo", total_timesteps=200)))
    params = [parse_param("algo_kwargs.learning_rate=1e-4,3e-4")]
    md = sweep(tmp_path / "tiny.toml", params, parse_seeds("0"), tmp_path / "sw", log=lambda *a: None)
    text = md.read_text()
    assert text.count("| ppo_t00") == 2 and "(best)" in text
    trials = sorted((tmp_path / "sw" / "trials").iterdir())
    assert len(trials) == 2 and all((t / "policy.zip").exists() for t in trials)
    vals = [load_bundle(t / "policy.zip").meta["validation"]["mean_tf"] for t in trials]
    best = text.split(" **(best)")[0].rsplit("| ", 1)[1].strip()
    assert best == trials[int(np.argmax(vals))].name  # chosen on validation
    # the same sweep again resumes its trials (each a normal run folder)
    again = sweep(tmp_path / "tiny.toml", params, [0], tmp_path / "sw", log=lambda *a: None)
    assert again.read_text().count("| ppo_t00") == 2


def test_sweep_arguments_are_checked():
    from training.sweeps.sweep import parse_param, parse_seeds

    assert parse_seeds("0-3") == [0, 1, 2, 3] and parse_seeds("1,5") == [1, 5]
    assert parse_param("policy.net_arch=[64, 64];[128, 128]") == ("policy.net_arch", [[64, 64], [128, 128]])
    assert parse_param("algo_kwargs.gamma=0.9,0.99") == ("algo_kwargs.gamma", [0.9, 0.99])
    with pytest.raises(ValueError, match="--seeds"):
        parse_seeds("3-1")
    with pytest.raises(ValueError, match="--param"):
        parse_param("gamma")


def test_a_sweep_on_a_simulated_two_node_cluster(tmp_path):
    from ray.cluster_utils import Cluster

    from training.sweeps.sweep import sweep

    if ray.is_initialized():
        ray.shutdown()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    try:
        (tmp_path / "tiny.toml").write_text(dump_config(tiny("ppo", total_timesteps=200)))
        md = sweep(tmp_path / "tiny.toml", [], [0, 1], tmp_path / "sw", scheduler="asha",
                   address=cluster.address, log=lambda *a: None)
        assert len(ray.nodes()) == 2
        assert md.read_text().count("| ppo_t00") == 2 and "scheduler asha" in md.read_text()
        assert all((t / "policy.zip").exists() for t in (tmp_path / "sw" / "trials").iterdir())
    finally:
        ray.shutdown()
        cluster.shutdown()


def test_the_any_team_report_as_ray_tasks_is_the_serial_one(local_ray, tmp_path):
    from training.base.paths import POLICY_DIR
    from training.evaluation.any_team import any_team_report

    kw = dict(teams=["random:0", "random_arms:1"], trajectories=["line"], methods=["static"])
    lines: list[str] = []
    serial = any_team_report(POLICY_DIR / "any_team_bc.zip", out=tmp_path / "s", log=lines.append, **kw)
    remote = any_team_report(POLICY_DIR / "any_team_bc.zip", out=tmp_path / "r", log=lines.append,
                             executor=local_ray, **kw)
    def scores(folder):  # every column but the decision time
        return [x.rsplit(",", 1)[0] for x in (folder / "any_team.csv").read_text().splitlines()]
    assert scores(tmp_path / "s") == scores(tmp_path / "r") and len(scores(tmp_path / "s")) == 7
    drop = ("Wall time",)  # the one line that differs
    assert [x for x in serial.splitlines() if not x.startswith(drop)] \
        == [x for x in remote.splitlines() if not x.startswith(drop)]
    assert "  2 cases of 2 teams as ray tasks" in lines
    assert any(x.startswith("  2/2 cases done") and "random_arms:1 line seed 0" in x for x in lines)
