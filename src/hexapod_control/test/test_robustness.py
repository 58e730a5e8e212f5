"""Adversarial inputs: huge finite values saturate, non-finite values are refused (safe output)."""
import math
import pathlib
import sys

import numpy as np
import pytest
from hypothesis import given, strategies as st

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import PROPERTY, reference, sensors  # noqa: E402

from hexapod_control import (AdaptationParams, EstimatorParams, HydraulicConstants, LegReference,  # noqa: E402
                             LegSensors, NCFSController, PIDController, PIDParams, SlidingModeParams, check_inputs)

HUGE = st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False)
VEC = st.lists(HUGE, min_size=6, max_size=6)


def _controllers():
    ncfs = NCFSController(SlidingModeParams(adaptation=AdaptationParams(start_time_s=0.0)), HydraulicConstants(),
                          EstimatorParams())
    pid = PIDController(PIDParams(kd_v_s_per_m=5.0, velocity_ff_gain=1.0))
    for c in (ncfs, pid):
        c.reset(np.full(6, 0.25))
    return ncfs, pid


@PROPERTY
@given(st.lists(st.tuples(VEC, VEC, VEC, VEC, HUGE, VEC, VEC, VEC, VEC, st.floats(1e-9, 1e3)),
                min_size=1, max_size=4))
def test_every_output_finite_and_saturated_for_huge_inputs(samples):
    for ctl in _controllers():
        for k, (x, p1, p2, f, ps, r0, r1, r2, r3, dt) in enumerate(samples):
            out = ctl.step(float(k), dt, LegSensors(x, p1, p2, f, ps), LegReference(r0, r1, r2, r3))
            assert not out.safe_state
            for name in ("u", "e", "s", "theta_hat", "load_force_used_n"):
                assert np.all(np.isfinite(getattr(out, name))), name
            assert np.all(np.abs(out.u) <= 10.0)
        # and a normal sample afterwards still yields a finite, bounded output
        out = ctl.step(10.0, 0.002, sensors(0.25, 1e6, 0.9e6, 2000.0), reference(0.25))
        assert np.all(np.isfinite(out.u)) and np.all(np.abs(out.u) <= 10.0)
        if isinstance(ctl, NCFSController):
            ad = ctl.params.adaptation
            assert np.all(ctl.theta_hat >= ad.theta_min) and np.all(ctl.theta_hat <= ad.theta_max)


def test_huge_demand_saturates_with_the_right_sign():
    # The sliding-mode law sees the position error only through s and the bounded switching
    # term k sat(s/phi); a huge demand enters u_hat through the reference jerk/velocity.
    ncfs, pid = _controllers()
    s = sensors(0.25, 1e6, 0.9e6, 2000.0)
    for ctl, up, down in ((ncfs, reference(0.25, 0.0, 0.0, 1e200), reference(0.25, -1e200)),
                          (pid, reference(1e200), reference(-1e200))):
        out = ctl.step(0.0, 0.002, s, up)
        np.testing.assert_array_equal(out.u, 10.0)
        assert out.saturated.all()
        out = ctl.step(0.002, 0.002, s, down)
        np.testing.assert_array_equal(out.u, -10.0)


BAD_FIELDS = ["stroke_m", "cap_pressure_pa", "rod_pressure_pa", "load_force_n", "supply_pressure_pa",
              "stroke_velocity_m_s", "ref", "dt", "t"]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", BAD_FIELDS)
def test_non_finite_input_refused_with_safe_output(where, bad):
    for ctl in _controllers():
        good_s = dict(x=0.25, P1=1e6, P2=0.9e6, F=2000.0, Ps=2e6)
        ctl.step(0.0, 0.002, sensors(**good_s), reference(0.25))
        state = (ctl.theta_hat.copy() if hasattr(ctl, "theta_hat") else ctl.integral.copy())
        kw, t, dt, ref = {}, 0.002, 0.002, reference(0.25)
        vec = np.full(6, 0.25)
        vec[2] = bad
        if where == "stroke_m":
            good_s["x"] = vec
        elif where == "cap_pressure_pa":
            good_s["P1"] = np.where(np.isfinite(vec), 1e6, bad)
        elif where == "rod_pressure_pa":
            good_s["P2"] = np.where(np.isfinite(vec), 1e6, bad)
        elif where == "load_force_n":
            good_s["F"] = np.where(np.isfinite(vec), 1e3, bad)
        elif where == "supply_pressure_pa":
            good_s["Ps"] = bad
        elif where == "stroke_velocity_m_s":
            kw["stroke_velocity_m_s"] = np.where(np.isfinite(vec), 0.0, bad)
        elif where == "ref":
            ref = reference(0.25, np.where(np.isfinite(vec), 0.0, bad))
        elif where == "dt":
            dt = bad
        else:
            t = bad
        bad_s = sensors(**good_s, **kw)
        out = ctl.step(t, dt, bad_s, ref)
        assert out.safe_state and out.input_rejected and out.message == check_inputs(t, dt, bad_s, ref)
        np.testing.assert_array_equal(out.u, 0.0)
        after = (ctl.theta_hat if hasattr(ctl, "theta_hat") else ctl.integral)
        np.testing.assert_array_equal(after, state)         # state untouched by the bad sample


@pytest.mark.parametrize("dt", [0.0, -0.002])
def test_non_positive_dt_refused(dt):
    for ctl in _controllers():
        out = ctl.step(0.0, dt, sensors(0.25, 1e6, 0.9e6, 2000.0), reference(0.25))
        assert out.safe_state and np.all(out.u == 0.0)


def test_wrong_shape_refused_at_construction():
    with pytest.raises(ValueError, match="stroke_m"):
        LegSensors(np.zeros(5), np.zeros(6), np.zeros(6), np.zeros(6), 2e6)
    with pytest.raises(ValueError, match="jerk_m_s3"):
        LegReference(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(7))


def test_kernel_clips_are_the_validation_clips():
    from hexapod_control import _validation, kernels
    assert (kernels.INPUT_CLIP, kernels.STATE_CLIP) == (_validation.INPUT_CLIP, _validation.STATE_CLIP)


def test_sample_block_is_the_fields():
    """LegSensors/LegReference hand the kernels one read-only block each: the fields are its
    rows (absent overrides zero and None), the supply pressure and override bits its last row."""
    from hexapod_control import kernels as K
    s = sensors(0.25, 1e6, 0.9e6, 2000.0, 1.9e6, stroke_acceleration_m_s2=np.arange(6.0))
    blk = s._kernel
    assert blk.shape == (K.IN_ROWS, 6) and blk.dtype == np.float64 and not blk.flags.writeable
    for row, a in ((K.IN_X, s.stroke_m), (K.IN_P1, s.cap_pressure_pa), (K.IN_P2, s.rod_pressure_pa),
                   (K.IN_F, s.load_force_n), (K.IN_A, s.stroke_acceleration_m_s2)):
        assert np.shares_memory(a, blk) and not a.flags.writeable
        np.testing.assert_array_equal(blk[row], a)
    assert s.stroke_velocity_m_s is None and s.load_force_rate_n_s is None
    np.testing.assert_array_equal(blk[[K.IN_V, K.IN_FR]], 0.0)
    assert blk[K.IN_MISC, 0] == 1.9e6 and int(blk[K.IN_MISC, 1]) == K.HAS_ACCELERATION
    r = reference(0.25, 0.1, 0.2, 0.3)
    sh = r.shifted(0.001)
    for ref in (r, sh):
        assert ref._kernel.shape == (4, 6) and not ref._kernel.flags.writeable
        np.testing.assert_array_equal(ref._kernel, [ref.stroke_m, ref.velocity_m_s, ref.acceleration_m_s2,
                                                    ref.jerk_m_s3])
    np.testing.assert_allclose(sh.stroke_m, 0.25 + 0.1e-3 + 0.1e-6 + 0.05e-9, rtol=1e-15)
    assert LegSensors(0.25, 1e6, 0.9e6, 0.0, 2e6).stroke_m.shape == (6,)     # a scalar per field broadcast


@pytest.mark.parametrize("where", ["stroke_acceleration_m_s2", "load_force_rate_n_s", "jerk", "acceleration"])
def test_other_non_finite_fields_refused_state_untouched(where):
    """The fields the kernels check beside BAD_FIELDS; the whole state (scratch rows included)
    is left as it was by a refused sample."""
    for ctl in _controllers():
        ctl.step(0.0, 0.002, sensors(0.25, 1e6, 0.9e6, 2000.0), reference(0.25))
        state = ctl._state.copy()
        bad = np.array([0.0, 0.0, math.nan, 0.0, 0.0, 0.0])
        kw = {where: bad} if where.endswith(("m_s2", "n_s")) else {}
        ref = (reference(0.25, 0.0, 0.0, bad) if where == "jerk"
               else reference(0.25, 0.0, bad) if where == "acceleration" else reference(0.25))
        s = sensors(0.25, 1e6, 0.9e6, 2000.0, **kw)
        out = ctl.step(0.002, 0.002, s, ref)
        assert out.safe_state and out.input_rejected and out.message == check_inputs(0.002, 0.002, s, ref)
        np.testing.assert_array_equal(ctl._state, state)
