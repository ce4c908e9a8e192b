import numpy as np
import pytest

from cable_envs.model import Closure, classify_closure, tension_factor, wrench_closure
from cable_envs.model.reference import numpy_pulling_maps, numpy_tf_closed_form
from cable_envs.model.scenario import pulling_map_from

from .conftest import fixed_scenario, random_configs


def symmetric_square():
    # point reflection pairs (1,2), (3,4) and a mirror between the pairs: f = (1,1,1,1)
    # balances every force and moment, so the max-min tension is uniform: TF = 1
    a, b, c = 0.2, 1.0, 0.3
    att = [(a, a), (-a, -a), (a, -a), (-a, a)]
    win = [(b, c), (-b, -c), (b, -c), (-b, c)]
    return fixed_scenario(win, att)


def pinwheel():
    ang = np.radians(45 + 90 * np.arange(4))
    att = 0.2 * np.column_stack([np.cos(ang), np.sin(ang)])
    u = np.column_stack([np.cos(ang + np.radians(60)), np.sin(ang + np.radians(60))])
    return fixed_scenario(att + u, att)


def test_symmetric_square_has_tf_one():
    s = symmetric_square()
    P = s.pulling_map(np.zeros(3), np.zeros(0))
    for method in ("exact", "simplex", "highs", "paper"):
        tf, f = tension_factor(P, method=method, return_tensions=True)
        assert tf == pytest.approx(1.0, abs=1e-9), method
        assert np.allclose(f, 1.0, atol=1e-9)
    assert s.tension_factor(np.zeros((1, 3)), np.zeros((1, 0)))[0] == pytest.approx(1.0)


def test_pinwheel_moments_share_a_sign_no_closure():
    s = pinwheel()
    P = s.pulling_map(np.zeros(3), np.zeros(0))
    assert np.all(P[2] > 0)
    for method in ("exact", "simplex", "highs", "paper"):
        assert tension_factor(P, method=method) == -1.0
    assert classify_closure(P) == Closure.OPEN
    assert not wrench_closure(P)


def test_closed_form_matches_lp_on_random_configurations(paper):
    poses, base = random_configs(paper, 5000, seed=1)
    P = paper.pulling_map(poses, base)
    closed = tension_factor(P)
    lp = tension_factor(P, method="simplex")
    assert 0.05 < np.mean(closed > 0) < 0.95  # both kinds of case occur
    assert np.array_equal(closed > 0, lp > 0)
    assert np.allclose(closed, lp, atol=1e-9)


def test_fast_kernel_matches_numpy_reference(paper):
    poses, base = random_configs(paper, 20000, seed=2)
    fast = paper.tension_factor(poses, base)
    winches = paper.winch_positions(base)
    ref = numpy_tf_closed_form(numpy_pulling_maps(poses, winches, paper.attachments))
    assert np.allclose(fast, ref, atol=1e-9)
    general = paper.closure(poses, base)[0]
    assert np.allclose(fast, general, atol=1e-12)


def test_highs_agrees_with_simplex_on_six_cables():
    from cable_envs.model.reference import random_configurations, ring_scenario

    ring = ring_scenario(6)
    poses, base = random_configurations(ring, 400, seed=3)
    poses[:, 2] *= 0.2  # keep orientations moderate so many are closed
    P = ring.pulling_map(poses, base)
    ours = tension_factor(P)
    highs = tension_factor(P, method="highs")
    assert np.mean(ours > 0) > 0.2
    assert np.array_equal(ours > 0, highs > 0)
    assert np.allclose(ours, highs, atol=1e-7)


def test_exact_is_at_least_paper_lp_for_redundant_cables():
    from cable_envs.model.reference import random_configurations, ring_scenario

    ring = ring_scenario(6)
    poses, base = random_configurations(ring, 300, seed=4)
    poses[:, 2] *= 0.2
    P = ring.pulling_map(poses, base)
    exact = tension_factor(P)
    paper_lp = tension_factor(P, method="paper")
    ok = exact > 0
    assert ok.sum() > 50
    assert np.array_equal(ok, paper_lp > 0)
    assert np.all(exact[ok] >= paper_lp[ok] - 1e-9)
    assert np.any(exact[ok] > paper_lp[ok] + 1e-3)  # the bound is not always tight


def test_paper_lp_equals_exact_for_four_cables(paper):
    poses, base = random_configs(paper, 300, seed=5)
    P = paper.pulling_map(poses, base)
    assert np.allclose(tension_factor(P, method="paper"), tension_factor(P), atol=1e-7)


def test_tensions_balance_and_attain_tf(paper):
    poses, base = random_configs(paper, 500, seed=6)
    P = paper.pulling_map(poses, base)
    tf, f = tension_factor(P, return_tensions=True)
    ok = tf > 0
    assert np.abs(np.einsum("nij,nj->ni", P[ok], f[ok])).max() < 1e-9
    assert np.allclose(f[ok].max(1), 1.0) and np.allclose(f[ok].min(1), tf[ok])
    assert np.all(f[~ok] == 0)


def test_batched_leading_shape(paper):
    poses, base = random_configs(paper, 24, seed=7)
    P = paper.pulling_map(poses, base)
    flat = tension_factor(P)
    assert tension_factor(P.reshape(2, 3, 4, 3, 4)).shape == (2, 3, 4)
    assert np.array_equal(tension_factor(P.reshape(2, 3, 4, 3, 4)).ravel(), flat)
    assert tension_factor(P[0]).shape == ()


def test_permuting_cables_keeps_tf(paper):
    poses, base = random_configs(paper, 300, seed=8)
    P = paper.pulling_map(poses, base)
    perm = [2, 0, 3, 1]
    assert np.allclose(tension_factor(P[..., perm]), tension_factor(P), atol=1e-12)


def test_rigid_motion_and_scaling_keep_tf(paper):
    poses, base = random_configs(paper, 300, seed=9)
    winches = paper.winch_positions(base)
    att = paper.attachments
    tf = tension_factor(pulling_map_from(poses, winches, att))
    th, t, scale = 0.7, np.array([3.0, -2.0]), 2.5
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved_poses = np.column_stack([poses[:, :2] @ R.T + t, poses[:, 2] + th])
    moved = tension_factor(pulling_map_from(moved_poses, winches @ R.T + t, att))
    assert np.allclose(moved, tf, atol=1e-10)
    scaled_poses = np.column_stack([scale * poses[:, :2], poses[:, 2]])
    scaled = tension_factor(pulling_map_from(scaled_poses, scale * winches, scale * att))
    assert np.allclose(scaled, tf, atol=1e-10)


def test_zero_length_cable_is_degenerate(paper):
    base = paper.mid_base()
    # put attachment A exactly on winch A
    pose = np.array([0.0, 0.0, 0.0])
    pose[:2] = paper.winch_positions(base)[0] - paper.attachments[0]
    tf, status, _ = paper.closure(pose, base)
    assert tf[0] == -1 and status[0] == Closure.DEGENERATE
    assert paper.tension_factor(pose[None], base[None])[0] == -1.0
    P = paper.pulling_map(pose, base)
    assert np.all(np.isfinite(P)) and classify_closure(P) == Closure.DEGENERATE


def test_cables_through_com_are_degenerate():
    # every cable's line passes through the COM: no moment, rank 2
    att = [(0.1, 0.0), (0.0, 0.1), (-0.1, 0.0), (0.0, -0.1)]
    win = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    P = fixed_scenario(win, att).pulling_map(np.zeros(3), np.zeros(0))
    assert classify_closure(P) == Closure.DEGENERATE
    assert tension_factor(P) == -1 and tension_factor(P, method="simplex") == -1


def test_parallel_cables_are_degenerate():
    P = np.array([[1.0, 1.0, -1.0, -1.0], [0.0, 0.0, 0.0, 0.0], [0.2, -0.2, 0.1, -0.1]])
    assert classify_closure(P) == Closure.DEGENERATE


def test_too_few_cables_never_close():
    P = np.array([[1.0, -0.5, -0.5], [0.0, 0.8, -0.8], [0.1, 0.1, 0.1]])
    assert tension_factor(P) == -1 and classify_closure(P) == Closure.OPEN


def test_spatial_case_general_n():
    # n = 6: seven cables whose columns sum to zero with positive weights
    rng = np.random.default_rng(10)
    cols = rng.normal(size=(6, 6))
    w = rng.uniform(0.5, 1.0, 7)
    last = -(cols @ w[:6]) / w[6]
    P = np.column_stack([cols, last])
    tf, f = tension_factor(P, return_tensions=True)
    assert tf == pytest.approx(w.min() / w.max(), abs=1e-9)
    assert tension_factor(P, method="simplex") == pytest.approx(tf, abs=1e-9)


@pytest.mark.parametrize("bad,msg", [
    (np.full((3, 4), np.nan), "non-finite"),
    (np.zeros(4), "shape"),
    ([["a"]], "numeric"),
])
def test_bad_maps_raise(bad, msg):
    with pytest.raises(ValueError, match=msg):
        tension_factor(bad)


def test_unknown_method_raises():
    with pytest.raises(ValueError, match="unknown tension-factor method 'fast'"):
        tension_factor(np.eye(3, 4), method="fast")
