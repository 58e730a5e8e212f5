"""Taylor-mode leg derivatives against finite differences of the IK."""

import math

import numpy as np
import pytest

from hexapod_kinematics import (
    Geometry,
    inverse_kinematics,
    leg_derivatives,
    leg_jacobian,
    leg_jdot_xdot,
    leg_series,
    rotation_matrix,
    rotation_series,
    sample_reachable_poses,
)

G = Geometry()


def _path(X, Xd, Xdd, Xddd):
    return lambda t: X + Xd * t + Xdd * t**2 / 2 + Xddd * t**3 / 6


def _random_state(seed):
    rng = np.random.default_rng(seed)
    X = sample_reachable_poses(G, 1, rng)[0]
    scale = np.array([0.2, 0.2, 0.2, 0.3, 0.3, 0.3])
    return X, rng.normal(size=6) * scale, rng.normal(size=6) * 3 * scale, rng.normal(size=6) * 10 * scale


@pytest.mark.parametrize("seed", range(12))
def test_derivatives_match_finite_differences(seed):
    X, Xd, Xdd, Xddd = _random_state(seed)
    q, qd, qdd, qddd = leg_derivatives(G, X, Xd, Xdd, Xddd)
    f = lambda t: inverse_kinematics(G, _path(X, Xd, Xdd, Xddd)(t))  # noqa: E731
    h = 1e-3
    np.testing.assert_allclose(q, f(0.0), rtol=0, atol=1e-15)
    # Central differences: errors O(h^2 q^(5)) plus rounding eps/h^k.
    h1 = 1e-4
    np.testing.assert_allclose(qd, (f(h1) - f(-h1)) / (2 * h1), rtol=0, atol=1e-7)
    np.testing.assert_allclose(qdd, (f(h) - 2 * f(0) + f(-h)) / h**2, rtol=0, atol=1e-5)
    h3 = 1e-2
    fd3 = (f(2 * h3) - 2 * f(h3) + 2 * f(-h3) - f(-2 * h3)) / (2 * h3**3)
    np.testing.assert_allclose(qddd, fd3, rtol=0, atol=2e-3 * max(1.0, np.abs(qddd).max()))
    # The exact first derivative is J X'.
    np.testing.assert_allclose(qd, leg_jacobian(G, X) @ Xd, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(4))
def test_derivatives_match_richardson_fd_tightly(seed):
    # Richardson-extrapolated central differences pin q'' and q''' to ~1e-8,
    # so an error in a single Cauchy-product term cannot hide in the tolerance.
    X, Xd, Xdd, Xddd = _random_state(100 + seed)
    _, _, qdd, qddd = leg_derivatives(G, X, Xd, Xdd, Xddd)
    f = lambda t: inverse_kinematics(G, _path(X, Xd, Xdd, Xddd)(t))  # noqa: E731

    def d2(h):
        return (f(h) - 2 * f(0) + f(-h)) / h**2

    def d3(h):
        return (f(2 * h) - 2 * f(h) + 2 * f(-h) - f(-2 * h)) / (2 * h**3)

    np.testing.assert_allclose(qdd, (4 * d2(1e-3) - d2(2e-3)) / 3, rtol=0, atol=1e-7)
    np.testing.assert_allclose(qddd, (4 * d3(5e-3) - d3(1e-2)) / 3, rtol=0, atol=1e-5)


@pytest.mark.parametrize("seed", range(6))
def test_jdot_xdot_is_qdd_minus_j_xdd(seed):
    X, Xd, Xdd, Xddd = _random_state(200 + seed)
    _, _, qdd, _ = leg_derivatives(G, X, Xd, Xdd, Xddd)
    q, qd, jdxd = leg_jdot_xdot(G, X, Xd)
    J = leg_jacobian(G, X)
    np.testing.assert_allclose(jdxd, qdd - J @ Xdd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, J @ Xd, rtol=0, atol=1e-14)
    # And against a finite difference of J along X'.
    h = 1e-6
    Jdot = (leg_jacobian(G, X + h * Xd) - leg_jacobian(G, X - h * Xd)) / (2 * h)
    np.testing.assert_allclose(jdxd, Jdot @ Xd, rtol=0, atol=1e-8)


def test_static_pose_has_zero_derivatives():
    z = np.zeros(6)
    q, qd, qdd, qddd = leg_derivatives(G, G.neutral_pose, z, z, z)
    np.testing.assert_allclose(q, G.neutral_leg_length_m, atol=1e-15)
    assert not qd.any() and not qdd.any() and not qddd.any()


def test_pure_heave_hand_case():
    # q = sqrt(c^2 + z^2) with z(t) = z0 + v t: q' = z v / q, q'' = c^2 v^2 / q^3,
    # q''' = -3 c^2 z v^3 / q^5.
    z0, v = 1.6, 0.3
    c2 = G.neutral_leg_length_m**2 - 1.6**2
    X = G.neutral_pose.copy()
    Xd = np.array([0, 0, v, 0, 0, 0.0])
    q, qd, qdd, qddd = leg_derivatives(G, X, Xd, np.zeros(6), np.zeros(6))
    L = math.sqrt(c2 + z0**2)
    np.testing.assert_allclose(qd, z0 * v / L, rtol=1e-14)
    np.testing.assert_allclose(qdd, c2 * v**2 / L**3, rtol=1e-13)
    np.testing.assert_allclose(qddd, -3 * c2 * z0 * v**3 / L**5, rtol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_rotation_series_matches_fd(seed):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(4, 3)) * 0.3
    Rk = rotation_series(c.tolist())
    np.testing.assert_allclose(Rk[0], rotation_matrix(c[0]), atol=1e-15)
    psi = lambda t: c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3  # noqa: E731
    R = lambda t: rotation_matrix(psi(t))  # noqa: E731
    h = 1e-3
    np.testing.assert_allclose(Rk[1], (R(h) - R(-h)) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(2 * Rk[2], (R(h) - 2 * R(0) + R(-h)) / h**2, atol=1e-5)


def test_leg_series_truncation_and_validation():
    X, Xd, Xdd, Xddd = _random_state(7)
    full = leg_series(G, np.stack([X, Xd, Xdd / 2, Xddd / 6]))
    for n in (1, 2, 3):
        np.testing.assert_array_equal(leg_series(G, np.stack([X, Xd, Xdd / 2, Xddd / 6])[:n]), full[:n])
    with pytest.raises(ValueError, match="shape"):
        leg_series(G, np.zeros((5, 6)))
    with pytest.raises(ValueError, match="shape"):
        leg_series(G, np.zeros(6))
