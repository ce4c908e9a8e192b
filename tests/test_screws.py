import numpy as np
import pytest

from cable_envs.model import screws


def rot3(axis, angle):
    K = screws.skew3(np.asarray(axis) / np.linalg.norm(axis))
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@pytest.mark.parametrize("xi", [np.array([0.3, -1.2, 0.7]), np.arange(1.0, 7.0)])
def test_hat_vee_round_trip(xi):
    assert np.allclose(screws.vee(screws.hat(xi)), xi)


def test_planar_adjoint_matches_paper_eq7():
    x, y, phi = 0.4, -0.7, 0.9
    g = screws.planar_g(x, y, phi)
    R = g[:2, :2]
    Ad = screws.adjoint(g)
    assert np.allclose(Ad[:2, :2], R) and np.allclose(Ad[:2, 2], [y, -x])
    co = screws.coadjoint(g)
    expected = np.eye(3)
    expected[:2, :2] = R
    expected[2, :2] = -np.array([y, -x]) @ R
    assert np.allclose(co, expected)
    assert np.allclose(co, np.linalg.inv(Ad).T)


@pytest.mark.parametrize("dim", [2, 3])
def test_adjoint_maps_body_to_spatial_twist(dim):
    rng = np.random.default_rng(dim)
    h = 1e-6
    if dim == 2:
        a, b = rng.normal(size=3), rng.normal(size=3)

        def g(t):
            p = a + t * b
            return screws.planar_g(*p)
    else:
        axis, p0, v = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)

        def g(t):
            return screws.spatial_g(rot3(axis, 0.3 + 2 * t), p0 + t * v)
    gdot = (g(h) - g(-h)) / (2 * h)
    Vb = screws.body_twist(g(0), gdot)
    Vs = screws.spatial_twist(g(0), gdot)
    assert np.allclose(screws.adjoint(g(0)) @ Vb, Vs, atol=1e-7)


def test_coadjoint_preserves_power():
    rng = np.random.default_rng(3)
    g = screws.spatial_g(rot3(rng.normal(size=3), 1.1), rng.normal(size=3))
    Vb, Fb = rng.normal(size=6), rng.normal(size=6)
    # power is frame independent: F_s . V_s == F_b . V_b with F_s = Ad_{g^-1}^T F_b
    Fs = screws.coadjoint(g) @ Fb
    Vs = screws.adjoint(g) @ Vb
    assert np.isclose(Fs @ Vs, Fb @ Vb)


def test_point_velocity_planar_rotation():
    # unit rotation about (1, 2): the point (1, 3) moves in -x at unit speed
    tw = np.array([2.0, -1.0, 1.0])
    assert np.allclose(screws.point_velocity(tw, [1.0, 3.0]), [-1.0, 0.0])


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="3 .planar. or 6"):
        screws.hat(np.zeros(4))
    with pytest.raises(ValueError, match="3x3 or 4x4"):
        screws.vee(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="transform"):
        screws.adjoint(np.eye(5))
