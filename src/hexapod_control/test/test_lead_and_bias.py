"""Velocity lead (ZOH mid-point), acceleration-bias tracker, theta_before_start: unit level."""
import numpy as np
import pytest

from hexapod_control import (AdaptationParams, BiasedAccelerationTracker, EstimatorParams, HydraulicConstants,
                             LegReference, SlidingModeParams, sliding_mode_law)


def test_bias_tracker_recovers_velocity_and_a_constant_acceleration_bias():
    t = BiasedAccelerationTracker(20.0)
    dt = 0.002
    t.reset(np.zeros(6), np.ones(6))
    for k in range(1, 2000):
        tt = k * dt
        v = t.update(np.full(6, np.sin(tt)), dt, np.full(6, -np.sin(tt) + 5.0))
    np.testing.assert_allclose(v, np.cos(tt), atol=1e-6)
    np.testing.assert_allclose(t.bias, 5.0, atol=1e-4)


def test_bias_tracker_error_poles_are_where_placed():
    t = BiasedAccelerationTracker(30.0)
    dt = 0.002
    L = t.gains(dt)
    Phi = np.array([[1, dt, -dt * dt / 2], [0, 1, -dt], [0, 0, 1.0]])
    A = (np.eye(3) - np.outer(L, [1, 0, 0])) @ Phi
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(A)), np.exp(-2 * np.pi * 30 * dt), rtol=1e-3)


def test_velocity_lead_shifts_only_the_cancelled_term():
    hc = HydraulicConstants()
    th = np.tile([3.45e7, 0.0, 0.05, 2.45], (6, 1))
    ones = np.ones(6)
    ref = LegReference(0.25 * ones, 0.05 * ones, 0.2 * ones, 0.0 * ones)
    g = SlidingModeParams(switching_gain_m_s3=0.0)
    a = sliding_mode_law(hc, g, th, 0.25 * ones, 0.05 * ones, 0.2 * ones, 1e6 * ones, 0.9e6 * ones, 0 * ones, ref)
    b = sliding_mode_law(hc, g, th, 0.25 * ones, 0.05 * ones, 0.2 * ones, 1e6 * ones, 0.9e6 * ones, 0 * ones, ref,
                         x2_cancel=(0.05 + 0.001 * 0.2) * ones)
    np.testing.assert_allclose(a.s, b.s)
    np.testing.assert_allclose(b.u_hat - a.u_hat, 3.45e7 * a.regressors.phi1 * 0.001 * 0.2, rtol=1e-9)


@pytest.mark.parametrize("kappa", [1.0, 0.9, 0.0])
def test_measured_velocity_weight_blends_the_cancelled_velocity(kappa):
    """kappa: the controller cancels theta_hat1 phi1 (kappa x2 + (1 - kappa) x_Ld' + T a_d);
    the sliding variable (which uses the measured velocity) does not change.  Checked
    against the law with that x2_cancel (ideal-sensing overrides)."""
    from hexapod_control import LegSensors, NCFSController
    hc = HydraulicConstants()
    ones = np.ones(6)
    lead = 1e-3
    g = SlidingModeParams(switching_gain_m_s3=100.0, boundary_layer_m_s2=1.0, velocity_lead_s=lead,
                          measured_velocity_weight=kappa,
                          adaptation=AdaptationParams(enabled=False, theta_before_start=[3.45e7, 0.0, 0.05, 2.45]))
    est = EstimatorParams()
    ctl = NCFSController(g, hc, est)
    ctl.reset(0.25 * ones)
    x2, xdd = 0.03 * ones, 0.1 * ones
    sens = LegSensors(stroke_m=0.2501 * ones, cap_pressure_pa=1e6 * ones, rod_pressure_pa=0.9e6 * ones,
                      load_force_n=2000.0 * ones, supply_pressure_pa=2e6, stroke_velocity_m_s=x2,
                      stroke_acceleration_m_s2=xdd, load_force_rate_n_s=10.0 * ones)
    ref = LegReference(0.25 * ones, 0.05 * ones, 0.2 * ones, 1.0 * ones)
    out = ctl.step(0.0, 0.002, sens, ref)
    th = np.tile([3.45e7, 0.0, 0.05, 2.45], (6, 1))
    x2c = kappa * x2 + (1 - kappa) * ref.velocity_m_s + lead * ref.acceleration_m_s2
    law = sliding_mode_law(hc, g, th, sens.stroke_m, x2, xdd, sens.cap_pressure_pa, sens.rod_pressure_pa,
                           sens.load_force_rate_n_s, ref, 2e6, x2_cancel=x2c)
    np.testing.assert_allclose(out.u, law.u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.s, law.s, rtol=1e-12)
    if kappa < 1.0:   # it is not the measured-velocity law
        plain = sliding_mode_law(hc, g, th, sens.stroke_m, x2, xdd, sens.cap_pressure_pa, sens.rod_pressure_pa,
                                 sens.load_force_rate_n_s, ref, 2e6, x2_cancel=x2 + lead * ref.acceleration_m_s2)
        assert np.all(np.abs(plain.u - out.u) > 1e-3)


def test_new_parameters_are_validated_by_name():
    with pytest.raises(ValueError, match="velocity_lead_s"):
        SlidingModeParams(velocity_lead_s=-1.0)
    with pytest.raises(ValueError, match="velocity_lead_source"):
        SlidingModeParams(velocity_lead_source="future")
    with pytest.raises(ValueError, match="theta_before_start"):
        AdaptationParams(theta_before_start=[1e8, 0, 0.05, 2.45])
    assert AdaptationParams(theta_before_start=[]).theta_before_start is None
    with pytest.raises(ValueError, match="acceleration_bias_estimation"):
        EstimatorParams(acceleration_bias_estimation="maybe")


def test_separate_bias_tracker_corrects_the_law_acceleration():
    """Position-only velocity + a bias tracker: a constant force-balance bias (friction the
    model omits) is removed from the law's x_L'' (the leg at rest, pressures biased)."""
    from hexapod_control import NCFSController
    hc = HydraulicConstants()
    est = EstimatorParams(velocity_uses_acceleration=False, acceleration_bias_estimation=True,
                          acceleration_bias_bandwidth_hz=50.0)
    ctl = NCFSController(SlidingModeParams(adaptation=AdaptationParams(enabled=False)), hc, est)
    assert ctl.bias_tracker is not None and ctl.bias_tracker is not ctl.velocity
    from hexapod_control import LegSensors
    x = np.full(6, 0.25)
    F = np.full(6, 1000.0)
    P2 = np.full(6, 1.0e6)
    P1 = (F + hc.rod_area_m2 * P2 + 20.0 * 5.0) / hc.cap_area_m2   # force balance off by m * 5 m/s^2
    ctl.reset(x)
    for k in range(400):
        ctl.step(k * 0.002, 0.002, LegSensors(x, P1, P2, F, 2e6), LegReference.hold(x))
    np.testing.assert_allclose(ctl.bias_tracker.bias, 5.0, atol=1e-3)
    np.testing.assert_allclose(ctl.acceleration.value, 0.0, atol=1e-3)
