"""Benchmark of the whole node graph (scripts/bench.sh graph): one JSON line.

Measured in the same run, side by side:

* lockstep: real-time factor of the graph (scripts/graph.sh, lockstep, paper_sim with
  NCFS for ``--lockstep-s`` simulated seconds), the offline simulator's on the same
  scenario and span, and the floor set by DDS itself: a bare rclpy ping-pong between
  two processes with LegState/ValveCommand-sized messages (the plant <-> controller
  round trip every lockstep step needs), as steps per second -> real-time factor.
* realtime: the controller's period error p50/p99/max and overruns (from
  ControllerStatus), the sensor-to-command latency p50/p99 (LegState publish at the
  plant -> ValveCommand arrival at the plant, steady clock, from the plant's
  diagnostics), beside a bare rclpy 500 Hz timer's period error under the same
  executor in its own process and the bare transport of the two hops (the paced
  ping-pong's inbound + return p50: the latency with a controller that takes no
  time); and the tracking error (max/p99 over legs and steps of
  ControllerStatus.tracking_error_m, after a 2.5 s warm-up past the start ramp) beside
  the offline simulator's (= the lockstep graph's) over the same span of the scenario.
  ``--realtime-controller`` picks the law (default ncfs).  Beside the measured
  sample-to-command delay (the plant's command arrival offsets, p50) the controller's
  own estimate of it, which the sliding-mode laws compensate
  (``realtime.delay_compensation``; ``--no-delay-compensation`` switches it off
  through the parameter service before the measurement, for comparison).

Targets (issue 5): lockstep >= 3x real time; latency p99 <= 0.5 ms on an idle machine;
realtime at 500 Hz within 1 %, under 1 % overruns, tracking error within 2x lockstep.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _child_env(domain: int) -> dict:
    from hexapod_ros.dds import PROFILE_FILE, localhost_env
    env = localhost_env(os.environ, ROOT / 'config' / PROFILE_FILE)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['PYTHONUNBUFFERED'] = '1'
    return env


# ---------------------------------------------------------------------------------
# Bare rclpy floors
# ---------------------------------------------------------------------------------
_ECHO = r'''
import time
import rclpy
from hexapod_msgs.msg import LegState, ValveCommand
from hexapod_ros.qos import STEP_QOS
from hexapod_ros.spin import make_executor, spin_until_shutdown
from rclpy.executors import ExternalShutdownException
rclpy.init()
node = rclpy.create_node('bench_echo')
pub = node.create_publisher(ValveCommand, '/bench/cmd', STEP_QOS)
def cb(m):
    # stamp = the LegState's arrival here (wall clock), so the sender splits the round trip
    c = ValveCommand(); c.sequence = m.sequence
    c.header.stamp.sec, c.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
    pub.publish(c)
node.create_subscription(LegState, '/bench/state', cb, STEP_QOS)
ex = make_executor('events'); ex.add_node(node)
try:
    spin_until_shutdown(ex)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
'''

_TIMER = r'''
import json, sys, time
import rclpy
from rclpy.clock import Clock, ClockType
from hexapod_ros.spin import make_executor
rclpy.init()
node = rclpy.create_node('bench_timer')
stamps = []
n = int(sys.argv[1])
def cb():
    stamps.append(time.perf_counter())
node.create_timer(0.002, cb, clock=Clock(clock_type=ClockType.STEADY_TIME))
ex = make_executor(sys.argv[2]); ex.add_node(node)
while len(stamps) < n:
    ex.spin_once(timeout_sec=0.1)
import numpy as np
err = np.abs(np.diff(stamps) - 0.002)
print(json.dumps({'p50_ms': 1e3 * float(np.percentile(err, 50)), 'p99_ms': 1e3 * float(np.percentile(err, 99)),
                  'max_ms': 1e3 * float(err.max())}))
'''


def ping_pong_floor(domain: int, n: int = 3000, paced_n: int = 2500) -> dict:
    """Round trips per second between two rclpy processes (EventsExecutor both sides),
    back to back; then the same exchange paced at 500 Hz by a timer with full-size
    LegStates stamped at publication, split into the inbound (LegState) and the return
    (ValveCommand) hop on the wall clock: the realtime latency's transport floor."""
    import rclpy
    from rclpy.context import Context

    from hexapod_msgs.msg import LegState, ValveCommand
    from hexapod_ros.qos import STEP_QOS

    echo = subprocess.Popen([sys.executable, '-c', _ECHO], env=_child_env(domain),
                            start_new_session=True)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('bench_ping', context=ctx)
        pub = node.create_publisher(LegState, '/bench/state', STEP_QOS)
        got = []
        node.create_subscription(ValveCommand, '/bench/cmd', lambda m: got.append(m.sequence), STEP_QOS)
        from rclpy.experimental import EventsExecutor
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + 30
        while (pub.get_subscription_count() == 0 or node.count_publishers('/bench/cmd') == 0):
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError('ping-pong echo never matched')
        time.sleep(0.5)
        rtts = []
        for k in range(n):
            t0 = time.perf_counter()
            pub.publish(LegState(sequence=k))
            while not got or got[-1] != k:
                ex.spin_once(timeout_sec=1.0)
            rtts.append(time.perf_counter() - t0)
        rtt = np.array(rtts[100:])
        result = {'round_trip_p50_ms': 1e3 * float(np.median(rtt)),
                  'round_trip_p99_ms': 1e3 * float(np.percentile(rtt, 99)),
                  'steps_per_s': float(1.0 / rtt.mean()),
                  'real_time_factor': float(1.0 / rtt.mean() * 0.002)}
        result.update(_paced_hops(ex, node, pub, paced_n))
        return result
    finally:
        ctx.try_shutdown()
        echo.send_signal(signal.SIGINT)
        try:
            echo.wait(timeout=10)
        except subprocess.TimeoutExpired:
            echo.kill()


def _paced_hops(ex, node, pub, n: int) -> dict:
    from rclpy.clock import Clock, ClockType

    from hexapod_msgs.msg import LegState, ValveCommand
    from hexapod_ros.qos import STEP_QOS
    from hexapod_ros.stamps import stamp_ns

    msg = LegState()
    for name in ('stroke_m', 'cap_pressure_pa', 'rod_pressure_pa', 'load_force_n'):
        setattr(msg, name, np.full(6, 1.0))
    sent, hops = {}, []
    k0 = 10_000_000            # above the back-to-back exchange's sequences

    def tick():
        k = k0 + len(sent)
        msg.sequence = k
        sent[k] = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(sent[k], 1_000_000_000)
        pub.publish(msg)

    def on_reply(c):
        if c.sequence in sent:
            echoed = stamp_ns(c.header.stamp)
            hops.append((echoed - sent[c.sequence], time.time_ns() - echoed))

    node.create_subscription(ValveCommand, '/bench/cmd', on_reply, STEP_QOS)
    timer = node.create_timer(0.002, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    deadline = time.monotonic() + 60
    while len(hops) < n and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)
    timer.cancel()
    h = 1e-6 * np.array(hops[100:], dtype=float)
    return {'paced_inbound_p50_ms': float(np.median(h[:, 0])),
            'paced_inbound_p99_ms': float(np.percentile(h[:, 0], 99)),
            'paced_return_p50_ms': float(np.median(h[:, 1])),
            'paced_return_p99_ms': float(np.percentile(h[:, 1], 99))}


def bare_timer(domain: int, executor: str, n: int = 5000) -> dict:
    out = subprocess.run([sys.executable, '-c', _TIMER, str(n), executor], env=_child_env(domain),
                         capture_output=True, text=True, timeout=120)
    if out.returncode:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------
# The graph
# ---------------------------------------------------------------------------------
def graph_lockstep(domain: int, duration_s: float, workdir: pathlib.Path) -> dict:
    env = _child_env(domain)
    t0 = time.perf_counter()
    out = subprocess.run(['bash', str(ROOT / 'scripts' / 'graph.sh'), '--mode', 'lockstep',
                          '--controller', 'ncfs', '--scenario', 'paper_sim', '--duration', str(duration_s),
                          '--log-dir', str(workdir / 'lockstep_logs')],
                         env=env, capture_output=True, text=True, timeout=600 + 20 * duration_s)
    wall = time.perf_counter() - t0
    if out.returncode:
        raise RuntimeError(f'graph.sh failed: {out.stderr[-2000:]}')
    # The start gate and process start-up are not simulation: take them out using the
    # plant log's timestamps of step 0 and of the end.
    log = (workdir / 'lockstep_logs' / 'plant_node.log').read_text().splitlines()
    t_start = t_end = None
    for line in log:
        if 'publishing step 0' in line:
            t_start = float(line.split('[')[2].split(']')[0])
        if 'duration reached' in line:
            t_end = float(line.split('[')[2].split(']')[0])
    if t_start is None or t_end is None:
        raise RuntimeError('plant log lacks start/end lines')
    return {'sim_s': duration_s, 'wall_s_total': wall, 'wall_s_stepping': t_end - t_start,
            'real_time_factor': duration_s / (t_end - t_start)}


WARMUP_S = 2.5     # realtime statistics start after the reference's 2 s start-up ramp


def offline(duration_s: float, controller: str = 'ncfs') -> dict:
    """The offline simulator (= the lockstep graph, step for step) over duration_s; its
    max leg error over the window the realtime run measures, [WARMUP_S, WARMUP_S + s]."""
    import yaml

    from hexapod_control.simulate import run_scenario

    scenario = yaml.safe_load((ROOT / 'config' / 'scenarios' / 'paper_sim.yaml').read_text())
    record, wall = run_scenario(scenario, controller, duration_s=duration_s + WARMUP_S)
    m = record.t_s >= WARMUP_S
    err = np.abs(record.stroke_measured_m[m] - record.stroke_desired_m[m]).max(axis=1)
    return {'sim_s': duration_s + WARMUP_S, 'wall_s': wall,
            'real_time_factor': (duration_s + WARMUP_S) / wall, 'controller': controller,
            'leg_error_max_mm': 1e3 * float(err.max()), 'leg_error_p99_mm': 1e3 * float(np.percentile(err, 99))}


# A participant joining the running graph, as a user's `ros2 topic echo` from a shell
# with ROS's own LOCALHOST setting (Fast-DDS shared memory on) would: like
# `ros2 topic echo`, it takes the publishers' durability (transient-local if they all
# offer it: it then gets their history).
_JOINER = r'''
import sys, time
import rclpy
from rclpy.qos import DurabilityPolicy
from hexapod_msgs.msg import LegState
from hexapod_ros.qos import VOLATILE_STEP_QOS, STEP_QOS
rclpy.init()
node = rclpy.create_node('bench_joiner_' + sys.argv[1])
give_up = time.monotonic() + 2.0
while not node.get_publishers_info_by_topic('/hexapod/leg_state') and time.monotonic() < give_up:
    rclpy.spin_once(node, timeout_sec=0.05)
offered = [i.qos_profile.durability for i in node.get_publishers_info_by_topic('/hexapod/leg_state')]
latched = bool(offered) and all(d == DurabilityPolicy.TRANSIENT_LOCAL for d in offered)
node.create_subscription(LegState, '/hexapod/leg_state', lambda m: None, STEP_QOS if latched else VOLATILE_STEP_QOS)
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
node.destroy_node()
rclpy.shutdown()
'''


def graph_realtime(domain: int, duration_s: float, workdir: pathlib.Path, controller: str = 'ncfs',
                   delay_compensation: bool = True, joiners: int = 0, shared_memory: bool = False) -> dict:
    """Run the realtime graph and collect ControllerStatus timing, tracking error, plant
    latency and arrival offsets, and the controller's delay estimate.

    ``joiners`` participants join the domain one by one during the measurement (each for
    4 s); ``shared_memory`` runs the graph with ROS's LOCALHOST setting instead of
    ``config/fastdds_localhost.xml`` (the comparison for the joiners)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context

    from hexapod_msgs.msg import ControllerStatus
    from hexapod_ros.qos import VOLATILE_STEP_QOS

    from hexapod_ros.dds import ros_localhost_env

    env = _child_env(domain)
    if shared_memory:
        env = ros_localhost_env(env)
    # This listener joins the domain before the graph starts: a participant joining a
    # running graph can still cost it a few-ms gap (README; --joiners measures that on
    # purpose), which would put the listener's own discovery into the measurement.
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    status, lat50, lat99, offset50, estimate = [], [], [], [], []
    proc, joined = None, []
    try:
        node = rclpy.create_node('bench_listener', context=ctx)
        node.create_subscription(ControllerStatus, '/hexapod/controller/status',
                                 lambda m: status.append((m.period_s, m.compute_time_s, m.overruns,
                                                          m.safe_state,
                                                          float(np.abs(m.tracking_error_m).max()))),
                                 VOLATILE_STEP_QOS)

        def on_diag(arr):
            for st in arr.status:
                if 'plant' in st.name:
                    kv = {v.key: v.value for v in st.values}
                    if 'command_latency_p50_ms' in kv:
                        lat50.append(float(kv['command_latency_p50_ms']))
                        lat99.append(float(kv['command_latency_p99_ms']))
                    if 'command_offset_p50_ms' in kv:
                        offset50.append(float(kv['command_offset_p50_ms']))
                elif 'controller' in st.name:
                    kv = {v.key: v.value for v in st.values}
                    if 'command_delay_estimate_ms' in kv:
                        estimate.append([float(kv[k]) for k in ('command_delay_estimate_ms',
                                                                'sample_to_receive_p50_ms',
                                                                'sample_to_publish_p50_ms')])
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        from rclpy.executors import SingleThreadedExecutor
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        settle = time.monotonic() + 1.0
        while time.monotonic() < settle:
            ex.spin_once(timeout_sec=0.05)
        proc = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'graph.sh'), '--mode', 'realtime',
                                 '--controller', controller, '--scenario', 'paper_sim',
                                 '--log-dir', str(workdir / f'realtime_logs_{controller}_j{joiners}'
                                                  f'{"_shm" if shared_memory else ""}'
                                                  f'{"" if delay_compensation else "_nocomp"}')],
                                env=env, start_new_session=True)
        deadline = time.monotonic() + 60
        if not delay_compensation:
            from rclpy.parameter import Parameter
            from rclpy.parameter_client import AsyncParameterClient
            client = AsyncParameterClient(node, '/controller_node')
            while not client.services_are_ready():
                ex.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline:
                    raise RuntimeError('controller_node parameter service not up')
            fut = client.set_parameters([Parameter('realtime.delay_compensation', value=False)])
            ex.spin_until_future_complete(fut, timeout_sec=10.0)
            if not (fut.done() and fut.result().results[0].successful):
                raise RuntimeError('could not switch the delay compensation off')
        while len(status) < WARMUP_S / 0.002:   # warm-up: the graph is up and past the ramp
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError('realtime graph never produced controller status')
        for series in (status, lat50, lat99, offset50, estimate):
            series.clear()
        t0 = time.monotonic()
        t_end = t0 + duration_s
        join_at = [t0 + (i + 1) * duration_s / (joiners + 1) for i in range(joiners)]
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
            if join_at and time.monotonic() >= join_at[0]:
                join_at.pop(0)
                joined.append(subprocess.Popen([sys.executable, '-c', _JOINER, str(len(joined)), '4.0'],
                                               env=ros_localhost_env(env)))
    finally:
        for j in joined:
            try:
                j.wait(timeout=10)
            except subprocess.TimeoutExpired:
                j.kill()
        ctx.try_shutdown()
        if proc is not None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
    a = np.array(status)
    err = np.abs(a[:, 0] - 0.002)
    return {'steps': int(len(a)), 'period_error_p50_ms': 1e3 * float(np.percentile(err, 50)),
            'period_error_p99_ms': 1e3 * float(np.percentile(err, 99)),
            'period_error_max_ms': 1e3 * float(err.max()),
            'mean_rate_hz': float(1.0 / a[:, 0].mean()),
            'compute_p50_ms': 1e3 * float(np.percentile(a[:, 1], 50)),
            'overrun_fraction': float((a[-1, 2] - a[0, 2]) / max(len(a), 1)),
            'safe_state_fraction': float(a[:, 3].mean()),
            'controller': controller,
            'leg_error_max_mm': 1e3 * float(a[a[:, 3] == 0, 4].max()),
            'leg_error_p99_mm': 1e3 * float(np.percentile(a[a[:, 3] == 0, 4], 99)),
            'sensor_to_command_latency_p50_ms': float(np.median(lat50)) if lat50 else None,
            'sensor_to_command_latency_p99_ms': float(np.median(lat99)) if lat99 else None,
            'command_arrival_offset_p50_ms': float(np.median(offset50)) if offset50 else None,
            **dict(zip(('controller_delay_estimate_ms', 'controller_sample_to_receive_p50_ms',
                        'controller_sample_to_publish_p50_ms'),
                       np.median(estimate, axis=0).tolist() if estimate else (None, None, None))),
            'delay_compensation': delay_compensation,
            'joiners': joiners, 'dds': 'ros_localhost_shared_memory' if shared_memory else 'fastdds_localhost.xml'}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--lockstep-s', type=float, default=10.0)
    ap.add_argument('--realtime-s', type=float, default=20.0)
    ap.add_argument('--domain', type=int, default=77)
    ap.add_argument('--realtime-controller', default='ncfs', choices=('ncfs', 'ncfo', 'pid'))
    ap.add_argument('--no-delay-compensation', action='store_true',
                    help='realtime: the controller does not compensate its sample-to-command delay')
    ap.add_argument('--joiners', type=int, default=0,
                    help='also run the realtime graph with this many participants joining mid-run, '
                         'with config/fastdds_localhost.xml and with ROS LOCALHOST (shared memory)')
    args = ap.parse_args(argv)
    os.environ.update(_child_env(args.domain))   # this process's own listeners too
    work = pathlib.Path(tempfile.mkdtemp(prefix='hexapod-bench-graph-'))
    result = {'bench': 'graph', 'machine_cpus': os.cpu_count(),
              'load_avg_1min': os.getloadavg()[0]}
    result['ping_pong_floor'] = ping_pong_floor(args.domain)
    result['lockstep_graph'] = graph_lockstep(args.domain, args.lockstep_s, work)
    result['offline_simulator'] = offline(args.lockstep_s)
    rc = args.realtime_controller
    result['offline_realtime_window'] = offline(args.realtime_s, rc)
    result['bare_timer_events'] = bare_timer(args.domain, 'events')
    result['bare_timer_single'] = bare_timer(args.domain, 'single')
    result['realtime_graph'] = graph_realtime(args.domain, args.realtime_s, work, rc,
                                              not args.no_delay_compensation)
    rt = result['realtime_graph']
    rt['leg_error_max_vs_lockstep'] = rt['leg_error_max_mm'] / result['offline_realtime_window']['leg_error_max_mm']
    pp = result['ping_pong_floor']
    rt['bare_transport_p50_ms'] = pp['paced_inbound_p50_ms'] + pp['paced_return_p50_ms']   # the latency's floor
    result['targets'] = {
        'lockstep_rtf_min': 3.0,
        'lockstep_rtf_met': result['lockstep_graph']['real_time_factor'] >= 3.0,
        'latency_p99_ms_max': 0.5,
        'latency_p99_met': (rt['sensor_to_command_latency_p99_ms'] is not None
                            and rt['sensor_to_command_latency_p99_ms'] <= 0.5),
        'realtime_error_vs_lockstep_max': 2.0,
        'realtime_error_met': rt['leg_error_max_vs_lockstep'] <= 2.0,
        'realtime_rate_within_1pct': abs(rt['mean_rate_hz'] / 500.0 - 1.0) <= 0.01,
        'realtime_overruns_below_1pct': rt['overrun_fraction'] < 0.01}
    if args.joiners > 0:
        for key, shm in (('realtime_graph_joiners', False), ('realtime_graph_joiners_shared_memory', True)):
            r = graph_realtime(args.domain, args.realtime_s, work, rc, not args.no_delay_compensation,
                               joiners=args.joiners, shared_memory=shm)
            r['leg_error_max_vs_lockstep'] = r['leg_error_max_mm'] / result['offline_realtime_window']['leg_error_max_mm']
            result[key] = r
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
