"""setpoint_source (ROS-free): the trajectory node's start, sequencing and end of run."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest

from hexapod_kinematics.setpoint_source import (SetpointSchedule, StartCondition, StartWait,
                                                load_trajectory_spec)
from hexapod_kinematics.scenario import ScenarioError

DT = 0.002


def test_no_rclpy_imported():
    code = 'import sys, hexapod_kinematics.setpoint_source; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_lockstep_publishes_preview_ahead_of_each_clock_tick():
    """Clock ticks k = 0..39, preview 5: setpoints 0..5 at the first, one more per tick."""
    s = SetpointSchedule(DT, preview_steps=5)
    got = [list(s.lockstep_due(k * DT)) for k in range(40)]
    assert got[0] == list(range(6))
    assert got[1:] == [[k + 5] for k in range(1, 40)]
    assert s.next_k == 45 and not s.done
    assert s.time_of(45) == 45 * DT


def test_lockstep_repeated_late_and_jumping_clock():
    s = SetpointSchedule(DT, preview_steps=2)
    assert list(s.lockstep_due(3 * DT)) == [0, 1, 2, 3, 4, 5]
    assert list(s.lockstep_due(3 * DT)) == []              # the same tick again
    assert list(s.lockstep_due(2 * DT)) == []              # an older one
    assert list(s.lockstep_due(6 * DT + 0.4 * DT)) == [6, 7, 8]   # rounded to step 6


def test_lockstep_timed_run_ends_at_its_last_setpoint():
    s = SetpointSchedule(DT, duration_s=0.02, preview_steps=10)   # k = 0..10
    assert s.last_k == 10
    assert list(s.lockstep_due(0.0)) == list(range(11))
    assert s.done and list(s.lockstep_due(1.0)) == []


def test_lockstep_failed_publish_stays_due():
    s = SetpointSchedule(DT, preview_steps=3)
    published = []
    with pytest.raises(RuntimeError):
        for k in s.lockstep_due(0.0):
            if k == 2:
                raise RuntimeError('publish failed')
            published.append(k)
    assert published == [0, 1] and s.next_k == 2
    assert list(s.lockstep_due(0.0)) == [2, 3]


@pytest.mark.parametrize('duration_s, last_k', [
    (0.0, math.inf), (0.5, 250), (0.001, 0), (0.0021, 1), (3 * 0.1, 150)])
def test_last_setpoint_of_a_timed_run(duration_s, last_k):
    """floor(duration / period), an exact multiple (0.3 / 0.002, inexact in binary) included."""
    assert SetpointSchedule(DT, duration_s).last_k == last_k


def test_realtime_waits_for_ready_then_runs_on_the_steady_clock():
    s = SetpointSchedule(DT, duration_s=0.006)          # k = 0..3
    asked = []

    def ready():
        asked.append(1)
        return len(asked) >= 3

    assert s.realtime_tick(10.000, ready) is None
    assert s.realtime_tick(10.002, ready) is None
    assert s.realtime_tick(10.004, ready) == (0, 0.0)
    assert s.t0_s == 10.004
    k, t = s.realtime_tick(10.0065, ready)               # a late tick: t is time since start
    assert k == 1 and t == pytest.approx(0.0025, abs=1e-12)
    assert [s.realtime_tick(10.008 + i * DT, ready)[0] for i in range(2)] == [2, 3]
    assert s.done and s.realtime_tick(10.02, ready) is None
    assert len(asked) == 3                                 # not asked once started


def test_start_condition():
    cond = StartCondition.from_parameters(1, '/hexapod/valve_command', True)
    assert cond == StartCondition(1, '/hexapod/valve_command', True)
    assert not cond.met(0, True, 1)                        # no subscriber yet
    assert not cond.met(1, False, 1)                       # the plant's clock not running
    assert not cond.met(1, True, 0)                        # no controller
    assert cond.met(2, True, 1)
    free = StartCondition.from_parameters(0, 'none', False)
    assert free.publisher_topic is None and free.met(0, False, 0)


def test_the_leg_state_is_listened_for_only_once_the_rest_held_and_the_start_says_when_each_did():
    """The plant's gate counts the LegState reader: opened last, the clock waits for the
    readers and the controller the reference's t = 0 needs."""
    wait = StartWait(StartCondition(2, '/hexapod/valve_command', True), now_s=100.0)
    assert not wait.listening
    assert not wait.update(100.002, 1, False, 1)           # one of the two readers
    assert not wait.listening
    assert wait.missing() == ['2 setpoint reader(s)', "the plant's first LegState"]
    assert not wait.update(101.900, 2, False, 1)           # the recorder's reader, late
    assert wait.listening
    assert wait.update(101.910, 2, True, 1)
    assert wait.missing() == []
    assert wait.summary(101.910) == (
        "t = 0 1.910 s after the first tick: a writer of /hexapod/valve_command at 0.002 s, "
        "2 setpoint reader(s) at 1.900 s, the plant's first LegState at 1.910 s")
    assert not StartWait(StartCondition(1, None, True), 0.0).update(0.0, 0, True, 0)
    free = StartWait(StartCondition(0, None, False), 5.0)
    assert free.listening and free.update(5.0, 0, False, 0)
    assert free.summary(5.0) == 't = 0 0.000 s after the first tick: 0 setpoint reader(s) at 0.000 s'


def test_trajectory_spec_precedence(tmp_path):
    assert load_trajectory_spec('', '', 'circle', 1.5) == ({'type': 'circle', 'ramp_s': 1.5}, None)
    spec, scn = load_trajectory_spec('', '{type: sines, ramp_s: 2.0}', 'circle', 1.5)
    assert spec == {'type': 'sines', 'ramp_s': 2.0} and scn is None
    spec, scn = load_trajectory_spec('paper_sim', '{type: sines}', 'circle', 1.5)
    assert scn is not None and spec == scn.trajectory.as_dict()
    with pytest.raises(ValueError, match='must be a YAML mapping'):
        load_trajectory_spec('', '[1, 2]', 'circle', 0.0)
    with pytest.raises(ScenarioError):
        load_trajectory_spec(str(tmp_path / 'missing.yaml'), '', 'circle', 0.0)
