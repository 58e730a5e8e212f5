"""hexapod_control.reentry: the path from the legs back onto the reference, against finite
differences, the closed-form peaks of the septic smoothstep and the limits it promises."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod_control.interface import LegReference
from hexapod_control.reentry import GAP_PEAKS, RATE_PEAKS, SPEED_OVERSHOOT, ReentryLimits, ReentryPath
from hexapod_kinematics import smoothstep7

GAP = np.array([0.03, -0.01, 0.0, 0.02, -0.03, 0.005])   # legs minus reference at the resume (m)


def _moving_ref(t):
    """A reference moving on its own (sine, 0.05 m/s peak)."""
    w = 2.0 * math.pi * 0.25
    a = 0.05 / w
    return LegReference(np.full(6, 0.25 + a * math.sin(w * t)), np.full(6, a * w * math.cos(w * t)),
                        np.full(6, -a * w * w * math.sin(w * t)), np.full(6, -a * w ** 3 * math.cos(w * t)))


FIELDS = ('stroke_m', 'velocity_m_s', 'acceleration_m_s2', 'jerk_m_s3')


def _walk(limits, ref_at, t0=3.0, gap=GAP, n=4000):
    """The path from legs at ``ref_at(t0).stroke_m + gap`` sampled on n + 200 points of its
    duration: (T, offsets {field: (n + 200, 6)}, outputs, references)."""
    path = ReentryPath(limits)
    T = path.start(t0, ref_at(t0).stroke_m + gap, ref_at(t0))
    dt = T / n
    t = t0 + dt * np.arange(n + 200)
    refs = [ref_at(ti) for ti in t]
    out = [path.apply(ti, r) for ti, r in zip(t, refs)]
    off = {f: np.array([getattr(o, f) - getattr(r, f) for o, r in zip(out, refs)]) for f in FIELDS}
    return T, dt, off, out, refs, path


@pytest.mark.parametrize('limits', [ReentryLimits(), ReentryLimits(0.002, 0.5, 50.0), ReentryLimits(1.0, 0.01, 50.0),
                                    ReentryLimits(1.0, 10.0, 0.05)], ids=['default', 'velocity', 'acceleration', 'jerk'])
def test_the_path_starts_at_the_legs_at_rest_and_joins_the_moving_reference(limits):
    T, dt, off, out, refs, path = _walk(limits, _moving_ref)
    ref0 = refs[0]
    assert T == pytest.approx(max(limits.gap_duration_s(np.abs(GAP).max()),
                                  limits.rate_duration_s(np.abs(ref0.velocity_m_s).max())))
    np.testing.assert_allclose(out[0].stroke_m, ref0.stroke_m + GAP, rtol=0, atol=1e-15)   # at the legs
    for f in FIELDS[1:]:
        np.testing.assert_allclose(getattr(out[0], f), 0.0, atol=1e-15)      # at rest: no kick in any rate
    path_of = {f: np.array([getattr(o, f) for o in out]) for f in FIELDS}
    for lo, hi in zip(FIELDS, FIELDS[1:]):                            # each rate the derivative of the one before
        fd = np.gradient(path_of[lo][:4000], dt, axis=0)
        np.testing.assert_allclose(fd[2:-2], path_of[hi][2:3998], rtol=0, atol=2e-3 * np.abs(path_of[hi][:4000]).max())
    # the speed: at most the overshoot over the reference's largest speed, plus the gap part's limit
    v_ref = max(np.abs(r.velocity_m_s).max() for r in refs)
    assert np.abs(path_of['velocity_m_s']).max() <= SPEED_OVERSHOOT * v_ref + limits.max_leg_velocity_m_s + 1e-12
    assert all(out[k] is refs[k] for k in range(4001, 4200)) and not path.active   # joined at T


def test_the_path_stays_between_the_held_legs_and_the_reference_so_inside_the_stroke():
    """A trajectory restarted at t = 0 far from the legs, then moving toward the end of the
    stroke the legs are near: every leg stays between the held legs and the reference at
    each instant (an offset added to the reference would carry it past the end stop)."""
    stroke_m = 0.5
    held = np.array([0.02, 0.48, 0.03, 0.47, 0.25, 0.01])

    def toward_the_ends(t):
        """From mid-stroke at 0.1 m/s toward the end each leg is near, stopping 5 mm short."""
        end = np.where(held < 0.25, 0.005, 0.495)
        d = np.sign(end - 0.25)
        x = 0.25 + d * np.minimum(0.1 * t, np.abs(end - 0.25))
        v = np.where(np.abs(x - 0.25) < np.abs(end - 0.25), 0.1 * d, 0.0)
        return LegReference(x, v, np.zeros(6), np.zeros(6))

    limits = ReentryLimits()
    path = ReentryPath(limits)
    T = path.start(0.0, held, toward_the_ends(0.0))
    assert T > 2.5                                   # the reference reaches its ends well inside the path
    for t in np.linspace(0.0, T, 3001):
        r = toward_the_ends(t)
        x = path.apply(t, r).stroke_m
        assert np.all(x >= np.minimum(held, r.stroke_m) - 1e-15) and np.all(x <= np.maximum(held, r.stroke_m) + 1e-15), t
        assert np.all((x >= 0.0) & (x <= stroke_m))


def test_the_peaks_are_those_of_the_septic_smoothstep():
    """GAP_PEAKS, RATE_PEAKS and SPEED_OVERSHOOT against smoothstep7 sampled on 2e5 points."""
    s = np.linspace(0.0, 1.0, 200_001)
    w = np.array([smoothstep7(si, 1.0) for si in s])           # (n, 4): w and its three derivatives
    gap = np.abs(w[:, 1:]).max(axis=0)
    rate = np.abs(2 * w[:, 1] + s * w[:, 2]).max(), np.abs(3 * w[:, 2] + s * w[:, 3]).max()
    np.testing.assert_allclose(gap, GAP_PEAKS, rtol=1e-8)
    np.testing.assert_allclose(rate, RATE_PEAKS, rtol=1e-8)
    assert (w[:, 0] + s * w[:, 1]).max() == pytest.approx(SPEED_OVERSHOOT, rel=1e-8)


@pytest.mark.parametrize('limits, field, limit', [
    (ReentryLimits(0.002, 0.5, 50.0), 'velocity_m_s', 0.002),
    (ReentryLimits(1.0, 0.01, 50.0), 'acceleration_m_s2', 0.01),
    (ReentryLimits(1.0, 10.0, 0.05), 'jerk_m_s3', 0.05),
])
def test_closing_a_gap_to_a_reference_at_rest_reaches_the_binding_limit_and_no_other(limits, field, limit):
    """The shortest duration: the binding limit is reached (within the sampling), none exceeded."""
    at_rest = lambda t: LegReference.hold(np.full(6, 0.25))   # noqa: E731
    T, dt, off, *_ = _walk(limits, at_rest)
    lim = dict(velocity_m_s=limits.max_leg_velocity_m_s, acceleration_m_s2=limits.max_leg_acceleration_m_s2,
               jerk_m_s3=limits.max_leg_jerk_m_s3)
    for f, li in lim.items():
        assert np.abs(off[f]).max() <= li * (1 + 1e-9), f
    assert np.abs(off[field]).max() >= 0.99 * limit


def test_matching_a_fast_reference_from_rest_stays_within_the_acceleration_limit():
    """A 1 mm gap but a reference moving at 0.1 m/s: its velocity sets the duration; the
    path minus the reference reaches the acceleration limit and stays within twice it
    (the gap part and the velocity part each within it)."""
    limits = ReentryLimits(0.02, 0.5, 1e6)
    fast = lambda t: LegReference(np.full(6, 0.25 + 0.1 * t), np.full(6, 0.1), np.zeros(6), np.zeros(6))   # noqa
    T, dt, off, out, *_ = _walk(limits, fast, gap=np.full(6, 1e-3))
    assert T == pytest.approx(limits.rate_duration_s(0.1)) and T > limits.gap_duration_s(1e-3)
    peak = np.abs(off['acceleration_m_s2']).max()
    assert 0.99 * 0.5 <= peak <= 2 * 0.5 * (1 + 1e-9)
    assert out[0].velocity_m_s[0] == pytest.approx(0.0, abs=1e-15)


def test_a_gap_below_min_gap_needs_no_path():
    path = ReentryPath(ReentryLimits(min_gap_m=5e-4))
    ref = _moving_ref(1.0)
    assert path.start(1.0, ref.stroke_m + 4e-4, ref) == 0.0 and not path.active
    assert path.apply(1.0, ref) is ref
    assert ReentryPath(ReentryLimits(min_gap_m=math.inf)).start(1.0, ref.stroke_m + 1.0, ref) == 0.0


@pytest.mark.parametrize('field, value', [('max_leg_velocity_m_s', 0.0), ('max_leg_acceleration_m_s2', -1.0),
                                          ('max_leg_jerk_m_s3', math.nan), ('min_gap_m', -1e-3)])
def test_limits_that_are_not_positive_are_refused(field, value):
    with pytest.raises(ValueError, match=f'reentry.{field}'):
        ReentryLimits(**{field: value})


def test_limits_from_node_parameters_by_name():
    from hexapod_control.reentry import ReentryLimits

    p = {'reentry.max_leg_velocity_m_s': 0.03, 'reentry.max_leg_acceleration_m_s2': 0.7,
         'reentry.max_leg_jerk_m_s3': 60.0, 'reentry.min_gap_m': 1e-3, 'mode': 'ncfs'}
    assert ReentryLimits.from_parameters(p) == ReentryLimits(0.03, 0.7, 60.0, 1e-3)
