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
