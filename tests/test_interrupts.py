"""Nothing a user made is lost: interrupted runs leave every file readable and resumable,
a run folder is never overwritten without --resume, and eval.csv's clock goes on."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from training.base.config import dump_config  # noqa: E402
from training.base.policy_file import load_bundle, load_checkpoint  # noqa: E402
from training.runs.train import TrainingInterrupted, train  # noqa: E402

from .test_training import tiny  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _readable(run: Path) -> None:
    """Every file the run wrote loads; no temporary file is left behind."""
    assert not list(run.glob(".*.tmp")), list(run.glob(".*"))
    for f in run.glob("*.zip"):
        load_bundle(f)
    if (run / "checkpoint.zip").exists():
        load_checkpoint(run / "checkpoint.zip")
    if (run / "eval.csv").exists():
        rows = list(csv.DictReader(open(run / "eval.csv")))
        assert all(float(r["mean_tf"]) <= 1 for r in rows)


def test_an_interrupt_mid_write_keeps_every_file_readable_and_the_run_resumable(tmp_path, monkeypatch):
    """Ctrl-C arrives while a file is being written (after its bytes, before the rename)."""
    import cable_envs.io as cio

    real, calls = os.replace, []

    def interrupted(src, dst):
        calls.append(dst)
        if len(calls) == 4:  # the fourth file written: mid-run
            raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(cio.os, "replace", interrupted)
    cfg = tiny("ppo", total_timesteps=800)
    with pytest.raises(TrainingInterrupted, match="interrupted at"):
        train(cfg, tmp_path, progress=False, log=lambda *a: None)
    monkeypatch.setattr(cio.os, "replace", real)
    _readable(tmp_path)
    assert (tmp_path / "checkpoint.zip").exists()
    path = train(cfg, tmp_path, resume=True, progress=False, log=lambda *a: None)
    assert load_bundle(path).meta["timesteps"] >= 1
    assert load_checkpoint(tmp_path / "checkpoint.zip")[0].meta["timesteps"] >= 800
    _readable(tmp_path)


def test_a_run_folder_is_not_overwritten_without_resume(tmp_path):
    cfg = tiny("ppo", total_timesteps=200)
    train(cfg, tmp_path, progress=False, log=lambda *a: None)
    before = (tmp_path / "policy.zip").read_bytes()
    with pytest.raises(ValueError, match=r"already holds a run \(checkpoint.zip, policy.zip\): "
                                         r"continue it with --resume"):
        train(cfg, tmp_path, progress=False, log=lambda *a: None)
    assert (tmp_path / "policy.zip").read_bytes() == before


def test_eval_wall_time_goes_on_after_a_resume(tmp_path):
    cfg = tiny("ppo", total_timesteps=400)
    train(cfg, tmp_path, progress=False, log=lambda *a: None)
    first = [float(r["wall_s"]) for r in csv.DictReader(open(tmp_path / "eval.csv"))]
    more = tiny("ppo", total_timesteps=800)
    train(more, tmp_path, resume=True, progress=False, log=lambda *a: None)
    walls = [float(r["wall_s"]) for r in csv.DictReader(open(tmp_path / "eval.csv"))]
    assert walls[: len(first)] == first and len(walls) > len(first)
    assert walls == sorted(walls) and walls[len(first)] >= first[-1]


def _as_background_job() -> None:
    """In the child: SIGINT ignored, as bash starts a background job (``cmd &``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_the_train_command_saves_says_how_to_resume_and_exits_130(tmp_path, sig):
    cfg = tiny("ppo", total_timesteps=10_000_000)
    cfg.eval.every = cfg.checkpoint.every = 64
    (tmp_path / "long.toml").write_text(dump_config(cfg))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "cable_cli", "train", "--config",
                             str(tmp_path / "long.toml"), "--out", str(tmp_path / "run"),
                             "--no-progress"], cwd=tmp_path, env=env, stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True, preexec_fn=_as_background_job)
    deadline = time.time() + 120
    while not (tmp_path / "run" / "checkpoint.zip").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(0.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Resume with:" in err and "--resume --out" in err
    _readable(tmp_path / "run")
    assert load_checkpoint(tmp_path / "run" / "checkpoint.zip")[0].meta["timesteps"] > 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_benchmark_leaves_the_earlier_results_whole(tmp_path, sig):
    out = tmp_path / "res"
    out.mkdir()
    (out / "benchmark.md").write_text("an earlier run\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1"}
    # started as a shell's background job is (SIGINT ignored, which Python keeps): the
    # command must listen to SIGINT itself
    proc = subprocess.Popen([sys.executable, "-m", "cable_cli", "benchmark", "--out", str(out),
                             "--seeds", "3"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_as_background_job)
    line = proc.stdout.readline()  # the first case has started
    assert line, proc.stderr.read()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "nothing in" in err, err
    assert (out / "benchmark.md").read_text() == "an earlier run\n"
    assert not list(out.rglob(".*.tmp"))
