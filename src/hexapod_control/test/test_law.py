"""The sliding-mode law (23)-(31) and the regressors (14)-(18) against hand computations."""
import numpy as np
from hypothesis import given, strategies as st

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import PROPERTY, reference, sensors  # noqa: E402
from hexapod_control import (AdaptationParams, EstimatorParams, HydraulicConstants, NCFSController,
                             SlidingModeParams, adaptation_regressor, adaptation_step, regressors,
                             sliding_mode_law)

# Round numbers chosen so that every intermediate can be written out by hand.
HC = HydraulicConstants(cap_area_m2=4e-3, rod_area_m2=2e-3, cap_dead_volume_m3=1e-3,
                        rod_dead_volume_m3=1e-3, stroke_m=0.5, supply_pressure_pa=2e6,
                        return_pressure_pa=0.0, piston_mass_kg=20.0)
AD = AdaptationParams(enabled=True, start_time_s=0.0, theta_hat0=[3e7, 1e-3, 0.05, 3.0],
                      theta_min=[2e7, 0.0, 0.03, 1.5], theta_max=[5e7, 0.2, 0.07, 3.5],
                      adaptation_gain=[1e7, 1.0, 1000.0, 1000.0], adaptation_gain_is_inverse=True)
GAINS = SlidingModeParams(lambda_1_s=20.0, boundary_layer_m_s2=0.1, switching_gain_m_s3=1.2,
                          u_max_v=10.0, dp_floor_pa=1e4, adaptation=AD)

# One leg, by hand:
#   x_L = 0.25 m -> V1 = 1e-3 + 4e-3*0.25 = 2e-3 m^3, V2 = 1e-3 + 2e-3*0.25 = 1.5e-3 m^3
#   phi1 = 16e-6/2e-3 + 4e-6/1.5e-3 = 0.008 + 0.0026666... = 0.0106666...
#   phi2 = 4e-3/2e-3 + 2e-3/1.5e-3 = 2 + 1.3333... = 3.3333...
#   P1 = 1.19e6, P2 = 0.64e6, u > 0: dP1 = 2e6 - 1.19e6 = 0.81e6 -> sqrt 900; dP2 = 0.64e6 -> sqrt 800
#   phi4 = 2*900 + 1.3333...*800 = 2866.666...
#   theta_hat = [3e7, 1e-3, 0.05, 3], x2 = 0.02 m/s, F_d' = 1000 N/s, P1 - P2 = 0.55e6
#   f_hat = -3e7*0.010666*0.02 - 1e-3*3.3333*0.55e6 - 0.05*1000 = -6400 - 1833.333 - 50 = -8283.333
#   ref x_Ld = 0.2499, x_Ld' = 0.01, x_Ld'' = 0.5, x_Ld''' = 2; x_L'' = 0.13
#   e = 1e-4, e' = 0.01, e'' = -0.37
#   s = -0.37 + 40*0.01 + 400*1e-4 = 0.07  (inside the boundary layer phi = 0.1)
#   v = -1.2 * 0.7 = -0.84
#   u_hat = 8283.333 + 2 - 40*(-0.37) - 400*0.01 = 8296.1333
#   g_hat = 3 * 2866.666 = 8600
#   u = (8296.1333 - 0.84) / 8600 = 8295.29333 / 8600 = 0.96456899...
X_L, X2, ACC, P1, P2, FDOT = 0.25, 0.02, 0.13, 1.19e6, 0.64e6, 1000.0
REF = reference(0.2499, 0.01, 0.5, 2.0)
U_HAND = 8295.293333333333 / 8600.0
F_D_HAND = 4e-3 * 1.19e6 - 2e-3 * 0.64e6 - 20.0 * 0.13   # 3477.4 N, so (A1P1-A2P2-F_d)/m = 0.13


def _law():
    th = np.tile(AD.theta_hat0, (6, 1))
    ones = np.ones(6)
    return sliding_mode_law(HC, GAINS, th, X_L * ones, X2 * ones, ACC * ones, P1 * ones, P2 * ones,
                            FDOT * ones, REF, 2e6)


def test_regressors_hand_case_positive_branch():
    r = regressors(HC, np.full(6, X_L), np.full(6, P1), np.full(6, P2), np.ones(6), 1e4)
    np.testing.assert_allclose(r.phi1, 0.008 + 4e-6 / 1.5e-3, rtol=1e-14)
    np.testing.assert_allclose(r.phi2, 2.0 + 2e-3 / 1.5e-3, rtol=1e-14)
    np.testing.assert_allclose(r.phi4, 2.0 * 900.0 + (2e-3 / 1.5e-3) * 800.0, rtol=1e-14)


def test_regressors_hand_case_negative_branch():
    # u < 0: dP1 = P1 - P_r = 1.19e6 (sqrt 1090.87), dP2 = P_s - P2 = 1.36e6 (sqrt 1166.19)
    r = regressors(HC, np.full(6, X_L), np.full(6, P1), np.full(6, P2), -np.ones(6), 1e4)
    np.testing.assert_allclose(r.phi4, 2.0 * np.sqrt(1.19e6) + (2e-3 / 1.5e-3) * np.sqrt(1.36e6), rtol=1e-14)
    np.testing.assert_array_equal(r.direction, -1.0)


def test_regressor_floor_keeps_gain_positive():
    # P1 above supply and P2 below tank on the u >= 0 branch: both drops floored at 1e4 Pa
    r = regressors(HC, np.full(6, X_L), np.full(6, 2.5e6), np.full(6, -1e5), np.ones(6), 1e4)
    np.testing.assert_allclose(r.phi4, 2.0 * 100.0 + (2e-3 / 1.5e-3) * 100.0, rtol=1e-14)


@PROPERTY
@given(st.lists(st.floats(-1e8, 1e8), min_size=2, max_size=2), st.floats(-1.0, 1.0),
       st.floats(-0.1, 0.6), st.floats(1.0, 1e3))
def test_g_hat_always_positive(p, direction, x, floor):
    r = regressors(HC, np.full(6, x), np.full(6, p[0]), np.full(6, p[1]), np.full(6, direction), floor)
    assert np.all(r.phi4 > 0.0) and np.all(np.isfinite(r.phi4))


def test_law_hand_case():
    law = _law()
    np.testing.assert_allclose(law.e, 1e-4, rtol=1e-9)
    np.testing.assert_allclose(law.s, 0.07, rtol=1e-9)
    np.testing.assert_allclose(law.f_hat, -8283.333333333333, rtol=1e-12)
    np.testing.assert_allclose(law.v, -0.84, rtol=1e-9)
    np.testing.assert_allclose(law.u_hat, 8296.133333333333, rtol=1e-12)
    np.testing.assert_allclose(law.g_hat, 8600.0, rtol=1e-12)
    np.testing.assert_allclose(law.u, U_HAND, rtol=1e-12)
    assert not law.saturated.any()


def test_law_outside_boundary_layer_and_sign():
    # bigger error: s = -0.37 + 0.4 + 400*1e-3 = 0.43 > phi  ->  v = -k exactly; larger e lowers u
    th = np.tile(AD.theta_hat0, (6, 1))
    ones = np.ones(6)
    ref = reference(0.249, 0.01, 0.5, 2.0)
    law = sliding_mode_law(HC, GAINS, th, X_L * ones, X2 * ones, ACC * ones, P1 * ones, P2 * ones,
                           FDOT * ones, ref, 2e6)
    np.testing.assert_allclose(law.s, 0.43, rtol=1e-9)
    np.testing.assert_allclose(law.v, -1.2)
    np.testing.assert_allclose(law.u, (8296.133333333333 - 1.2) / 8600.0, rtol=1e-12)


def test_negative_u_uses_reverse_branch():
    # make the numerator negative with a large negative reference jerk: u_hat + v = 8295.2933 - 2e4 < 0
    th = np.tile(AD.theta_hat0, (6, 1))
    ones = np.ones(6)
    ref = reference(0.2499, 0.01, 0.5, 2.0 - 2e4)
    law = sliding_mode_law(HC, GAINS, th, X_L * ones, X2 * ones, ACC * ones, P1 * ones, P2 * ones,
                           FDOT * ones, ref, 2e6)
    phi4_neg = 2.0 * np.sqrt(1.19e6) + (2e-3 / 1.5e-3) * np.sqrt(1.36e6)
    np.testing.assert_allclose(law.u, (8295.293333333333 - 2e4) / (3.0 * phi4_neg), rtol=1e-12)
    assert np.all(law.u < 0)


def test_adaptation_regressor_and_step_hand_case():
    law = _law()
    ones = np.ones(6)
    Y = adaptation_regressor(law, X2 * ones, P1 * ones, P2 * ones, FDOT * ones, law.u)
    phi1, phi2, phi4 = 0.008 + 4e-6 / 1.5e-3, 2.0 + 2e-3 / 1.5e-3, 1800.0 + (2e-3 / 1.5e-3) * 800.0
    expect = [-phi1 * 0.02 * 0.07, -phi2 * 0.55e6 * 0.07, -1000.0 * 0.07, phi4 * U_HAND * 0.07]
    np.testing.assert_allclose(Y[0], expect, rtol=1e-9)
    # Euler at dt = 2 ms with Gamma^-1 = [1e7, 1, 1e3, 1e3]:
    # theta1: 3e7 + 0.002*1e7*(-1.4933e-5) = 3e7 - 0.29867;  theta2: 1e-3 - 256.7 -> clipped to 0;
    # theta3: 0.05 - 140 -> clipped to 0.03;  theta4: 3 + 387.1 -> clipped to 3.5
    th = adaptation_step(np.tile(AD.theta_hat0, (6, 1)), Y, AD, 0.002)
    np.testing.assert_allclose(th[0], [3e7 - 0.002 * 1e7 * phi1 * 0.02 * 0.07, 0.0, 0.03, 3.5], rtol=1e-14)


def test_ncfs_controller_reproduces_hand_case():
    ctl = NCFSController(GAINS, HC, EstimatorParams())
    ctl.reset(np.full(6, X_L))
    out = ctl.step(0.0, 0.002, sensors(X_L, P1, P2, F_D_HAND, 2e6, stroke_velocity_m_s=X2,
                                       load_force_rate_n_s=FDOT), REF)
    np.testing.assert_allclose(out.u, U_HAND, rtol=1e-9)
    np.testing.assert_allclose(out.s, 0.07, rtol=1e-6)
    np.testing.assert_allclose(out.e, 1e-4, rtol=1e-9)
    np.testing.assert_allclose(out.load_force_used_n, F_D_HAND)
    assert out.adaptation_active and out.mode == "ncfs" and not out.safe_state
    np.testing.assert_allclose(out.theta_hat[:, 1:], np.tile([0.0, 0.03, 3.5], (6, 1)))
    assert out.theta_at_bound[:, 1:].all() and not out.theta_at_bound[:, 0].any()


def test_adaptation_waits_for_start_time():
    gains = SlidingModeParams(adaptation=AdaptationParams(start_time_s=40.0, theta_hat0=AD.theta_hat0,
                                                          theta_min=AD.theta_min, theta_max=AD.theta_max))
    ctl = NCFSController(gains, HC, EstimatorParams())
    ctl.reset(np.full(6, X_L))
    s = sensors(X_L, P1, P2, F_D_HAND, 2e6, stroke_velocity_m_s=X2, load_force_rate_n_s=FDOT)
    out = ctl.step(39.998, 0.002, s, REF)
    assert not out.adaptation_active
    np.testing.assert_array_equal(out.theta_hat, np.tile(AD.theta_hat0, (6, 1)))
    out = ctl.step(40.0, 0.002, s, REF)
    assert out.adaptation_active and not np.array_equal(out.theta_hat, np.tile(AD.theta_hat0, (6, 1)))


def test_output_saturates_at_u_max():
    th = np.tile(AD.theta_hat0, (6, 1))
    ones = np.ones(6)
    ref = reference(0.2499, 0.01, 0.5, 1e6)
    law = sliding_mode_law(HC, GAINS, th, X_L * ones, X2 * ones, ACC * ones, P1 * ones, P2 * ones,
                           FDOT * ones, ref, 2e6)
    np.testing.assert_array_equal(law.u, 10.0)
    assert law.saturated.all() and np.all(law.u_unsat > 10.0)


def test_ncfs_velocity_estimate_aided_by_acceleration_option():
    est = EstimatorParams(velocity_uses_acceleration=True)
    ctl = NCFSController(GAINS, HC, est)
    ctl.reset(np.full(6, 0.2))
    # pressures and load force balanced (zero acceleration), stroke ramp at 0.03 m/s
    F = 4e-3 * 1.0e6 - 2e-3 * 0.8e6
    for k in range(1, 300):
        ctl.step(k * 0.002, 0.002, sensors(0.2 + 0.03 * k * 0.002, 1.0e6, 0.8e6, F), REF)
    np.testing.assert_allclose(ctl.velocity.velocity, 0.03, atol=1e-9)
