"""Benchmark of the whole node graph (scripts/bench.sh graph): one JSON line.

Measured in the same run (paper_sim; realtime law ``--realtime-controller``, default ncfs), one key family a line:

* ping_pong_floor: bare rclpy ping-pong, 2 processes: round trip p50/p99, RTF; paced 500 Hz: hops, two-hop p50/p99
* lockstep_graph: graph.sh --mode lockstep, ncfs, ``--lockstep-s`` simulated s: real-time factor of the stepping
* offline_simulator: the offline simulator over the same span: wall time, real-time factor
* offline_realtime_window: offline (= lockstep) leg error max/p99 over the realtime window [2.5 s, 2.5 s + span]
* bare_timer_events/_single: a bare rclpy 500 Hz steady timer's period error p50/p99/max per executor
* realtime_graph timing: controller period error p50/p99/max, rate, compute p50, overrun/safe-state fractions
* realtime_graph latency: sensor-to-command p50/p99, arrival offset, delay estimate; bare two-hop, p99 above bare
* realtime_graph tracking: leg error max/p99 after a 2.5 s warm-up, leg_error_max_vs_lockstep
* realtime_graph CPU: cpu_cores of graph.sh's session over the window (/proc), cpu_cores_by_process, SCHED_FIFO
* realtime_graph_no_rt: the same realtime run with ``--rt-priority off`` (``--skip-no-rt`` leaves it out)
* realtime_graph_views: ``--views-repeats`` N realtime runs with ``--markers --foxglove`` and a Foxglove
  client subscribed to every channel, each followed by one without (realtime_graph_repeat); views_effect:
  overruns, period error, latency and safe-state fraction, the median of the runs with the views against
  the median of the N + 1 without (realtime_graph first), and whether the difference lies within the
  spread of the runs without (``--skip-views`` leaves them out)
* realtime_graph_joiners/_shared_memory (``--joiners N``): N participants join mid-run (fastdds xml / ROS LOCALHOST)
* ``--no-delay-compensation``: the realtime runs with realtime.delay_compensation off (parameter service)

Targets: lockstep RTF >= 3 and >= 0.5x the ping-pong floor's; latency p99 <= 0.5 ms (idle machine) and
<= 0.1 ms above the bare two-hop p99; realtime 500 Hz within 1 %, overruns < 1 %, leg error max <= 2x
lockstep (<= 1.5x without RT priority); realtime graph CPU <= 0.8 cores.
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

from hexapod_bringup.graph import end_session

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
            'paced_return_p99_ms': float(np.percentile(h[:, 1], 99)),
            # each sample's inbound + return: the round trip of a controller that takes no time
            'bare_two_hop_p50_ms': float(np.median(h.sum(axis=1))),
            'bare_two_hop_p99_ms': float(np.percentile(h.sum(axis=1), 99))}


def bare_timer(domain: int, executor: str, n: int = 5000) -> dict:
    out = subprocess.run([sys.executable, '-c', _TIMER, str(n), executor], env=_child_env(domain),
                         capture_output=True, text=True, timeout=120)
    if out.returncode:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------
# CPU of the graph's processes (/proc)
# ---------------------------------------------------------------------------------
def _session_cpu(sid: int) -> dict:
    """{(pid, start time): (name, utime + stime in clock ticks, SCHED_FIFO)} of every
    process of session ``sid`` (graph.sh runs in its own session: all its children)."""
    out = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            stat = pathlib.Path(f'/proc/{entry}/stat').read_text()
            # fields after "pid (comm)": [0] = field 3 (state), so field n is [n - 3]
            f = stat[stat.rindex(')') + 2:].split()
            if int(f[6 - 3]) != sid:
                continue
            argv = pathlib.Path(f'/proc/{entry}/cmdline').read_bytes().split(b'\0')
        except (OSError, ValueError, IndexError):
            continue      # gone meanwhile
        name = _exe_name([a.decode(errors='replace') for a in argv if a],
                         stat[stat.index('(') + 1:stat.rindex(')')])
        out[(int(entry), int(f[22 - 3]))] = (name, int(f[14 - 3]) + int(f[15 - 3]), int(f[41 - 3]) == 1)
    return out


def _exe_name(argv: list, comm: str) -> str:
    """The node executable's name from a command line, past interpreters (python, bash)
    and chrt: plant_node, graph.sh, ...; ``ros2 run PKG EXE`` -> 'ros2 run EXE'."""
    args = argv[:argv.index('--ros-args')] if '--ros-args' in argv else list(argv)
    while args:
        base = os.path.basename(args[0])
        if base == 'ros2' and 'run' in args[1:]:
            return 'ros2 run ' + os.path.basename(args[-1])     # ros2 run [--prefix P] PKG EXE
        if not (base.startswith('python') or base in ('chrt', 'bash', 'sh')):
            return base
        args = args[1:]
        while args and (args[0].startswith('-') or args[0].isdigit()):   # options: -u, -f 50
            if args[0] in ('-c', '-m'):
                return f'{base} -c' if args[0] == '-c' else f'{base} -m {" ".join(args[1:2])}'
            args = args[1:]
    return comm


def _cpu_cores(before: dict, after: dict, wall_s: float) -> dict:
    """Cores used between two _session_cpu snapshots: per-process deltas for processes
    present at both, from 0 for those started meanwhile (those that ended are lost)."""
    tick = os.sysconf('SC_CLK_TCK')
    by_name = {}
    for key, (name, ticks, _) in after.items():
        by_name[name] = by_name.get(name, 0) + ticks - (before[key][1] if key in before else 0)
    cores = {k: round(v / tick / wall_s, 4) for k, v in sorted(by_name.items())}
    return {'cpu_cores': round(sum(by_name.values()) / tick / wall_s, 4), 'cpu_cores_by_process': cores,
            'cpu_window_s': wall_s, 'cpu_processes': len(after),
            'sched_fifo_processes': sorted({name for name, _, fifo in after.values() if fifo})}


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

    from hexapod_tools.simulate import run_scenario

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
                   delay_compensation: bool = True, joiners: int = 0, shared_memory: bool = False,
                   rt_priority: str | None = None, views_port: int | None = None) -> dict:
    """Run the realtime graph and collect ControllerStatus timing, tracking error, plant
    latency and arrival offsets, and the controller's delay estimate.

    ``joiners`` participants join the domain one by one during the measurement (each for
    4 s); ``shared_memory`` runs the graph with ROS's LOCALHOST setting instead of
    ``config/fastdds_localhost.xml`` (the comparison for the joiners); ``rt_priority``
    (auto|off|N) is passed to graph.sh as ``--rt-priority`` (None: its default);
    ``views_port`` runs the graph with ``--markers --foxglove PORT`` and a client
    (:mod:`hexapod_tools.live_client`) subscribed to every channel over the window. The CPU
    of graph.sh's session (every graph process) over the measurement window, from /proc."""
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
    # running graph can still cost it a few-ms gap (docs/REALTIME.md; --joiners measures that on
    # purpose), which would put the listener's own discovery into the measurement.
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    status, lat50, lat99, offset50, estimate = [], [], [], [], []
    proc, joined, client = None, [], None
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
                                                  f'{"" if delay_compensation else "_nocomp"}'
                                                  f'{"" if rt_priority is None else "_rt" + rt_priority}'
                                                  f'{"" if views_port is None else "_views"}')]
                                + ([] if rt_priority is None else ['--rt-priority', rt_priority])
                                + ([] if views_port is None else ['--markers', '--foxglove', str(views_port)]),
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
        if views_port is not None:     # the client's own CPU is outside graph.sh's session
            client = subprocess.Popen([sys.executable, '-m', 'hexapod_tools.live_client', '--port', str(views_port),
                                       '--seconds', str(duration_s + 1.0), '--connect-timeout', '10'],
                                      env=env, stdout=subprocess.PIPE, text=True)
            time.sleep(1.0)            # connected and subscribed before the window opens
        cpu0, cpu_t0 = _session_cpu(proc.pid), time.monotonic()
        t0 = time.monotonic()
        t_end = t0 + duration_s
        join_at = [t0 + (i + 1) * duration_s / (joiners + 1) for i in range(joiners)]
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
            if join_at and time.monotonic() >= join_at[0]:
                join_at.pop(0)
                joined.append(subprocess.Popen([sys.executable, '-c', _JOINER, str(len(joined)), '4.0'],
                                               env=ros_localhost_env(env)))
        cpu1, cpu_t1 = _session_cpu(proc.pid), time.monotonic()
        if proc.poll() is not None:
            raise RuntimeError(f'graph.sh exited during the measurement (status {proc.returncode})')
        cpu = _cpu_cores(cpu0, cpu1, cpu_t1 - cpu_t0)
        views = None
        if client is not None:
            out, _ = client.communicate(timeout=30)
            views = json.loads(out.strip().splitlines()[-1]) if out.strip() else {'connected': False}
            if not views['connected'] or not views['messages']:
                raise RuntimeError(f'the Foxglove client received nothing from the live server: {views}')
    finally:
        if client is not None and client.poll() is None:
            client.kill()
        for j in joined:
            try:
                j.wait(timeout=10)
            except subprocess.TimeoutExpired:
                j.kill()
        ctx.try_shutdown()
        if proc is not None:
            end_session(proc)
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
            'joiners': joiners, 'dds': 'ros_localhost_shared_memory' if shared_memory else 'fastdds_localhost.xml',
            'rt_priority': 'auto (graph.sh default)' if rt_priority is None else rt_priority,
            **({} if views is None else {'views_client': views}),
            **cpu}


VIEW_KEYS = ('overrun_fraction', 'period_error_p99_ms', 'sensor_to_command_latency_p99_ms', 'safe_state_fraction')
RUN_KEYS = VIEW_KEYS + ('mean_rate_hz', 'leg_error_max_mm', 'cpu_cores', 'cpu_cores_by_process', 'views_client')


def views_effect(off: list[dict], on: list[dict]) -> dict:
    """Each of :data:`VIEW_KEYS` with the views on against the runs without: ``difference``
    (the median of ``on`` minus the median of ``off``), ``spread`` (max minus min of
    ``off``, the run-to-run spread) and ``within_spread`` (``|difference| <= spread``)."""
    out = {}
    for k in VIEW_KEYS:
        a = [r.get(k) for r in off]
        v = [r.get(k) for r in on]
        if None in a or None in v or not a or not v:
            out[k] = None
            continue
        spread, diff = max(a) - min(a), float(np.median(v) - np.median(a))
        out[k] = {'off': a, 'on': v, 'difference': diff, 'spread': spread, 'within_spread': abs(diff) <= spread}
    out['all_within_spread'] = all(e['within_spread'] for e in out.values() if isinstance(e, dict))
    return out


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
    ap.add_argument('--skip-no-rt', action='store_true',
                    help='leave out realtime_graph_no_rt (the realtime run with --rt-priority off)')
    ap.add_argument('--skip-views', action='store_true',
                    help='leave out realtime_graph_views and realtime_graph_repeat (the views on and their baseline)')
    ap.add_argument('--views-port', type=int, default=8799, help='the live server\'s port in realtime_graph_views')
    ap.add_argument('--views-repeats', type=int, default=2,
                    help='realtime runs with the views on, each followed by one without (default 2)')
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
    ref_err = result['offline_realtime_window']['leg_error_max_mm']
    rt['leg_error_max_vs_lockstep'] = rt['leg_error_max_mm'] / ref_err
    pp = result['ping_pong_floor']
    rt['bare_transport_p50_ms'] = pp['paced_inbound_p50_ms'] + pp['paced_return_p50_ms']   # the latency's floor
    rt['bare_two_hop_p50_ms'] = pp['bare_two_hop_p50_ms']
    rt['bare_two_hop_p99_ms'] = pp['bare_two_hop_p99_ms']
    lat99 = rt['sensor_to_command_latency_p99_ms']
    rt['latency_p99_above_bare_ms'] = None if lat99 is None else lat99 - pp['bare_two_hop_p99_ms']
    no_rt = None
    if not args.skip_no_rt:
        no_rt = result['realtime_graph_no_rt'] = graph_realtime(
            args.domain, args.realtime_s, work, rc, not args.no_delay_compensation, rt_priority='off')
        no_rt['leg_error_max_vs_lockstep'] = no_rt['leg_error_max_mm'] / ref_err
        lat99_no_rt = no_rt['sensor_to_command_latency_p99_ms']
        no_rt['latency_p99_above_bare_ms'] = None if lat99_no_rt is None else lat99_no_rt - pp['bare_two_hop_p99_ms']
    if not args.skip_views and args.views_repeats > 0:
        on, off = [], [rt]
        for _ in range(args.views_repeats):
            for runs, port in ((on, args.views_port), (off, None)):
                runs.append(graph_realtime(args.domain, args.realtime_s, work, rc, not args.no_delay_compensation,
                                           views_port=port))
        result['realtime_graph_views'] = [{k: r.get(k) for k in RUN_KEYS} for r in on]
        result['realtime_graph_repeat'] = [{k: r.get(k) for k in RUN_KEYS} for r in off[1:]]
        result['views_effect'] = views_effect(off, on)
    vs_pp = result['lockstep_graph']['real_time_factor'] / pp['real_time_factor']
    result['targets'] = {
        'lockstep_rtf_min': 3.0,
        'lockstep_rtf_met': result['lockstep_graph']['real_time_factor'] >= 3.0,
        'lockstep_vs_ping_pong_min': 0.5,
        'lockstep_vs_ping_pong': vs_pp,
        'lockstep_vs_ping_pong_met': vs_pp >= 0.5,
        'latency_p99_ms_max': 0.5,
        'latency_p99_met': lat99 is not None and lat99 <= 0.5,
        'latency_p99_above_bare_max_ms': 0.1,
        'latency_p99_above_bare_met': (rt['latency_p99_above_bare_ms'] is not None
                                       and rt['latency_p99_above_bare_ms'] <= 0.1),
        'realtime_error_vs_lockstep_max': 2.0,
        'realtime_error_met': rt['leg_error_max_vs_lockstep'] <= 2.0,
        'realtime_rate_within_1pct': abs(rt['mean_rate_hz'] / 500.0 - 1.0) <= 0.01,
        'realtime_overruns_below_1pct': rt['overrun_fraction'] < 0.01,
        'realtime_cpu_cores_max': 0.8,
        'realtime_cpu_cores_met': rt['cpu_cores'] <= 0.8,
        'no_rt_error_vs_lockstep_max': 1.5,
        'no_rt_error_vs_lockstep_met': None if no_rt is None else no_rt['leg_error_max_vs_lockstep'] <= 1.5}
    if args.joiners > 0:
        for key, shm in (('realtime_graph_joiners', False), ('realtime_graph_joiners_shared_memory', True)):
            r = graph_realtime(args.domain, args.realtime_s, work, rc, not args.no_delay_compensation,
                               joiners=args.joiners, shared_memory=shm)
            r['leg_error_max_vs_lockstep'] = r['leg_error_max_mm'] / ref_err
            result[key] = r
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
