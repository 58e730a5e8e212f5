"""controller_node over real DDS: lockstep equivalence with the library, bumpless mode
switches through the parameter service, refused parameters, realtime watchdog, bad input.

The node runs as the installed console script (``install/hexapod_control/lib/...``, as
``ros2 run`` starts it), on the kernel cache that ``scripts/setup.sh`` warmed.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import pytest

from hexapod_testing import (REPO, installed_executable, sine_leg_reference, spin_for, spin_until, start_process,
                             stop_process)

pytestmark = [pytest.mark.dds, pytest.mark.system]

DT = 0.002
CONFIG = REPO / 'config' / 'controllers.yaml'
#: See src/hexapod_control/test/test_mode_switch.py: max |du| around a blended switch
#: into a sliding-mode law <= BLEND_FACTOR x the max |du| in the 0.2 s before it.
BLEND_FACTOR = 10.0
#: Of 100 realtime commands fed by a 500 Hz Python timer, at least this many normal ones.
NORMAL_MAJORITY = 50


def _snapshot_config(tmp_path):
    """A copy of config/controllers.yaml: the tuning may rewrite it while a test runs, and
    the node and the offline reference must read the same gains."""
    import shutil

    dst = tmp_path / 'controllers.yaml'
    shutil.copyfile(CONFIG, dst)
    return dst


def _pinned_config(tmp_path, ros_env):
    """The library's default gains (paper values, placeholder PID) as a controllers file:
    the switch-smoothness bound (BLEND_FACTOR) was measured with these, and the
    controllers.yaml gains change with the tuning.  Written by a child with the node's
    PYTHONPATH, so that the fields are those of the library the node runs."""
    import subprocess

    dst = tmp_path / 'controllers_pinned.yaml'
    code = ('import sys, yaml\n'
            'from hexapod_control.node_config import SECTIONS, flatten, unflatten\n'
            'from hexapod_control.params import ControllerConfig\n'
            'cfg = ControllerConfig()\n'
            'open(sys.argv[1], "w").write(yaml.safe_dump('
            '{s: unflatten(flatten(getattr(cfg, s))) for s in SECTIONS}))\n')
    subprocess.run([sys.executable, '-c', code, str(dst)], env=ros_env, check=True, timeout=60)
    return dst


class _Harness:
    """Test-side node: publishes leg states/references, collects commands/status/diagnostics."""

    def __init__(self, ctx):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient

        from hexapod_msgs.msg import ControllerStatus, LegReference, LegState, ValveCommand
        from hexapod_ros import topics
        from hexapod_ros.qos import VOLATILE_STEP_QOS, STEP_QOS

        self.node = rclpy.create_node('controller_node_test', context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.ls_pub = self.node.create_publisher(LegState, topics.LEG_STATE, STEP_QOS)
        self.ref_pub = self.node.create_publisher(LegReference, topics.LEG_REFERENCE, STEP_QOS)
        self.cmds, self.cmd_times, self.status, self.diags = [], [], [], []
        # volatile, as the realtime writers are; their match is waited for (controller)
        self.subs = [
            self.node.create_subscription(ValveCommand, topics.VALVE_COMMAND, self._on_cmd, VOLATILE_STEP_QOS),
            self.node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, self.status.append,
                                          VOLATILE_STEP_QOS)]
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.diags.append, 10)
        self.params = AsyncParameterClient(self.node, '/controller_node')

    def _on_cmd(self, msg):
        self.cmds.append(msg)
        self.cmd_times.append(time.monotonic())

    def wait(self, cond, timeout_s=20.0, what=''):
        spin_until(self.ex, cond, timeout_s, what, 0.01)

    def spin_for(self, seconds):
        spin_for(self.ex, seconds, step_s=0.005)

    def set_param(self, name, value):
        from rclpy.parameter import Parameter

        fut = self.params.set_parameters([Parameter(name, value=value)])
        self.wait(fut.done, what=f'set {name}')
        return fut.result().results[0]

    def get_param(self, name):
        fut = self.params.get_parameters([name])
        self.wait(fut.done, what=f'get {name}')
        from rclpy.parameter import parameter_value_to_python
        return parameter_value_to_python(fut.result().values[0])

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.fixture
def controller(rclpy_context, ros_env, tmp_path):
    """Factory: start controller_node with extra ``--ros-args`` and a connected harness."""
    started = []

    def start(*ros_args):
        log = tmp_path / f'controller_node_{len(started)}.log'
        proc = start_process([str(installed_executable('hexapod_control', 'controller_node')), '--ros-args',
                              *ros_args], ros_env, log)
        h = _Harness(rclpy_context)
        started.append((h, proc))
        try:
            h.wait(lambda: h.ls_pub.get_subscription_count() > 0 and h.ref_pub.get_subscription_count() > 0
                   and all(s.get_publisher_count() > 0 for s in h.subs)
                   and h.params.services_are_ready(), timeout_s=30.0, what='controller_node')
        except AssertionError:
            raise AssertionError(f'controller_node not up (exit code {proc.poll()}); log:\n'
                                 f'{log.read_text()}') from None
        time.sleep(0.3)
        return h, proc, log

    yield start
    codes = []
    for h, proc in started:
        h.close()
        codes.append(stop_process(proc))
    assert codes == [0] * len(codes), f'controller_node did not stop cleanly on SIGINT: {codes}'


def _synthetic(n, seed):
    """Plausible measurements and references (seeded): strokes near mid-stroke, 0.5 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    w = 2 * np.pi * 0.5
    base = 0.25 + 0.01 * np.sin(w * t)[:, None] * np.ones(6)
    states = dict(stroke=base + 2e-4 * rng.normal(size=(n, 6)), P1=1.2e6 + 2e4 * rng.normal(size=(n, 6)),
                  P2=8e5 + 2e4 * rng.normal(size=(n, 6)), F=3e3 + 100 * rng.normal(size=(n, 6)),
                  Ps=2e6 + 1e3 * rng.normal(size=n))
    wt = w * t[:, None] + 0.01
    refs = dict(stroke=0.25 + 0.01 * np.sin(wt) * np.ones(6), vel=0.01 * w * np.cos(wt) * np.ones(6),
                acc=-0.01 * w * w * np.sin(wt) * np.ones(6), jerk=-0.01 * w ** 3 * np.cos(wt) * np.ones(6))
    return states, refs


#: The library stepped offline on the same inputs, in a child process with the node's
#: PYTHONPATH (the test process may import an older installed build of a library).
_OFFLINE = r"""
import dataclasses, sys
import numpy as np
import hexapod_kinematics as hk
from hexapod_control import (ForceObserver, LegReference, LegSensors, NCFOController, NCFSController,
                             PIDController, load_controller_config)
mode, config, data, out = sys.argv[1:5]
cfg = load_controller_config(config)
for name in ('ncfs', 'ncfo'):
    sm = getattr(cfg, name)
    cfg = dataclasses.replace(cfg, **{name: dataclasses.replace(
        sm, adaptation=dataclasses.replace(sm.adaptation, start_time_s=0.0))})
if mode == 'ncfs':
    ctl = NCFSController(cfg.ncfs, cfg.hydraulics, cfg.estimators)
elif mode == 'ncfo':
    ctl = NCFOController(cfg.ncfo, cfg.hydraulics, cfg.estimators,
                         ForceObserver(hk.Geometry(), hk.PlatformInertia(), cfg.hydraulics))
else:
    ctl = PIDController(cfg.pid)
d = np.load(data)
res = {key: [] for key in ('u', 'e', 's', 'theta', 'F')}
for k in range(len(d['stroke'])):
    s = LegSensors(d['stroke'][k], d['P1'][k], d['P2'][k], d['F'][k], d['Ps'][k])
    r = LegReference(d['ref_stroke'][k], d['ref_vel'][k], d['ref_acc'][k], d['ref_jerk'][k])
    if k == 0:
        ctl.reset(s.stroke_m)
    o = ctl.step(k * 0.002, 0.002, s, r)
    for key, v in zip(res, (o.u, o.e, o.s, o.theta_hat, o.load_force_used_n)):
        res[key].append(np.array(v))
np.savez(out, **{k: np.array(v) for k, v in res.items()})
"""


def _offline(mode, config, st, rf, tmp_path, ros_env):
    import subprocess

    data, out = tmp_path / 'inputs.npz', tmp_path / 'offline.npz'
    np.savez(data, **st, **{f'ref_{k}': v for k, v in rf.items()})
    subprocess.run([sys.executable, '-c', _OFFLINE, mode, str(config), str(data), str(out)],
                   env=ros_env, check=True, timeout=120)
    return dict(np.load(out))


def _state_msg(k, st, stamp_ns=None):
    from hexapod_msgs.msg import LegState

    m = LegState(sequence=k, writer='/plant_node')
    ns = (1_000_000_000 + 2_000_000 * k) if stamp_ns is None else stamp_ns
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    m.stroke_m = np.asarray(st['stroke'][k], float)
    m.cap_pressure_pa = np.asarray(st['P1'][k], float)
    m.rod_pressure_pa = np.asarray(st['P2'][k], float)
    m.load_force_n = np.asarray(st['F'][k], float)
    m.supply_pressure_pa = float(st['Ps'][k])
    return m


def _ref_msg(k, rf):
    from hexapod_msgs.msg import LegReference

    m = LegReference(sequence=k, writer='/kinematics_node')
    m.stroke_m = np.asarray(rf['stroke'][k], float)
    m.length_m = m.stroke_m + 1.0
    m.velocity_m_s = np.asarray(rf['vel'][k], float)
    m.acceleration_m_s2 = np.asarray(rf['acc'][k], float)
    m.jerk_m_s3 = np.asarray(rf['jerk'][k], float)
    return m


@pytest.mark.parametrize('mode', ['ncfs', 'ncfo', 'pid'])
def test_lockstep_one_command_per_state_equal_to_library(controller, mode, tmp_path, ros_env):
    n = 200
    config = _snapshot_config(tmp_path)
    h, proc, log = controller('-p', 'clock_mode:=lockstep', '-p', f'mode:={mode}', '-p', f'controllers_file:={config}',
                              '-p', 'ncfs.adaptation.start_time_s:=0.0', '-p', 'ncfo.adaptation.start_time_s:=0.0')
    st, rf = _synthetic(n, seed=11)
    # Another writer's reference and state, valid-looking, for the first step: never used.
    rogue_ref, rogue_state = _ref_msg(0, rf), _state_msg(0, st)
    rogue_ref.writer, rogue_ref.stroke_m = '/rogue', np.full(6, 0.45)
    rogue_state.writer, rogue_state.stroke_m = '', np.full(6, 0.05)
    h.ref_pub.publish(rogue_ref)
    h.ls_pub.publish(rogue_state)
    # References partly ahead, partly behind the states: the node must wait for them.
    for k in range(n // 2):
        h.ref_pub.publish(_ref_msg(k, rf))
    for k in range(n):
        h.ls_pub.publish(_state_msg(k, st))
    h.spin_for(0.2)
    for k in range(n // 2, n):
        h.ref_pub.publish(_ref_msg(k, rf))
    h.wait(lambda: len(h.cmds) >= n and len(h.status) >= n, what=f'{n} commands')
    h.spin_for(0.5)
    assert len(h.cmds) == n, 'exactly one ValveCommand per LegState'
    assert [c.sequence for c in h.cmds] == list(range(n))
    assert all(c.controller == mode for c in h.cmds)
    assert [(c.header.stamp.sec, c.header.stamp.nanosec) for c in h.cmds] == \
        [divmod(1_000_000_000 + 2_000_000 * k, 1_000_000_000) for k in range(n)]

    ref = _offline(mode, config, st, rf, tmp_path, ros_env)
    for k, (cmd, status) in enumerate(zip(h.cmds, h.status)):
        np.testing.assert_allclose(np.asarray(cmd.input), ref['u'][k], rtol=0, atol=1e-12, err_msg=f'u, step {k}')
        assert status.sequence == k and status.mode == mode and not status.safe_state
        np.testing.assert_allclose(status.tracking_error_m, ref['e'][k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(status.sliding_variable, ref['s'][k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.reshape(status.parameter_estimates, (6, 4)), ref['theta'][k],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(status.load_force_used_n, ref['F'][k], rtol=1e-12, atol=1e-9)
        assert status.compute_time_s > 0.0
    assert np.abs(ref['u']).max() > 0.1, 'the comparison is not vacuous'
    assert all(c.writer == '/controller_node' for c in h.cmds)
    # (lockstep /diagnostics run on /clock, which this test does not publish: the log says it)
    text = log.read_text()
    assert "reference 0 from '/rogue', not '/kinematics_node': dropped (1 so far)" in text, text
    assert "state 0 from 'an unnamed writer', not '/plant_node': dropped (1 so far)" in text, text
    if mode != 'pid':
        assert np.ptp(ref['theta'][:, :, 3]) > 0.0, 'adaptation ran (start_time_s override reached the node)'
    assert proc.poll() is None


def test_mode_switch_via_parameter_service_is_bumpless(controller, tmp_path, ros_env):
    """Closed loop over DDS in lockstep: the test steps the plant library on every
    ValveCommand; pid -> ncfs (blended) -> pid (exact) switched with SetParameters."""
    import hexapod_kinematics as hk
    from hexapod_plant import HexapodPlant, load_profile

    from hexapod_msgs.msg import LegReference as LegReferenceMsg, LegState

    # the sine starts 35 mm off the neutral pose: no re-entry path at the start (a switch is tested)
    h, proc, log = controller('-p', 'clock_mode:=lockstep', '-p', 'mode:=pid', '-p', 'switch_blend_s:=0.05',
                              '-p', 'reentry.min_gap_m:=1.0',
                              '-p', f'controllers_file:={_pinned_config(tmp_path, ros_env)}')
    geom = hk.Geometry()
    plant = HexapodPlant(geom, hk.PlatformInertia(), load_profile('paper'), None, seed=0)
    plant.reset()
    k0, k1, n = 400, 650, 700
    us = []
    for k in range(n):
        if k in (k0, k1):
            res = h.set_param('mode', 'ncfs' if k == k0 else 'pid')
            assert res.successful, res.reason
        r = sine_leg_reference(geom, k * DT)
        rm = LegReferenceMsg(sequence=k, writer='/kinematics_node')
        rm.stroke_m, rm.velocity_m_s = r.stroke_m, r.velocity_m_s
        rm.acceleration_m_s2, rm.jerk_m_s3 = r.acceleration_m_s2, r.jerk_m_s3
        rm.length_m = r.stroke_m + geom.q0_m
        h.ref_pub.publish(rm)
        m = plant.measure()
        ls = LegState(sequence=k, writer='/plant_node')
        ls.stroke_m = m.leg_length_m - geom.q0_m
        ls.cap_pressure_pa, ls.rod_pressure_pa = m.cap_pressure_pa, m.rod_pressure_pa
        ls.load_force_n, ls.supply_pressure_pa = m.load_force_n, float(m.supply_pressure_pa)
        h.ls_pub.publish(ls)
        h.wait(lambda: len(h.cmds) > k, timeout_s=10.0, what=f'command {k}')
        assert h.cmds[k].sequence == k
        us.append(np.asarray(h.cmds[k].input))
        plant.step(us[-1], DT)
    names = [c.controller for c in h.cmds]
    assert names[:k0] == ['pid'] * k0 and names[k0:k1] == ['ncfs'] * (k1 - k0) and names[k1:] == ['pid'] * (n - k1)
    u = np.array(us)
    du = np.abs(np.diff(u, axis=0)).max(axis=1)
    before = du[k0 - 101:k0 - 1].max()
    around = du[k0 - 1:k0 + 35].max()
    assert around <= BLEND_FACTOR * before, (around, before)
    assert 'blending into ncfs' in h.status[k0].message
    # into pid: exact, the PID's first output is the last applied input
    np.testing.assert_allclose(u[k1], u[k1 - 1], rtol=0, atol=1e-12)
    assert np.max(np.abs(plant.truth().stroke_m - sine_leg_reference(geom, (n - 1) * DT).stroke_m)) < 0.05
    assert proc.poll() is None


def test_invalid_parameters_refused_with_reason(controller):
    h, proc, log = controller('--params-file', str(REPO / 'config' / 'controller_node.yaml'),
                              '-p', 'clock_mode:=lockstep', '-p', 'switch_blend_s:=0.1')
    assert h.get_param('watchdog_periods') == 3 and h.get_param('switch_blend_s') == 0.1
    assert h.get_param('controllers_file') == str(CONFIG)     # found in the workspace by default
    lam = h.get_param('ncfs.lambda_1_s')
    res = h.set_param('mode', 'lqr')
    assert not res.successful and 'ncfs, ncfo, pid' in res.reason and 'lqr' in res.reason
    res = h.set_param('ncfs.lambda_1_s', -1.0)           # outside the descriptor range (rcl)
    assert not res.successful and 'ncfs.lambda_1_s' in res.reason
    res = h.set_param('ncfs.lambda_1_s', 0.0)            # in range, refused by SlidingModeParams
    assert not res.successful and res.reason.startswith('ncfs.lambda_1_s must be > 0'), res.reason
    res = h.set_param('ncfo.adaptation.theta_min', [6e7, 0.0, 0.03, 1.5])
    assert not res.successful and 'ncfo.adaptation.theta_m' in res.reason, res.reason
    res = h.set_param('pid.anti_windup', 'clamp')
    assert not res.successful and res.reason.startswith('pid.anti_windup'), res.reason
    res = h.set_param('control_period_s', 0.001)
    assert not res.successful and 'read-only' in res.reason
    res = h.set_param('clock_mode', 'realtime')
    assert not res.successful
    assert h.get_param('mode') == 'ncfs' and h.get_param('ncfs.lambda_1_s') == lam
    res = h.set_param('pid.kp_v_per_m', 500.0)
    assert res.successful and h.get_param('pid.kp_v_per_m') == 500.0
    res = h.set_param('ncfs.lambda_1_s', 35.0)
    assert res.successful and h.get_param('ncfs.lambda_1_s') == 35.0
    res = h.set_param('mode', 'ncfo')
    assert res.successful and h.get_param('mode') == 'ncfo'
    assert proc.poll() is None


def test_lockstep_nan_missing_reference_duplicate(controller):
    h, proc, log = controller('-p', 'clock_mode:=lockstep', '-p', 'mode:=pid')
    n = 12
    st, rf = _synthetic(n, seed=5)
    st['stroke'][5, 2] = math.nan
    st['Ps'][6] = math.inf
    for k in range(n):
        if k != 8:
            h.ref_pub.publish(_ref_msg(k, rf))
    h.spin_for(0.2)
    for k in range(n):
        h.ls_pub.publish(_state_msg(k, st))
        if k == 3:
            h.ls_pub.publish(_state_msg(3, st))          # duplicate: ignored
    h.wait(lambda: len(h.cmds) >= n and len(h.status) >= n, what=f'{n} commands')
    h.spin_for(0.5)
    assert [c.sequence for c in h.cmds] == list(range(n))
    safe = {k for k, c in enumerate(h.cmds) if c.controller == 'safe'}
    assert safe == {5, 6, 8}
    for k in safe:
        np.testing.assert_array_equal(h.cmds[k].input, np.zeros(6))
        assert h.status[k].safe_state
    assert 'non-finite' in h.status[5].message and 'non-finite' in h.status[6].message
    assert 'leg reference 8 missing' in h.status[8].message
    assert not any(h.status[k].safe_state for k in range(n) if k not in safe)
    assert all(c.controller == 'pid' for k, c in enumerate(h.cmds) if k not in safe)
    assert proc.poll() is None
    text = log.read_text()
    assert 'refused' in text and 'missing' in text and 'ignored' in text
    # sequence 0 again: a new run, answered from the start (controllers reset)
    for k in range(4):
        h.ref_pub.publish(_ref_msg(k, rf))
        h.ls_pub.publish(_state_msg(k, st))
    h.wait(lambda: len(h.cmds) >= n + 4, what='the new run')
    assert [c.sequence for c in h.cmds[n:]] == [0, 1, 2, 3]
    np.testing.assert_array_equal(h.cmds[n].input, h.cmds[0].input)
    assert 'new run' in log.read_text()


@pytest.mark.realtime
def test_realtime_watchdog_nan_and_resume(controller):
    """500 Hz publisher in the test; stop leg states -> safe within a few periods; a NaN
    state -> safe, node alive; resume -> pid again, re-initialised from u = 0 (no kick)."""
    h, proc, log = controller('-p', 'clock_mode:=realtime', '-p', 'mode:=pid')
    st = dict(stroke=np.full((1, 6), 0.25), P1=np.full((1, 6), 1.2e6), P2=np.full((1, 6), 8e5),
              F=np.full((1, 6), 3e3), Ps=np.full(1, 2e6))
    rf = dict(stroke=np.full((1, 6), 0.26), vel=np.zeros((1, 6)), acc=np.zeros((1, 6)), jerk=np.zeros((1, 6)))
    state = {'k': 0, 'states': True, 'nan': 0, 'pub_times': []}

    def tick():
        k = state['k']
        state['k'] += 1
        h.ref_pub.publish(_ref_msg(0, rf))
        if state['states']:
            m = _state_msg(0, st, stamp_ns=k)
            m.sequence = k
            if state['nan'] > 0:
                m.cap_pressure_pa = np.full(6, math.nan)
                state['nan'] -= 1
            h.ls_pub.publish(m)
            state['last_pub'] = time.monotonic()
            state['last_seq'] = k
            state['pub_times'].append(state['last_pub'])

    def mostly_pid():
        # This feeder is a Python timer on a shared 2-core VM: a stall of the feeder or the
        # node beyond the watchdog's 6 ms now and then rightly trips it; so the normal
        # phase is a majority of pid commands, the rest the watchdog's safe output only.
        recent = h.cmds[-100:]
        assert all(c.controller in ('pid', 'safe') for c in recent)
        return sum(c.controller == 'pid' for c in recent) >= NORMAL_MAJORITY

    def driven_hard():
        # each trip re-initialises the PID from u = 0, and its integral needs ~7 periods
        # without a trip to pass 3 V: on a loaded VM that takes a while
        return max((np.min(np.abs(c.input)) for c in h.cmds if c.controller == 'pid'), default=0.0) > 3.0

    h.node.create_timer(DT, tick)
    h.spin_for(1.0)
    assert len(h.cmds) > 100
    # PID drives the 10 mm error hard, so that a resume without re-initialisation would kick
    h.wait(lambda: driven_hard() and mostly_pid(), timeout_s=20.0, what='pid driving the error hard')

    # --- leg states stop: safe within a few periods
    state['states'] = False
    i0 = len(h.cmds)
    h.spin_for(0.3)
    t_stop, last_seq = state['last_pub'], state['last_seq']
    after = h.cmds[i0:]       # (may start with commands in flight, maybe a sporadic trip)
    normal = [i for i, c in enumerate(after) if c.controller != 'safe']
    first_safe = normal[-1] + 1 if normal else 0
    assert len(after) - first_safe > 50, 'safe commands every period while no leg state comes'
    # The watchdog counts the controller's own periods, so its bound is in commands: at most
    # 3 normal ones (+2 in flight) on the last state. Wall time to the first safe command
    # adds any stall of the node, DDS or this harness, which the design does not bound.
    late_normal = [c for c in after if c.sequence == last_seq and c.controller != 'safe']
    assert len(late_normal) <= 3 + 2, 'watchdog must trip after 3 periods'
    print(f'first safe command {1e3 * (h.cmd_times[i0 + first_safe] - t_stop):.1f} ms after the last '
          f'leg state, {len(late_normal)} normal command(s) on it')
    assert not any(np.any(np.asarray(c.input)) for c in after[first_safe:])
    st_safe = [s for s in h.status if s.safe_state]
    assert st_safe and 'watchdog' in st_safe[-1].message and 'leg_state' in st_safe[-1].message

    # --- resume: normal again, PID re-initialised from the safe input u = 0
    i1 = len(h.cmds)
    state['states'] = True
    h.spin_for(0.3)
    resumed = [c for c in h.cmds[i1:] if c.controller == 'pid']
    assert resumed, 'normal commands after fresh data'
    assert np.max(np.abs(resumed[0].input)) < 0.5, 'no kick on resume'
    h.wait(mostly_pid, timeout_s=20.0, what='mostly pid commands again')

    # --- NaN leg states (5, so that a tick surely takes one as the newest): safe output
    # with the reason, node alive, then normal
    i2 = len(h.status)
    state['nan'] = 5
    h.spin_for(0.3)
    bad = [s for s in h.status[i2:] if s.safe_state]
    assert any('non-finite' in s.message for s in bad)
    h.wait(mostly_pid, timeout_s=20.0, what='mostly pid commands after the NaN states')
    assert proc.poll() is None

    # --- timing and counters
    # the node's measured period is the spacing of the samples it answered (this feeder's)
    periods = np.array([s.period_s for s in h.status[-300:]])
    fed = np.diff(state['pub_times'][-300:])
    assert abs(np.median(periods) - np.median(fed)) < 0.5e-3, (np.median(periods), np.median(fed))
    h.wait(lambda: any(_diag_value(d, 'rejected_inputs') not in (None, '0') for d in h.diags[-1:]),
           timeout_s=5.0, what='diagnostics with the counters')
    d = h.diags[-1]
    assert int(_diag_value(d, 'watchdog_trips')) >= 1
    assert float(_diag_value(d, 'period_p50_ms')) > 0.0 and _diag_value(d, 'latency_p99_ms') is not None


@pytest.mark.realtime
def test_realtime_states_without_a_reference_are_unanswered_and_said(controller):
    """Realtime, leg states but no reference yet: no command (the plant's stale-command
    timeout holds the valves safe), a throttled warning and the references_missing
    count; the first reference is answered at once."""
    h, proc, log = controller('-p', 'clock_mode:=realtime', '-p', 'mode:=pid')
    st = dict(stroke=np.full((1, 6), 0.25), P1=np.full((1, 6), 1.2e6), P2=np.full((1, 6), 8e5),
              F=np.full((1, 6), 3e3), Ps=np.full(1, 2e6))
    rf = dict(stroke=np.full((1, 6), 0.26), vel=np.zeros((1, 6)), acc=np.zeros((1, 6)), jerk=np.zeros((1, 6)))
    state = {'k': 0, 'refs': False}

    def tick():
        k = state['k']
        state['k'] += 1
        m = _state_msg(0, st, stamp_ns=k)
        m.sequence = k
        h.ls_pub.publish(m)
        if state['refs']:
            h.ref_pub.publish(_ref_msg(0, rf))

    h.node.create_timer(DT, tick)
    h.spin_for(0.5)
    assert state['k'] > 100 and h.cmds == [], 'no command without a reference'
    h.wait(lambda: any(int(_diag_value(d, 'references_missing') or 0) > 50 for d in h.diags[-1:]),
           timeout_s=5.0, what='references_missing counted')
    assert 'unanswered: no leg_reference yet' in log.read_text()
    state['refs'] = True
    h.wait(lambda: any(c.controller == 'pid' for c in h.cmds), timeout_s=5.0, what='answered')
    assert proc.poll() is None


@pytest.mark.realtime
def test_realtime_answers_each_sample_and_aligns_the_reference(controller):
    """realtime, trigger sample: every LegState gets exactly one command with its
    sequence, whatever the spacing; the reference is moved to the state's stamp by its
    derivatives (tracking_error_m = x - (x_d + v dt)), also a reference delayed beyond
    the watchdog's 3 periods; stamps further apart than realtime.max_reference_shift_s
    give the safe output, counted. Each exchange waits for its answer over DDS, so the
    state watchdog is set to 10 periods here (the watchdog has tests of its own), and the
    legs 10 mm off the reference need no re-entry path (the path has tests of its own)."""
    h, proc, log = controller('-p', 'clock_mode:=realtime', '-p', 'mode:=pid', '-p', 'watchdog_periods:=10',
                              '-p', 'reentry.min_gap_m:=1.0')
    st = dict(stroke=np.full((1, 6), 0.25), P1=np.full((1, 6), 1.2e6), P2=np.full((1, 6), 8e5),
              F=np.full((1, 6), 3e3), Ps=np.full(1, 2e6))
    rf = dict(stroke=np.full((1, 6), 0.26), vel=np.full((1, 6), 0.1), acc=np.zeros((1, 6)),
              jerk=np.zeros((1, 6)))
    base_ns = time.time_ns()

    def exchange(k, ref_lag_ns):
        # the reference first (as the graph delivers it), then the sample, stamped on one clock
        ns = base_ns + 2_000_000 * k
        r = _ref_msg(0, rf)
        r.header.stamp.sec, r.header.stamp.nanosec = divmod(ns - ref_lag_ns, 1_000_000_000)
        h.ref_pub.publish(r)
        h.spin_for(0.001)
        m = _state_msg(0, st, stamp_ns=ns)
        m.sequence = k
        i0 = len(h.status)
        h.ls_pub.publish(m)
        h.wait(lambda: any(s.sequence == k for s in h.status[i0:]), 5.0, f'the answer to state {k}')
        # the first: the answer itself (the watchdog's later safe outputs repeat the sequence)
        return next(s for s in h.status[i0:] if s.sequence == k)

    checked, answered = 0, []
    for k in range(1, 39):                 # irregular spacing: 1 to 4 ms
        s = exchange(k, 2_000_000)
        h.spin_for(0.0005 * (k % 7))
        if s.safe_state:                   # this test's own loop was starved past 20 ms
            assert 'watchdog' in s.message, s.message
            continue
        # x_d moved forward by 2 ms at 0.1 m/s: 0.26 + 0.0002
        np.testing.assert_allclose(s.tracking_error_m, 0.25 - 0.2602, rtol=0, atol=1e-12)
        checked += 1
        answered.append(k)
    assert checked >= 30, checked
    # (the watchdog's safe outputs between these slow samples repeat the last sequence)
    seqs = [c.sequence for c in h.cmds if c.controller == 'pid']
    assert sorted(seqs) == answered, 'exactly one command per sample'
    # a reference delayed upstream, sampled 10 ms (5 periods, beyond the default
    # watchdog's 3) before the state yet freshly received: bridged by its derivatives
    s = exchange(39, 10_000_000)
    if not s.safe_state:                   # (unless this loop itself was starved)
        np.testing.assert_allclose(s.tracking_error_m, 0.25 - 0.261, rtol=0, atol=1e-12)
    else:
        assert 'watchdog' in s.message, s.message
    # sampled 50 ms apart (beyond realtime.max_reference_shift_s = 30 ms) but freshly
    # received (old data replayed, or clocks that disagree): not a valid pair, so the
    # safe output with the reason, never a guess. (Two topics are not ordered with each
    # other: a state may overtake its reference and pair with the previous one, so state
    # 40 may meet the bridged reference of 39; from 41 on every pairing is refused.)
    mismatched = 0
    for k in range(40, 46):
        s = exchange(k, 50_000_000)
        if k > 40:
            assert s.safe_state, f'state {k} controlled with a reference sampled >= 50 ms before it'
            mismatched += 'ms from the leg_state (old data' in s.message
    assert mismatched >= 1, 'no pair refused for its stamps'
    cmds = [c for c in h.cmds if 41 <= c.sequence <= 45]
    assert cmds and all(c.controller == 'safe' and not np.any(np.asarray(c.input)) for c in cmds)
    h.wait(lambda: any(_diag_value(d, 'reference_stamp_mismatch') not in (None, '0') for d in h.diags[-2:]),
           timeout_s=5.0, what='the mismatch counted')
    exchange(46, 2_000_000)                # valid pairs again (46 may still meet 45's reference)
    s = exchange(47, 2_000_000)            # controlling
    assert not s.safe_state or 'watchdog' in s.message, s.message
    assert proc.poll() is None
    assert 'clocks not synchronised' in log.read_text()


@pytest.mark.realtime
def test_realtime_estimates_the_command_delay_and_compensation_toggles(controller):
    """realtime NCFS fed samples stamped at publication (as the plant stamps them): the
    node's sample-to-command delay estimate reaches /diagnostics and agrees with the
    round trip this test measures (stamp -> command received here); once the LegStates
    carry the plant's measured offset (command_offset_s) the estimate is that; the
    dynamic realtime.delay_compensation switches it off and on; a wrong type is refused."""
    from hexapod_msgs.msg import ValveCommand
    from hexapod_ros import topics
    from hexapod_ros.stamps import stamp_ns

    h, proc, log = controller('-p', 'clock_mode:=realtime', '-p', 'mode:=ncfs')
    st = dict(stroke=np.full((1, 6), 0.25), P1=np.full((1, 6), 1.2e6), P2=np.full((1, 6), 8e5),
              F=np.full((1, 6), 3e3), Ps=np.full(1, 2e6))
    rf = dict(stroke=np.full((1, 6), 0.25), vel=np.zeros((1, 6)), acc=np.zeros((1, 6)), jerk=np.zeros((1, 6)))
    sent = {}
    state = {'k': 0, 'offset': -1.0}

    def tick():
        k = state['k'] = state['k'] + 1
        ns = time.time_ns()
        r = _ref_msg(0, rf)
        r.header.stamp.sec, r.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        h.ref_pub.publish(r)
        m = _state_msg(0, st, stamp_ns=time.time_ns())
        m.sequence = k
        m.command_offset_s = state['offset']
        sent[k] = stamp_ns(m.header.stamp)
        h.ls_pub.publish(m)

    round_trip = []
    h.node.create_subscription(
        ValveCommand, topics.VALVE_COMMAND,
        lambda c: round_trip.append(1e-9 * (time.time_ns() - sent[c.sequence])) if c.sequence in sent else None,
        10)
    h.node.create_timer(DT, tick)

    def estimate():
        vals = [_diag_value(d, 'command_delay_estimate_ms') for d in h.diags[-1:]]
        return float(vals[0]) if vals and vals[0] is not None else 0.0

    h.wait(lambda: estimate() > 0.0, timeout_s=10.0, what='a delay estimate in the diagnostics')
    est_ms = estimate()
    rt_ms, rt_p5_ms = 1e3 * float(np.median(round_trip)), 1e3 * float(np.percentile(round_trip, 5))
    print(f'delay estimate {est_ms:.3f} ms, round trip measured by the test {rt_ms:.3f} ms '
          f'(p5 {rt_p5_ms:.3f} ms, {len(round_trip)} commands)')
    assert 0.0 < est_ms < 2.0
    # the round trip includes this process's own receive latency: on a loaded machine its
    # median grows with the test's backlog (once 19 ms against a 0.68 ms estimate), its
    # fast tail stays the transport's
    assert 0.25 * rt_p5_ms < est_ms < 4.0 * rt_ms, (est_ms, rt_p5_ms, rt_ms)
    assert _diag_value(h.diags[-1], 'command_delay_source') == 'own clock'
    state['offset'] = 7.1e-4      # the plant's measurement, when it reports one
    h.wait(lambda: _diag_value(h.diags[-1], 'command_delay_source') == 'plant', timeout_s=10.0,
           what="the plant's measured delay taken")
    assert estimate() == pytest.approx(0.71, abs=1e-9)
    state['offset'] = math.nan    # refused, back to the own clock
    h.wait(lambda: _diag_value(h.diags[-1], 'command_delay_source') == 'own clock', timeout_s=10.0,
           what='the own-clock estimate again')
    assert _diag_value(h.diags[-1], 'delay_compensation') == 'True'
    assert h.set_param('realtime.delay_compensation', False).successful
    assert not h.set_param('realtime.delay_compensation', 'yes').successful
    n = len(h.diags)
    h.wait(lambda: len(h.diags) > n, timeout_s=5.0, what='diagnostics after the switch')
    assert _diag_value(h.diags[-1], 'delay_compensation') == 'False'
    assert h.set_param('realtime.delay_compensation', True).successful
    assert 'delay compensation off' in log.read_text()
    assert proc.poll() is None


def _diag_value(arr, key):
    for st in arr.status:
        for kv in st.values:
            if kv.key == key:
                return kv.value
    return None


@pytest.mark.parametrize('arg, needle', [('ncfs.lambda_1_s:=0.0', 'ncfs.lambda_1_s must be > 0'),
                                         ('ncfs.lambda_1_s:=-1.0', 'ncfs.lambda_1_s'),
                                         ('pid.kp_v_per_m:=5', 'pid.kp_v_per_m'),
                                         ('mode:=lqr', 'ncfs, ncfo, pid'),
                                         ('clock_mode:=sometimes', 'realtime, lockstep'),
                                         ('controllers_file:=/nonexistent.yaml', 'nonexistent'),
                                         ('realtime.reference_timeout_s:=0.05',
                                          'must not exceed max_reference_shift_s')])
def test_invalid_startup_parameters_exit_with_reason(ros_env, arg, needle):
    import subprocess

    res = subprocess.run([str(installed_executable('hexapod_control', 'controller_node')), '--ros-args', '-p', arg],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 1, res.stdout + res.stderr
    assert 'cannot start' in res.stderr and needle in res.stderr, res.stdout + res.stderr
    assert 'Traceback' not in res.stderr


@pytest.mark.parametrize('value', ['0', 'high'])
def test_a_bad_sched_fifo_option_exits_with_reason(ros_env, value):
    """hexapod_ros.spin.run, which every node's main() calls, refuses the option before
    anything starts."""
    import subprocess

    res = subprocess.run([str(installed_executable('hexapod_control', 'controller_node')), '--sched-fifo', value,
                          '--ros-args', '-p', 'mode:=pid'], env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"cannot start: --sched-fifo must be an integer in 1..99, got '{value}'" in res.stderr, res.stderr
    assert 'Traceback' not in res.stderr


def test_scenario_gains_and_run_info(controller):
    """scenario_file: the variant's gains as the offline simulator builds them; run_info."""
    import json

    from std_msgs.msg import String

    from hexapod_ros import topics
    from hexapod_ros.qos import LATCHED_QOS

    scenario = REPO / 'config' / 'scenarios' / 'paper_sim.yaml'
    h, proc, log = controller('-p', 'clock_mode:=lockstep', '-p', 'mode:=ncfs',
                              '-p', f'scenario_file:={scenario}', '-p', 'scenario_variant:=ncfs_paper_gains')
    infos = []
    h.node.create_subscription(String, topics.RUN_INFO, lambda m: infos.append(json.loads(m.data)), LATCHED_QOS)
    h.wait(lambda: infos, what='run_info (latched)')
    info = infos[-1]
    assert info['scenario'] == 'paper_sim' and info['controller'] == 'ncfs_paper_gains'
    assert info['control_period_s'] == DT and 'disturbance_onset_s' not in info   # the plant's part
    assert len(info['theta_min']) == 4 and len(info['theta_max']) == 4
    assert h.get_param('ncfs.switching_gain_m_s3') == 1.2 and h.get_param('ncfs.boundary_layer_m_s2') == 0.1
    assert h.set_param('mode', 'pid').successful
    h.wait(lambda: infos[-1]['controller'] == 'pid', what='run_info after the switch')
    assert proc.poll() is None
