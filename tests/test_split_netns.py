"""System test: the host/target split as two machines, two network namespaces of this host.

Namespaces A and B are joined by a veth pair (private /30 addresses, no other route:
:mod:`netns`).  Two realtime runs of one scenario and duration, each recorded to a bag:

1. one namespace: ``--role all`` in A with the default (local-only) settings; while it
   runs, a participant in B with ROS's widest discovery (SUBNET, A's address as a static
   peer) must see none of its topics, and one in A, as a control, must see them;
2. the split: ``--role target --expect-recorder --peer B`` in A, ``--role host --bag
   --peer A`` in B (DDS only on the link, :func:`hexapod_ros.dds.peer_profile_xml`), with
   faults applied on the link from outside in sequence: 5 ms delay, 5 % loss (each way,
   set on the link's relay: :meth:`netns.LinkedNamespaces.impair`) and the link down for
   500 ms.

The figures of both (published periods, tracking error, sample-to-command latency, the
bag's completeness) are printed side by side (``pytest -s``).  Every bound is the
design's: the controller's 20 ms reference timeout, the plant's 2 ms period, DDS's
heartbeat period for the repair of what the link lost, the runner's stop timeouts.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import netns
from hexapod_ros.dds import HEARTBEAT_PERIOD_NS
from hexapod_testing import REPO
from hexapod_tools.run_logs import resumes, stale_input_age_ms, watchdog_trips

pytestmark = [pytest.mark.dds, pytest.mark.system, pytest.mark.realtime]

SCENARIO, CONTROLLER = 'paper_sim_nominal', 'ncfs'
DURATION_S = 16.0
PERIOD_S = 0.002
#: controller realtime.reference_timeout_s (config/controller_node.yaml): the reference is
#: bridged by its derivatives up to this age, then the valves go safe.
REFERENCE_TIMEOUT_S = 0.020
#: A reliable writer's heartbeat period on the link (hexapod_ros.dds.peer_profile_xml): a
#: reader that lost samples (the link down) gets them repaired, and the later ones
#: delivered, after at most one.
HEARTBEAT_PERIOD_S = HEARTBEAT_PERIOD_NS * 1e-9
#: The faults, in seconds from the plant's first sample: (name, start, end, the link's
#: impairment; None: the link down).
FAULTS = (('delay 5 ms', 2.5, 5.5, {'delay_s': 0.005}),
          ('loss 5 %', 6.5, 9.5, {'loss': 0.05}),
          ('link down 500 ms', 11.0, 11.5, None))
#: The plant publishes each period but those it catches up after a late tick; the realtime
#: bag test's bound on those (this VM's vCPUs stall for a few ms at times).
MAX_UNPUBLISHED_FRACTION = 0.05
CLOCK_START = re.compile(r'\[(\d+\.\d+)\] \[plant_node\]: realtime: all participants present, starting the clock')

_PEEK = r'''
import sys, time
import rclpy
rclpy.init()
node = rclpy.create_node('split_netns_peek')
end, seen = time.monotonic() + float(sys.argv[1]), set()
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
    seen |= {name for name, _ in node.get_topic_names_and_types() if name.startswith('/hexapod/')}
print('SEEN', ','.join(sorted(seen)), flush=True)
'''


@pytest.fixture(scope='module')
def link():
    reason = netns.why_not()
    if reason:
        pytest.skip(f'two network namespaces cannot be made here: {reason}')
    ln = netns.LinkedNamespaces()
    try:
        yield ln
    finally:
        ln.close()


def _graph(ln, ns: str, args: list[str], env: dict, out) -> subprocess.Popen:
    return subprocess.Popen(ln.exec_prefix(ns) + ['bash', str(REPO / 'scripts' / 'graph.sh'), '--mode', 'realtime',
                                                  '--scenario', SCENARIO, '--controller', CONTROLLER, '--quiet', *args],
                            env=env, stdout=open(out, 'w'), stderr=subprocess.STDOUT, start_new_session=True)


def _clock_start(log, procs, timeout_s: float = 240.0) -> float:
    """The wall time of the plant's first sample, from its log line (ROS stamps it)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = CLOCK_START.search(log.read_text()) if log.exists() else None
        if m:
            return float(m.group(1))
        dead = [p.args for p in procs if p.poll() is not None]
        assert not dead, f'a graph ended before the plant started its clock: {dead}'
        time.sleep(0.2)
    raise AssertionError(f'the plant did not start its clock in {timeout_s:.0f} s:\n{log.read_text()[-2000:]}')


def _sleep_until(t_wall: float) -> None:
    time.sleep(max(0.0, t_wall - time.time()))


def _end(procs, timeout_s: float) -> None:
    for p in procs:
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, 9)
            p.wait()


def _logs(*dirs) -> str:
    return '\n'.join(f'--- {p}\n{p.read_text()[-2500:]}' for d in dirs for p in sorted(d.glob('*.log')))


@pytest.fixture(scope='module')
def one_namespace(link, ros_env, tmp_path_factory):
    """The reference run: ``--role all`` in A, local-only DDS; the confinement peeks."""
    d = tmp_path_factory.mktemp('one_namespace')
    g = _graph(link, link.a, ['--duration', str(DURATION_S), '--bag', str(d / 'bag'), '--log-dir', str(d / 'logs')],
               ros_env, d / 'graph.out')
    try:
        t0 = _clock_start(d / 'logs' / 'plant_node.log', [g])
        wide = {k: v for k, v in ros_env.items() if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
        wide.update(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS=link.addr_a)
        peeks = {name: subprocess.Popen(link.exec_prefix(ns) + [sys.executable, '-c', _PEEK, '5.0'], env=env,
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                 for name, ns, env in (('B', link.b, wide), ('A', link.a, ros_env))}
        seen = {}
        for name, p in peeks.items():
            out = p.communicate(timeout=60)[0]
            line = next((x for x in out.splitlines() if x.startswith('SEEN ')), None)
            assert p.returncode == 0 and line is not None, f'peek in {name} failed:\n{out[-2000:]}'
            seen[name] = set(filter(None, line[5:].split(',')))
        _end([g], DURATION_S + 120)
    finally:
        _end([g], 0.1)
    assert g.returncode == 0, (d / 'graph.out').read_text()[-3000:] + _logs(d / 'logs')
    return {'dir': d, 't0': t0, 'seen': seen, 'routes': (link.routes(link.a), link.routes(link.b))}


@pytest.fixture(scope='module')
def split(link, ros_env, one_namespace, tmp_path_factory):
    """The split run with the faults on the link; their wall times (None: not applied)."""
    d = tmp_path_factory.mktemp('split')
    target = _graph(link, link.a, ['--role', 'target', '--expect-recorder', '--duration', str(DURATION_S),
                                   '--peer', link.addr_b, '--log-dir', str(d / 'target')], ros_env, d / 'target.out')
    host = _graph(link, link.b, ['--role', 'host', '--duration', str(DURATION_S), '--bag', str(d / 'bag'),
                                 '--peer', link.addr_a,
                                 '--log-dir', str(d / 'host')], ros_env, d / 'host.out')
    applied = {}
    try:
        t0 = _clock_start(d / 'target' / 'plant_node.log', [target, host])
        for name, start, end, spec in FAULTS:
            _sleep_until(t0 + start)
            t_cmd = time.time()         # before the command: the fault holds from no earlier
            if spec is None:
                link.set_link(False)
            else:
                link.impair(**spec)
            t_on = time.time()          # after the command: the fault holds from here
            _sleep_until(t0 + end)
            t_off0 = time.time()        # before the command: the fault held until here
            if spec is None:
                link.set_link(True)
            else:
                link.impair()
            applied[name] = (t_cmd, t_on, t_off0)
        target.wait(timeout=DURATION_S + 120)
        t_target = time.monotonic()
        host.wait(timeout=120)
        t_host = time.monotonic()
    finally:
        link.set_link(True)
        link.impair()
        _end([target, host], 0.1)
    logs = _logs(d / 'target', d / 'host')
    assert target.returncode == 0, (d / 'target.out').read_text()[-3000:] + logs
    assert host.returncode == 0, (d / 'host.out').read_text()[-3000:] + logs
    return {'dir': d, 't0': t0, 'faults': applied,
            'host_after_target_s': t_host - t_target, 'logs': logs}


# --- reading a bag ----------------------------------------------------------------

def _stamp(h) -> float:
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


def _read(bag) -> dict:
    """Statuses (stamp, safe, message, period), commands (stamp, controller, max |u|),
    LegState (stamp, sequence, command offset) and the plant's diagnostics from a bag."""
    from rosbags.highlevel import AnyReader

    from hexapod_ros.typestore import hexapod_typestore

    out = {'status': [], 'command': [], 'state': [], 'plant_diag': []}
    with AnyReader([bag], default_typestore=hexapod_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in (
            '/hexapod/controller/status', '/hexapod/valve_command', '/hexapod/leg_state', '/diagnostics')]
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/hexapod/controller/status':
                out['status'].append((_stamp(m.header), bool(m.safe_state), m.message, float(m.period_s)))
            elif conn.topic == '/hexapod/valve_command':
                out['command'].append((_stamp(m.header), m.controller, float(np.abs(m.input).max())))
            elif conn.topic == '/hexapod/leg_state':
                out['state'].append((_stamp(m.header), int(m.sequence), float(m.command_offset_s)))
            else:
                for st in m.status:
                    values = {kv.key: kv.value for kv in st.values}
                    if st.name.endswith('plant') and 'steps' in values:
                        out['plant_diag'].append((_stamp(m.header), {k: int(values[k]) for k in (
                            'steps', 'caught_up_periods', 'lost_periods')}))
    return out


def _figures(bag, t0: float, until_s: float, plant_log) -> dict:
    """A run's figures: periods published (the plant's own count, from its log), tracking
    error over [t0, t0 + until_s) and over the run, the plant's sample-to-command offset
    (LegState.command_offset_s), the bag's completeness."""
    from hexapod_tools.report import completeness, read_bag, record_from_bag

    data = read_bag(bag)
    complete, line = completeness(bag, data)
    published = {k: v for k, v in (data.run_info or {}).items() if k.startswith('published_by_')}
    notes: list[str] = []
    rec, _ = record_from_bag(bag, notes=notes, max_missing_fraction=1.0)
    b = _read(bag)
    leg_state = {s[1]: s[0] for s in b['state']}
    stamps = np.array([leg_state[round(t / PERIOD_S)] for t in rec.t_s])
    err = np.abs(rec.stroke_true_m - rec.stroke_desired_m).max(axis=1)
    early = err[stamps < t0 + until_s]
    offsets = np.array([s[2] for s in b['state'] if s[2] >= 0.0])
    n_periods = round(DURATION_S / PERIOD_S) + 1
    m = re.search(r'finished: published (\{.*\})', plant_log.read_text())
    assert m, f'the plant did not state what it published:\n{plant_log.read_text()[-2000:]}'
    n_published = json.loads(m.group(1))['published_by_plant_node']['/hexapod/leg_state']
    safe = np.array([s[1] for s in b['status']])
    return {'published_fraction': n_published / n_periods, 'n_published': n_published,
            'max_err_mm': 1e3 * float(err.max()), 'p99_err_mm': 1e3 * float(np.percentile(err, 99)),
            'early_max_err_mm': 1e3 * float(early.max()), 'early_p99_err_mm': 1e3 * float(np.percentile(early, 99)),
            'offset_p50_ms': 1e3 * float(np.median(offsets)), 'offset_p99_ms': 1e3 * float(np.percentile(offsets, 99)),
            'safe_fraction': float(safe.mean()), 'complete': complete, 'completeness': line,
            'message_counts': data.message_counts, 'published': published, 'bag': b, 'notes': notes}


@pytest.fixture(scope='module')
def figures(one_namespace, split):
    first_fault = min(start for _, start, _, _ in FAULTS)
    one = _figures(one_namespace['dir'] / 'bag', one_namespace['t0'], first_fault,
                   one_namespace['dir'] / 'logs' / 'plant_node.log')
    two = _figures(split['dir'] / 'bag', split['t0'], first_fault, split['dir'] / 'target' / 'plant_node.log')
    print(f'\n[split] {SCENARIO}/{CONTROLLER}, {DURATION_S:g} s realtime; one namespace vs split '
          f'(first {first_fault:g} s: before any fault):')
    for key, unit in (('published_fraction', ''), ('early_max_err_mm', ' mm'), ('early_p99_err_mm', ' mm'),
                      ('max_err_mm', ' mm'), ('p99_err_mm', ' mm'), ('offset_p50_ms', ' ms'),
                      ('offset_p99_ms', ' ms'), ('safe_fraction', '')):
        print(f'[split]   {key:20s} {one[key]:10.4f}{unit} | {two[key]:10.4f}{unit}')
    print(f'[split]   one namespace: {one["completeness"]}')
    print(f'[split]   split:         {two["completeness"]}')
    print(f'[split]   host ended {split["host_after_target_s"]:.2f} s after the target')
    return {'one': one, 'split': two}


# --- the tests --------------------------------------------------------------------

def test_a_graph_with_default_settings_is_not_seen_from_the_other_namespace(one_namespace):
    ra, rb = one_namespace['routes']
    assert 'default' not in ra and 'default' not in rb, f'a route out of the pair:\n{ra}\n{rb}'
    assert '/hexapod/leg_state' in one_namespace['seen']['A'], \
        f'the control in A saw no graph: {one_namespace["seen"]["A"]}'
    assert one_namespace['seen']['B'] == set(), \
        f'a SUBNET participant in B saw the local-only graph of A: {sorted(one_namespace["seen"]["B"])}'


@pytest.mark.netns_split
@pytest.mark.realtime_graph
def test_the_split_holds_the_loop_and_tracks_beside_one_namespace(figures):
    """The plant's published periods (its own count), the sample-to-command offset it
    measured, and tracking before any fault; the figures are printed by ``figures``."""
    for name, f in figures.items():
        assert f['published_fraction'] >= 1 - MAX_UNPUBLISHED_FRACTION, \
            f'{name}: the plant published {f["n_published"]} periods of {DURATION_S:g} s'
        # the command of a sample reaches the valves within its period (transport + compute)
        assert f['offset_p50_ms'] < 1e3 * PERIOD_S, f'{name}: sample-to-command p50 {f["offset_p50_ms"]:.3f} ms'
        # sanity, as the realtime graph test: a diverging loop reaches the end stops (~250 mm)
        assert f['early_max_err_mm'] < 100.0, f'{name}: tracking diverged before any fault'
    assert figures['split']['early_p99_err_mm'] < 100.0


@pytest.mark.netns_split
def test_the_host_ends_with_the_target(split):
    from hexapod_bringup.graph import STOP_TIMEOUT_S
    from hexapod_ros.run_end import ACK_TIMEOUT_S

    host_out = (split['dir'] / 'host.out').read_text()
    assert "run finished: the target's nodes ended their run" in host_out, host_out[-2000:]
    # after the plant's end: the target's nodes finish (acknowledgements, <= 5 s), the
    # trajectory node its own (<= 5 s), the runner stops the recorder (<= 10 s)
    bound = 2 * ACK_TIMEOUT_S + STOP_TIMEOUT_S
    assert split['host_after_target_s'] <= bound, f'the host ran on {split["host_after_target_s"]:.1f} s'


@pytest.mark.netns_split
@pytest.mark.realtime_graph
def test_the_bag_on_the_host_says_what_it_missed(figures):
    f = figures['split']
    assert f['complete'] is not None, f['completeness']
    for node in ('plant_node', 'kinematics_node', 'controller_node', 'trajectory_node'):
        assert f'published_by_{node}' in f['published'], f'{node} stated no counts: {f["published"].keys()}'
    total: dict[str, int] = {}
    for counts in f['published'].values():
        for topic, n in counts.items():
            total[topic] = total.get(topic, 0) + n
    for topic, n in total.items():
        missing = n - f['message_counts'].get(topic, 0)
        if missing > 0:
            assert f'{topic}: {missing} of {n} missing' in f['completeness'], f['completeness']
    assert f['complete'] == all(f['message_counts'].get(t, 0) >= n for t, n in total.items())


def _window(rows, a: float, b: float):
    return [r for r in rows if a < r[0] < b]


@pytest.mark.netns_split
@pytest.mark.realtime_graph
def test_link_down_the_valves_go_safe_and_the_loop_resumes(split, figures):
    """The target's own account (the controller's log: every trip and resume, the age of
    the reference at the trip) and, where the host's bag holds them, the outage's samples."""
    # the link went down between t_cmd and t_down (the command's own run time, which a VM
    # stall stretches), and was up again from t_up
    t_cmd, t_down, t_up = split['faults']['link down 500 ms']
    log = (split['dir'] / 'target' / 'controller_node.log').read_text()
    trips = watchdog_trips(log)
    resumed_at = resumes(log)
    # the reference stops at t_down at the latest: the controller trips on it once it is older
    # than the timeout, on the first sample or watchdog tick past it: within 3 periods. A trip
    # on leg_state may come first where the VM stalled the target; then the valves are safe
    # already, and the stale reference trips them again on the first fresh sample. So: safe at
    # t_down + the timeout + 3 periods, and still safe when the link comes back.
    t_safe = t_down + REFERENCE_TIMEOUT_S + 3 * PERIOD_S
    events = sorted([(t, 'trip', why) for t, why in trips] + [(t, 'resume', '') for t in resumed_at])
    before = [e for e in events if e[0] <= t_safe]
    assert before and before[-1][1] == 'trip', \
        f'not in the safe state {1e3 * (t_safe - t_down):.0f} ms after the link went down: {events}'
    at_up = [e for e in events if e[0] < t_up][-1]
    assert at_up[1] == 'trip', f'out of the safe state with the link still down: {events}'
    ages = [(t, why, stale_input_age_ms(why)) for t, why in trips if t_cmd < t < t_up]
    stalls = [(t, why) for t, why, age in ages if not (age and age[0] == 'leg_reference')]
    trip = next(((t, why) for t, why, age in ages if age and age[0] == 'leg_reference'), None)
    age_ms = stale_input_age_ms(trip[1])[1] if trip else None
    if trip is not None:   # the reference's own trip, where the state's did not come first
        assert 1e3 * REFERENCE_TIMEOUT_S <= age_ms <= 1e3 * (REFERENCE_TIMEOUT_S + 3 * PERIOD_S), \
            f'safe at a reference age of {age_ms} ms'
    # then resumes by itself: the setpoints the link lost are repaired (and the later ones
    # delivered) within a heartbeat period
    resumed = next((t for t in resumed_at if t > t_up), None)
    assert resumed is not None, f'the controller did not resume after the link returned: {resumed_at}'
    resumed_s = resumed - t_up
    safe_at = before[-1][0]
    print(f'[split] link down {1e3 * (t_up - t_down):.0f} ms: safe {1e3 * (safe_at - t_down):.1f} ms after it '
          f'({before[-1][2]}; the reference\'s own trip at an age of {age_ms} ms; '
          f'{len(stalls)} trip(s) of a stalled target: {[why for _, why in stalls]}); '
          f'resumed {1e3 * resumed_s:.0f} ms after the link returned')
    assert resumed_s <= HEARTBEAT_PERIOD_S + 1.0, f'resumed only {resumed_s:.2f} s after the link returned'
    # the host's bag, where it holds the outage: every sample past the timeout answered safe
    b = figures['split']['bag']
    st = _window(b['status'], t_down + REFERENCE_TIMEOUT_S, t_up)
    cmds = _window(b['command'], t_down + REFERENCE_TIMEOUT_S, t_up)
    n = (t_up - t_down - REFERENCE_TIMEOUT_S) / PERIOD_S
    print(f'[split] the bag holds {len(st)} statuses, {len(cmds)} commands of the outage\'s ~{n:.0f} safe periods')
    assert not [x for x in st if not x[1]], 'a sample answered out of the safe state in the outage'
    assert all(c[1] == 'safe' and c[2] == 0.0 for c in cmds), {(c[1], c[2]) for c in cmds}


@pytest.mark.netns_split
@pytest.mark.realtime_graph
@pytest.mark.parametrize('fault', ['delay 5 ms', 'loss 5 %'])
def test_delay_and_loss_keep_the_loop(split, figures, fault):
    _, t_on, t_off = split['faults'][fault]
    b = figures['split']['bag']
    st = _window(b['status'], t_on, t_off)
    safe = [s for s in st if s[1]]
    print(f'[split] {fault}: {len(st)} statuses, {len(safe)} safe '
          f'({sorted({s[2].split(" for ")[0] for s in safe})})')
    # The reference is all the target takes over the link, and the controller bridges it by
    # its derivatives up to the 20 ms timeout: 5 ms more, or a lost sample (best-effort
    # loop inputs: a gap, not a wait for the repair; 10 lost in a row at 5 %: p ~ 1e-13),
    # gives no safe state. A stalled target's own trips (leg_state) are not the link's.
    from_link = [s for s in safe if 'leg_reference' in s[2]]
    assert not from_link, f'{len(from_link)} safe outputs from the reference: {sorted({s[2] for s in from_link})}'
    seqs = [s[1] for s in _window(b['state'], t_on, t_off)]
    assert seqs and seqs[-1] - seqs[0] >= (t_off - t_on) / PERIOD_S - 10
    # recovered before the next fault (a second later): out of the safe state again
    next_start = split['t0'] + min(start for _, start, _, _ in FAULTS if split['t0'] + start > t_off)
    after = _window(b['status'], t_off, next_start)
    assert after and not after[-1][1], f'still in the safe state {next_start - t_off:.1f} s after {fault}'
