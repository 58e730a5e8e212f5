"""The plant node's loop logic (no ROS): command accounting, realtime tick and safe
state, timed end, progress cadence, start gate; on a recording stand-in plant and
hand-given times."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod_plant.node_params import PARAMS
from hexapod_plant.plant_loop import (COUNTERS, LockstepLoop, LoopConfig, RealtimeLoop, StartGate,
                                      make_loop, ready_topics)

T = 0.002


class RecordingPlant:
    """Records the input of every period: (6,) V for ``step``, the schedule for
    ``step_schedule``, as [(offset_s, u[0])]."""

    def __init__(self):
        self.periods = []

    def step(self, u, dt_s):
        assert dt_s == T
        self.periods.append(np.array(u, dtype=float))

    def step_schedule(self, schedule, dt_s):
        assert dt_s == T
        self.periods.append([(round(off, 9), float(u[0])) for off, u in schedule])


def _u(v):
    return np.full(6, float(v))


def _lockstep(duration_s=0.0, **kw):
    plant = RecordingPlant()
    return plant, LockstepLoop(plant, LoopConfig(T, duration_s, 10.0, **kw))


def _counts(loop, **nonzero):
    return dict(dict.fromkeys(COUNTERS, 0), **nonzero)


# --- lockstep --------------------------------------------------------------------------
def test_lockstep_in_order_commands_step_one_period_each():
    plant, loop = _lockstep()
    for k in range(3):
        d = loop.on_command(k, _u(k + 1), 0.0)
        assert d.publish and not d.finished and d.notes == ()
        assert loop.k == k + 1
    assert [p[0] for p in plant.periods] == [1.0, 2.0, 3.0]
    assert loop.counts == _counts(loop, steps=3, commands=3)
    assert list(loop.counts) == list(COUNTERS)   # the /diagnostics names, in order
    assert loop.warning == ''


@pytest.mark.parametrize('sequence', [7, 1, 0], ids=['future', 'past', 'duplicate'])
def test_lockstep_out_of_sequence_is_dropped_and_counted(sequence):
    plant, loop = _lockstep()
    loop.on_command(0, _u(1), 0.0)
    loop.on_command(1, _u(2), 0.0)
    d = loop.on_command(sequence, _u(9), 0.0)
    assert not d.publish and loop.k == 2 and len(plant.periods) == 2
    assert d.notes[0].message == (f'command with sequence {sequence} while waiting for 2: dropped, '
                                  'not integrated (1 so far)')
    assert (d.notes[0].kind, d.notes[0].level) == ('out_of_sequence', 'error')
    assert loop.warning == f'out-of-sequence command {sequence}'
    d = loop.on_command(2, _u(3), 0.0)                # the awaited one still steps
    assert d.publish and loop.k == 3 and plant.periods[-1][0] == 3.0
    assert loop.counts == _counts(loop, steps=3, commands=4, out_of_sequence=1)


def test_lockstep_refused_commands_step_with_zeros_and_are_counted():
    plant, loop = _lockstep()
    loop.on_command(0, _u(1), 0.0)
    d_nan = loop.on_command(1, [math.nan, 0, 0, 0, 0, 0], 0.0)
    d_big = loop.on_command(2, [0, 0, 50.0, 0, 0, 0], 0.0)
    d_inf = loop.on_command(3, [0, 0, 0, 0, 0, -math.inf], 0.0)
    loop.on_command(4, _u(-10.0), 0.0)                # |u| = u_max: accepted
    assert d_nan.publish and d_big.publish and d_inf.publish and loop.k == 5
    assert not d_inf.notes   # a second non-finite one within THROTTLE_S: counted, not noted again
    for i in (1, 2, 3):
        np.testing.assert_array_equal(plant.periods[i], np.zeros(6))
    np.testing.assert_array_equal(plant.periods[4], _u(-10.0))
    assert loop.counts == _counts(loop, steps=5, commands=5, rejected_nonfinite=2, rejected_out_of_range=1)
    assert [n.kind for n in d_nan.notes + d_big.notes] == ['nonfinite', 'out_of_range']
    assert d_nan.notes[0].message == ('command 1 refused: non-finite valve input [nan, 0.0, 0.0, 0.0, 0.0, 0.0]: '
                                      'valves held at u = 0 for this period')
    assert d_big.notes[0].message == ('command 2 refused: valve input [0.0, 0.0, 50.0, 0.0, 0.0, 0.0] outside '
                                      '+-10.0 V: valves held at u = 0 for this period')
    assert loop.warning.startswith('command 3 refused: non-finite')


def test_lockstep_timed_end():
    plant, loop = _lockstep(duration_s=0.01)          # 5 steps
    assert loop.last_k == 5
    for k in range(4):
        assert not loop.on_command(k, _u(1), 0.0).finished
    d = loop.on_command(4, _u(1), 0.0)
    assert d.publish and d.finished and loop.done
    assert d.notes[-1].message == 'duration reached at step 5 (t = 0.010 s)'
    d = loop.on_command(5, _u(1), 0.0)                # the answer to the last state: not integrated
    assert d == (False, False, ()) and loop.k == 5 and len(plant.periods) == 5
    assert loop.counts == _counts(loop, steps=5, commands=6)


def test_lockstep_progress_every_percent():
    _, loop = _lockstep(duration_s=1.0)               # 500 steps: a line every 5
    lines = [n.message for k in range(500) for n in loop.on_command(k, _u(0), 0.0).notes
             if n.kind == 'progress']
    assert len(lines) == 100
    assert lines[:2] == ['progress: t = 0.010 s', 'progress: t = 0.020 s'] and lines[-1] == 'progress: t = 1.000 s'
    _, endless = _lockstep()                          # no duration: no progress
    assert not any(endless.on_command(k, _u(0), 0.0).notes for k in range(300))


def test_lockstep_short_run_progress_each_step_and_no_offset():
    _, loop = _lockstep(duration_s=0.1)               # 50 steps: 1 % is less than a step
    assert sum(n.kind == 'progress' for k in range(50) for n in loop.on_command(k, _u(0), 0.0).notes) == 50
    assert loop.published(0.0) == -1.0                # lockstep measures no arrival offset


def test_command_latency_window():
    _, loop = _lockstep()
    for k in range(500):
        loop.published(k * 1.0)
        loop.on_command(k, _u(0), k * 1.0 + (0.0005 if k % 2 else 0.0015))
    assert loop.timing == {'command_latency_p50_ms': 1.0, 'command_latency_p99_ms': 1.5}


def test_step_overruns_counted():
    t = [0.0]

    class SlowPlant(RecordingPlant):
        def step(self, u, dt_s):
            t[0] += 0.003 if len(self.periods) == 1 else 0.001   # the second period too slow
            super().step(u, dt_s)

    loop = LockstepLoop(SlowPlant(), LoopConfig(T), perf_counter=lambda: t[0])
    for k in range(3):
        loop.on_command(k, _u(0), 0.0)
    assert loop.counts['step_overruns'] == 1


# --- realtime --------------------------------------------------------------------------
def _realtime(duration_s=0.0, **kw):
    plant = RecordingPlant()
    return plant, RealtimeLoop(plant, LoopConfig(T, duration_s, 10.0, **kw))


def _tick(loop, now_s):
    """A tick as the node does it: the decision, and the publication it asks for."""
    d = loop.on_tick(now_s)
    if d.publish:
        loop.published(now_s)
    return d


def test_realtime_stale_command_gives_the_safe_state_then_resumes():
    plant, loop = _realtime(timeout_periods=3)
    loop.published(0.0)                                # step 0 published at t = 0
    loop.on_command(0, _u(1), 0.0005)
    assert _tick(loop, 0.002).notes == ()              # period 0: u = 0, then 1 V from 0.5 ms
    for k in (2, 3):
        _tick(loop, k * T)                             # 1 V held, 3.5 and 5.5 ms old
    d = _tick(loop, 4 * T)                             # 7.5 ms > 3 periods: stale
    assert plant.periods == [[(0.0, 0.0), (0.0005, 1.0)], [(0.0, 1.0)], [(0.0, 1.0)], [(0.0, 0.0)]]
    assert [(n.kind, n.message) for n in d.notes] == [
        ('stale', 'stale command (7.5 ms old): valves held at u = 0 for this period')]
    assert loop.warning == 'stale command (7.5 ms old)'
    _tick(loop, 5 * T)
    assert loop.counts['stale_steps'] == 2
    loop.on_command(5, _u(2), 5 * T + 0.0003)          # fresh again: from u = 0, 2 V from 0.3 ms
    d = _tick(loop, 6 * T)
    assert d.notes == () and plant.periods[-1] == [(0.0, 0.0), (0.0003, 2.0)]
    assert loop.counts == _counts(loop, steps=6, commands=2, stale_steps=2) and loop.k == 6


def test_problem_notes_throttled_per_kind_counts_exact():
    plant, loop = _realtime(timeout_periods=1)
    loop.published(0.0)
    loop.on_command(0, _u(1), 0.0005)
    kinds = []
    for k in range(1, 1001):                           # 2 s of ticks, stale from the 2nd
        t = k * T
        kinds += [n.kind for n in _tick(loop, t).notes]
        if k in (10, 700):                             # a refusal of another kind is not hidden
            kinds += [n.kind for n in loop.on_command(k, [math.nan] * 6, t + 0.0005).notes]
    # fresh at tick 1 only: a refused command is dropped, the valves stay stale at u = 0
    assert loop.counts['stale_steps'] == 999 and loop.counts['rejected_nonfinite'] == 2
    # one stale note a second (at 4 ms and about 1.004 s), the nonfinite ones not hidden
    assert kinds == ['stale', 'nonfinite', 'stale', 'nonfinite']


def test_realtime_refused_command_is_dropped_and_the_held_one_stays():
    """Junk (NaN, out of range) cannot replace the controller's command: it is dropped and
    counted, the command held before goes on until the next valid one or the watchdog."""
    plant, loop = _realtime()
    loop.published(0.0)
    loop.on_command(0, _u(1), 0.0002)
    d = loop.on_command(0, [0, 0, 0, 0, 0, 11.0], 0.0008)
    assert [n.kind for n in d.notes] == ['out_of_range'] and not d.publish
    assert 'the last command holds' in d.notes[0].message
    loop.on_command(0, [math.nan] * 6, 0.0010)
    _tick(loop, T)
    assert plant.periods == [[(0.0, 0.0), (0.0002, 1.0)]]
    assert loop.counts == _counts(loop, steps=1, commands=3, rejected_out_of_range=1, rejected_nonfinite=1)


@pytest.mark.parametrize('sequence', [2, 2 ** 64 - 1, 0], ids=['future', 'max_uint64', 'older_than_the_timeout'])
def test_realtime_a_command_answering_no_recent_state_is_dropped(sequence):
    """Only an answer to one of the last timeout_periods states is applied: a future
    sequence, 2^64 - 1 (another writer's) or one older than the watchdog is dropped."""
    plant, loop = _realtime(timeout_periods=3)
    for k in range(5):                                   # states 0..4 published
        loop.published(k * T)
        loop.on_command(k, _u(0.5), k * T + 0.0002)
        _tick(loop, (k + 1) * T)
    assert loop.k == 5
    loop.published(5 * T)
    bad = sequence + 5 if sequence == 2 else sequence     # 7 > 5 is the future
    d = loop.on_command(bad, _u(9), 5 * T + 0.0003)
    assert [n.kind for n in d.notes] == ['out_of_sequence'] and loop.counts['out_of_sequence'] == 1
    _tick(loop, 6 * T)
    assert plant.periods[-1] == [(0.0, 0.5)]               # the answer to state 4 holds
    loop.published(6 * T)
    loop.on_command(4, _u(-1), 6 * T + 0.0001)             # state 4, within the last 3 periods: applied
    _tick(loop, 7 * T)
    assert plant.periods[-1] == [(0.0, 0.5), (0.0001, -1.0)]


def test_realtime_command_offset_goes_with_the_next_state_once():
    _, loop = _realtime()
    loop.published(0.0)
    loop.on_command(0, _u(1), 0.0007)                 # answers step 0
    assert loop.on_tick(T).publish
    assert loop.published(T) == pytest.approx(0.0007)   # LegState 1 carries it
    assert loop.published(T) == -1.0                  # once
    loop.on_command(0, _u(1), T + 0.0004)             # an answer to an older state: no offset
    assert loop.published(T) == -1.0
    assert loop.counts['late_commands'] == 1


def test_realtime_offset_window():
    _, loop = _realtime()
    loop.published(0.0)
    for k in range(500):
        if k % 2:   # an answer to the state before, after this period's start: not an offset of 0.1 ms
            loop.on_command(k - 1, _u(0), k * T + 0.0001)
        loop.on_command(k, _u(0), k * T + (0.0006 if k < 250 else 0.0008))
        _tick(loop, (k + 1) * T)
    assert loop.timing['command_offset_p50_ms'] == pytest.approx(0.7)
    assert loop.timing['command_offset_max_ms'] == 0.8
    assert loop.counts['late_commands'] == 250


def test_realtime_late_tick_catches_up_and_publishes_once():
    plant, loop = _realtime(max_catch_up=2)
    loop.published(0.0)
    _tick(loop, 1.0)                                  # t = 0 at 1.0 - T
    d = _tick(loop, 1.0 + 3.5 * T)                    # 3 periods due
    assert d.publish and loop.k == 4 and len(plant.periods) == 4
    assert [(n.kind, n.message) for n in d.notes] == [('caught_up', 'tick 5.0 ms late at step 1: '
                                                                    '2 period(s) caught up')]
    d = _tick(loop, 1.0 + 10 * T)                     # 7 due: 1 + 2, 4 lost
    assert loop.k == 7
    assert loop.counts == _counts(loop, steps=7, caught_up_periods=4, lost_periods=4)


def test_realtime_timed_end_within_a_catch_up():
    plant, loop = _realtime(duration_s=0.006)         # 3 steps
    _tick(loop, 1.0)
    d = _tick(loop, 1.0 + 5 * T)                       # 5 due, the run ends after 2
    assert d.publish and d.finished and loop.k == 3 and len(plant.periods) == 3
    assert d.notes[-1].message == 'duration reached at step 3 (t = 0.006 s)'
    assert _tick(loop, 1.0 + 6 * T) == (False, False, ()) and loop.k == 3
    assert not any(n.kind == 'progress' for n in d.notes)   # realtime: no progress lines


def test_make_loop_and_config_checks():
    assert isinstance(make_loop('lockstep', RecordingPlant(), LoopConfig()), LockstepLoop)
    assert isinstance(make_loop('realtime', RecordingPlant(), LoopConfig()), RealtimeLoop)
    with pytest.raises(ValueError, match='clock mode'):
        make_loop('sometimes', RecordingPlant(), LoopConfig())
    with pytest.raises(ValueError, match='hold'):
        make_loop('realtime', RecordingPlant(), LoopConfig(command_hold='later'))
    for bad in (dict(period_s=0.0), dict(period_s=math.nan), dict(duration_s=-1.0)):
        with pytest.raises(ValueError):
            LoopConfig(**bad)
    assert LoopConfig(duration_s=0.0).last_k == math.inf and LoopConfig(duration_s=3.0).last_k == 1500


def test_loop_defaults_are_the_node_parameter_defaults():
    defaults = {name: default for name, default, _, _ in PARAMS}
    c = LoopConfig()
    assert (c.period_s, c.duration_s, c.timeout_periods, c.command_hold, c.max_catch_up) == (
        defaults['control_period_s'], defaults['duration_s'], defaults['command_timeout_periods'],
        defaults['realtime.command_hold'], defaults['realtime.max_catch_up_periods'])


# --- start gate ------------------------------------------------------------------------
def test_start_gate_waits_for_everything_then_the_delay():
    g = StartGate({'/a': 2, '/b': 1}, 0.3, ['/r/ready'], '/cmd')
    assert g.needed
    assert g.check({'/a': 1, '/b': 1}, 0, 0.0) == (False, [
        '/a (1/2 subscribers)', 'a /cmd publisher', 'an announcement on /r/ready'])
    assert g.ready('/r/ready', 'bag').message == 'realtime: ready on /r/ready (bag)'
    assert g.ready('/r/ready', 'again') is None
    assert g.check({'/a': 2, '/b': 1}, 1, 1.0) == (False, [])    # all there: the delay starts
    assert g.check({'/a': 2, '/b': 1}, 1, 1.2) == (False, [])
    assert g.check({'/a': 2, '/b': 0}, 1, 1.25) == (False, ['/b (0/1 subscribers)'])   # a break
    assert g.check({'/a': 2, '/b': 1}, 1, 1.4) == (False, [])    # the delay starts again
    assert g.check({'/a': 2, '/b': 1}, 1, 1.69) == (False, [])
    assert g.check({'/a': 2, '/b': 1}, 1, 1.7) == (True, [])


def test_start_gate_with_nothing_required():
    g = StartGate({}, 0.0)
    assert not g.needed
    assert g.check({}, 0, 0.0) == (False, ['a /hexapod/valve_command publisher'])
    assert g.check({}, 1, 0.0) == (True, [])


def test_ready_topics():
    assert ready_topics(['', ' /a ', '/b', '/a']) == ['/a', '/b']
    with pytest.raises(ValueError, match="realtime.wait_for_ready: 'a/b' is not an absolute topic name"):
        ready_topics(['/a', 'a/b'])


# --- the bound controller ------------------------------------------------------------------
CONTROLLER = '/controller_node'


@pytest.mark.parametrize('writer', ['', '/rogue', '/rig1/controller_node'], ids=['unnamed', 'other', 'namespace'])
def test_lockstep_command_from_another_writer_steps_nothing(writer):
    """Only the bound controller's command k steps period k; another writer's with the
    same sequence is refused, counted and noted, and the controller's still steps."""
    plant, loop = _lockstep(command_writer=CONTROLLER)
    loop.on_command(0, _u(1), 0.0, CONTROLLER)
    d = loop.on_command(1, _u(9), 0.1, writer)
    assert not d.publish and loop.k == 1 and len(plant.periods) == 1
    assert [(n.kind, n.level) for n in d.notes] == [('writer', 'error')]
    assert f"command 1 from {writer or 'an unnamed writer'!r}, not the bound controller '/controller_node'" \
        in d.notes[0].message
    d = loop.on_command(1, _u(2), 0.2, CONTROLLER)
    assert d.publish and [p[0] for p in plant.periods] == [1.0, 2.0]
    assert loop.counts == _counts(loop, steps=2, commands=2, rejected_writer=1)


def test_realtime_command_from_another_writer_never_replaces_the_controllers():
    """In realtime a foreign command in range, answering the current state, does not
    replace the held command within its period or after it."""
    plant, loop = _realtime(command_writer=CONTROLLER)
    loop.published(0.0)
    loop.on_command(0, _u(1), 0.0002, CONTROLLER)
    loop.on_command(0, _u(-10), 0.0004, '/rogue')      # valid-looking, the right sequence
    loop.on_command(0, _u(-10), 0.0006, '')
    _tick(loop, T)
    assert plant.periods == [[(0.0, 0.0), (0.0002, 1.0)]]
    assert loop.counts['rejected_writer'] == 2 and loop.counts['commands'] == 1


def test_unbound_plant_accepts_any_writer():
    plant, loop = _lockstep()
    assert loop.on_command(0, _u(1), 0.0, '/anyone').publish
    assert loop.on_command(1, _u(1), 0.0, '').publish and loop.counts['rejected_writer'] == 0


def test_the_node_binds_the_plant_to_the_controller_by_default():
    default = {name: value for name, value, *_ in PARAMS}['command_writer']
    assert default == 'controller_node'
