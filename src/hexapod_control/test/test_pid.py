"""PID: law, filtered derivative, anti-windup, velocity feed-forward, bumpless transfer."""
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import reference, sensors  # noqa: E402

from hexapod_control import (EstimatorParams, HydraulicConstants, LegController, NCFSController,  # noqa: E402
                             PIDController, PIDParams, SlidingModeParams, bumpless_switch)

DT = 0.002


def test_pid_is_a_leg_controller():
    assert isinstance(PIDController(PIDParams()), LegController)
    assert isinstance(NCFSController(SlidingModeParams(), HydraulicConstants(), EstimatorParams()), LegController)


def test_proportional_and_integral_hand_case():
    # kp = 100 V/m, ki = 1000 V/(m s): e = 0.01 m -> u0 = 1 V; then I = 1000*0.01*0.002 = 0.02 V
    pid = PIDController(PIDParams(kp_v_per_m=100.0, ki_v_per_m_s=1000.0, kd_v_s_per_m=0.0))
    pid.reset(np.full(6, 0.2))
    out = pid.step(0.0, DT, sensors(0.2, 1e6, 1e6, 0.0), reference(0.21))
    np.testing.assert_allclose(out.u, 1.0)
    np.testing.assert_allclose(out.e, -0.01)                  # reported as x_L - x_Ld
    out = pid.step(DT, DT, sensors(0.2, 1e6, 1e6, 0.0), reference(0.21))
    np.testing.assert_allclose(out.u, 1.02)


def test_derivative_on_measurement_has_no_kick_and_is_filtered():
    p = PIDParams(kp_v_per_m=0.0, ki_v_per_m_s=0.0, kd_v_s_per_m=1.0, derivative_tau_s=0.01)
    pid = PIDController(p)
    pid.reset(np.full(6, 0.2))
    out = pid.step(0.0, DT, sensors(0.2, 0, 0, 0), reference(0.3))      # reference step: no kick
    np.testing.assert_allclose(out.u, 0.0)
    # measurement ramp 0.1 m/s -> D converges to -kd * 0.1 through the filter
    for k in range(1, 300):
        out = pid.step(k * DT, DT, sensors(0.2 + 0.1 * k * DT, 0, 0, 0), reference(0.3))
    np.testing.assert_allclose(out.u, -0.1, rtol=1e-6)
    # derivative on error: a reference step produces a (filtered) kick
    pid = PIDController(PIDParams(kp_v_per_m=0.0, ki_v_per_m_s=0.0, kd_v_s_per_m=1.0, derivative_tau_s=0.01,
                                  derivative_on="error"))
    pid.reset(np.full(6, 0.2))
    pid.step(0.0, DT, sensors(0.2, 0, 0, 0), reference(0.2))
    out = pid.step(DT, DT, sensors(0.2, 0, 0, 0), reference(0.3))
    assert np.all(out.u > 0.5)


def _windup_run(anti_windup, n_sat=2000):
    """Saturate for n_sat steps with a big error, then remove the error; count steps until |u| < 1 V."""
    p = PIDParams(kp_v_per_m=100.0, ki_v_per_m_s=1000.0, u_max_v=10.0, anti_windup=anti_windup,
                  back_calculation_gain_1_s=100.0)
    pid = PIDController(p)
    pid.reset(np.zeros(6))
    for k in range(n_sat):
        out = pid.step(k * DT, DT, sensors(0.0, 0, 0, 0), reference(0.5))   # e = 0.5 m -> kp e = 50 V
        assert np.all(out.u == 10.0) and out.saturated.all()
    integral_at_release = pid.integral.copy()
    for k in range(2000):
        out = pid.step((n_sat + k) * DT, DT, sensors(0.5, 0, 0, 0), reference(0.5))   # e = 0
        if np.all(np.abs(out.u) < 1.0):
            return k, integral_at_release
    return None, integral_at_release


@pytest.mark.parametrize("mode", ["conditional", "back_calculation"])
def test_anti_windup_limits_integrator(mode):
    steps, integral = _windup_run(mode)
    # without anti-windup the integrator would hold 1000*0.5*4 s = 2000 V; conditional
    # integration keeps it at 0, back-calculation at its equilibrium
    # ki e = kb (kp e + I - u_max) -> I = 500/100 - 50 + 10 = -35 V
    expect = 0.0 if mode == "conditional" else -35.0
    np.testing.assert_allclose(integral, expect, atol=1e-6)
    if mode == "conditional":
        assert steps == 0


def _step_overshoot(anti_windup, kb=100.0):
    """Closed loop on a velocity-source axis x' = K_v u (K_v = 0.0176 m/s/V), 0.3 m step."""
    p = PIDParams(kp_v_per_m=400.0, ki_v_per_m_s=500.0, u_max_v=10.0, anti_windup=anti_windup,
                  back_calculation_gain_1_s=kb)
    pid = PIDController(p)
    x = np.zeros(6)
    pid.reset(x)
    peak = 0.0
    for k in range(5000):
        out = pid.step(k * DT, DT, sensors(x, 0, 0, 0), reference(0.3))
        x = x + DT * 0.0176 * out.u
        peak = max(peak, float(x[0]))
    return (peak - 0.3) / 0.3, x


@pytest.mark.parametrize("mode", ["conditional", "back_calculation"])
def test_anti_windup_step_response(mode):
    overshoot, x = _step_overshoot(mode)
    windup, _ = _step_overshoot("back_calculation", kb=0.0)    # kb = 0: no anti-windup at all
    assert overshoot < 0.1, overshoot
    assert windup > 3 * max(overshoot, 0.05), (windup, overshoot)
    np.testing.assert_allclose(x, 0.3, atol=1e-3)


def test_velocity_feedforward():
    p = PIDParams(kp_v_per_m=0.0, ki_v_per_m_s=0.0, velocity_ff_gain=0.8, nominal_velocity_gain_m_s_per_v=0.02)
    pid = PIDController(p)
    pid.reset(np.zeros(6))
    out = pid.step(0.0, DT, sensors(0.0, 0, 0, 0), reference(0.0, 0.05))
    np.testing.assert_allclose(out.u, 0.8 * 0.05 / 0.02)


def test_output_limit():
    pid = PIDController(PIDParams(kp_v_per_m=1e4, u_max_v=7.5))
    pid.reset(np.zeros(6))
    out = pid.step(0.0, DT, sensors(0.0, 0, 0, 0), reference(np.linspace(-1, 1, 6)))
    assert np.all(np.abs(out.u) <= 7.5) and out.saturated[[0, -1]].all()


def _ncfs_run(n):
    hc = HydraulicConstants()
    ctl = NCFSController(SlidingModeParams(), hc, EstimatorParams())
    ctl.reset(np.full(6, 0.25))
    rng = np.random.default_rng(1)
    outs, samples = [], []
    for k in range(n):
        t = k * DT
        s = sensors(0.25 + 0.002 * np.sin(3 * t) + 1e-3, 1.0e6 + 1e4 * np.sin(5 * t), 0.9e6, 2200.0)
        r = reference(0.25 + 0.002 * np.sin(3 * t), 0.006 * np.cos(3 * t), -0.018 * np.sin(3 * t),
                      -0.054 * np.cos(3 * t))
        outs.append(ctl.step(t, DT, s, r))
        samples.append((s, r))
    del rng
    return outs, samples


def test_bumpless_transfer_ncfs_to_pid_exact_on_same_sample():
    outs, samples = _ncfs_run(50)
    last = outs[-1]
    pid = bumpless_switch(PIDController(PIDParams(kd_v_s_per_m=2.0, velocity_ff_gain=0.5)), last, *samples[-1])
    out = pid.step(49 * DT, DT, *samples[-1])
    np.testing.assert_allclose(out.u, last.u, atol=1e-12)


def test_bumpless_transfer_no_jump_on_next_sample():
    outs, samples = _ncfs_run(51)
    pid = PIDController(PIDParams(kd_v_s_per_m=2.0))
    pid.initialize_from(outs[49].u, *samples[49])
    out = pid.step(50 * DT, DT, *samples[50])
    jump = np.max(np.abs(out.u - outs[49].u))
    # the NCFS itself changes by this much between the two samples; the PID must not do worse by much
    own = np.max(np.abs(outs[50].u - outs[49].u))
    assert jump <= own + 0.05, (jump, own)
    # a cold PID (no hand-over) jumps by far more
    cold = PIDController(PIDParams(kd_v_s_per_m=2.0))
    cold.reset(samples[49][0].stroke_m)
    assert np.max(np.abs(cold.step(50 * DT, DT, *samples[50]).u - outs[49].u)) > 10 * (jump + 1e-3)
