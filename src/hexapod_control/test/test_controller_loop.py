"""The controller node's loop (hexapod_control.controller_loop) on hand-driven clocks and
plain message objects, no ROS: what it publishes, counts, logs and applies."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hexapod_control.controller_loop import ControllerLoop, ControllerParameters, LoopSettings
from hexapod_control.mode_switch import Supervisor, build_controllers
from hexapod_control.node_config import flatten
from hexapod_control.params import ControllerConfig
from hexapod_control.sampling import SamplerConfig

T = 0.002
NS = 1_000_000_000


class _IO:
    """Records what the loop publishes and logs."""

    def __init__(self):
        self.commands, self.statuses, self.logs, self.health_calls = [], [], [], []

    def command(self, step):
        self.commands.append(step)

    def status(self, step, timing, overruns):
        self.statuses.append((step, timing, overruns))

    def log(self, level, message):
        self.logs.append((level, message))

    def health(self, ok, message):
        self.health_calls.append((ok, message))


class _Clock:
    def __init__(self):
        self.perf, self.wall, self.mono = 0.0, 0, 0.0

    def advance(self, s):
        self.perf += s
        self.wall += int(round(s * NS))
        self.mono += s


def _loop(clock_mode='lockstep', trigger='sample', mode='pid', writers=('', ''), reentry=None, **sampler):
    cfg = ControllerConfig()
    flat = {s: flatten(getattr(cfg, s)) for s in ('ncfs', 'ncfo', 'pid')}
    io = _IO()
    clock = _Clock()
    sampler_cfg = SamplerConfig(**{'period_s': T, 'state_timeout_s': 3 * T, 'reference_timeout_s': 0.02,
                                   **sampler})
    loop = ControllerLoop(LoopSettings(T, clock_mode, trigger, sampler_cfg, state_writer=writers[0],
                                       reference_writer=writers[1]),
                          Supervisor(build_controllers(cfg), mode, T, 0.05, reentry=reentry), ControllerParameters(flat), io,
                          perf_s=lambda: clock.perf, wall_ns=lambda: clock.wall, monotonic_s=lambda: clock.mono)
    return loop, io, clock


def _stamp(t_ns):
    return SimpleNamespace(sec=t_ns // NS, nanosec=t_ns % NS)


def _state(k, t_ns=None, stroke=0.25, offset_s=-1.0, writer=''):
    return SimpleNamespace(sequence=k, writer=writer, header=SimpleNamespace(stamp=_stamp(k * 2_000_000 if t_ns is None else t_ns)),
                           stroke_m=np.full(6, stroke), cap_pressure_pa=np.full(6, 1e6),
                           rod_pressure_pa=np.full(6, 8e5), load_force_n=np.full(6, 2e3),
                           supply_pressure_pa=2e6, command_offset_s=offset_s)


def _ref(k, stroke=0.26, t_ns=None, writer=''):
    return SimpleNamespace(sequence=k, writer=writer, header=SimpleNamespace(stamp=_stamp(k * 2_000_000 if t_ns is None else t_ns)),
                           stroke_m=np.full(6, stroke), velocity_m_s=np.zeros(6), acceleration_m_s2=np.zeros(6),
                           jerk_m_s3=np.zeros(6))


def _ns(msg):
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def test_lockstep_answers_each_state_once_in_order_with_its_stamp():
    loop, io, clock = _loop()
    for k in range(5):
        loop.on_reference(_ref(k), _ns(_ref(k)), clock.perf)
        loop.on_state(_state(k), _ns(_state(k)), clock.perf)
    loop.on_state(_state(2), _ns(_state(2)), clock.perf)          # a duplicate: ignored
    assert [c.sequence for c in io.commands] == [0, 1, 2, 3, 4]
    assert [_ns(SimpleNamespace(header=SimpleNamespace(stamp=c.stamp))) for c in io.commands] == \
        [k * 2_000_000 for k in range(5)]
    assert all(not c.output.safe_state for c in io.commands)
    # PID on a 10 mm error: a command towards the reference, and a status per command
    assert np.all(io.commands[-1].output.u > 0.0) and len(io.statuses) == 5
    d = loop.diagnostics()
    assert d['steps'] == '5' and d['safe_steps'] == 0 and d['duplicate_leg_states'] == 1
    assert d['pending_leg_states'] == 0 and d['active_mode'] == 'pid' and d['safe_state'] is False
    assert io.logs == [('warning', 'leg state 2 not after 4: ignored (1 so far)')]


def test_a_non_finite_sample_gives_the_safe_output_counted_and_logged_once_per_second():
    loop, io, clock = _loop()
    for k in range(3):
        bad = _state(k)
        bad.cap_pressure_pa = np.full(6, math.nan)
        loop.on_reference(_ref(k), 0, clock.perf)
        loop.on_state(bad, 0, clock.perf)
        clock.advance(0.1)
    assert all(c.output.safe_state and np.all(c.output.u == 0.0) for c in io.commands)
    assert loop.diagnostics()['rejected_inputs'] == 3 and loop.diagnostics()['safe_steps'] == 3
    rejected = [m for lvl, m in io.logs if lvl == 'error' and 'refused' in m]
    assert len(rejected) == 1 and '(1 so far)' in rejected[0] and 'non-finite' in rejected[0]
    assert io.health_calls[0][0] is False and 'non-finite' in io.health_calls[0][1]
    assert io.statuses[0][0].message == io.commands[0].output.reason
    clock.advance(1.0)
    loop.on_reference(_ref(3), 0, clock.perf)
    loop.on_state(_state(3), 0, clock.perf)                      # good again: the safe state ends
    assert not io.commands[-1].output.safe_state and io.health_calls[-1] == (True, 'ok')
    assert loop.diagnostics()['safe_state'] is False


def test_realtime_watchdog_gives_a_stale_safe_output_and_fresh_data_resumes():
    loop, io, clock = _loop('realtime')
    loop.on_reference(_ref(0, t_ns=clock.wall), clock.wall, clock.perf)
    loop.on_state(_state(0, t_ns=clock.wall), clock.wall, clock.perf)
    assert len(io.commands) == 1 and io.commands[0].stamp is not None
    clock.advance(T)
    loop.on_tick()                                              # 1 period: nothing due
    assert len(io.commands) == 1
    clock.advance(3 * T)
    loop.on_tick()                                              # > 3 periods without a state
    c = io.commands[-1]
    assert c.stamp is None and c.output.safe_state and 'leg_state' in c.output.reason
    assert np.all(c.output.u == 0.0) and loop.diagnostics()['safe_state'] is True
    clock.advance(T)
    loop.on_reference(_ref(5, t_ns=clock.wall), clock.wall, clock.perf)
    loop.on_state(_state(5, t_ns=clock.wall), clock.wall, clock.perf)
    assert not io.commands[-1].output.safe_state and io.commands[-1].sequence == 5


def test_each_re_entry_path_is_logged_with_its_leg_state_and_counted():
    """The start (legs 10 mm from the reference) and the resume after a watchdog trip each
    begin a path: logged at once with the sample it starts on, its gap and duration."""
    from hexapod_control.reentry import ReentryLimits

    limits = ReentryLimits()
    loop, io, clock = _loop('realtime', reentry=limits)
    loop.on_reference(_ref(0, t_ns=clock.wall), clock.wall, clock.perf)
    loop.on_state(_state(0, t_ns=clock.wall), clock.wall, clock.perf)
    clock.advance(4 * T)
    loop.on_tick()                                              # the watchdog trips
    clock.advance(T)
    loop.on_reference(_ref(5, stroke=0.28, t_ns=clock.wall), clock.wall, clock.perf)
    loop.on_state(_state(5, t_ns=clock.wall), clock.wall, clock.perf)
    paths = [m for lvl, m in io.logs if m.startswith('re-entry path')]
    assert paths == [f're-entry path 1 from leg state 0: largest gap 10.0 mm, on the reference in '
                     f'{limits.gap_duration_s(0.01):.2f} s',
                     f're-entry path 2 from leg state 5: largest gap 30.0 mm, on the reference in '
                     f'{limits.gap_duration_s(0.03):.2f} s']
    assert loop.diagnostics()['reentry_paths'] == 2


def test_parameters_are_checked_as_a_whole_and_applied_from_the_next_step():
    loop, io, clock = _loop()
    assert 'must be one of' in loop.check([('mode', 'lqr')])
    assert 'kp_v_per_m' in loop.check([('pid.kp_v_per_m', -1.0)])
    assert loop.check([('use_sim_time', False)]).startswith('use_sim_time must stay True')
    assert loop.check([('switch_blend_s', math.nan)]) and loop.check([('realtime.delay_compensation', 1)])
    kp = loop.parameters.flat['pid']['kp_v_per_m']
    assert loop.check([('pid.kp_v_per_m', 2 * kp)]) == ''
    assert loop.apply([('pid.kp_v_per_m', 2 * kp)]) is False
    assert loop.sup.controllers['pid'].params.kp_v_per_m == kp          # not before the next step
    loop.on_reference(_ref(0), 0, clock.perf)
    loop.on_state(_state(0), 0, clock.perf)
    assert loop.sup.controllers['pid'].params.kp_v_per_m == 2 * kp
    assert loop.apply([('mode', 'ncfs')]) is True and loop.apply([('mode', 'ncfs')]) is False
    d = loop.diagnostics()
    assert d['gain_updates'] == 1 and d['mode_switches'] == 1
    assert ('info', 'pid gains updated (from the next step)') in io.logs


def test_the_plants_measured_delay_reaches_the_sliding_mode_laws_per_block():
    loop, io, clock = _loop('realtime', mode='ncfs')
    for k in range(60):
        clock.advance(T)
        t = clock.wall
        loop.on_reference(_ref(k, t_ns=t), t, clock.perf)
        clock.advance(0.0002)                                     # 0.2 ms inbound
        loop.on_state(_state(k, t_ns=t, offset_s=0.0007), t, clock.perf)
    assert loop.delay.source == 'plant' and loop.delay.estimate_s == pytest.approx(0.0007)
    assert loop.sup.controllers['ncfs'].command_delay_s == pytest.approx(0.0007)
    loop.apply([('realtime.delay_compensation', False)])
    assert loop.sup.controllers['ncfs'].command_delay_s == 0.0
    assert loop.diagnostics()['command_delay_estimate_ms'] == pytest.approx(0.7)


@pytest.mark.parametrize("field, value, what", [
    ("stroke_m", 0.7, "leg 0 stroke 0.7 m outside [0, 0.5] m"),             # 0.7 m of a 0.5 m stroke
    ("stroke_m", math.nan, "leg 0 stroke nan m outside [0, 0.5] m"),
    ("velocity_m_s", 1e6, "leg 0 velocity 1e+06 m/s outside [-0.25, 0.25] m/s"),
    ("acceleration_m_s2", -60.0, "leg 0 acceleration -60 m/s^2 outside [-50, 50] m/s^2"),
    ("jerk_m_s3", 5e4, "leg 0 jerk 50000 m/s^3 outside [-40000, 40000] m/s^3"),
])
def test_a_reference_out_of_the_stroke_or_too_fast_gives_the_safe_output_counted(field, value, what):
    """A LegReference from anywhere (not only the kinematics node) is held to the stroke
    and the leg rate limits: outside them the valves get the safe output, counted."""
    loop, io, clock = _loop()
    bad = _ref(0)
    row = getattr(bad, field).copy()
    row[0] = value
    setattr(bad, field, row)
    loop.on_reference(bad, 0, clock.perf)
    loop.on_state(_state(0), 0, clock.perf)
    c = io.commands[-1]
    assert c.output.safe_state and np.all(c.output.u == 0.0) and c.output.reason == f"reference refused: {what}"
    assert loop.diagnostics()["rejected_references"] == 1
    assert io.logs[-1] == ("error", f"leg reference 0 refused (1 so far): {what}; safe output")
    loop.on_reference(_ref(1), 0, clock.perf)                 # a good one: the law again
    loop.on_state(_state(1), 0, clock.perf)
    assert not io.commands[-1].output.safe_state and np.any(io.commands[-1].output.u != 0.0)


@pytest.mark.parametrize("field, value", [("stroke_m", 0.7), ("velocity_m_s", 1e6), ("jerk_m_s3", math.inf)])
def test_in_realtime_a_bad_reference_is_refused_on_arrival_and_the_last_valid_one_kept(field, value):
    """Between two samples a violating LegReference arrives after a valid one: refused and
    counted at once, and the next sample is answered on the valid one (shifted to its
    stamp), not with the safe output."""
    loop, io, clock = _loop('realtime')
    loop.on_reference(_ref(0, t_ns=clock.wall), clock.wall, clock.perf)
    loop.on_state(_state(0, t_ns=clock.wall), clock.wall, clock.perf)
    good = io.commands[-1]
    assert not good.output.safe_state
    clock.advance(T)
    bad = _ref(1, t_ns=clock.wall)
    row = getattr(bad, field).copy()
    row[2] = value
    setattr(bad, field, row)
    loop.on_reference(bad, clock.wall, clock.perf)
    assert loop.diagnostics()["rejected_references"] == 1
    assert io.logs[-1][0] == "error" and io.logs[-1][1].startswith("leg reference 1 refused (1 so far): leg 2 ")
    assert io.logs[-1][1].endswith("; the last valid one held")
    loop.on_state(_state(1, t_ns=clock.wall), clock.wall, clock.perf)
    c = io.commands[-1]
    assert c.sequence == 1 and not c.output.safe_state and np.all(np.isfinite(c.output.u))
    assert np.abs(c.output.u - good.output.u).max() < 0.5      # the same law on the same reference


PLANT, KINEMATICS = '/plant_node', '/kinematics_node'


@pytest.mark.parametrize('clock_mode', ['lockstep', 'realtime'])
def test_states_and_references_from_other_writers_are_dropped_counted(clock_mode):
    """Bound to the plant and the kinematics node, the loop never samples another
    writer's LegState or LegReference (valid-looking, the right sequence): nothing is
    commanded for them, they are counted and logged; the bound writers' still are."""
    loop, io, clock = _loop(clock_mode, writers=(PLANT, KINEMATICS))
    loop.on_reference(_ref(0, stroke=0.45, writer='/rogue'), 0, clock.perf)
    loop.on_state(_state(0, writer=''), 0, clock.perf)
    assert io.commands == []
    d = loop.diagnostics()
    assert d['rejected_writer_states'] == 1 and d['rejected_writer_references'] == 1
    assert [lv for lv, _ in io.logs] == ['error', 'error']
    assert io.logs[0][1] == "reference 0 from '/rogue', not '/kinematics_node': dropped (1 so far)"
    assert io.logs[1][1] == "state 0 from 'an unnamed writer', not '/plant_node': dropped (1 so far)"
    loop.on_reference(_ref(0, writer=KINEMATICS), 0, clock.perf)
    loop.on_state(_state(0, writer=PLANT), 0, clock.perf)
    assert len(io.commands) == 1 and not io.commands[0].output.safe_state
    # the reference the law tracked is the kinematics node's (0.26 m), not the rogue's 0.45 m
    assert np.allclose(io.statuses[0][0].output.output.e, 0.25 - 0.26)


def test_loop_settings_from_the_node_parameter_defaults():
    from hexapod_control.controller_loop import LoopSettings
    from hexapod_control.node_config import LOOP_PARAMETERS

    p = {name: default for name, default, _text, _opts in LOOP_PARAMETERS}
    s = LoopSettings.from_parameters(p, 0.5, '/rig')
    assert (s.period_s, s.clock_mode, s.stroke_m) == (p['control_period_s'], p['clock_mode'], 0.5)
    assert s.sampler.state_timeout_s == p['watchdog_periods'] * p['control_period_s']
    assert s.state_writer == '/rig/' + p['state_writer'] and s.reference_writer == '/rig/' + p['reference_writer']
