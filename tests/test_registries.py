"""The registries a user extends: robot kinds, observation parts (as reward terms)."""

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import pytest

import cable_envs  # noqa: F401
from cable_envs.envs.observations import (
    OBS_PARTS,
    OBSERVATION_PARTS,
    register_observation_part,
    unregister_observation_part,
)
from cable_envs.model import ROBOT_KINDS, Robot, register_robot_kind
from cable_envs.model.robots import WinchForm
from cable_envs.model.robots.base import prismatic_twist, revolute_twist
from cable_envs.model.scenario_file import BUILTIN_DIR, ScenarioError, load_scenario


@dataclass
class Pole(Robot):
    """A user's kind: a winch sliding up a vertical pole at ``(x, [y0, y1])``."""

    name: str
    x: float
    y0: float
    y1: float
    kind: str = field(default="pole", init=False)
    variables = ("h",)

    def base_bounds(self):
        return np.array([self.y0]), np.array([self.y1])

    def winch_form(self):
        return WinchForm(np.array([self.x, 0.0]), np.array([[0.0], [1.0]]))

    def spatial_jacobian(self, q):
        h, theta2, _ = np.asarray(q, dtype=float)
        return np.column_stack([prismatic_twist(np.pi / 2), revolute_twist(self.x, h),
                                prismatic_twist(theta2)])

    @classmethod
    def from_table(cls, f, name, v_max):
        return cls(name, f.number("x"), *f.pair("y_range", increasing=True))


@pytest.fixture
def pole_file(tmp_path):
    register_robot_kind(Pole)
    text = (BUILTIN_DIR / "mixed.toml").read_text().replace(
        'kind = "fixed"\nposition = [-1.0, 0.0]', 'kind = "pole"\nx = -1.0\ny_range = [-0.5, 0.5]')
    path = tmp_path / "pole.toml"
    path.write_text(text)
    yield path
    ROBOT_KINDS.pop("pole", None)


def test_a_users_robot_kind_plugs_into_the_file_the_model_and_the_envs(pole_file):
    s = load_scenario(pole_file)
    assert [r.kind for r in s.robots] == ["gantry", "mobile", "gantry", "pole"]
    assert s.dof == 5
    q = np.array([0.3, 0.9, -0.2, 0.7, 0.25])
    np.testing.assert_allclose(s.winch_positions(q)[3], [-1.0, 0.25])
    env = gym.make("cable_envs/CableTransport-v0", scenario=str(pole_file)).unwrapped
    assert env.action_space.shape == (5,) and "h_D" in env.observation_names
    env.reset(seed=0)
    *_, info = env.step(np.ones(5, np.float32))
    assert info["q"][4] == pytest.approx(0.0 + 0.05)  # mid-pole, then one step of v_max dt up
    assert info["tf"] == pytest.approx(s.tension_factor(info["pose"][None], info["q"][None])[0])


def test_the_kind_registry_refuses_a_taken_name_and_names_the_kinds():
    @dataclass
    class Impostor(Pole):
        kind: str = field(default="gantry", init=False)

    with pytest.raises(ValueError, match="robot kind 'gantry' is taken by Gantry"):
        register_robot_kind(Impostor)
    text = (BUILTIN_DIR / "paper.toml").read_text().replace('kind = "gantry"', 'kind = "crane"', 1)
    from cable_envs.model.scenario_file import scenario_from_dict, tomllib

    with pytest.raises(ScenarioError, match=r"robots\[0\]\.kind: unknown robot kind 'crane' "
                                            r"\(arm, arm3d, fixed, fixed3d, gantry, gantry3d, mobile, mast"):
        scenario_from_dict(tomllib.loads(text), "crane.toml")


def test_a_users_observation_part_is_computed_named_and_bounded():
    def speed(core):
        i = np.arange(core.N)
        nxt = np.minimum(core.k + 1, core.t_len - 1)
        d = core.traj[i, nxt, :2] - core.traj[i, core.k, :2]
        return np.hypot(d[:, 0], d[:, 1])[:, None] / core.config.dt

    register_observation_part("payload_speed", 1, speed, low=0.0, high=10.0)
    try:
        with pytest.raises(ValueError, match="exists already"):
            register_observation_part("payload_speed", 1, speed)
        env = gym.make("cable_envs/CableTransport-v0", scenario="mixed",
                       obs_include=[*OBS_PARTS, "payload_speed"]).unwrapped
        obs, _ = env.reset(seed=1)
        assert env.observation_names[-1] == "payload_speed0"
        assert env.observation_space.high[-1] == 10.0
        core = env.core
        assert obs[-1] == pytest.approx(speed(core)[0, 0], rel=1e-6) and obs[-1] > 0
        obs, *_ = env.step(np.zeros(4, np.float32))
        assert obs[-1] == pytest.approx(speed(core)[0, 0], rel=1e-6)
    finally:
        unregister_observation_part("payload_speed")
    assert "payload_speed" not in OBSERVATION_PARTS
    with pytest.raises(ValueError, match="built in"):
        unregister_observation_part("q")


def test_the_old_part_name_gantries_warns_and_gives_the_same_observation():
    new = gym.make("cable_envs/GantryTransport-v0", obs_include=["pose", "q", "tf"]).unwrapped
    with pytest.warns(DeprecationWarning, match=r"GantryTransport: obs_include part\(s\) "
                                                r"\['gantries'\] are now called \['q'\]"):
        old = gym.make("cable_envs/GantryTransport-v0",
                       obs_include=["pose", "gantries", "tf"]).unwrapped
    a, _ = new.reset(seed=4)
    b, _ = old.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    assert new.observation_names == old.observation_names
