import numpy as np
import pytest

from cable_envs import load_scenario
from cable_envs.model import Attachment, FixedWinch, Payload, Scenario


@pytest.fixture(scope="session")
def paper():
    return load_scenario("paper")


def fixed_scenario(winches, attachments, com=(0.0, 0.0), name="fixed"):
    """Fixed winches pulling free attachment points of a big square payload."""
    outline = np.array([[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]) + np.asarray(com)
    agents = [FixedWinch(f"W{i}", float(x), float(y)) for i, (x, y) in enumerate(winches)]
    specs = tuple(Attachment.at(*(np.asarray(a) + np.asarray(com))) for a in attachments)
    return Scenario(agents, Payload(outline, com, specs), (-5, 5, -5, 5), name)


def random_configs(scenario, n, seed=0, spread=0.5):
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-spread, spread, n), rng.uniform(-spread, spread, n),
                             rng.uniform(-np.pi, np.pi, n)])
    lo, hi = scenario.base_bounds
    return poses, lo + (hi - lo) * rng.random((n, scenario.base_dim))


def shipped_rollout(name, task, scenario):
    """Roll out the shipped policy ``name`` on ``task``; checks that the file was trained on
    ``scenario`` (by fingerprint) and that its plan keeps every robot in its stroke and
    speed. Returns the rollout."""
    from agents import rollout
    from training.base.policy_file import POLICY_DIR, load_bundle, planner_from_file

    path = POLICY_DIR / f"{name}.zip"
    assert load_bundle(path).env_config.problem.load_scenario().fingerprint() == \
        scenario.fingerprint()
    res = rollout(planner_from_file(path, name), task)
    q = res.plan.q
    assert q.shape == (task.T, task.m) and res.metrics.velocity_violations == 0
    lo, hi = task.bounds
    assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    assert np.abs(np.diff(q, axis=0)).max() <= task.vstep.max() + 1e-9
    return res


_ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
_LEFT_BEHIND = ("results", "runs")


@pytest.fixture(scope="session", autouse=True)
def nothing_left_in_the_working_folder():
    """The suite writes into temporary folders only: a results/ or runs/ folder that a
    test created in the project (or the working folder) fails the session."""
    import os

    places = {_ROOT, __import__("pathlib").Path(os.getcwd())}
    before = {p / d for p in places for d in _LEFT_BEHIND if (p / d).exists()}
    yield
    made = sorted(str(p / d) for p in places for d in _LEFT_BEHIND
                  if (p / d).exists() and p / d not in before)
    assert not made, f"the test suite left {made} behind"
