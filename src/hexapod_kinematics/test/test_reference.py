"""LegReferenceGenerator: exact leg references, the refusals and their reasons,
hold-last-valid, and the stream form (update_many) against step-by-step updates."""

import numpy as np
import pytest

from hexapod_kinematics import Geometry, leg_derivatives, make_trajectory
from hexapod_kinematics.reference import LegReferenceGenerator

G = Geometry()
FIELDS = ("length_m", "stroke_m", "velocity_m_s", "acceleration_m_s2", "jerk_m_s3")
X = G.neutral_pose + np.array([0.02, -0.01, 0.03, 0.02, -0.03, 0.01])
Xd = np.array([0.05, -0.1, 0.025, 0.15, -0.05, 0.1])     # leg rates within LegRateLimits()
Xdd = np.array([0.5, 0.2, -0.3, 1.0, -0.7, 0.4])
Xddd = np.array([2.0, -1.0, 0.5, -3.0, 1.5, 2.5])


def test_accepted_setpoint_is_the_leg_derivatives():
    r = LegReferenceGenerator(G).update(X, Xd, Xdd, Xddd)
    assert r.accepted and r.reason == ""
    q, qd, qdd, qddd = leg_derivatives(G, X, Xd, Xdd, Xddd)
    for name, v in zip(FIELDS, (q, q - G.q0_m, qd, qdd, qddd)):
        np.testing.assert_array_equal(getattr(r, name), v, err_msg=name)
    # lists, tuples, read-only and strided arrays give the same result
    ro = Xdd.copy()
    ro.setflags(write=False)
    r2 = LegReferenceGenerator(G).update(X.tolist(), tuple(Xd), ro, np.repeat(Xddd, 2)[::2])
    np.testing.assert_array_equal(r2.jerk_m_s3, r.jerk_m_s3)


def test_before_any_valid_setpoint_the_neutral_pose_is_held():
    r = LegReferenceGenerator(G).update(np.full(6, np.nan), Xd, Xdd, Xddd)
    assert not r.accepted and r.reason.startswith("pose is not finite: [nan")
    np.testing.assert_allclose(r.length_m, G.neutral_leg_length_m)
    assert not (r.velocity_m_s.any() or r.acceleration_m_s2.any() or r.jerk_m_s3.any())


@pytest.mark.parametrize("which,name", [(0, "pose"), (1, "velocity"), (2, "acceleration"), (3, "jerk")])
def test_non_finite_and_misshapen_setpoints_are_refused_by_name(which, name):
    gen = LegReferenceGenerator(G)
    good = gen.update(X, Xd, Xdd, Xddd)
    args = [X, Xd, Xdd, Xddd]
    bad = args[which].copy()
    bad[2] = np.inf
    r = gen.update(*[bad if i == which else a for i, a in enumerate(args)])
    assert not r.accepted
    assert r.reason == f"{name} is not finite: {bad.tolist()}"
    # the last valid reference is held, at rest
    np.testing.assert_array_equal(r.stroke_m, good.stroke_m)
    assert not r.velocity_m_s.any()
    r = gen.update(*[args[i][:4] if i == which else a for i, a in enumerate(args)])
    assert r.reason == f"{name} has shape (4,), expected (6,)"
    # the first problem in the order pose, velocity, ... is the one reported
    r = gen.update(np.full(6, np.nan), [1.0, 2.0], Xdd, Xddd)
    assert r.reason.startswith("pose is not finite")


def test_unreachable_setpoint_names_the_legs_and_the_window():
    gen = LegReferenceGenerator(G, stroke_margin_m=0.01)
    good = gen.update(X, Xd, Xdd, Xddd)
    far = G.neutral_pose + np.array([0.0, 0.0, 0.5 * G.stroke_m + 0.05, 0.0, 0.0, 0.0])
    r = gen.update(far, Xd, Xdd, Xddd)
    assert not r.accepted
    x = leg_derivatives(G, far, Xd, Xdd, Xddd)[0] - G.q0_m
    hi = G.stroke_m - 0.01
    assert r.reason == (f"unreachable: leg(s) {list(range(6))} stroke {np.round(x, 4).tolist()} m "
                        f"outside [0.010, {hi:.3f}] m")
    np.testing.assert_array_equal(r.stroke_m, good.stroke_m)
    # the margin is applied at once
    gen.set_margin(0.0)
    assert gen.update(X, Xd, Xdd, Xddd).accepted


@pytest.mark.parametrize("row, field, name, unit", [(1, "velocity_m_s", "velocity", "m/s"),
                                                     (2, "acceleration_m_s2", "acceleration", "m/s^2"),
                                                     (3, "jerk_m_s3", "jerk", "m/s^3")])
def test_a_setpoint_asking_a_leg_to_move_too_fast_is_refused_and_the_last_held(row, field, name, unit):
    """A reachable pose with an absurd rate (a setpoint typed by hand: velocity 1e6) is
    refused, naming the legs and the limit, the held reference has zero rates; a rate
    just inside the limit passes."""
    from hexapod_kinematics.reference import LegRateLimits, refusal_kind

    limits = LegRateLimits()
    gen = LegReferenceGenerator(G, limits=limits)
    good = gen.update(X, Xd, Xdd, Xddd)
    assert good.accepted
    rates = [np.asarray(Xd, float).copy(), np.asarray(Xdd, float).copy(), np.asarray(Xddd, float).copy()]
    rates[row - 1] = np.array([1e6, 0, 0, 0, 0, 0])
    r = gen.update(X, *rates)
    assert not r.accepted and refusal_kind(r.reason) == "too_fast"
    assert r.reason.startswith("too fast: leg(s) ") and f"{name}" in r.reason
    assert f"beyond +-{getattr(limits, field):g} {unit}" in r.reason
    np.testing.assert_array_equal(r.stroke_m, good.stroke_m)
    assert not np.any(r.velocity_m_s) and not np.any(r.acceleration_m_s2) and not np.any(r.jerk_m_s3)
    # the limit is the leg's rate: scale a pure heave rate to 0.99 and 1.01 of it
    heave = np.array([0, 0, 1.0, 0, 0, 0])
    rates = [np.zeros(6), np.zeros(6), np.zeros(6)]
    rates[row - 1] = heave
    leg_rate = np.abs(leg_derivatives(G, X, *rates)[row]).max()
    for factor, ok in ((0.99, True), (1.01, False)):
        rates[row - 1] = heave * factor * getattr(limits, field) / leg_rate
        assert gen.update(X, *rates).accepted is ok, (factor, name)


def test_rate_limits_are_validated_and_paper_trajectories_pass():
    from hexapod_kinematics.reference import LegRateLimits

    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="velocity_m_s"):
            LegRateLimits(velocity_m_s=bad)
    gen = LegReferenceGenerator(G, stroke_margin_m=0.0)
    for spec in ({"type": "paper_sim"}, {"type": "circle", "ramp_s": 1.0}):
        Xs = make_trajectory(spec).evaluate_many(np.arange(0, 16.0, 0.002))
        _, accepted = gen.update_many(Xs)
        assert accepted.all(), spec


def test_update_many_is_update_step_by_step():
    # a reference that leaves the stroke for a while, with non-finite setpoints inside:
    # refusals, holds and resumption as n calls of update() give them, bit for bit
    tr = make_trajectory({"type": "paper_sim", "amplitude_m": 0.45, "ramp_s": 1.0})
    Xs = tr.evaluate_many(np.arange(4000) * 0.002)
    Xs[10, 1, 4] = np.nan
    Xs[2500, 3, 0] = -np.inf
    for margin in (0.0, 0.02):
        one, many = LegReferenceGenerator(G, margin), LegReferenceGenerator(G, margin)
        refs, accepted = many.update_many(Xs[:1700])
        refs2, accepted2 = many.update_many(Xs[1700:])      # the held reference carries over
        refs, accepted = np.concatenate([refs, refs2]), np.concatenate([accepted, accepted2])
        assert 0 < (~accepted).sum() < 4000
        for k in range(4000):
            r = one.update(*Xs[k])
            assert accepted[k] == r.accepted, k
            np.testing.assert_array_equal(refs[k], np.stack([getattr(r, f) for f in FIELDS]), err_msg=f"step {k}")
        for f in ("length_m", "stroke_m"):
            np.testing.assert_array_equal(getattr(many._held, f), getattr(one._held, f))
    with pytest.raises(ValueError, match=r"\(n, 4, 6\)"):
        many.update_many(np.zeros((3, 6)))


def test_a_refused_setpoint_is_answered_in_lockstep_and_in_realtime_only_after_the_quiet_time():
    from hexapod_kinematics.reference import REFUSED_QUIET_S, RefusedAnswer

    lockstep, realtime = RefusedAnswer(True), RefusedAnswer(False)
    assert lockstep.answer(0.0) and realtime.answer(0.0)            # nothing accepted yet: held
    for r in (lockstep, realtime):
        r.accepted(1.0)
    assert lockstep.answer(1.002)
    assert not realtime.answer(1.002)                                # valid setpoints keep coming
    assert not realtime.answer(1.0 + 0.99 * REFUSED_QUIET_S)
    assert realtime.answer(1.0 + REFUSED_QUIET_S)                    # the source went bad: hold
    realtime.accepted(2.0)
    assert not realtime.answer(2.001)
