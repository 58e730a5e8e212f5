"""Benchmark of the realtime graph under a flood (scripts/bench.sh flood): one JSON line.

A rogue process publishes on one of the graph's inputs at ``--rate-hz`` (default 5 kHz,
10x the loop rate) for ``--flood-s`` seconds in the middle of a realtime run
(paper_sim_nominal, NCFS), as ``ros2 topic pub -r`` would: reliable, volatile, depth 10,
``writer`` empty. Three windows of the same run, each ``--window-s`` long: ``before``
(the baseline), ``flood`` and ``after``. Per window: the controller's period error
p99/max and rate (its ControllerStatus), safe-state fraction, leg error max, and the
change of every counter the plant and controller report on /diagnostics (refusals,
lost and caught-up periods, stale steps, watchdog trips; /diagnostics comes once a
second, so a window's counts are offset by up to 1 s), and ``bins_off_figures``: the
0.25 s bins with a safe-state status or a mean rate off 500 Hz by more than 1 % (the
``before`` window's are the machine's own noise). ``recovery_s``: from the end of the
flood to the end of the last such bin in the ``after`` window (0: none).

Targets (the realtime graph's own, scripts/bench.sh graph): during the flood the rate
within 1 % of 500 Hz, no safe-state step, no lost plant period, no watchdog trip; back
within 1 s after it.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'scripts'))
from bench_graph import WARMUP_S, _child_env, _cpu_cores, _session_cpu  # noqa: E402
from hexapod_bringup.graph import end_session  # noqa: E402

SCENARIO = 'paper_sim_nominal'

# The rogue writer (argv: topic, rate Hz, seconds[, payload]); prints 'start' once matched
# and publishing, 'end N SECONDS' after. One message serialized once and published raw, in paced bursts (one
# per 2 ms), so that a Python publisher comes near 5 kHz on a loaded machine.
FLOODER = r'''
import math, sys, time
import rclpy
from rclpy.serialization import serialize_message
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from hexapod_msgs.msg import CartesianSetpoint, LegReference, LegState, ValveCommand
topic, rate_hz, seconds = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
payload = sys.argv[4] if len(sys.argv) > 4 else 'nan'   # ValveCommand input: nan | full (+10 V)
kind = {'/hexapod/valve_command': ValveCommand, '/hexapod/leg_state': LegState,
        '/hexapod/leg_reference': LegReference, '/hexapod/setpoint': CartesianSetpoint}[topic]
rclpy.init()
node = rclpy.create_node('rogue_flooder')
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
pub = node.create_publisher(kind, topic, qos)
give_up = time.monotonic() + 10.0
while pub.get_subscription_count() < 1 and time.monotonic() < give_up:
    rclpy.spin_once(node, timeout_sec=0.05)
msg = kind()
if kind is ValveCommand:
    msg.input = [math.nan if payload == 'nan' else 10.0] * 6
raw = serialize_message(msg)
burst, period = max(1, round(rate_hz * 0.002)), 0.002
print('start', flush=True)
t0 = time.monotonic()
n, k = 0, 0
while True:
    t = t0 + k * period
    now = time.monotonic()
    if now - t0 >= seconds:
        break
    if t > now:
        time.sleep(t - now)
    for _ in range(burst):
        pub.publish(raw)
    n += burst
    k += 1
print('end', n, time.monotonic() - t0, flush=True)
node.destroy_node()
rclpy.try_shutdown()
'''


def _counter_snapshot(diag: dict) -> dict:
    return {f'{who}.{k}': v for who, kv in diag.items() for k, v in kv.items()}


def _delta(a: dict, b: dict) -> dict:
    """Counters that changed between snapshots ``a`` and ``b`` (integers only)."""
    out = {}
    for k, v in b.items():
        try:
            d = int(v) - int(a.get(k, 0))
        except ValueError:
            continue
        if d:
            out[k] = d
    return out


def _offline_error(duration_s: float):
    """(t_s, max leg error m) of the offline simulator (= the lockstep graph) on the run's scenario."""
    import yaml

    from hexapod_tools.simulate import run_scenario

    scenario = yaml.safe_load((ROOT / 'config' / 'scenarios' / f'{SCENARIO}.yaml').read_text())
    record, _ = run_scenario(scenario, 'ncfs', duration_s=duration_s)
    return record.t_s, np.abs(record.stroke_measured_m - record.stroke_desired_m).max(axis=1)


def _window(rows: np.ndarray, offline) -> dict:
    if len(rows) == 0:
        return {'statuses': 0}
    err = np.abs(rows[:, 1] - 0.002)
    ok = rows[:, 2] == 0
    t_s, off = offline
    span = (t_s >= rows[:, 4].min() * 0.002) & (t_s <= rows[:, 4].max() * 0.002)
    return {'statuses': int(len(rows)),
            'offline_leg_error_max_mm': 1e3 * float(off[span].max()),
            'period_error_p99_ms': 1e3 * float(np.percentile(err, 99)),
            'period_error_max_ms': 1e3 * float(err.max()),
            'mean_rate_hz': float(1.0 / rows[:, 1].mean()),
            'safe_state_fraction': float(1.0 - ok.mean()),
            'leg_error_max_mm': 1e3 * float(rows[ok, 3].max()) if ok.any() else None}


def flood_run(domain: int, topic: str, rate_hz: float, flood_s: float, window_s: float,
              workdir: pathlib.Path) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from hexapod_msgs.msg import ControllerStatus
    from hexapod_ros.qos import VOLATILE_STEP_QOS

    env = _child_env(domain)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    status: list = []
    diag: dict = {}
    proc = flooder = None
    try:
        node = rclpy.create_node('bench_flood_listener', context=ctx)
        node.create_subscription(ControllerStatus, '/hexapod/controller/status',
                                 lambda m: status.append((time.monotonic(), m.period_s, m.safe_state,
                                                          float(np.abs(m.tracking_error_m).max()),
                                                          m.sequence)),
                                 VOLATILE_STEP_QOS)

        def on_diag(arr):
            for st in arr.status:
                for who in ('plant', 'controller', 'kinematics'):
                    if st.name.endswith(who):
                        diag[who] = {v.key: v.value for v in st.values}
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)

        def spin_for(s):
            end = time.monotonic() + s
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.02)

        spin_for(1.0)
        proc = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'graph.sh'), '--mode', 'realtime',
                                 '--controller', 'ncfs', '--scenario', SCENARIO,
                                 '--log-dir', str(workdir / 'logs')], env=env, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 60
        while len(status) < WARMUP_S / 0.002 or 'plant' not in diag:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError('the realtime graph never produced statuses and diagnostics')
        # /diagnostics is published once a second: each window's counters are the change
        # between the snapshots at its edges; the flood window is the flooder's own
        # publishing span (it starts after its Python start-up and its match)
        marks, snaps, cpu = [], [], []

        def mark(t):   # a window edge: its time, the counters and the graph's CPU there
            marks.append(t)
            snaps.append(_counter_snapshot(diag))
            cpu.append(_session_cpu(proc.pid))

        mark(time.monotonic())
        spin_for(window_s)
        lines: list = []
        flooder = subprocess.Popen([sys.executable, '-c', FLOODER, topic, str(rate_hz), str(flood_s)],
                                   env=env, stdout=subprocess.PIPE, text=True)
        threading.Thread(target=lambda: lines.extend((time.monotonic(), ln.split()) for ln in flooder.stdout),
                         daemon=True).start()
        while not lines:
            ex.spin_once(timeout_sec=0.02)
            if (flooder.poll() is not None and not lines) or time.monotonic() > deadline + 60:
                raise RuntimeError('the flooder never started')
        mark(lines[0][0])
        while len(lines) < 2:
            ex.spin_once(timeout_sec=0.02)
            if flooder.poll() is not None and len(lines) < 2 and time.monotonic() > marks[1] + flood_s + 10:
                raise RuntimeError('the flooder ended without its count')
        t_flood_end = lines[1][0]
        mark(t_flood_end)
        spin_for(window_s)
        mark(time.monotonic())
        sent_s = lines[1][1][1:]
        if proc.poll() is not None:
            raise RuntimeError(f'graph.sh exited during the measurement (status {proc.returncode})')
    finally:
        if flooder is not None and flooder.poll() is None:
            flooder.kill()
        ctx.try_shutdown()
        if proc is not None:
            end_session(proc)
    rows = np.array(status)
    offline = _offline_error(rows[:, 4].max() * 0.002 + 0.01)
    out = {'topic': topic, 'rate_hz': rate_hz, 'flood_s': flood_s,
           'sent': int(sent_s[0]), 'sent_rate_hz': int(sent_s[0]) / float(sent_s[1])}
    for i, name in enumerate(('before', 'flood', 'after')):
        sel = rows[(rows[:, 0] >= marks[i]) & (rows[:, 0] < marks[i + 1])]
        c = _cpu_cores(cpu[i], cpu[i + 1], marks[i + 1] - marks[i])
        out[name] = {**_window(sel, offline), 'counters': _delta(snaps[i], snaps[i + 1]),
                     'cpu_cores': c['cpu_cores'], 'cpu_cores_by_process': c['cpu_cores_by_process']}
    for i, name in enumerate(('before', 'flood', 'after')):
        off = out[name]['bins_off_figures'] = _bins_off(rows, marks[i], marks[i + 1])
        out[name]['bins_off'] = len(off)
    bad = _bins_off(rows, t_flood_end, marks[3])
    out['recovery_s'] = bad[-1] + BIN_S if bad else 0.0
    return out


BIN_S = 0.25


def _bins_off(rows: np.ndarray, t0: float, t1: float) -> list[float]:
    """Starts (s after ``t0``) of the ``BIN_S`` bins in [t0, t1) off the loop's figures: a
    safe-state status, or a mean rate off 500 Hz by more than 1 %."""
    out = []
    for b in np.arange(t0, t1 - BIN_S + 1e-9, BIN_S):
        sel = rows[(rows[:, 0] >= b) & (rows[:, 0] < b + BIN_S)]
        if len(sel) and ((sel[:, 2] != 0).any() or abs(0.002 / sel[:, 1].mean() - 1.0) > 0.01):
            out.append(round(float(b - t0), 3))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--topic', default='/hexapod/valve_command',
                    choices=('/hexapod/valve_command', '/hexapod/leg_state', '/hexapod/leg_reference',
                             '/hexapod/setpoint'))
    ap.add_argument('--rate-hz', type=float, default=5000.0)
    ap.add_argument('--flood-s', type=float, default=5.0)
    ap.add_argument('--window-s', type=float, default=5.0)
    ap.add_argument('--domain', type=int, default=78)
    args = ap.parse_args(argv)
    os.environ.update(_child_env(args.domain))
    work = pathlib.Path(tempfile.mkdtemp(prefix='hexapod-bench-flood-'))
    r = flood_run(args.domain, args.topic, args.rate_hz, args.flood_s, args.window_s, work)
    fl, ctr = r['flood'], r['flood']['counters']
    r['sent_rate_vs_loop'] = r['sent_rate_hz'] / 500.0
    r['targets'] = {
        'flood_at_10x_loop_rate': r['sent_rate_vs_loop'] >= 9.5,
        'flood_rate_within_1pct': abs(fl['mean_rate_hz'] / 500.0 - 1.0) <= 0.01,
        'flood_no_safe_state': fl['safe_state_fraction'] == 0.0,
        'flood_no_lost_periods': ctr.get('plant.lost_periods', 0) == 0,
        'flood_no_watchdog_trips': ctr.get('controller.watchdog_trips', 0) == 0,
        'recovery_s_max': 1.0,
        'recovery_met': r['recovery_s'] <= 1.0}
    print(json.dumps({'bench': 'flood', 'machine_cpus': os.cpu_count(),
                      'load_avg_1min': os.getloadavg()[0], **r}))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
