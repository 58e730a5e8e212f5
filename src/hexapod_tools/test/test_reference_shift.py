"""LegReference.shifted: a reference moved in time by its own derivatives."""
import math

import numpy as np
import pytest

import hexapod_kinematics as hk
from hexapod_control import LegReference
from hexapod_tools.simulate import load_scenario
from hexapod_kinematics.reference import LegReferenceGenerator


def _ref(traj, gen, t):
    r = gen.update(*traj.evaluate(t))
    return LegReference(r.stroke_m, r.velocity_m_s, r.acceleration_m_s2, r.jerk_m_s3)


@pytest.mark.parametrize("dt", [-0.03, -0.006, -0.001, 0.0007, 0.004, 0.03])
def test_shifted_matches_the_reference_later(dt):
    """Against paper_sim's leg references evaluated at t + dt (the realtime controller
    shifts by at most realtime.max_reference_shift_s = 30 ms)."""
    traj = load_scenario("paper_sim").trajectory.build()
    gen = LegReferenceGenerator(hk.Geometry(), stroke_margin_m=0.0)
    for t in (3.1, 5.3, 11.0):
        exact = _ref(traj, gen, t + dt)
        moved = _ref(traj, gen, t).shifted(dt)
        # the jerk is held: the remainder is the snap's, S dt^4/24, S dt^3/6, S dt^2/2 with
        # |S| < 0.05 m/s^4 on these legs (measured ~2e-3)
        S, h = 0.05, abs(dt)
        np.testing.assert_allclose(moved.stroke_m, exact.stroke_m, rtol=0, atol=max(1e-10, S * h ** 4 / 24))
        np.testing.assert_allclose(moved.velocity_m_s, exact.velocity_m_s, rtol=0, atol=max(1e-8, S * h ** 3 / 6))
        np.testing.assert_allclose(moved.acceleration_m_s2, exact.acceleration_m_s2, rtol=0,
                                   atol=max(1e-5, S * h ** 2 / 2))
        # a zero-order hold of the same reference would be off by |v dt|
        held = _ref(traj, gen, t)
        assert np.abs(held.stroke_m - exact.stroke_m).max() > 100 * np.abs(moved.stroke_m - exact.stroke_m).max()


def test_shift_by_zero_is_identity_and_nan_refused():
    r = LegReference(np.full(6, 0.25), np.full(6, 0.01), np.full(6, -0.2), np.full(6, 3.0))
    z = r.shifted(0.0)
    for f in ("stroke_m", "velocity_m_s", "acceleration_m_s2", "jerk_m_s3"):
        np.testing.assert_array_equal(getattr(z, f), getattr(r, f))
    with pytest.raises(ValueError, match="finite"):
        r.shifted(math.nan)
