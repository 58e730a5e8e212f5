"""Estimators: steady state, bandwidth, reset."""
import math

import numpy as np
import pytest

from hexapod_control import (AccelerationEstimator, FilteredDerivative, HydraulicConstants, LowPassFilter,
                             VelocityEstimator)

DT = 0.002


@pytest.mark.parametrize("damping", [0.7, 1.0, 1.5])
def test_velocity_of_ramp_converges_to_slope(damping):
    est = VelocityEstimator(60.0, damping)
    slope = np.array([0.05, -0.1, 0.0, 0.2, 1e-3, -0.3])
    est.reset(np.zeros(6))
    for k in range(1, 400):
        v = est.update(0.1 + slope * k * DT, DT)
    np.testing.assert_allclose(v, slope, atol=1e-9)
    np.testing.assert_allclose(est.position, 0.1 + slope * 399 * DT, atol=1e-9)


def test_velocity_estimator_bandwidth():
    """Sinusoid well below the bandwidth passes with small error; far above it is attenuated."""
    f_bw = 60.0
    for f, check in ((2.0, lambda g: abs(g - 1) < 0.02), (200.0, lambda g: g < 0.6)):
        est = VelocityEstimator(f_bw, 1.0)
        w = 2 * np.pi * f
        t = np.arange(0, 2.0, DT)
        x = 1e-3 * np.sin(w * t)
        est.reset(np.full(6, x[0]), np.full(6, 1e-3 * w))
        v = np.array([est.update(np.full(6, xi), DT)[0] for xi in x[1:]])
        gain = np.max(np.abs(v[len(v) // 2:])) / (1e-3 * w)
        assert check(gain), (f, gain)


def test_velocity_estimator_stable_for_any_dt():
    est = VelocityEstimator(240.0, 0.5)
    est.reset(np.zeros(6))
    for dt in (1e-6, 0.002, 0.1, 10.0):
        for _ in range(50):
            v = est.update(np.ones(6), dt)
        assert np.all(np.isfinite(v)) and np.all(np.abs(v) < 1e6)


def test_low_pass_dc_gain_and_corner():
    lp = LowPassFilter(10.0)
    lp.reset(np.zeros(6))
    for _ in range(2000):
        y = lp.update(np.full(6, 3.0), DT)
    np.testing.assert_allclose(y, 3.0, rtol=1e-12)
    # step response reaches 1 - e^-1 at t = tau = 1/(2 pi 10)
    lp.reset(np.zeros(6))
    tau = 1 / (2 * np.pi * 10.0)
    y = lp.update(np.ones(6), tau)
    np.testing.assert_allclose(y, 1 - math.exp(-1), rtol=1e-12)


def test_acceleration_estimator_from_pressures():
    hc = HydraulicConstants()
    est = AccelerationEstimator(hc, 100.0)
    P1, P2, F = np.full(6, 1.0e6), np.full(6, 0.5e6), np.full(6, 2000.0)
    expect = (hc.cap_area_m2 * 1.0e6 - hc.rod_area_m2 * 0.5e6 - 2000.0) / hc.piston_mass_kg
    for _ in range(200):
        a = est.update_from_pressures(P1, P2, F, DT)
    np.testing.assert_allclose(a, expect, rtol=1e-12)


def test_filtered_derivative_of_ramp_and_bandwidth():
    d = FilteredDerivative(30.0)
    d.reset(np.zeros(6))
    slope = np.linspace(-500.0, 500.0, 6)
    for k in range(1, 500):
        r = d.update(slope * k * DT, DT)
    np.testing.assert_allclose(r, slope, rtol=1e-9, atol=1e-9)
    # a 200 Hz tone is attenuated by the 30 Hz filter relative to the true derivative
    d.reset(np.zeros(6))
    w = 2 * np.pi * 200.0
    out = [d.update(np.full(6, np.sin(w * k * 1e-4)), 1e-4)[0] for k in range(1, 2000)]
    assert np.max(np.abs(out[1000:])) < 0.3 * w


def test_filtered_derivative_raw_difference_when_tau_zero():
    d = FilteredDerivative.from_time_constant(0.0)
    d.reset(np.zeros(6))
    np.testing.assert_allclose(d.update(np.full(6, 2.0), 0.5), 4.0)


def test_first_update_initialises_from_sample():
    est = VelocityEstimator(50.0)
    np.testing.assert_array_equal(est.update(np.full(6, 0.3), DT), 0.0)
    np.testing.assert_array_equal(est.position, 0.3)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_estimator_rejects_bad_bandwidth(bad):
    with pytest.raises(ValueError, match="velocity_bandwidth_hz"):
        VelocityEstimator(bad)


def test_acceleration_aided_velocity_has_no_lag():
    """With the measured acceleration, a 100 Hz motion (above the 60 Hz bandwidth) is tracked."""
    w = 2 * np.pi * 100.0
    dt = 2e-4
    t = np.arange(0.0, 0.2, dt)
    x, v, a = 1e-4 * np.sin(w * t), 1e-4 * w * np.cos(w * t), -1e-4 * w ** 2 * np.sin(w * t)
    aided, plain = VelocityEstimator(60.0), VelocityEstimator(60.0)
    for est in (aided, plain):
        est.reset(np.full(6, x[0]), np.full(6, v[0]))
    err_aided, err_plain = [], []
    for k in range(1, len(t)):
        err_aided.append(aided.update(np.full(6, x[k]), dt, np.full(6, a[k]))[0] - v[k])
        err_plain.append(plain.update(np.full(6, x[k]), dt)[0] - v[k])
    peak = 1e-4 * w
    assert np.max(np.abs(err_aided[len(t) // 2:])) < 0.01 * peak
    assert np.max(np.abs(err_plain[len(t) // 2:])) > 0.3 * peak


def test_acceleration_aided_velocity_ramp_and_bias():
    est = VelocityEstimator(60.0)
    est.reset(np.zeros(6))
    for k in range(1, 400):
        v = est.update(0.05 * k * DT * np.ones(6), DT, np.zeros(6))
    np.testing.assert_allclose(v, 0.05, atol=1e-9)
    # a constant acceleration bias b leaves a bounded velocity bias of about 2 zeta b / w
    # (continuous time; here 2 * 0.5 / (2 pi 60) = 2.65 mm/s) and a position offset b / w^2
    est.reset(np.zeros(6))
    for k in range(1, 2000):
        v = est.update(np.zeros(6), DT, np.full(6, 0.5))
    w = 2 * np.pi * 60.0
    assert np.all(np.abs(v) <= 2 * 0.5 / w) and np.all(np.abs(v) >= 0.5 * 2 * 0.5 / w)
