"""Rotation, inverse kinematics, Jacobians and forward kinematics."""

import math

import numpy as np
import pytest

from hexapod_kinematics import (
    FKResult,
    Geometry,
    angular_velocity_matrix,
    force_jacobian,
    forward_kinematics,
    inverse_kinematics,
    is_reachable,
    leg_jacobian,
    leg_vectors,
    rotation_matrix,
    sample_reachable_poses,
    stroke_positions,
)

G = Geometry()


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _fd_jacobian(f, X, h):
    return np.array([(f(X + h * e) - f(X - h * e)) / (2 * h) for e in np.eye(6)]).T


@pytest.fixture(scope="module")
def poses():
    return sample_reachable_poses(G, 1000, np.random.default_rng(20110101))


@pytest.mark.parametrize("seed", range(5))
def test_rotation_is_zyx(seed):
    ang = np.random.default_rng(seed).uniform(-1.0, 1.0, 3)
    R = rotation_matrix(ang)
    np.testing.assert_allclose(R, _rz(ang[2]) @ _ry(ang[1]) @ _rx(ang[0]), atol=1e-15)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_angular_velocity_matrix_matches_rdot_rT(seed):
    rng = np.random.default_rng(seed)
    psi = rng.uniform(-0.5, 0.5, 3)
    psid = rng.normal(size=3)
    h = 1e-6
    Rd = (rotation_matrix(psi + h * psid) - rotation_matrix(psi - h * psid)) / (2 * h)
    W = Rd @ rotation_matrix(psi).T
    omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(W, -W.T, atol=1e-9)
    np.testing.assert_allclose(angular_velocity_matrix(psi) @ psid, omega, atol=1e-9)


def test_ik_hand_cases():
    # Pure heave by dz: every leg is sqrt(horizontal^2 + (1.6 + dz)^2).
    horiz = np.linalg.norm((G.platform_joints_m - G.base_joints_m)[0, :2])
    q = inverse_kinematics(G, [0, 0, 1.7, 0, 0, 0])
    np.testing.assert_allclose(q, math.hypot(horiz, 1.7), atol=1e-15)
    # Yaw by the full azimuth offset (40 deg) puts legs 0, 2, 4 in vertical radial
    # planes: horizontal length |1.0 - 0.8|.
    q = inverse_kinematics(G, [0, 0, 1.6, 0, 0, math.radians(40.0)])
    np.testing.assert_allclose(q[0::2], math.hypot(0.2, 1.6), atol=1e-14)
    np.testing.assert_allclose(leg_vectors(G, G.neutral_pose)[0],
                               G.platform_joints_m[0] + [0, 0, 1.6] - G.base_joints_m[0], atol=1e-15)


def test_ik_rejects_bad_shape():
    with pytest.raises(ValueError, match="shape"):
        inverse_kinematics(G, np.zeros(5))


@pytest.mark.parametrize("seed", range(10))
def test_jacobian_matches_central_differences(seed):
    X = sample_reachable_poses(G, 1, np.random.default_rng(seed))[0]
    J = leg_jacobian(G, X)
    Jfd = _fd_jacobian(lambda Y: inverse_kinematics(G, Y), X, 1e-6)
    np.testing.assert_allclose(J, Jfd, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(force_jacobian(G, X), J)


@pytest.mark.parametrize("seed", range(5))
def test_force_jacobian_virtual_work(seed):
    rng = np.random.default_rng(seed)
    X = sample_reachable_poses(G, 1, rng)[0]
    F = rng.normal(size=6) * 1e4
    Xd = rng.normal(size=6)
    Jf = force_jacobian(G, X)
    # Power of the leg forces equals power of the generalized force.
    assert F @ (leg_jacobian(G, X) @ Xd) == pytest.approx((Jf.T @ F) @ Xd, rel=1e-12)
    # A pure push on a vertical-ish leg set lifts: the z generalized force is sum F n_z.
    n = leg_vectors(G, X) / inverse_kinematics(G, X)[:, None]
    assert (Jf.T @ F)[2] == pytest.approx(F @ n[:, 2], rel=1e-12)


def test_stroke_and_reachability():
    q = inverse_kinematics(G, G.neutral_pose)
    np.testing.assert_allclose(stroke_positions(G, q), 0.25, atol=1e-14)
    assert is_reachable(G, G.neutral_pose)
    assert is_reachable(G, G.neutral_pose, margin_m=0.2)
    assert not is_reachable(G, G.neutral_pose, margin_m=0.26)
    assert not is_reachable(G, [0, 0, 2.2, 0, 0, 0])
    assert not is_reachable(G, [0, 0, 1.2, 0, 0, 0])
    assert not is_reachable(G, [0, 0, float("nan"), 0, 0, 0])


def test_sampler_respects_box_and_stroke(poses):
    assert poses.shape == (1000, 6)
    d = poses - G.neutral_pose
    assert np.all(np.abs(d[:, :3]) <= 0.15) and np.all(np.abs(d[:, 3:]) <= math.radians(10.0))
    assert all(is_reachable(G, X) for X in poses)
    # Spread: the box is actually explored.
    assert np.all(np.abs(d).max(axis=0) > 0.8 * np.array([0.15, 0.15, 0.15] + [math.radians(10)] * 3))


def test_ik_then_fk_roundtrip_cold_start(poses):
    worst = 0.0
    for X in poses:
        r = forward_kinematics(G, inverse_kinematics(G, X), G.neutral_pose)
        assert r.success, r.message
        assert r.residual_m <= 1e-12
        worst = max(worst, float(np.abs(r.pose - X).max()))
    assert worst <= 1e-9


def test_ik_then_fk_roundtrip_warm_start(poses):
    rng = np.random.default_rng(7)
    its = []
    for X in poses:
        # A 2 ms step at up to ~0.1 m/s and ~0.1 rad/s.
        guess = X + rng.uniform(-2e-4, 2e-4, 6)
        r = forward_kinematics(G, inverse_kinematics(G, X), guess)
        assert r.success, r.message
        np.testing.assert_allclose(r.pose, X, rtol=0, atol=1e-9)
        its.append(r.iterations)
    assert max(its) <= 3


def test_fk_exact_guess_takes_zero_iterations():
    X = np.array([0.01, -0.02, 1.65, 0.01, 0.02, -0.03])
    r = forward_kinematics(G, inverse_kinematics(G, X), X)
    assert r.success and r.iterations == 0 and r.message == "converged"


@pytest.mark.parametrize(
    "q, guess, kwargs, pattern",
    [
        ([np.nan] + [1.7] * 5, None, {}, "non-finite leg lengths"),
        ([1.7] * 6, [0, 0, np.inf, 0, 0, 0], {}, "non-finite initial guess"),
        ([1.7] * 5 + [5.0], None, {}, "plausible range"),
        ([1.7] * 5 + [-1.0], None, {}, "plausible range"),
        ([0.0] * 6, None, {}, "plausible range"),
        ("far", [0.3, 0.3, 1.9, 0.5, 0.5, 0.5], {"max_iter": 1}, "no convergence in 1"),
        ("far", [0, 0, -1.6, 0, 0, 0], {}, "plausible pose region"),
        ("far", [0, 0, 1.6, 0, math.radians(89.5), 0], {}, "plausible pose region"),
        ("far", None, {"max_iter": 1}, "no convergence in 1"),
    ],
)
def test_fk_failures_are_explicit(q, guess, kwargs, pattern):
    X = np.array([0.05, -0.04, 1.62, 0.05, -0.03, 0.08])
    if isinstance(q, str):
        q = inverse_kinematics(G, X)
    r = forward_kinematics(G, np.asarray(q, float), G.neutral_pose if guess is None else guess, **kwargs)
    assert isinstance(r, FKResult)
    assert r.success is False
    assert pattern in r.message
    assert r.message


def test_fk_incompatible_lengths_do_not_converge():
    # Alternating 1.0 / 2.45 m: each inside the plausible range, but no pose fits
    # them (scipy least_squares from 20 random starts leaves >= 1 m^2 squared residual).
    r = forward_kinematics(G, np.array([1.0, 2.45] * 3), G.neutral_pose)
    assert not r.success and r.message


@pytest.mark.parametrize("seed", range(3))
def test_fk_success_always_means_consistent(seed):
    # Perturbed, possibly infeasible lengths: success must imply IK(pose) == q.
    rng = np.random.default_rng(seed)
    q_n = inverse_kinematics(G, G.neutral_pose)
    n_ok = 0
    for _ in range(200):
        q = q_n + rng.uniform(-0.7, 0.7, 6)
        r = forward_kinematics(G, q, G.neutral_pose)
        if r.success:
            n_ok += 1
            assert np.abs(inverse_kinematics(G, r.pose) - q).max() <= 1e-12
            assert r.pose[2] > 0
        else:
            assert r.message and r.message != "converged"
    assert 0 < n_ok < 200


def test_fk_near_singular_geometry_fails_explicitly():
    g = Geometry(base_pair_spacing_deg=59.9999999, platform_pair_spacing_deg=59.9999999)
    X = g.neutral_pose + [0.01, 0, 0, 0, 0, 0.01]
    r = forward_kinematics(g, inverse_kinematics(g, X), g.neutral_pose + [0, 0, 0, 0, 0, 0.05])
    assert not r.success
    assert "singular" in r.message


def test_fk_argument_validation():
    with pytest.raises(ValueError):
        forward_kinematics(G, np.zeros(5), G.neutral_pose)
    with pytest.raises(ValueError):
        forward_kinematics(G, np.ones(6), G.neutral_pose, tol_m=0.0)


def test_fk_result_is_frozen():
    r = forward_kinematics(G, inverse_kinematics(G, G.neutral_pose), G.neutral_pose)
    with pytest.raises(Exception):
        r.success = False


def test_fk_matches_scipy_root_on_the_same_residual(poses):
    # scipy's MINPACK hybrj on IK(X) - q with the same J: the same root, from the same
    # warm starts, to well inside the 1e-9 pose accuracy promised.
    from scipy.optimize import root

    rng = np.random.default_rng(3)
    for X in poses[:50]:
        q = inverse_kinematics(G, X)
        guess = X + rng.uniform(-2e-3, 2e-3, 6)
        ours = forward_kinematics(G, q, guess)
        ref = root(lambda Y: inverse_kinematics(G, Y) - q, guess, jac=lambda Y: leg_jacobian(G, Y),
                   method="hybr", tol=1e-13)
        assert ours.success and ref.success
        np.testing.assert_allclose(ours.pose, ref.x, rtol=0, atol=1e-10)
        assert ours.residual_m <= 1e-12


def test_rotation_is_orthonormal_on_random_angles():
    for ang in np.random.default_rng(9).uniform(-3.0, 3.0, (50, 3)):
        R = rotation_matrix(ang)
        np.testing.assert_allclose(R.T @ R, np.eye(3), rtol=0, atol=2e-15)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_neutral_leg_lengths_closed_form():
    # At the neutral pose every leg is |(b_i + [0, 0, h]) - a_i| with the ring geometry:
    # sqrt(r_b^2 + r_p^2 - 2 r_b r_p cos(angle between a_i and b_i) + h^2).
    q = inverse_kinematics(G, G.neutral_pose)
    ang = math.radians(60.0 - (G.base_pair_spacing_deg + G.platform_pair_spacing_deg) / 2.0)
    expect = math.sqrt(G.base_radius_m ** 2 + G.platform_radius_m ** 2
                       - 2 * G.base_radius_m * G.platform_radius_m * math.cos(ang) + G.neutral_height_m ** 2)
    np.testing.assert_allclose(q, expect, rtol=0, atol=1e-15)
    assert G.neutral_leg_length_m == pytest.approx(expect, abs=1e-15)
