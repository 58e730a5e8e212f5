"""KinematicsLoop: the kinematics node's decisions and counts, without ROS."""
import numpy as np
import pytest

from hexapod_kinematics import Geometry, leg_derivatives
from hexapod_kinematics.kinematics_loop import COUNTERS, THROTTLE_S, KinematicsLoop
from hexapod_kinematics.reference import REFUSED_QUIET_S, LegReferenceGenerator, PoseEstimator

SOURCE = '/trajectory_node'
Z6 = [0.0] * 6


@pytest.fixture(scope='module')
def geom():
    return Geometry()


def _loop(geom, lockstep=False, writer=SOURCE):
    return KinematicsLoop(LegReferenceGenerator(geom), PoseEstimator(geom), writer, lockstep)


def _pose(geom, dz=0.0):
    X = np.array(geom.neutral_pose, dtype=float)
    X[2] += dz
    return X


def test_an_accepted_setpoint_is_answered_with_its_leg_reference(geom):
    loop = _loop(geom)
    X, Xd = _pose(geom, 0.01), np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    res, notes = loop.on_setpoint(SOURCE, 0, X, Xd, Z6, Z6, 1.0)
    q, qd, _, _ = leg_derivatives(geom, X, Xd, np.zeros(6), np.zeros(6))
    assert notes == () and res.accepted
    np.testing.assert_allclose(res.length_m, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.velocity_m_s, qd, rtol=0, atol=1e-12)
    assert loop.counts == {**dict.fromkeys(COUNTERS, 0), 'setpoints': 1}


def test_another_writers_setpoint_is_dropped_counted_and_noted_once_a_second(geom):
    loop = _loop(geom)
    answers = [loop.on_setpoint('/careless_user', k, _pose(geom), Z6, Z6, Z6, 1.0 + 1e-3 * k) for k in range(5)]
    assert all(a.result is None for a in answers)
    assert loop.counts['refused_writer'] == 5 and loop.counts['setpoints'] == 0
    notes = [n for a in answers for n in a.notes]
    assert [(n.kind, n.level) for n in notes] == [('writer', 'error')]
    assert "'/careless_user', not '/trajectory_node'" in notes[0].message and '(1 so far)' in notes[0].message
    later = loop.on_setpoint('', 9, _pose(geom), Z6, Z6, Z6, 1.0 + THROTTLE_S)
    assert later.result is None
    assert 'an unnamed writer' in later.notes[0].message and '(6 so far)' in later.notes[0].message
    # the bound source's own sequence is untouched by the foreign ones
    assert loop.on_setpoint(SOURCE, 0, _pose(geom), Z6, Z6, Z6, 2.5).result.accepted


def test_realtime_answers_a_refused_setpoint_only_once_valid_ones_stopped(geom):
    loop = _loop(geom)
    held = loop.on_setpoint(SOURCE, 0, _pose(geom, 0.02), Z6, Z6, Z6, 1.0).result
    fast = [1e6, 0.0, 0.0, 0.0, 0.0, 0.0]
    res, notes = loop.on_setpoint(SOURCE, 1, _pose(geom), fast, Z6, Z6, 1.0 + 0.5 * REFUSED_QUIET_S)
    assert res is None and 'not answered (valid setpoints keep coming)' in notes[0].message
    res, notes = loop.on_setpoint(SOURCE, 2, [np.nan] * 6, Z6, Z6, Z6, 1.0 + REFUSED_QUIET_S)
    assert not res.accepted and notes == ()          # a second refusal in the same second: counted only
    np.testing.assert_array_equal(res.stroke_m, held.stroke_m)
    assert np.all(res.velocity_m_s == 0.0)
    c = loop.counts
    assert (c['setpoints'], c['setpoints_refused'], c['refused_too_fast'], c['refused_nonfinite']) == (3, 2, 1, 1)
    unreachable = _pose(geom, 1.0)
    res, notes = loop.on_setpoint(SOURCE, 3, unreachable, Z6, Z6, Z6, 1.0 + 0.5 * REFUSED_QUIET_S + THROTTLE_S)
    assert not res.accepted and 'holding last valid reference' in notes[0].message
    assert loop.counts['refused_unreachable'] == 1


def test_lockstep_answers_every_refused_setpoint(geom):
    loop = _loop(geom, lockstep=True)
    loop.on_setpoint(SOURCE, 0, _pose(geom), Z6, Z6, Z6, 1.0)
    res, _ = loop.on_setpoint(SOURCE, 1, [np.inf] * 6, Z6, Z6, Z6, 1.0)
    assert res is not None and not res.accepted


def test_sequence_gaps_of_the_source_are_counted(geom):
    loop = _loop(geom)
    for k in (0, 1, 4, 5):
        loop.on_setpoint(SOURCE, k, _pose(geom), Z6, Z6, Z6, 1.0)
    assert loop.counts['setpoint_sequence_gaps'] == 2


def test_a_leg_state_gives_its_pose_and_a_failed_solve_is_counted_not_published(geom):
    loop = _loop(geom)
    X = _pose(geom, 0.015)
    q, _, _, _ = leg_derivatives(geom, X, np.zeros(6), np.zeros(6), np.zeros(6))
    res, notes = loop.on_leg_state(7, q - geom.q0_m, 1.0)
    assert notes == () and res.success
    np.testing.assert_allclose(res.pose, X, rtol=0, atol=1e-9)
    res, notes = loop.on_leg_state(8, [np.nan] * 6, 1.0)
    assert res is None and notes[0].kind == 'fk' and 'leg state 8' in notes[0].message
    assert (loop.counts['fk_solves'], loop.counts['fk_failures']) == (2, 1)
