"""Adaptation with discontinuous projection (34)-(38) and the Lyapunov function (32)."""
import pathlib
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import PROPERTY, reference, sensors  # noqa: E402

import hexapod_control.sliding_mode as sm  # noqa: E402
from hexapod_control import (AdaptationParams, EstimatorParams, HydraulicConstants, NCFSController,  # noqa: E402
                             SlidingModeParams, adaptation_step, lyapunov_v1, project)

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
# Closed loop with the exact model: per-leg simulation of eq. (13)/(16) in the test.
BETA, M, KQKA = 690e6, 20.0, 2.45 * 20.0 / 690e6          # theta = [3.45e7, 0, 0.05, 2.45]
THETA_TRUE = np.array([BETA / M, 0.0, 1.0 / M, BETA * KQKA / M])
HC = HydraulicConstants()                                  # Table 1 areas, V10 = V20 = 2e-4


def _load(t):
    """Measured load force F_d (N) and its known rate (N/s), per leg."""
    w = 2 * np.pi * np.array([1.0, 1.5, 2.0, 0.5, 3.0, 1.2])
    return 2000.0 + 300.0 * np.sin(w * t), 300.0 * w * np.cos(w * t)


def _ref(t):
    w = np.pi / 2
    a = np.array([0.01, -0.01, 0.02, 0.005, -0.015, 0.0])
    return reference(0.25 + a * np.sin(w * t), a * w * np.cos(w * t), -a * w ** 2 * np.sin(w * t),
                     -a * w ** 3 * np.cos(w * t))


def _plant_rhs(x, u, t):
    x1, x2, p1, p2 = x
    F, _ = _load(t)
    V1 = HC.cap_dead_volume_m3 + HC.cap_area_m2 * x1
    V2 = HC.rod_dead_volume_m3 + HC.rod_area_m2 * (HC.stroke_m - x1)
    ps = HC.supply_pressure_pa
    dp1 = np.where(u >= 0, ps - p1, p1)
    dp2 = np.where(u >= 0, p2, ps - p2)
    q1 = KQKA * u * np.sqrt(np.maximum(dp1, 0.0))
    q2 = KQKA * u * np.sqrt(np.maximum(dp2, 0.0))
    return np.array([x2, (HC.cap_area_m2 * p1 - HC.rod_area_m2 * p2 - F) / M,
                     BETA / V1 * (-HC.cap_area_m2 * x2 + q1), BETA / V2 * (HC.rod_area_m2 * x2 - q2)])


def _closed_loop(rate_gain, duration_s=0.2, dt=2e-5):
    ad = AdaptationParams(start_time_s=0.0, adaptation_gain=rate_gain, adaptation_gain_is_inverse=True)
    gains = SlidingModeParams(lambda_1_s=20.0, boundary_layer_m_s2=0.1, switching_gain_m_s3=1.2,
                              u_max_v=1e3, adaptation=ad)
    ctl = NCFSController(gains, HC, EstimatorParams())
    e0 = np.array([1e-3, -1e-3, 5e-4, 2e-3, -2e-3, 0.0])
    x1 = _ref(0.0).stroke_m + e0
    p2 = np.full(6, 0.8e6)
    p1 = (_load(0.0)[0] + HC.rod_area_m2 * p2) / HC.cap_area_m2      # at rest, x2' = 0
    x = np.array([x1, np.zeros(6), p1, p2])
    ctl.reset(x1)
    V, sat_any = [], False
    for k in range(int(round(duration_s / dt))):
        t = k * dt
        F, Fdot = _load(t)
        acc = _plant_rhs(x, np.zeros(6), t)[1]
        theta_before = ctl.theta_hat.copy()        # the estimate at t_k (Euler: held over the step)
        out = ctl.step(t, dt, sensors(x[0], x[2], x[3], F, HC.supply_pressure_pa, stroke_velocity_m_s=x[1],
                                      stroke_acceleration_m_s2=acc, load_force_rate_n_s=Fdot), _ref(t))
        V.append(lyapunov_v1(out.s, np.tile(THETA_TRUE, (6, 1)), theta_before, ad))
        sat_any |= bool(out.saturated.any())
        u = out.u
        k1 = _plant_rhs(x, u, t)
        k2 = _plant_rhs(x + dt / 2 * k1, u, t + dt / 2)
        k3 = _plant_rhs(x + dt / 2 * k2, u, t + dt / 2)
        k4 = _plant_rhs(x + dt * k3, u, t + dt)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(V), sat_any, ctl.theta_hat


# Gamma^-1 for this test: large enough that every term of V1 matters (Gamma theta_tilde^2 ~ 1).
TEST_RATES = [1e13, 1e-10, 1e3, 1.0]


def test_lyapunov_v1_does_not_increase_with_exact_model():
    """V1 (32) along a closed-loop run, exact model, measured F_d, known F_d' (Assumption 1).

    The controller runs at 1e-5 s with a fine RK4 plant; V1 is sampled with the s of each
    step and the estimate used in it.  Its increase over the running minimum must stay
    at integration-error level, and it must decrease overall.  (At 2e-5 s the sampled-data
    effect of the very fast test adaptation gains already produces visible rises, so the
    step is 1e-5 s.)
    """
    V, saturated, theta = _closed_loop(TEST_RATES, duration_s=0.05, dt=1e-5)
    assert not saturated                     # the Lyapunov argument needs g u = u_hat + v
    rise = np.max(V - np.minimum.accumulate(V))
    assert rise <= 1e-6 * V[0], rise
    assert V[-1] < 0.9 * V[0]
    assert np.all(theta >= PAPER.theta_min) and np.all(theta <= PAPER.theta_max)


def test_lyapunov_v1_increases_with_wrong_sign_adaptation(monkeypatch):
    """Negative control: with the adaptation sign flipped, V1 does rise (the test above can fail)."""
    real = sm.adaptation_regressor
    monkeypatch.setattr(sm, "adaptation_regressor", lambda *a, **k: -real(*a, **k))
    V, _, _ = _closed_loop(TEST_RATES, duration_s=0.05, dt=1e-5)
    assert np.max(V - np.minimum.accumulate(V)) > 1e-2 * V[0]
