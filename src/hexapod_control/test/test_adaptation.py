"""Adaptation with discontinuous projection (34)-(38) and the Lyapunov function (32)."""
import pathlib
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import PROPERTY, reference, sensors  # noqa: E402

from hexapod_control import (AdaptationParams, EstimatorParams, HydraulicConstants, NCFSController,  # noqa: E402
                             SlidingModeParams, adaptation_step, lyapunov_v1, project, regressors)

PAPER = AdaptationParams()
finite = dict(allow_nan=False, allow_infinity=False)


@settings(PROPERTY, max_examples=100)
@given(st.data(), st.integers(1, 40))
def test_projection_keeps_estimates_in_bounds(data, n_steps):
    lo, hi = PAPER.theta_min, PAPER.theta_max
    frac = np.array(data.draw(st.lists(st.floats(0.0, 1.0), min_size=24, max_size=24))).reshape(6, 4)
    th = lo + frac * (hi - lo)
    for _ in range(n_steps):
        Y = np.array(data.draw(st.lists(st.floats(-1e300, 1e300, **finite), min_size=24, max_size=24)))
        dt = data.draw(st.floats(1e-9, 1e3, **finite))
        th = adaptation_step(th, Y.reshape(6, 4), PAPER, dt)
        assert np.all(th >= lo) and np.all(th <= hi) and np.all(np.isfinite(th))


@settings(PROPERTY, max_examples=60)
@given(st.data())
def test_projection_through_the_controller_keeps_bounds(data):
    """Random s (via position error), phi, u (via jerk), dt and starting estimates."""
    ad = AdaptationParams(start_time_s=0.0)
    phi = data.draw(st.floats(1e-3, 10.0))
    ctl = NCFSController(SlidingModeParams(boundary_layer_m_s2=phi, adaptation=ad), HydraulicConstants(),
                         EstimatorParams())
    ctl.reset(np.full(6, 0.25))
    frac = np.array(data.draw(st.lists(st.floats(0.0, 1.0), min_size=24, max_size=24))).reshape(6, 4)
    ctl.theta_hat = ad.theta_min + frac * (ad.theta_max - ad.theta_min)
    for k in range(data.draw(st.integers(1, 20))):
        err = data.draw(st.floats(-1.0, 1.0))
        jerk = data.draw(st.floats(-1e6, 1e6))
        dt = data.draw(st.floats(1e-6, 1.0))
        P1 = data.draw(st.floats(0.0, 3e6))
        P2 = data.draw(st.floats(0.0, 3e6))
        out = ctl.step(float(k), dt, sensors(0.25, P1, P2, 1000.0, stroke_velocity_m_s=0.05,
                                             load_force_rate_n_s=data.draw(st.floats(-1e5, 1e5))),
                       reference(0.25 - err, 0.0, 0.0, jerk))
        assert np.all(out.theta_hat >= ad.theta_min) and np.all(out.theta_hat <= ad.theta_max)
        assert np.all(np.abs(out.u) <= 10.0)


def test_project_zeroes_only_outward_rates():
    lo, hi = np.zeros(4), np.ones(4)
    th = np.array([[0.0, 1.0, 0.5, 0.0]])
    rate = np.array([[-1.0, 2.0, -3.0, 4.0]])
    np.testing.assert_array_equal(project(th, rate, lo, hi), [[0.0, 0.0, -3.0, 4.0]])


@pytest.mark.parametrize("inverse,expected", [(True, [1e7, 1.0, 1e3, 1e3]), (False, [1e-7, 1.0, 1e-3, 1e-3])])
def test_gamma_reading(inverse, expected):
    ad = AdaptationParams(adaptation_gain_is_inverse=inverse)
    np.testing.assert_allclose(ad.rate_gain, expected)
    np.testing.assert_allclose(ad.gamma, 1.0 / np.asarray(expected))


# ---------------------------------------------------------------------------
# The Lyapunov function (32) along six decoupled ideal legs.
#
# Each leg is the model the law is designed for, x_L''' = f + g u with
# f = -theta1 phi1 x2 - theta2 phi2 (P1 - P2) - theta3 F_d' and g = theta4 phi4, for a known
# true theta; the pressures, the load force and its rate are given signals (supplied from
# outside), and the controller sees exact x, x', x'', F_d' (the ideal-sensor overrides).
# Leg and reference are both advanced by explicit Euler with the input held over the step,
# so that s_{k+1} - s_k = dt s'(t_k) exactly and the estimate moves by
# theta_hat_{k+1} - theta_hat_k = dt Gamma^-1 Y_k (away from the bounds).  For the quadratic V1
#
#   V1_{k+1} - V1_k = [s_k ds_k - sum Gamma theta_tilde_k dtheta_hat_k]
#                     + ds_k^2/2 + sum Gamma dtheta_hat_k^2/2,
#
# and the bracket is dt (s s' - theta_tilde . Y) = dt v s = -k dt s sat(s/phi) <= 0 when the
# adaptation cancels the theta_tilde terms of s' (34)-(37).  So V1 may rise by at most the
# second-order terms, O(dt^2), plus the round-off of V1 itself (a few ulp of its terms); with
# the adaptation's sign flipped the bracket is dt (v s + 2 theta_tilde . Y), first order in
# dt, and V1 rises by far more.
HC = HydraulicConstants()
THETA_TRUE = np.array([3.45e7, 0.09, 0.05, 2.45])
THETA_HAT0 = np.array([3.3e7, 0.0905, 0.04, 2.5])
EPS = np.finfo(float).eps
W = 2.0 * np.pi * np.array([1.0, 1.5, 2.0, 0.5, 3.0, 1.2])


def _signals(t):
    """Pressures (Pa), load force (N) and its rate (N/s), reference jerk (m/s^3), per leg."""
    P1 = 1.2e6 + 1e5 * np.sin(W * t)
    P2 = 0.8e6 + 5e4 * np.cos(W * t)
    F = 2000.0 + 300.0 * np.sin(W * t)
    Fdot = 300.0 * W * np.cos(W * t)
    jerk = -0.002 * W ** 3 * np.cos(W * t)
    return P1, P2, F, Fdot, jerk


def _lyapunov_run(rate_gain, flip=False, dt=1e-5, n=1500):
    """V1_k (the s of step k, the estimate it used), the second-order allowance of each
    V1_{k+1} - V1_k, and whether an estimate reached a bound."""
    ad = AdaptationParams(start_time_s=0.0, theta_hat0=THETA_HAT0, adaptation_gain=rate_gain,
                          adaptation_gain_is_inverse=True)
    gains = SlidingModeParams(lambda_1_s=20.0, boundary_layer_m_s2=0.1, switching_gain_m_s3=20.0, u_max_v=1e3,
                              adaptation=ad)
    ctl = NCFSController(gains, HC, EstimatorParams())
    ref = np.array([np.full(6, 0.25), 0.002 * W, np.zeros(6)])           # x_d, x_d', x_d''
    leg = ref + np.array([[1e-4, -1e-4, 5e-5, 2e-4, -2e-4, 0.0], np.zeros(6), np.zeros(6)])
    ctl.reset(leg[0])
    V, allowance, s_prev, th_prev, on_bound, saturated = [], [], None, None, False, False
    for k in range(n):
        t = k * dt
        P1, P2, F, Fdot, jerk = _signals(t)
        th = ctl.theta_hat
        out = ctl.step(t, dt, sensors(leg[0], P1, P2, F, HC.supply_pressure_pa, stroke_velocity_m_s=leg[1],
                                      stroke_acceleration_m_s2=leg[2], load_force_rate_n_s=Fdot),
                       reference(ref[0], ref[1], ref[2], jerk))
        V.append(lyapunov_v1(out.s, np.tile(THETA_TRUE, (6, 1)), th, ad))
        if s_prev is not None:
            allowance.append(0.5 * np.sum((out.s - s_prev) ** 2) + 0.5 * np.sum(ad.gamma * (th - th_prev) ** 2))
        s_prev, th_prev = out.s, th
        on_bound |= bool(out.theta_at_bound.any())
        saturated |= bool(out.saturated.any())
        if flip:   # the same Euler step of the estimate with the opposite sign
            ctl.theta_hat = 2.0 * th - out.theta_hat
        u = out.u
        r = regressors(HC, leg[0], P1, P2, u, gains.dp_floor_pa, HC.supply_pressure_pa)
        f = -THETA_TRUE[0] * r.phi1 * leg[1] - THETA_TRUE[1] * r.phi2 * (P1 - P2) - THETA_TRUE[2] * Fdot
        leg = leg + dt * np.array([leg[1], leg[2], f + THETA_TRUE[3] * r.phi4 * u])
        ref = ref + dt * np.array([ref[1], ref[2], jerk])
    assert not saturated                 # g u = u_hat + v needs the unsaturated input
    V = np.array(V)
    return V, np.array(allowance) + 16 * EPS * (V[1:] + V[:-1]), on_bound


# Gamma^-1 (the rate gains): Gamma_i^-1 = (theta_tilde_i(0) / c)^2, so every term
# Gamma_i theta_tilde_i^2 / 2 of V1 starts at c^2 / 2 (all four matter).  Estimate i and s
# exchange energy at omega_i = sqrt(Gamma_i^-1) |psi_i| = |theta_tilde_i psi_i| / c
# (psi = phi1 x2, phi2 dP, F_d', phi4 u ~ 4e-4, 2.5e6, 4e3, 8e4 here: the largest
# mismatch, theta_tilde4 phi4 u, is ~4000 m/s^3), and explicit Euler lets V1 grow by
# ~(omega dt)^2 per step; omega dt <= 4000 / c * 1e-5 <= 5e-3 keeps that growth below the
# decrease k s sat(s/phi) dt over the run.
RATE_GAINS = [tuple(((THETA_TRUE - THETA_HAT0) / c) ** 2) for c in (8.0, 16.0, 32.0)]


@pytest.mark.parametrize("rate_gain", RATE_GAINS)
def test_lyapunov_v1_never_increases_on_ideal_legs(rate_gain):
    V, allowance, on_bound = _lyapunov_run(rate_gain)
    assert not on_bound                  # the identity above holds away from the bounds
    rise = np.diff(V) - allowance
    assert np.all(rise <= 0.0), (np.max(rise), int(np.argmax(rise)))
    assert V[-1] < V[0]


@pytest.mark.parametrize("rate_gain", RATE_GAINS)
def test_lyapunov_v1_rises_with_the_adaptation_sign_flipped(rate_gain):
    """Negative control: the same check fails when the estimate moves the other way."""
    V, allowance, _ = _lyapunov_run(rate_gain, flip=True, n=300)
    rise = np.diff(V) - allowance
    assert np.max(rise) > 0.0 and np.mean(rise > 0.0) > 0.5


# ---------------------------------------------------------------------------
# adapted: which estimates adapt (the others keep their value)
def test_adapted_default_is_all_four():
    assert PAPER.adapted.tolist() == [True, True, True, True]


@pytest.mark.parametrize("mask", [[True, False, True, False], [1, 0, 1, 0], [1.0, 0.0, 1.0, 0.0]])
def test_adapted_fixes_the_other_estimates(mask):
    """The kernel's step with the same regressor moves exactly the adapted entries."""
    ad = AdaptationParams(adapted=mask)
    assert ad.adapted.tolist() == [True, False, True, False]
    np.testing.assert_array_equal(ad.rate_gain, [1e7, 0.0, 1e3, 0.0])
    th0 = np.tile(np.array([3e7, 0.1, 0.05, 3.0]), (6, 1))
    Y = np.tile(np.array([1e-3, 5.0, -1e-6, 1e-4]), (6, 1))
    th = adaptation_step(th0, Y, ad, 1e-3)
    full = adaptation_step(th0, Y, AdaptationParams(), 1e-3)
    np.testing.assert_array_equal(th[:, [1, 3]], th0[:, [1, 3]])
    np.testing.assert_array_equal(th[:, [0, 2]], full[:, [0, 2]])
    assert np.all(th[:, 0] > th0[:, 0]) and np.all(th[:, 2] < th0[:, 2])


def test_adapted_in_the_controller_keeps_theta2_and_theta4():
    ad = AdaptationParams(start_time_s=0.0, adapted=[True, False, True, False])
    ctl = NCFSController(SlidingModeParams(boundary_layer_m_s2=1.0, adaptation=ad), HydraulicConstants(),
                         EstimatorParams())
    ctl.reset(np.full(6, 0.25))
    th0 = ctl.theta_hat
    for k in range(20):
        out = ctl.step(0.002 * k, 0.002, sensors(0.25, 1.2e6, 0.9e6, 1000.0, stroke_velocity_m_s=0.05,
                                                 load_force_rate_n_s=500.0), reference(0.2499, 0.0, 0.0, 0.0))
    np.testing.assert_array_equal(out.theta_hat[:, [1, 3]], th0[:, [1, 3]])
    assert np.all(out.theta_hat[:, 0] != th0[:, 0])


@pytest.mark.parametrize("bad", [[True, False, True], [True, False, 2, True], ["yes", True, True, True], "TFTF"])
def test_adapted_refuses_what_is_not_a_mask(bad):
    with pytest.raises(ValueError, match="^adapted"):
        AdaptationParams(adapted=bad)


def test_lyapunov_v1_leaves_out_fixed_estimates():
    ad = AdaptationParams(adapted=[True, False, True, False])
    tt = np.array([1e3, 0.5, 0.01, 0.7])
    v = lyapunov_v1(np.zeros(6), np.tile(THETA_TRUE, (6, 1)), np.tile(THETA_TRUE - tt, (6, 1)), ad)
    expected = 0.5 * 6 * (tt[0] ** 2 / 1e7 + tt[2] ** 2 / 1e3)
    assert v == pytest.approx(expected, rel=1e-12)
