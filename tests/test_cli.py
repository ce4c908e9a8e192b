import csv

import numpy as np

from cable_cli.main import main


def test_figures_cli_writes_png_and_csv(tmp_path):
    assert main(["figures", "--out", str(tmp_path), "--only", "6", "7"]) == 0
    for stem in ("fig6_attachment_sweep", "fig7_base_sweep"):
        png = tmp_path / f"{stem}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        rows = list(csv.DictReader(open(tmp_path / f"{stem}.csv")))
        assert len(rows) == 61 * 61
        tf = np.array([float(r["tf"]) for r in rows])
        assert np.all((tf == -1) | ((tf > 0) & (tf <= 1))) and np.any(tf == -1) and np.any(tf > 0)


def test_figures_cli_unknown_figure(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--only", "99"]) == 2
    assert "unknown figure" in capsys.readouterr().err


def test_speed_prints_a_table(capsys):
    assert main(["speed", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "cable-envs speed: model" in out and "cable-envs speed: decisions" in out
    assert "configs -> TF" in out and "solves/s" in out and "x plain numpy" in out
    assert "x faster than cascaded" in out  # every shipped policy against the optimiser
    assert "in the env's loop" in out  # as the benchmark times a decision


def test_bench_is_the_speed_benchmarks_old_name(capsys):
    assert main(["bench", "--quick", "--only", "envs"]) == 0
    out = capsys.readouterr().out
    assert "cable-envs speed: envs" in out and "CartPole-v1" in out and "model" not in out


def test_fig8_on_a_user_trajectory_file(tmp_path):
    from cable_envs.trajectories import make_trajectory

    traj = tmp_path / "short.npy"
    np.save(traj, make_trajectory("paper", 12))
    assert main(["figures", "--out", str(tmp_path), "--only", "8", "--trajectory", str(traj)]) == 0
    assert (tmp_path / "fig8_trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(open(tmp_path / "fig8_trajectory.csv")))
    assert {r["method"] for r in rows} == {"cascaded", "dp"} and len(rows) == 2 * 12
    tf = np.array([float(r["tf"]) for r in rows])
    assert tf[0] == -1.0  # the paper's start is outside closure at mid-stroke
    tens = np.array([[float(r[f"tension_{a}"]) for a in "ABCD"] for r in rows])
    assert np.all(tens[tf > 0].max(axis=1) == 1.0) and np.all(tens[tf <= 0] == 0.0)
