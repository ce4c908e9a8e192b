"""The held-out family: its kinds, lengths and paces, its own seeds, and that no training
config can evaluate on it."""

import numpy as np
import pytest

from training.base.config import ConfigError, load_config
from training.protocol.eval_sets import make_eval_tasks
from training.protocol.heldout import HELDOUT_KINDS, heldout_path
from training.protocol.seeds import HELDOUT_SEED_BASE, SEED_BASES


def test_the_family_is_what_the_protocol_says():
    paths = [heldout_path(k) for k in range(24)]
    assert all(40 <= len(p) <= 200 for p in paths)
    assert {len(p) for p in paths} != {len(paths[0])}  # lengths vary
    speeds = [np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).max() / 0.1 for p in paths]
    assert max(speeds) <= 0.85 and max(speeds) >= 0.6  # up to 0.8 m/s
    sweeps = [p for k, p in enumerate(paths) if HELDOUT_KINDS[k % 4] == "sweep"]
    assert all(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).max() / 0.1 <= 0.16 for p in sweeps)
    corners = [p for k, p in enumerate(paths) if HELDOUT_KINDS[k % 4] == "corners"]
    for p in corners:  # sharp: somewhere the heading turns by more than 45 degrees in a step
        d = np.diff(p[:, :2], axis=0)
        ang = np.arctan2(d[:, 1], d[:, 0])
        assert np.max(np.abs(np.angle(np.exp(1j * np.diff(ang))))) > np.pi / 4
    np.testing.assert_array_equal(heldout_path(5), heldout_path(5))  # seeded
    tasks = make_eval_tasks(["heldout:0", "heldout:1"], {})
    np.testing.assert_array_equal(tasks[1].trajectory, heldout_path(1))


def test_its_seeds_are_apart_from_every_other_stream():
    from training.protocol.seeds import (
        DEMO_SEED_BASE,
        FAMILY_DEMO_SEED_BASE,
        HARD_DEMO_SEED_BASE,
        MAX_DEMOS,
    )

    others = [DEMO_SEED_BASE, HARD_DEMO_SEED_BASE, FAMILY_DEMO_SEED_BASE] + [
        v for k, v in SEED_BASES.items() if k != "heldout"]
    assert SEED_BASES["heldout"] == HELDOUT_SEED_BASE
    for base in others:  # every stream holds under 10,000 * run seeds + MAX_DEMOS
        assert base + 10_000 * 50 + MAX_DEMOS < HELDOUT_SEED_BASE or base > HELDOUT_SEED_BASE + 1_000_000
    # the hard and family streams share each run seed's block of 10,000, in halves
    for run_seed in (0, 1, 49):
        hard = range(HARD_DEMO_SEED_BASE + 10_000 * run_seed,
                     HARD_DEMO_SEED_BASE + 10_000 * run_seed + MAX_DEMOS)
        fam = range(FAMILY_DEMO_SEED_BASE + 10_000 * run_seed,
                    FAMILY_DEMO_SEED_BASE + 10_000 * run_seed + MAX_DEMOS)
        assert hard.stop <= fam.start and fam.stop <= HARD_DEMO_SEED_BASE + 10_000 * (run_seed + 1)


@pytest.mark.parametrize("spec", ["heldout:3", "test:0"])
def test_no_training_config_can_choose_checkpoints_on_report_sets(tmp_path, spec):
    p = tmp_path / "c.toml"
    p.write_text((load_config("ppo").source and open(load_config("ppo").source).read())
                 .replace('trajectories = ["validation:0"', f'trajectories = ["{spec}", "validation:0"'))
    with pytest.raises(ConfigError, match="final report's held-out family"):
        load_config(p)


def test_the_validation_family_has_the_kinds_on_other_seeds():
    from training.protocol.heldout import family_path
    from training.protocol.seeds import FAMILY_VALIDATION_SEED_BASE

    assert SEED_BASES["validation_family"] == FAMILY_VALIDATION_SEED_BASE
    assert SEED_BASES["validation_family"] + 1_000 < SEED_BASES["test"]
    val = [family_path(k, FAMILY_VALIDATION_SEED_BASE) for k in range(8)]
    held = [heldout_path(k) for k in range(8)]
    assert all(40 <= len(p) <= 200 for p in val)
    assert not any(len(a) == len(b) and np.allclose(a, b) for a in val for b in held)
    sweeps = [p for k, p in enumerate(val) if HELDOUT_KINDS[k % 4] == "sweep"]
    assert all(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).max() / 0.1 <= 0.16 for p in sweeps)
    tasks = make_eval_tasks(["validation_family:2"], {})
    np.testing.assert_array_equal(tasks[0].trajectory, val[2])

def test_a_training_config_may_choose_checkpoints_on_the_validation_family(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(open(load_config("ppo").source).read()
                 .replace('trajectories = ["validation:0"', 'trajectories = ["validation_family:0"'))
    assert "validation_family:0" in load_config(p).eval.trajectories
