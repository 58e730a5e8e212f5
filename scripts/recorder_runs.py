"""Consecutive realtime runs with a recorder (a script for this machine, not a CI test).

``python scripts/recorder_runs.py [--runs 20] [--seconds 20] [--out DIR]`` runs
``scripts/graph.sh --mode realtime --duration S --bag DIR/runNN`` N times in a row
(paper_sim_nominal, NCFS) and prints one JSON line per run: whether its bag is complete
(``hexapod_tools.report.completeness``: every message the writers say they published is
in the bag, or the missing counts), the controller's watchdog trips before the plant's
last step (its log), the plant's lost and stale periods (its last /diagnostics in the
bag), and the
change of the kernel's UDP ``RcvbufErrors`` over the run (datagrams a full socket
buffer dropped, any process). The last line sums them up.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def udp_rcvbuf_errors() -> int:
    """The kernel's UDP ``RcvbufErrors`` counter (/proc/net/snmp)."""
    lines = [ln.split() for ln in pathlib.Path('/proc/net/snmp').read_text().splitlines() if ln.startswith('Udp:')]
    return int(lines[1][lines[0].index('RcvbufErrors')])


def last_counters(bag: pathlib.Path) -> dict:
    """``{'controller': {...}, 'plant': {...}}``: the last /diagnostics values of each in the bag."""
    from hexapod_tools.report import _open_reader

    out: dict = {}
    reader = _open_reader(bag)
    try:
        conns = [c for c in reader.connections if c.topic == '/diagnostics']
        for conn, _, raw in reader.messages(connections=conns):
            for st in reader.deserialize(raw, conn.msgtype).status:
                for who in ('controller', 'plant'):
                    if st.name.endswith(who):
                        out[who] = {kv.key: kv.value for kv in st.values}
    finally:
        reader.close()
    return out


def one_run(i: int, seconds: float, out: pathlib.Path) -> dict:
    from hexapod_tools.report import completeness, read_bag
    from hexapod_tools.run_logs import loop_stalls

    bag, logs = out / f'run{i:02d}', out / f'logs{i:02d}'
    e0, t0 = udp_rcvbuf_errors(), time.monotonic()
    run = subprocess.run(['bash', str(ROOT / 'scripts' / 'graph.sh'), '--mode', 'realtime', '--scenario',
                          'paper_sim_nominal', '--controller', 'ncfs', '--duration', str(seconds),
                          '--bag', str(bag), '--log-dir', str(logs), '--quiet'],
                         capture_output=True, text=True, timeout=seconds + 120)
    r = {'run': i, 'exit': run.returncode, 'wall_s': round(time.monotonic() - t0, 1),
         'udp_rcvbuf_errors': udp_rcvbuf_errors() - e0}
    try:
        complete, text = completeness(bag, read_bag(bag))
        c = last_counters(bag)
    except Exception as exc:   # a bag the report cannot read is this run's result
        return {**r, 'complete': False, 'completeness': f'unreadable: {exc}'}
    ctl, plant = c.get('controller', {}), c.get('plant', {})
    try:
        trips = loop_stalls(logs).trips
    except FileNotFoundError:
        trips = None
    return {**r, 'complete': complete, 'completeness': text,
            'watchdog_trips': trips, 'watchdog_trips_incl_end': int(ctl.get('watchdog_trips', -1)),
            'plant_lost_periods': int(plant.get('lost_periods', -1)),
            'plant_stale_steps': int(plant.get('stale_steps', -1))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=20)
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--out', type=pathlib.Path, default=None)
    args = ap.parse_args(argv)
    out = args.out or pathlib.Path(tempfile.mkdtemp(prefix='hexapod-recorder-runs-'))
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for i in range(args.runs):
        runs.append(one_run(i, args.seconds, out))
        print(json.dumps(runs[-1]), flush=True)
    print(json.dumps({'summary': True, 'runs': len(runs), 'seconds': args.seconds, 'out': str(out),
                      'load_avg_1min': os.getloadavg()[0],
                      'complete': sum(r['complete'] is True for r in runs),
                      'without_watchdog_trip': sum(r.get('watchdog_trips') == 0 for r in runs),
                      'watchdog_trips': sum(r.get('watchdog_trips') or 0 for r in runs),
                      'udp_rcvbuf_errors': sum(r['udp_rcvbuf_errors'] for r in runs)}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
