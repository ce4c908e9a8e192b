"""Every env and planner on the ``paper`` scenario gives, bit for bit, the observations,
rewards and plans stored before the env core was split into named parts."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def now() -> dict[str, np.ndarray]:
    spec = importlib.util.spec_from_file_location("make_rollout", DATA / "make_rollout.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.rollouts()


def test_rollouts_match_the_stored_reference_bit_for_bit(now):
    ref = np.load(DATA / "rollout_paper.npz")
    assert sorted(now) == sorted(ref.files)
    for key in ref.files:
        np.testing.assert_array_equal(now[key], ref[key], err_msg=key)


@pytest.fixture(scope="module")
def now_teams() -> dict[str, np.ndarray]:
    spec = importlib.util.spec_from_file_location("make_rollout", DATA / "make_rollout.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.team_rollouts()


def test_other_teams_match_their_reference_bit_for_bit(now_teams):
    """``mixed`` and ``mobile``: the general env, the parallel env and the planners give
    the numbers stored before robot kinds became plug-ins."""
    ref = np.load(DATA / "rollout_teams.npz")
    assert sorted(now_teams) == sorted(ref.files)
    for key in ref.files:
        np.testing.assert_array_equal(now_teams[key], ref[key], err_msg=key)
