"""Platform rigid-body dynamics: M, V, G against hand cases and invariants."""

import math

import numpy as np
import pytest

from hexapod_kinematics import angular_velocity_matrix, rotation_matrix
from hexapod_kinematics.dynamics import PlatformInertia, body_rate_matrix

P = PlatformInertia()
I_B = np.diag(P.inertia_diag_kg_m2)


def _random_state(seed):
    rng = np.random.default_rng(seed)
    X = np.concatenate([rng.uniform(-0.2, 0.2, 2), [1.6 + rng.uniform(-0.2, 0.2)], rng.uniform(-0.6, 0.6, 3)])
    Xd = rng.normal(size=6) * np.array([0.2, 0.2, 0.2, 0.5, 0.5, 0.5])
    Xdd = rng.normal(size=6)
    return X, Xd, Xdd


def test_table1_defaults():
    assert P.mass_kg == 550.3
    assert P.inertia_diag_kg_m2 == (78.5, 108.25, 185.26)
    assert P.gravity_m_s2 == 9.80665


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"mass_kg": float("nan")}, "mass_kg"),
        ({"inertia_diag_kg_m2": (1.0, 2.0)}, "inertia_diag_kg_m2"),
        ({"inertia_diag_kg_m2": (1.0, -2.0, 2.0)}, "inertia_diag_kg_m2"),
        ({"inertia_diag_kg_m2": (1.0, 1.0, 5.0)}, "triangle"),
        ({"gravity_m_s2": -1.0}, "gravity_m_s2"),
    ],
)
def test_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PlatformInertia(**kwargs)


def test_from_params():
    p = PlatformInertia.from_params({"mass_kg": 500.0, "inertia_diag_kg_m2": [70.0, 100.0, 160.0]})
    assert p.mass_kg == 500.0 and p.inertia_diag_kg_m2 == (70.0, 100.0, 160.0)
    with pytest.raises(ValueError, match="mass"):
        PlatformInertia.from_params({"mass": 1.0})


@pytest.mark.parametrize("seed", range(20))
def test_mass_matrix_spd_and_matches_world_form(seed):
    X, _, _ = _random_state(seed)
    M = P.mass_matrix(X)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0.0
    R = rotation_matrix(X[3:])
    Q = angular_velocity_matrix(X[3:])
    np.testing.assert_allclose(M[3:, 3:], Q.T @ R @ I_B @ R.T @ Q, atol=1e-12)
    np.testing.assert_allclose(M[:3, :3], P.mass_kg * np.eye(3))
    assert not M[:3, 3:].any() and not M[3:, :3].any()
    np.testing.assert_allclose(body_rate_matrix(X[3:]), R.T @ Q, atol=1e-15)


@pytest.mark.parametrize("seed", range(20))
def test_mdot_minus_2v_is_skew(seed):
    X, Xd, _ = _random_state(seed)
    h = 1e-5
    Mdot = (P.mass_matrix(X + h * Xd) - P.mass_matrix(X - h * Xd)) / (2 * h)
    V = P.coriolis_matrix(X, Xd)
    S = Mdot - 2 * V
    scale = np.abs(Mdot).max() + 1.0
    np.testing.assert_allclose(S + S.T, 0.0, atol=1e-7 * scale)
    # And the (non-trivial) V is not itself skew or zero, so the test has teeth.
    assert np.abs(V).max() > 1.0


@pytest.mark.parametrize("seed", range(10))
def test_mass_matrix_partials_match_fd(seed):
    X, _, _ = _random_state(seed)
    dM = P.mass_matrix_partials(X)
    h = 1e-6
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        np.testing.assert_allclose(dM[k], (P.mass_matrix(X + e) - P.mass_matrix(X - e)) / (2 * h), atol=1e-6)


@pytest.mark.parametrize("seed", range(10))
def test_v_xdot_equals_newton_euler(seed):
    X, Xd, _ = _random_state(seed)
    Qb = body_rate_matrix(X[3:])
    h = 1e-6
    Qbd = (body_rate_matrix(X[3:] + h * Xd[3:]) - body_rate_matrix(X[3:] - h * Xd[3:])) / (2 * h)
    w = Qb @ Xd[3:]
    expect = Qb.T @ (I_B @ (Qbd @ Xd[3:]) + np.cross(w, I_B @ w))
    VX = P.coriolis_matrix(X, Xd) @ Xd
    np.testing.assert_allclose(VX[3:], expect, rtol=1e-7, atol=1e-8)
    assert not VX[:3].any()


@pytest.mark.parametrize("seed", range(5))
def test_pure_translation(seed):
    X, _, _ = _random_state(seed)
    rng = np.random.default_rng(seed)
    v = np.concatenate([rng.normal(size=3), np.zeros(3)])
    a = np.concatenate([rng.normal(size=3), np.zeros(3)])
    tau = P.inverse_dynamics(X, v, a)
    np.testing.assert_allclose(tau[:3], P.mass_kg * (a[:3] + [0, 0, P.gravity_m_s2]), rtol=1e-14)
    np.testing.assert_array_equal(tau[3:], 0.0)
    np.testing.assert_array_equal(P.gravity_vector(X), [0, 0, P.mass_kg * P.gravity_m_s2, 0, 0, 0])


@pytest.mark.parametrize("psi_z", [0.0, 0.4, -1.2])
def test_constant_yaw_rate_about_principal_axis_needs_no_torque(psi_z):
    X = np.array([0.05, -0.02, 1.6, 0.0, 0.0, psi_z])
    Xd = np.array([0, 0, 0, 0, 0, 0.7])
    VX = P.coriolis_matrix(X, Xd) @ Xd
    np.testing.assert_allclose(VX, 0.0, atol=1e-12)
    tau = P.inverse_dynamics(X, Xd, np.zeros(6))
    np.testing.assert_allclose(tau, P.gravity_vector(X), atol=1e-12)


def test_hand_worked_gyroscopic_term_at_neutral():
    # At psi = 0, Q_b = I and Q_b' psi' = [-wy wz, wx wz, -wx wy]. With psi' = [w1, 0, w3]:
    # omega x I omega = [0, (I1 - I3) w1 w3, 0] (gyroscopic), I Q_b' psi' = [0, I2 w1 w3, 0],
    # so V X' = [0, 0, 0, 0, (I1 + I2 - I3) w1 w3, 0].
    w1, w3 = 0.6, -1.1
    I1, I2, I3 = P.inertia_diag_kg_m2
    X = np.array([0, 0, 1.6, 0, 0, 0.0])
    Xd = np.array([0, 0, 0, w1, 0, w3])
    VX = P.coriolis_matrix(X, Xd) @ Xd
    np.testing.assert_allclose(VX, [0, 0, 0, 0, (I1 + I2 - I3) * w1 * w3, 0], atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_steady_spin_needs_gyroscopic_body_torque(seed):
    # Constant body angular velocity: omega_b' = Q_b psi'' + Q_b' psi' = 0, and the
    # required body torque is omega_b x I omega_b, i.e. generalized Q_b^T (w x I w).
    rng = np.random.default_rng(seed)
    X, _, _ = _random_state(seed)
    w = rng.normal(size=3)
    Qb = body_rate_matrix(X[3:])
    psid = np.linalg.solve(Qb, w)
    h = 1e-6
    Qbd = (body_rate_matrix(X[3:] + h * psid) - body_rate_matrix(X[3:] - h * psid)) / (2 * h)
    psidd = -np.linalg.solve(Qb, Qbd @ psid)
    Xd = np.concatenate([np.zeros(3), psid])
    Xdd = np.concatenate([np.zeros(3), psidd])
    tau = P.inverse_dynamics(X, Xd, Xdd) - P.gravity_vector(X)
    np.testing.assert_allclose(tau[3:], Qb.T @ np.cross(w, I_B @ w), rtol=1e-7, atol=1e-7)


def test_energy_conserved_without_gravity():
    p = PlatformInertia(gravity_m_s2=0.0)

    def f(s):
        X, Xd = s[:6], s[6:]
        Xdd = np.linalg.solve(p.mass_matrix(X), -p.coriolis_matrix(X, Xd) @ Xd - p.gravity_vector(X))
        return np.concatenate([Xd, Xdd])

    s = np.concatenate([[0, 0, 1.6, 0.1, -0.2, 0.3], [0.1, -0.05, 0.02, 0.3, -0.25, 0.4]])
    T0 = p.kinetic_energy(s[:6], s[6:])
    dt = 1e-3
    Ts = []
    for _ in range(3000):  # 3 s, tumbling about a non-principal axis
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        Ts.append(p.kinetic_energy(s[:6], s[6:]))
    assert max(abs(T - T0) for T in Ts) / T0 < 1e-8
    # The motion is not trivial: the Euler rates changed substantially.
    assert np.abs(s[9:] - [0.3, -0.25, 0.4]).max() > 0.05


def test_energy_check_detects_wrong_coriolis():
    p = PlatformInertia(gravity_m_s2=0.0)

    def f(s):
        X, Xd = s[:6], s[6:]
        Xdd = np.linalg.solve(p.mass_matrix(X), -0.5 * p.coriolis_matrix(X, Xd) @ Xd)
        return np.concatenate([Xd, Xdd])

    s = np.concatenate([[0, 0, 1.6, 0.1, -0.2, 0.3], [0.1, -0.05, 0.02, 0.3, -0.25, 0.4]])
    T0 = p.kinetic_energy(s[:6], s[6:])
    dt = 1e-3
    for _ in range(1000):
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(p.kinetic_energy(s[:6], s[6:]) - T0) / T0 > 1e-5


@pytest.mark.parametrize("seed", range(20))
def test_bias_force_equals_christoffel_form(seed):
    # The Newton-Euler V X' + G of the kernel against the Christoffel matrix (a
    # different derivation, numpy), and the inverse dynamics assembled from both.
    X, Xd, Xdd = _random_state(seed)
    G = np.array([0, 0, P.mass_kg * P.gravity_m_s2, 0, 0, 0])
    VX = P.coriolis_matrix(X, Xd) @ Xd
    np.testing.assert_allclose(P.bias_force(X, Xd), VX + G, rtol=0, atol=1e-10 * (1 + np.abs(VX).max()))
    np.testing.assert_allclose(P.inverse_dynamics(X, Xd, Xdd), P.mass_matrix(X) @ Xdd + VX + G,
                               rtol=0, atol=1e-9)
    np.testing.assert_array_equal(P.gravity_vector(X), G)


@pytest.mark.parametrize("seed", range(10))
def test_kinetic_energy_from_body_velocity(seed):
    # T = 1/2 m |p'|^2 + 1/2 w_b^T I_b w_b with w_b read off R^T R' (central differences).
    X, Xd, _ = _random_state(seed)
    h = 1e-6
    Rd = (rotation_matrix(X[3:] + h * Xd[3:]) - rotation_matrix(X[3:] - h * Xd[3:])) / (2 * h)
    W = rotation_matrix(X[3:]).T @ Rd
    wb = np.array([W[2, 1], W[0, 2], W[1, 0]])
    T = 0.5 * P.mass_kg * Xd[:3] @ Xd[:3] + 0.5 * wb @ I_B @ wb
    assert P.kinetic_energy(X, Xd) == pytest.approx(T, rel=1e-8)


def test_shape_validation():
    with pytest.raises(ValueError, match="shape"):
        P.mass_matrix(np.zeros(5))
    with pytest.raises(ValueError, match="Xd"):
        P.coriolis_matrix(np.zeros(6), np.zeros(3))
    assert math.isfinite(P.kinetic_energy(np.zeros(6), np.ones(6)))
