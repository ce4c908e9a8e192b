import numpy as np
import pytest

from cable_envs import load_scenario
from cable_envs.model import ScenarioError, tension_factor
from cable_envs.model.kernels import sincos
from cable_envs.model.scenario_file import BUILTIN_DIR

PAPER_TOML = (BUILTIN_DIR / "paper.toml").read_text()


def test_paper_layout_is_the_documented_assumption(paper):
    assert paper.num_agents == 4 and paper.robot_names == ["A", "B", "C", "D"]
    mid = paper.mid_base()
    assert np.allclose(mid, 0.5)
    assert np.allclose(paper.winch_positions(mid), [[0, -1], [1, 0], [0, 1], [-1, 0]], atol=1e-12)
    tips = np.array([[0.4, 0], [0.4, 0.15], [0.15, 0.4], [0, 0.4]]) - [0.12, 0.10]
    assert np.allclose(paper.attachments, tips)
    assert paper.pulling_map(np.zeros(3), mid).shape == (3, 4)
    assert paper.tension_factor(np.zeros((5, 3)), np.full((5, 4), 0.5)).dtype == np.float64


def test_sincos_kernel_accuracy():
    import numba

    @numba.njit
    def run(x, s, c):
        for i in range(x.size):
            s[i], c[i] = sincos(x[i])

    x = np.linspace(-100, 100, 200001)
    s, c = np.empty_like(x), np.empty_like(x)
    run(x, s, c)
    assert np.abs(s - np.sin(x)).max() < 1e-14 and np.abs(c - np.cos(x)).max() < 1e-14


def test_toml_file_round_trip(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text(PAPER_TOML.replace('name = "paper"', 'name = "mine"'))
    s = load_scenario(p)
    assert s.name == "mine"
    pose, base = np.array([0.1, 0.0, 0.2]), np.array([0.3, 0.4, 0.5, 0.6])
    assert tension_factor(s.pulling_map(pose, base)) == pytest.approx(
        tension_factor(load_scenario("paper").pulling_map(pose, base)))


def test_mixed_kinds_from_toml(tmp_path):
    text = """
[payload]
outline = [[0, 0], [0.4, 0], [0.4, 0.3], [0, 0.3]]
com = [0.2, 0.15]
[[agents]]
kind = "gantry"
start = [-0.5, -1.0]
angle_deg = 0
stroke = 1.0
attachment = { vertex = 0 }
[[agents]]
kind = "fixed"
position = [1.0, 0.0]
attachment = { edge = 1, fraction = 0.5 }
[[agents]]
kind = "mobile"
x_range = [-0.5, 0.5]
y_range = [0.8, 1.0]
attachment = { vertex = 2 }
[[agents]]
kind = "fixed"
position = [-1.0, 0.0]
attachment = { point = [0.0, 0.3] }
"""
    p = tmp_path / "mixed.toml"
    p.write_text(text)
    s = load_scenario(p)
    assert [a.kind for a in s.robots] == ["gantry", "fixed", "mobile", "fixed"]
    assert s.base_dim == 3 and s.robot_names == ["A", "B", "C", "D"]
    base = s.mid_base()
    assert np.allclose(s.winch_positions(base)[2], [0.0, 0.9])
    tf = s.tension_factor(np.zeros((1, 3)), base[None])
    assert tf[0] == pytest.approx(tension_factor(s.pulling_map(np.zeros(3), base)))


BAD = [
    ("name = ", "malformed TOML"),
    (PAPER_TOML.replace("stroke = 1.0", "stroke = -1.0", 1), r"robots\[0\]\.stroke: must be positive"),
    (PAPER_TOML.replace('kind = "gantry"', 'kind = "crane"', 1), r"robots\[0\]\.kind: unknown robot kind"),
    (PAPER_TOML.replace("attachment = { vertex = 1 }", "attachment = { vertex = 9 }"),
     r"robots\[0\]\.attachment\.vertex: must be an integer in 0..5"),
    (PAPER_TOML.replace("attachment = { vertex = 1 }", "attachment = { edge = 1 }"),
     r"robots\[0\]\.attachment: give exactly one of"),
    (PAPER_TOML.replace("com = [0.12, 0.10]", "com = [0.12]"), r"payload\.com: must be two"),
    (PAPER_TOML.replace("com = [0.12, 0.10]", "com = [0.12, 0.1]\ncolour = 1"),
     r"payload\.colour: unknown field"),
    (PAPER_TOML.replace('start = [-0.5, -1.0]\n', ''), r"robots\[0\]\.start: required field is missing"),
    (PAPER_TOML.replace("x = [-1.0, 1.0]", "x = [1.0, -1.0]"), r"arena\.x: must be increasing"),
    (PAPER_TOML.replace('name = "B"', 'name = "A"'), "robot names must be unique"),
    (PAPER_TOML.replace("angle_deg = 0.0", 'angle_deg = "east"', 1), r"angle_deg: must be a finite number"),
]


def test_unknown_scenario_name():
    with pytest.raises(ScenarioError, match="neither a built-in name"):
        load_scenario("no-such-scenario")


@pytest.mark.parametrize("poses,base,msg", [
    (np.array([[np.nan, 0, 0]]), np.full((1, 4), 0.5), r"poses has 1 non-finite value"),
    (np.zeros((1, 3)), np.array([[0.5, np.inf, 0.5, 0.5]]), r"base coordinates has 1 non-finite"),
    (np.zeros((1, 3)), np.array([[0.5, 1.5, 0.5, 0.5]]), r"outside the range \[0, 1\] of robot 'B'"),
    (np.zeros((1, 2)), np.full((1, 4), 0.5), r"poses must have shape \(..., 3\)"),
    (np.zeros((1, 3)), np.full((1, 3), 0.5), r"must have shape \(..., 4\)"),
    (np.zeros((2, 3)), np.full((3, 4), 0.5), "must match"),
])
def test_bad_configurations_raise(paper, poses, base, msg):
    with pytest.raises(ValueError, match=msg):
        paper.tension_factor(poses, base)
    with pytest.raises(ValueError, match=msg):
        paper.closure(poses, base)


def test_bad_single_evaluate(paper):
    with pytest.raises(ValueError, match="outside the range"):
        paper.evaluate(np.zeros(3), [0.5, 0.5, 0.5, -0.2])
    ev = paper.evaluate(np.zeros(3), paper.mid_base())
    assert ev.tf == pytest.approx(paper.tension_factor(np.zeros((1, 3)), paper.mid_base()[None])[0])
    assert np.allclose(ev.cable_lengths, np.hypot(*(ev.attachments_world - ev.winches).T))


def test_tf_and_closure_fast_path_agrees(paper):
    from cable_envs.model import Closure

    rng = np.random.default_rng(0)
    for _ in range(50):
        pose = np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(-3, 3)])
        base = rng.uniform(0, 1, 4)
        tf, status = paper.tf_and_closure(pose, base)
        tf2, st2, _ = paper.closure(pose, base)
        assert tf == pytest.approx(tf2[0], abs=1e-12) and status == Closure(int(st2[0]))
    with pytest.raises(ValueError, match="outside the range"):
        paper.tf_and_closure(np.zeros(3), [0.5, 0.5, 0.5, 2.0])


def test_scenario_files_from_before_the_rename_still_load(tmp_path):
    """``[[agents]]`` was the robots' table before it was called ``[[robots]]``."""
    old = tmp_path / "old.toml"
    old.write_text(PAPER_TOML.replace("[[robots]]", "[[agents]]"))
    a, b = load_scenario(old), load_scenario("paper")
    assert a.robot_names == b.robot_names
    np.testing.assert_array_equal(a.winch_positions(a.q_mid), b.winch_positions(b.q_mid))
    both = tmp_path / "both.toml"
    both.write_text(PAPER_TOML + '\n[[agents]]\nname = "E"\nkind = "fixed"\nposition = [0, 1]\n'
                    'attachment = { vertex = 0 }\n')
    with pytest.raises(ScenarioError, match="use \\[\\[robots\\]\\] only"):
        load_scenario(both)


L_OUTLINE = "outline = [[0.0, 0.0], [0.4, 0.0], [0.4, 0.15], [0.15, 0.15], [0.15, 0.4], [0.0, 0.4]]"
GEOMETRY = [
    (PAPER_TOML.replace(L_OUTLINE, "outline = [[0, 0], [0.4, 0], [0, 0.4], [0.4, 0.4], [0.2, 0.6], "
                                   "[0.1, 0.5]]"), r"payload\.outline: crosses itself"),
    (PAPER_TOML.replace(L_OUTLINE, "outline = [[0, 0], [0.1, 0], [0.2, 0], [0.3, 0], [0.4, 0], "
                                   "[0.5, 0]]"), r"payload\.outline: has no area"),
    (PAPER_TOML.replace("com = [0.12, 0.10]", "com = [0.9, 0.9]"),
     r"payload\.com: \[0\.9, 0\.9\] is outside"),
    (PAPER_TOML.replace("attachment = { vertex = 1 }", "attachment = { point = [1.0, 1.0] }"),
     r"robots\[0\]\.attachment: \[1\.0, 1\.0\] is off the payload"),
    (PAPER_TOML.replace("start = [1.0, -0.5]", "start = [-0.5, -1.0]")
     .replace("angle_deg = 90.0", "angle_deg = 0.0", 1),
     r"robots\[1\]: robot 'B' shares a rail with robot 'A'"),
]


BAD += GEOMETRY  # the geometry checks: each an error naming the file and the field


@pytest.mark.parametrize("text,msg", BAD)
def test_malformed_scenario_files_name_file_and_field(tmp_path, text, msg):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=msg) as info:
        load_scenario(p)
    assert "bad.toml" in str(info.value)


def test_fewer_cables_than_closure_needs_is_an_error(tmp_path):
    text = PAPER_TOML
    last = text.rindex("[[robots]]")
    p = tmp_path / "three.toml"
    p.write_text(text[:last])
    with pytest.raises(ScenarioError, match=r"three.toml: robots: has 3 robot\(s\): wrench closure "
                                            r"of a planar payload needs at least 4 cables"):
        load_scenario(p)


def test_two_fixed_winches_at_one_point_and_a_rail_beyond_the_arena(tmp_path):
    from cable_envs.model.scenario_file import ScenarioWarning

    fixed = (PAPER_TOML.replace('kind = "gantry"\nstart = [-0.5, -1.0]\nangle_deg = 0.0\nstroke = 1.0',
                                'kind = "fixed"\nposition = [0.0, -1.0]', 1)
             .replace('kind = "gantry"\nstart = [1.0, -0.5]\nangle_deg = 90.0\nstroke = 1.0',
                      'kind = "fixed"\nposition = [0.0, -1.0]', 1))
    p = tmp_path / "same.toml"
    p.write_text(fixed)
    with pytest.raises(ScenarioError, match=r"robots\[1\]: robot 'B' shares a winch point"):
        load_scenario(p)
    wide = tmp_path / "wide.toml"
    wide.write_text(PAPER_TOML.replace("stroke = 1.0", "stroke = 3.0", 1))
    with pytest.warns(ScenarioWarning, match=r"robots\[0\]: robot 'A': its rail leaves the arena"):
        s = load_scenario(wide)
    assert s.q_bounds[1][0] == 3.0  # loaded as written


def test_the_built_in_teams_load_as_their_files_say():
    """mobile, mixed and paper6 (issue 15's teams; the envs and planners serve gantry
    teams so far): kinds, decision variables and a closed configuration at mid-range."""
    from cable_envs.model.scenario_file import BUILTIN_SCENARIOS

    assert set(BUILTIN_SCENARIOS) >= {"paper", "mobile", "mixed", "paper6"}
    kinds = {"mobile": ["mobile"] * 4, "mixed": ["gantry", "mobile", "gantry", "fixed"],
             "paper6": ["gantry"] * 6}
    dof = {"mobile": 8, "mixed": 4, "paper6": 6}
    for name, want in kinds.items():
        s = load_scenario(name)
        assert [r.kind for r in s.robots] == want and s.dof == dof[name]
        tf = s.tension_factor(np.zeros((1, 3)), s.q_mid[None])[0]
        assert 0 < tf <= 1
    # six cables: the exact TF is the LP's; the paper's LP (15) only a lower bound
    s = load_scenario("paper6")
    P = s.pulling_map(np.zeros(3), s.q_mid)
    assert tension_factor(P, method="paper") <= tension_factor(P) + 1e-12
