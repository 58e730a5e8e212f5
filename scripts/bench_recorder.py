"""Benchmark of the recorder (scripts/bench.sh recorder): one JSON line.

A publisher process sends the graph's seven per-step topics (their message types,
realtime QoS) at 500 Hz for ``--seconds``; the installed ``recorder_node`` records them,
once on the EventsExecutor (what it uses) and once on the SingleThreadedExecutor (the
baseline), in the same run (``HEXAPOD_EXECUTOR``). For each: the recorder's CPU time
while the messages come (user + system from /proc, from the first message to 0.5 s
after the last; its start-up not counted), per message and as a fraction of a core, and the messages in the closed bag against those published (a
recorder short of CPU falls behind and its keep-last queues overflow, silently).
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

ROOT = pathlib.Path(__file__).resolve().parents[1]
TOPICS = ['/hexapod/setpoint', '/hexapod/leg_reference', '/hexapod/leg_state', '/hexapod/plant/truth',
          '/hexapod/valve_command', '/hexapod/controller/status', '/hexapod/pose_estimate']

_PUBLISHER = r'''
import sys, time, rclpy
from geometry_msgs.msg import PoseStamped
from hexapod_msgs.msg import (CartesianSetpoint, ControllerStatus, LegReference, LegState,
                              PlantTruth, ValveCommand)
from hexapod_ros.qos import VOLATILE_STEP_QOS
rclpy.init()
node = rclpy.create_node('bench_recorder_publisher')
types = [CartesianSetpoint, LegReference, LegState, PlantTruth, ValveCommand, ControllerStatus,
         PoseStamped]
pubs = [node.create_publisher(c, t, VOLATILE_STEP_QOS) for t, c in zip(sys.argv[2:], types)]
deadline = time.monotonic() + 60.0
while any(p.get_subscription_count() < 1 for p in pubs):
    if time.monotonic() > deadline:
        sys.exit('no recorder matched')
    time.sleep(0.05)
time.sleep(1.0)   # the recorder's side of each match as well
n = int(round(float(sys.argv[1]) * 500))
msgs = [c() for c in types]
print('start', flush=True)
t0 = time.monotonic()
for k in range(n):
    for p, m in zip(pubs, msgs):
        if hasattr(m, 'sequence'):
            m.sequence = k
        p.publish(m)
    pause = t0 + (k + 1) * 0.002 - time.monotonic()
    if pause > 0:
        time.sleep(pause)
print(n * len(pubs), flush=True)
'''


def _cpu_s(pid: int) -> float:
    fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_once(executor: str, seconds: float, domain: int, tmp: pathlib.Path) -> dict:
    from hexapod_ros.dds import PROFILE_FILE, localhost_env

    env = localhost_env(os.environ, ROOT / 'config' / PROFILE_FILE)
    env.update(ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1', HEXAPOD_EXECUTOR=executor)
    bag = tmp / f'bag_{executor}'
    exe = ROOT / 'install' / 'hexapod_tools' / 'lib' / 'hexapod_tools' / 'recorder_node'
    log = open(tmp / f'recorder_{executor}.log', 'w')
    rec = subprocess.Popen([str(exe), '--ros-args', '-p', f'bag_path:={bag}'], env=env,
                           stdout=log, stderr=subprocess.STDOUT)
    try:
        pub = subprocess.Popen([sys.executable, '-c', _PUBLISHER, str(seconds), *TOPICS], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = pub.stdout.readline().strip()
        if first != 'start':
            raise RuntimeError(f'publisher failed: {first} {pub.communicate(timeout=30)[1][-2000:]}')
        cpu0 = _cpu_s(rec.pid)
        out, err = pub.communicate(timeout=seconds + 120)
        if pub.returncode != 0:
            raise RuntimeError(f'publisher failed: {err[-2000:]}')
        published = int(out.split()[-1])
        time.sleep(0.5)
        cpu = _cpu_s(rec.pid) - cpu0
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
        log.close()
    from rosbags.highlevel import AnyReader

    from hexapod_ros.typestore import hexapod_typestore

    with AnyReader([bag], default_typestore=hexapod_typestore()) as reader:
        recorded = sum(c.msgcount for c in reader.connections if c.topic in TOPICS)
    return {'executor': executor, 'cpu_s': round(cpu, 3), 'published': published,
            'recorded': recorded, 'cpu_us_per_message': round(1e6 * cpu / published, 1),
            'cores_at_500_hz': round(cpu / seconds, 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=10.0, help='publishing time (s)')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('HEXAPOD_BENCH_DOMAIN', '88')))
    args = ap.parse_args(argv)
    if not (0.5 <= args.seconds <= 600):
        ap.error('--seconds must be in [0.5, 600]')
    with tempfile.TemporaryDirectory(prefix='bench_recorder_') as d:
        events = run_once('events', args.seconds, args.domain, pathlib.Path(d))
        single = run_once('single', args.seconds, args.domain, pathlib.Path(d))
    print(json.dumps({'bench': 'recorder', 'machine_cpus': os.cpu_count(),
                      'load_avg_1min': os.getloadavg()[0], 'seconds': args.seconds,
                      'topics': len(TOPICS), 'recorder': events, 'baseline_single_threaded': single,
                      'cpu_ratio_single_vs_events': round(single['cpu_s'] / events['cpu_s'], 2)}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
