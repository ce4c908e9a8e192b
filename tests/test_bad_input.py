"""Each bad input a careless user gives gets a clear error that names what is wrong."""

import numpy as np
import pytest

from cable_envs.envs import GantryTransportEnv, GantryTransportVectorEnv
from cable_envs.multi import gantry_v0
from cable_envs.trajectories import load_trajectory, make_trajectory


def test_a_headerless_savetxt_csv_keeps_its_first_pose(tmp_path):
    poses = make_trajectory("line", 2)
    np.savetxt(tmp_path / "t.csv", poses)  # numpy's defaults: %.18e, space-delimited
    np.testing.assert_array_equal(load_trajectory(tmp_path / "t.csv"), poses)
    np.savetxt(tmp_path / "h.csv", poses, delimiter=",", header="x,y,phi", comments="")
    np.testing.assert_array_equal(load_trajectory(tmp_path / "h.csv"), poses)


def test_trajectory_files_other_than_csv_load_or_are_named(tmp_path):
    poses = make_trajectory("line", 5)
    np.savetxt(tmp_path / "t.txt", poses)
    env = GantryTransportEnv()
    env.reset(options={"trajectory": str(tmp_path / "t.txt")})  # a file, not a name
    np.testing.assert_array_equal(env.trajectory, poses)
    (tmp_path / "bad.npy").write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(ValueError, match=r"bad.npy is not a numpy .npy array of poses"):
        load_trajectory(tmp_path / "bad.npy")
    (tmp_path / "t.json").write_text("[]")
    with pytest.raises(ValueError, match=r"t.json: use .npy or a text table"):
        env.reset(options={"trajectory": str(tmp_path / "t.json")})
    (tmp_path / "rows.csv").write_text("0,0,0\n0.1,0,0\nfoo,0,0\n")
    with pytest.raises(ValueError, match=r"rows.csv: line 3 is not numbers"):
        load_trajectory(tmp_path / "rows.csv")


@pytest.mark.parametrize("action,exc,msg", [
    (np.zeros((4, 1)), ValueError, r"must have shape \(4,\) \(the action space's\), got \(4, 1\)"),
    (np.zeros(4, bool), TypeError, "must be real numbers .* got dtype bool"),
    (np.zeros(4, complex), TypeError, "got dtype complex128"),
    (["a", "b", "c", "d"], TypeError, "must be real numbers"),
    (np.array([0, 0, np.inf, 0]), ValueError, r"NaN or inf at index \[2\]"),
])
def test_the_single_env_names_a_bad_action(action, exc, msg):
    env = GantryTransportEnv()
    env.reset(seed=0)
    with pytest.raises(exc, match=msg):
        env.step(action)


def test_the_vector_env_names_the_rows_with_nan():
    v = GantryTransportVectorEnv(5)
    v.reset(seed=0)
    a = np.zeros((5, 4))
    a[1, 2] = a[3, 0] = np.nan
    with pytest.raises(ValueError, match=r"actions: row\(s\) \[1, 3\] contain NaN or inf"):
        v.step(a)


def test_the_pettingzoo_env_names_bad_calls():
    par = gantry_v0.parallel_env()
    with pytest.raises(RuntimeError, match="call reset\\(\\) before step\\(\\)"):
        par.step({a: [0.0] for a in par.possible_agents})
    par.reset(seed=0)
    with pytest.raises(TypeError, match="step\\(\\) takes a dict of agent name to action .* got list"):
        par.step([[0.0]] * 4)
    with pytest.raises(ValueError, match=r"reset: unknown option\(s\) \['speed'\]"):
        par.reset(options={"speed": 1})
    par.reset(seed=0, options={"options": 1})  # PettingZoo's own tests pass this probe
    with pytest.raises(TypeError, match="action of agent 'gantry_1' must be real numbers"):
        par.step({a: np.zeros(1, complex) if a == "gantry_1" else [0.0] for a in par.agents})
