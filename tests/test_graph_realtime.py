"""System test: the realtime graph (scripts/graph.sh --mode realtime) as a user runs it.

One graph, several checks in sequence (starting a realtime graph costs seconds):

1. 20 s of closed-loop tracking: the controller steps at 500 Hz within 2 %, and away
   from its safe states (a stall of this VM trips the watchdog, as designed) its error
   is within 5x the lockstep run's over the same steps (hexapod_testing: the bounds and
   why they hold). The figures go to the test's output; scripts/bench.sh graph measures
   them on a quiet machine.
2. ``mode`` switched (ncfs -> pid) through the parameter service: the valve commands change
   controller without a jump; an invalid mode is refused with a reason.
3. The watchdog: the plant process is stopped (SIGSTOP), the controller goes to its
   safe state and says why; the plant continues (SIGCONT), the controller resumes.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time

import numpy as np
import pytest

from hexapod_bringup.graph import end_session
from hexapod_testing import (ERROR_VS_LOCKSTEP_MAX, PERIOD_S, RATE_TOLERANCE, REPO, error_vs_lockstep, settled,
                             spin_for, spin_until)

pytestmark = [pytest.mark.dds, pytest.mark.system, pytest.mark.realtime, pytest.mark.realtime_graph]

# The graph starts with NCFS, the paper's law (with its sample-to-command delay
# compensated, realtime.delay_compensation), and switches to the PID. The blend into a
# sliding-mode law is checked over DDS by tests/test_controller_node.py.
START, SWITCH_TO = 'ncfs', 'pid'
# paper_sim without the adaptation test: the switch comes ~45 s into the run, and from 40 s
# on paper_sim's adaptation test drives NCFS into saturation (docs/FINDINGS.md), which would be the
# "before" of the switch.
SCENARIO = 'paper_sim_nominal'


def _plant_pid(pgid: int) -> int:
    out = subprocess.run(['pgrep', '-g', str(pgid), '-f', 'plant_node'], capture_output=True, text=True)
    pids = [int(p) for p in out.stdout.split()]
    if not pids:
        raise AssertionError('plant_node process not found')
    return max(pids)   # the python process (the highest pid in a ros2-run/exec chain)


class _Listener:
    def __init__(self, ctx):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor

        from hexapod_msgs.msg import ControllerStatus, ValveCommand
        from hexapod_ros import topics
        from hexapod_ros.qos import VOLATILE_STEP_QOS

        self.node = rclpy.create_node('realtime_graph_test', context=ctx)
        self.status, self.cmds, self.counters = [], [], []
        self._param_cli = self.node.create_client(SetParameters, '/controller_node/set_parameters')
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, 50)
        self.node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS,
                                      lambda m: self.status.append((time.monotonic(), m)), VOLATILE_STEP_QOS)
        self.node.create_subscription(ValveCommand, topics.VALVE_COMMAND,
                                      lambda m: self.cmds.append((time.monotonic(), m)), VOLATILE_STEP_QOS)
        # (not rclpy's EventsExecutor: with it this client's calls got no reply in 3 of 3
        # runs; the statuses this executor loses are not counted on, see the test)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)

    def _on_diagnostics(self, arr):
        for st in arr.status:
            if st.name.endswith('controller'):
                values = {kv.key: kv.value for kv in st.values}
                if 'steps' in values:
                    stamp = arr.header.stamp.sec + 1e-9 * arr.header.stamp.nanosec
                    self.counters.append((stamp, values))

    def spin_for(self, seconds: float, until=None):
        spin_for(self.ex, seconds, until)

    def spin_until(self, cond, timeout_s: float, what: str):
        spin_until(self.ex, cond, timeout_s, what, 0.01)

    def set_mode(self, value: str):
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        cli = self._param_cli
        self.spin_until(cli.service_is_ready, 20, 'parameter service')
        req = SetParameters.Request(parameters=[Parameter(
            name='mode', value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))])
        # service_is_ready() means the request's path is matched, not the reply's: a reply
        # sent before the server's reply writer matched this client is lost (seen here: no
        # reply in 20 s). Setting a mode is idempotent, so the request is sent again.
        for _ in range(5):
            fut = cli.call_async(req)
            self.spin_for(4.0, until=fut.done)
            if fut.done():
                return fut.result().results[0]
            cli.remove_pending_request(fut)
        raise AssertionError('no set_parameters reply to 5 requests in 20 s')

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def test_realtime_graph_tracks_switches_and_recovers(rclpy_context, ros_env, tmp_path):
    import yaml

    from hexapod_tools.simulate import run_scenario

    logs = tmp_path / 'logs'
    graph = subprocess.Popen(['bash', str(REPO / 'scripts' / 'graph.sh'), '--mode', 'realtime',
                              '--scenario', SCENARIO, '--controller', START, '--log-dir', str(logs)],
                             env=ros_env, start_new_session=True,
                             stdout=open(tmp_path / 'graph.out', 'w'), stderr=subprocess.STDOUT)
    lis = _Listener(rclpy_context)
    try:
        lis.spin_until(lambda: sum(not m.safe_state for _, m in lis.status) > 500, 60,
                       'the controller running out of its safe state')
        # --- 1. tracking for 20 s -------------------------------------------------
        lis.status.clear()
        lis.spin_until(lambda: lis.counters, 5, 'the controller\'s diagnostics')
        c0 = lis.counters[-1]
        lis.spin_for(20.0)
        c1 = lis.counters[-1]
        st = [m for _, m in lis.status]
        # Rate, safe fraction and overruns from the controller's own counters (its
        # /diagnostics, stamped by the node): this listener may lose statuses when starved.
        steps = int(c1[1]['steps']) - int(c0[1]['steps'])
        rate_hz = steps / (c1[0] - c0[0])
        safe = (int(c1[1]['safe_steps']) - int(c0[1]['safe_steps'])) / steps
        overruns = st[-1].overruns - st[0].overruns
        print(f'\n[realtime] this listener received {len(st)} of the controller\'s {steps} statuses')
        stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in st if not m.safe_state])
        err = np.array([m.tracking_error_m for m in st if not m.safe_state])
        realtime_max_err = float(np.abs(err).max())
        leg_err = np.abs(err).max(axis=1)
        t_max_s = float(stamps[int(np.argmax(leg_err))] - stamps[0])
        above_s = float(np.sum(leg_err > 0.5e-3)) * PERIOD_S
        # the loop's own error: the steps away from any safe state (and any status this
        # listener missed), against the lockstep run's over the same steps
        seqs = np.array([m.sequence for m in st])
        # a gap in what this listener received hides a safe episode only if the controller
        # counted more safe steps (from before the window to after it) than arrived here
        n_counts = len(lis.counters)
        lis.spin_until(lambda: len(lis.counters) > n_counts, 3, 'the controller\'s diagnostics after the window')
        c2 = lis.counters[-1]
        counted_safe = int(c2[1]['safe_steps']) - int(c0[1]['safe_steps'])
        received_safe = sum(m.safe_state for m in st
                            if c0[0] <= m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec <= c2[0])
        away = settled(seqs, [m.safe_state for m in st], gaps_may_hide_safe=counted_safe > received_safe)
        scenario = yaml.safe_load((REPO / 'config' / 'scenarios' / f'{SCENARIO}.yaml').read_text())
        offline, _ = run_scenario(scenario, START, duration_s=(int(seqs.max()) + 10) * PERIOD_S)
        clean_s = float(away.sum()) * PERIOD_S
        rt_err = lk_err = ratio = float('nan')
        if away.any():
            rt_err, lk_err, ratio = error_vs_lockstep(seqs[away], np.array([m.tracking_error_m for m in st])[away],
                                                      offline)
        print(f'[realtime] rate {rate_hz:.2f} Hz ({100 * (rate_hz / 500 - 1):+.2f} %), overruns '
              f'{overruns}/{steps} ({100 * overruns / steps:.2f} %), safe-state fraction {safe:.4f}; '
              f'max leg error {1e3 * realtime_max_err:.3f} mm (at {t_max_s:.2f} s of 20, {above_s:.2f} s above '
              f'0.5 mm); safe steps counted {counted_safe}, received {received_safe}; away from safe states '
              f'({clean_s:.1f} s of {len(st) * PERIOD_S:.1f} received) '
              f'{1e3 * rt_err:.4f} mm vs lockstep {1e3 * lk_err:.4f} mm over the same steps (x{ratio:.2f})')
        assert abs(rate_hz / 500.0 - 1.0) <= RATE_TOLERANCE, f'the controller stepped at {rate_hz:.1f} Hz'
        assert safe < 0.2, 'the controller spent most of the run in its safe state'
        assert clean_s >= 5.0, f'only {clean_s:.1f} s of the 20 s away from a safe state (or a missed status)'
        assert ratio <= ERROR_VS_LOCKSTEP_MAX, \
            f'realtime error {1e3 * rt_err:.4f} mm, {ratio:.2f} x the lockstep run\'s {1e3 * lk_err:.4f} mm'

        # --- 2. mode switch through the parameter service -------------------------
        bad = lis.set_mode('lqr')
        assert not bad.successful and 'ncfs' in bad.reason and 'pid' in bad.reason
        lis.cmds.clear()
        lis.spin_for(0.5)
        t_switch = time.monotonic()
        ok = lis.set_mode(SWITCH_TO)
        assert ok.successful, ok.reason
        lis.spin_until(lambda: sum(t > t_switch and m.controller == SWITCH_TO for t, m in lis.cmds) > 50,
                       10, f'{SWITCH_TO} commands after the switch')
        before = [m for t, m in lis.cmds if t < t_switch and m.controller == START]
        after = [m for t, m in lis.cmds if t > t_switch and m.controller == SWITCH_TO]
        labels = sorted({(m.controller, t > t_switch) for t, m in lis.cmds})
        assert before and after, f'commands did not change controller: {labels}'
        seq = [m for _, m in lis.cmds if m.controller in (START, SWITCH_TO)]
        u = np.array([m.input for m in seq])
        # per sampled period: a stalled loop or this listener may skip sequences, and over
        # g periods the law's input moves g times as far
        gap = np.maximum(np.diff([m.sequence for m in seq]), 1)
        du = np.abs(np.diff(u, axis=0)).max(axis=1)
        k = next(i for i, m in enumerate(seq) if m.controller == SWITCH_TO)
        typical = (du / gap)[max(0, k - 200):k - 1].max()
        print(f'[realtime] switch {START}->{SWITCH_TO}: |du| at switch {du[k - 1]:.4f} V over '
              f'{gap[k - 1]} period(s), largest per period before {typical:.4f} V')
        # Into the PID the hand-over is exact (its integrator takes the last input): the
        # step at the switch is the law's own variation, bounded by 10 x the largest
        # per-period change before it times the periods between the two commands. Into a
        # sliding-mode law the blend (a linear ramp from the last input over
        # N = switch_blend_s / period steps) adds at most 2 u_max / N (the widest gap, spread).
        blend_step = 0.0 if SWITCH_TO == 'pid' else 2 * 10.0 / round(0.05 / 0.002)
        assert du[k - 1] <= blend_step + 10.0 * typical * gap[k - 1] + 1e-3, 'the valve command jumped at the switch'

        # --- 3. watchdog: stop the plant, then continue it ------------------------
        plant = _plant_pid(os.getpgid(graph.pid))
        os.kill(plant, signal.SIGSTOP)
        try:
            # (the first safe status may be a reference hiccup of the same moment, seen once
            # in a fresh-clone run: 'no fresh leg_reference for 6.8 ms'; the plant's own
            # watchdog reason must follow)
            lis.spin_until(lambda: lis.status and lis.status[-1][1].safe_state
                           and 'leg_state' in lis.status[-1][1].message, 10,
                           'safe state naming leg_state with the plant stopped')
            lis.spin_until(lambda: lis.cmds[-1][1].controller == 'safe', 5, 'a safe command')
            assert np.all(np.asarray(lis.cmds[-1][1].input) == 0.0)
        finally:
            os.kill(plant, signal.SIGCONT)
        lis.spin_until(lambda: sum(not m.safe_state for _, m in lis.status[-200:]) > 100, 20,
                       'recovery after the plant continues')
        assert graph.poll() is None, 'the graph died'
    finally:
        lis.close()
        end_session(graph)
    for f in logs.glob('*.log'):
        assert 'Traceback' not in f.read_text(), f'{f.name} raised:\n{f.read_text()[-3000:]}'
