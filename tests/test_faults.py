"""Faults of real processes: a recorder killed with SIGKILL, its bag recovered; a flood from
a rogue writer; a careless user naming the bound writers; kill -9 of each node of a
running realtime graph, and the restarts.

The recorder (the installed ``recorder_node``) records LegStates this process publishes
at ~500 Hz, then only a /diagnostics marker every 0.1 s, which closes the chunk the last
LegStates are in once it is ``MAX_CHUNK_S`` old.  Once a copy of the growing file
recovers every LegState (polled), the recorder gets SIGKILL: its directory then has an
MCAP file without summary and no metadata.yaml, which ``recover`` (the installed
executable) turns into a bag holding every LegState and every marker that was on disk
at the last poll; the file's chunks each span less than ``MAX_CHUNK_S``, so the open
one, all a kill loses, held less than that.
"""
from __future__ import annotations

import json
import math
import os
import pathlib
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from hexapod_bringup.graph import end_session
from hexapod_bringup.plan import AUTO_RT_PRIORITY
from hexapod_kinematics import Geometry
from hexapod_ros.sched import thread_policies
from hexapod_testing import PERIOD_S, REPO, graph_lines, installed_executable, spin_for, spin_until, start_process
from hexapod_tools.run_logs import reentry_starts, stale_input_age_ms, stamped_lines, watchdog_trips

pytestmark = [pytest.mark.dds, pytest.mark.system]

N_LEG_STATES = 750                      # 1.5 s at 500 Hz


def _counts(bag: pathlib.Path) -> dict[str, int]:
    with AnyReader([bag]) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def test_recorder_sigkill_then_recover_loses_at_most_one_chunk(tmp_path, ros_env, rclpy_context):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from hexapod_msgs.msg import LegState
    from hexapod_ros.qos import VOLATILE_STEP_QOS
    from hexapod_tools.bag_writer import MAX_CHUNK_S
    from hexapod_tools.recover import recover
    from rosbags.rosbag2.storage_mcap import McapReader

    bag = tmp_path / 'bag'
    rec = start_process(
        [str(installed_executable('hexapod_tools', 'recorder_node')), '--ros-args',
         '-p', f'bag_path:={bag}', '-p', 'topics:=[/hexapod/leg_state,/diagnostics]',
         '-p', 'types:=[hexapod_msgs/msg/LegState,diagnostic_msgs/msg/DiagnosticArray]'],
        ros_env, tmp_path / 'recorder.log')
    node = Node('fault_publisher', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    try:
        legs = node.create_publisher(LegState, '/hexapod/leg_state', VOLATILE_STEP_QOS)
        diag = node.create_publisher(DiagnosticArray, '/diagnostics', VOLATILE_STEP_QOS)
        deadline = time.monotonic() + 30.0
        while legs.get_subscription_count() < 1 or diag.get_subscription_count() < 1:
            assert rec.poll() is None, (tmp_path / 'recorder.log').read_text()
            assert time.monotonic() < deadline, 'the recorder never matched'
            ex.spin_once(timeout_sec=0.05)
        for k in range(N_LEG_STATES):
            legs.publish(LegState(sequence=k))
            time.sleep(0.002)
        assert legs.wait_for_all_acked(Duration(seconds=20.0))
        mcap = bag / 'bag.mcap'
        on_disk: dict[str, int] = {}
        deadline = time.monotonic() + 20.0
        polls = 0
        while on_disk.get('/hexapod/leg_state', 0) < N_LEG_STATES:
            assert time.monotonic() < deadline, f'LegStates on disk: {on_disk}'
            diag.publish(DiagnosticArray())
            time.sleep(0.1)
            polls += 1
            if polls % 3 == 0 and mcap.exists():
                snapshot = tmp_path / f'poll{polls}.mcap'
                snapshot.write_bytes(mcap.read_bytes())
                try:
                    on_disk = recover(snapshot).counts
                except Exception:   # noqa: BLE001 -- no complete chunk yet
                    on_disk = {}
        rec.send_signal(signal.SIGKILL)
        assert rec.wait(timeout=10) == -signal.SIGKILL
    finally:
        if rec.poll() is None:
            rec.kill()
            rec.wait()
        ex.shutdown()
        node.destroy_node()

    assert not (bag / 'metadata.yaml').exists()          # a real kill: nothing finalised
    with pytest.raises(Exception):
        McapReader(bag / 'bag.mcap').open()               # no footer: indexed readers refuse it
    out = subprocess.run([str(installed_executable('hexapod_tools', 'recover')), str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    fixed = tmp_path / 'bag_recovered'
    assert f'/hexapod/leg_state: {N_LEG_STATES}' in out.stdout
    assert (fixed / 'metadata.yaml').is_file()
    counts = _counts(fixed)
    assert counts['/hexapod/leg_state'] == N_LEG_STATES
    assert counts.get('/diagnostics', 0) >= on_disk.get('/diagnostics', 0)   # what was on disk stays
    with AnyReader([fixed]) as r:
        seqs = [r.deserialize(raw, c.msgtype).sequence
                for c, _, raw in r.messages() if c.topic == '/hexapod/leg_state']
        assert seqs == list(range(N_LEG_STATES))
    # a kill loses the open chunk only, and no chunk of the damaged file spans MAX_CHUNK_S
    spans = _chunk_spans_ns(bag / 'bag.mcap')
    assert len(spans) >= 3
    assert max(spans) < MAX_CHUNK_S * 1e9


def _chunk_spans_ns(mcap: pathlib.Path) -> list[int]:
    """Bag-time span of each complete chunk record (MCAP: opcode 0x06, its first two
    fields the message start and end times), in file order."""
    import struct

    from hexapod_tools.recover import complete_records_end
    spans = []
    with mcap.open('rb') as bio:
        pos, end = complete_records_end(bio)
        while pos < end:
            bio.seek(pos)
            op, length = struct.unpack('<BQ', bio.read(9))
            if op == 0x06:
                start_ns, end_ns = struct.unpack('<QQ', bio.read(16))
                spans.append(end_ns - start_ns)
            pos += 9 + length
    return spans


#: How long after a break of the loop (a safe state, or a step more than the watchdog's
#: periods after the one before: the graph's own stall on this VM) its tracking is not
#: judged: ten times the 50 ms blend into the law at a resume (config/controller_node.yaml).
SETTLE_S = 0.5


@dataclass(frozen=True)
class Window:
    """The controller's statuses over a stretch of a run. ``err_mm``: the largest leg error
    away from the safe state (mm); ``err_intact_mm``: the same over the statuses at least
    ``SETTLE_S`` after any break of the loop (a VM stall here has left 4-5 mm behind it on
    the way back, the loop's own error is ~0.1 mm); ``safe_fraction``; ``intact_fraction``:
    the share of the statuses that are judged."""

    err_mm: float
    err_intact_mm: float
    safe_fraction: float
    intact_fraction: float


class _Watch:
    """The controller's statuses ``(receive time (monotonic s), safe, max |leg error| m,
    measured period s)`` and the latest integer /diagnostics values of the plant,
    controller and kinematics node (``diag[who]``), on one single-threaded executor."""

    def __init__(self, context, name: str):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        from hexapod_msgs.msg import ControllerStatus
        from hexapod_ros import topics
        from hexapod_ros.qos import VOLATILE_STEP_QOS

        self.node = rclpy.create_node(name, context=context)
        self.status, self.diag = [], {}
        self.node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS,
                                      lambda m: self.status.append((time.monotonic(), m.safe_state,
                                                                    float(np.abs(m.tracking_error_m).max()),
                                                                    float(m.period_s))),
                                      VOLATILE_STEP_QOS)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, 50)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(self.node)

    def _on_diag(self, arr):
        for st in arr.status:
            for who in ('plant', 'controller', 'kinematics'):
                if st.name.endswith(who):
                    self.diag[who] = {kv.key: int(kv.value) for kv in st.values if kv.value.lstrip('-').isdigit()}

    def window(self, t0: float, t1: float) -> Window:
        """The statuses received in [t0, t1], judged as :class:`Window` says."""
        w = [s for s in self.status if t0 <= s[0] <= t1]
        broken = [t for t, safe, _, period_s in self.status if safe or period_s > WATCHDOG_PERIODS * PERIOD_S]
        intact = [not any(0.0 <= t - b <= SETTLE_S for b in broken) for t, *_ in w]
        moving = [(e, ok) for (_, safe, e, _), ok in zip(w, intact) if not safe]
        return Window(err_mm=1e3 * max((e for e, _ in moving), default=math.nan),
                      err_intact_mm=1e3 * max((e for e, ok in moving if ok), default=math.nan),
                      safe_fraction=float(np.mean([s[1] for s in w])), intact_fraction=float(np.mean(intact)))

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def _realtime_graph(tmp_path, env) -> subprocess.Popen:
    """NCFS on paper_sim_nominal, realtime, until SIGINT; its output in ``tmp_path``."""
    return subprocess.Popen(['bash', str(REPO / 'scripts' / 'graph.sh'), '--mode', 'realtime',
                             '--scenario', 'paper_sim_nominal', '--controller', 'ncfs',
                             '--log-dir', str(tmp_path / 'logs')], env=env, start_new_session=True,
                            stdout=open(tmp_path / 'graph.out', 'w'), stderr=subprocess.STDOUT)


def _run_writer(w: _Watch, argv: list[str], env) -> int:
    """Run a writer script (``python -c argv[0] argv[1:]``) to its end while ``w`` keeps
    listening; the number of messages it says it sent ("start ... end N")."""
    proc = subprocess.Popen([sys.executable, '-c', *argv], env=env, stdout=subprocess.PIPE, text=True)
    while proc.poll() is None:
        spin_for(w.ex, 0.1)
    words = proc.stdout.read().split()
    assert proc.returncode == 0 and words[:1] == ['start'] and 'end' in words, words
    return int(words[words.index('end') + 1])


FLOOD_S = 2.0
FLOOD_RATE_HZ = 5000.0     # 10x the loop rate


@pytest.mark.realtime
@pytest.mark.realtime_graph
def test_flood_from_a_rogue_writer_moves_nothing_and_is_counted(tmp_path, ros_env, rclpy_context):
    """The realtime graph under a flood on each of its four inputs in turn from a writer
    that is not the bound one, as ``ros2 topic pub -r`` would send them (``writer``
    empty), at up to 10x the loop rate (the rate the flooder reaches is printed):
    full-scale (+10 V, in range) ValveCommands, then LegStates, LegReferences and
    CartesianSetpoints (all zero). Each is refused before it is sampled, stepped or
    tracked, and counted; had the plant applied the commands the legs would run to their
    end stops (~250 mm). The timing figures under a flood are scripts/bench.sh flood's."""
    from hexapod_ros import topics

    sys.path.insert(0, str(REPO / 'scripts'))
    from bench_flood import FLOODER

    w = _Watch(rclpy_context, 'flood_test')
    graph = _realtime_graph(tmp_path, ros_env)
    try:
        spin_until(w.ex, lambda: sum(not s[1] for s in w.status) > 500 and len(w.diag) == 3, 60,
                   'the controller running out of its safe state')
        for topic, counter in ((topics.VALVE_COMMAND, ('plant', 'rejected_writer')),
                               (topics.LEG_STATE, ('controller', 'rejected_writer_states')),
                               (topics.LEG_REFERENCE, ('controller', 'rejected_writer_references')),
                               (topics.SETPOINT, ('kinematics', 'refused_writer'))):
            before = dict(w.diag[counter[0]])
            t0 = time.monotonic()
            n = _run_writer(w, [FLOODER, topic, str(FLOOD_RATE_HZ), str(FLOOD_S), 'full'], ros_env)
            t_end = time.monotonic()
            # counts from /diagnostics (once a second): wait for the refusals to show
            spin_until(w.ex, lambda: w.diag[counter[0]].get(counter[1], 0) > before.get(counter[1], 0), 5,
                       f'{counter[1]} counted')
            spin_for(w.ex, 1.5)
            after = w.diag[counter[0]]
            refused = after.get(counter[1], 0) - before.get(counter[1], 0)
            win = w.window(t0, t_end + 1.0)
            print(f'[flood] {topic}: {n} sent at {n / FLOOD_S:.0f} Hz, {refused} refused as another writer\'s; '
                  f'max leg error {win.err_mm:.3f} mm, safe-state fraction {win.safe_fraction:.4f}')
            # every refusal is one of the flood's: at most what was sent (the QoS depth
            # may drop the rest before the callback); none was used
            assert 0 < refused <= n
            for k in ('rejected_nonfinite', 'rejected_out_of_range', 'rejected_inputs', 'rejected_references',
                      'refused_nonfinite', 'refused_unreachable', 'refused_too_fast'):
                assert after.get(k, 0) == before.get(k, 0), f'{k}: a rogue message got past the writer check'
            assert win.err_mm < 100.0, 'the platform moved: a rogue command was applied'
        assert graph.poll() is None, 'a node of the graph ended under the flood'
    finally:
        end_session(graph)
        w.close()


# A careless or hostile user who names the bound writer in ``writer`` (as ``ros2 topic pub``
# can): argv topic, seconds, JSON of the message's fields. Publishes at 500 Hz, or with
# "answer": true (ValveCommand) one command per LegState, with that state's sequence, as a
# second controller would; prints 'start' once matched, 'end N' after.
ROGUE = r'''
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from hexapod_msgs.msg import CartesianSetpoint, LegReference, LegState, ValveCommand
topic, seconds, fields = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
kind = {'/hexapod/valve_command': ValveCommand, '/hexapod/leg_reference': LegReference,
        '/hexapod/setpoint': CartesianSetpoint}[topic]
answer = fields.pop('answer', False)
rclpy.init()
node = rclpy.create_node('careless_user')
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
pub = node.create_publisher(kind, topic, qos)
msg = kind()
for k, v in fields.items():
    setattr(msg, k, v)
n = 0
def send(state=None):
    global n
    if state is not None:
        msg.sequence = state.sequence
    msg.header.stamp = node.get_clock().now().to_msg()
    pub.publish(msg)
    n += 1
give_up = time.monotonic() + 10.0
while pub.get_subscription_count() < 1 and time.monotonic() < give_up:
    rclpy.spin_once(node, timeout_sec=0.05)
if answer:
    node.create_subscription(LegState, '/hexapod/leg_state', send,     # depth 1: the newest state
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
else:
    node.create_timer(0.002, send)
print('start', flush=True)
end = time.monotonic() + seconds
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.01)
print('end', n, flush=True)
'''
NAN = float('nan')
U64_MAX = 2 ** 64 - 1
#: What the issue's careless user sent, each with the bound writer's name: (case, topic,
#: fields, (who, the counters of its refusals: the first must grow)). A NaN answer that
#: comes later than 3 periods is refused as answering no recent state.
CARELESS = [
    ('a reachable setpoint at 1e6 m/s', '/hexapod/setpoint',
     {'writer': '/trajectory_node', 'pose': Geometry().neutral_pose.tolist(), 'velocity': [1e6, 0.0, 0.0, 0.0, 0.0, 0.0]},
     ('kinematics', ('refused_too_fast',))),
    ('+10 V with sequence 2^64 - 1', '/hexapod/valve_command',
     {'writer': '/controller_node', 'sequence': U64_MAX, 'input': [10.0] * 6, 'controller': 'ncfs'},
     ('plant', ('out_of_sequence',))),
    ('NaN answering each LegState', '/hexapod/valve_command',
     {'writer': '/controller_node', 'input': [NAN] * 6, 'controller': 'ncfs', 'answer': True},
     ('plant', ('rejected_nonfinite', 'out_of_sequence'))),
    ('a LegReference at 0.7 m of the 0.5 m stroke', '/hexapod/leg_reference',
     {'writer': '/kinematics_node', 'stroke_m': [0.7] * 6}, ('controller', ('rejected_references',))),
    ('a LegReference at 1e6 m/s', '/hexapod/leg_reference',
     {'writer': '/kinematics_node', 'stroke_m': [0.25] * 6, 'velocity_m_s': [1e6] * 6},
     ('controller', ('rejected_references',))),
]
#: Counters the graph's own traffic can raise too: a command of the controller that a VM
#: stall made late answers no recent state (out of sequence) as the rogue's do.
SHARED_COUNTERS = {'out_of_sequence'}
ROGUE_S = 1.0
#: The largest leg error judged while a case runs (m; :class:`Window`): the loop's own
#: error is ~0.1 mm; an applied +10 V moves the legs ~250 mm in 1 s, NaN commands held as
#: u = 0 gave 30-44 mm, a reference beyond the stroke 116-139 mm.
CARELESS_ERROR_MAX_M = 5e-3
#: The least share of a case's statuses that must be judged: one VM stall leaves out
#: SETTLE_S of a window of 3-4 s; a rogue that kept breaking the loop leaves out most.
CARELESS_INTACT_MIN = 0.5


@pytest.mark.realtime
@pytest.mark.realtime_graph
def test_a_careless_user_naming_the_bound_writer_is_refused_counted_and_moves_nothing(tmp_path, ros_env,
                                                                                        rclpy_context):
    """The issue's list against a running realtime graph, each message naming the writer
    its reader is bound to (so only the checks behind the writer's stand): too-fast
    setpoints, commands for no recent sample, NaN commands for every sample, references
    outside the stroke or the rate limits. Each is refused and counted; the controller's
    valid command and the last valid reference are kept, so tracking goes on."""
    w = _Watch(rclpy_context, 'careless_user_test')
    graph = _realtime_graph(tmp_path, ros_env)
    try:
        spin_until(w.ex, lambda: sum(not s[1] for s in w.status) > 500 and len(w.diag) == 3, 60,
                   'the controller running out of its safe state')
        for case, topic, fields, (who, counters) in CARELESS:
            before = dict(w.diag[who])
            t0 = time.monotonic()
            n = _run_writer(w, [ROGUE, topic, str(ROGUE_S), json.dumps(fields)], ros_env)
            t_end = time.monotonic()
            first = counters[0]
            spin_until(w.ex, lambda: w.diag[who].get(first, 0) > before.get(first, 0), 5, f'{first} counted')
            spin_for(w.ex, 1.5)
            refused = {c: w.diag[who].get(c, 0) - before.get(c, 0) for c in counters}
            win = w.window(t0, t_end + 1.0)
            print(f'[careless] {case}: {n} sent, refused ({who}) {refused}; max leg error '
                  f'{win.err_intact_mm:.3f} mm judged ({win.intact_fraction:.3f} of the statuses; '
                  f'{win.err_mm:.3f} mm with the rest), safe-state fraction {win.safe_fraction:.4f}')
            # counted, and never more often than sent (where only the rogue's can be counted)
            assert refused[first] > 0 and sum(v for c, v in refused.items() if c not in SHARED_COUNTERS) <= n
            # a rogue that broke the loop would leave little to judge; one that moved the
            # platform would show in what is judged
            assert win.intact_fraction >= CARELESS_INTACT_MIN, f'{case}: the loop broke for most of the case'
            assert win.err_intact_mm <= 1e3 * CARELESS_ERROR_MAX_M, f'{case}: the platform moved'
            assert win.err_mm < 100.0, f'{case}: the platform moved'
        assert graph.poll() is None, 'a node of the graph ended'
    finally:
        end_session(graph)
        w.close()


# --- kill -9 of each node of a running realtime graph, and the restarts ----------------
#
# One realtime graph (--keep-going: the runner reports a dead node and leaves the rest
# running), NCFS on paper_sim_nominal. In turn the controller, the kinematics node, the
# trajectory node and the plant get SIGKILL; each time the valves must go to u = 0 within
# the watchdog that covers the loss. The controller, the kinematics node and the trajectory
# node (its trajectory starts again at t = 0) are started again from the command lines the
# runner printed; the loop must come back, and the legs must follow the re-entry path the
# controller logs at each resume (hexapod_control.reentry, rebuilt here from the legs at
# its leg state and the reference): without it the law closes tens of mm at the valves'
# full speed.

#: config/controller_node.yaml: the LegState watchdog (periods, checked on the 2 ms timer or
#: the next sample) and the reference timeout; hexapod_plant.node_params: a command older
#: than 3 periods at a tick is stale.
WATCHDOG_PERIODS = 3
REFERENCE_TIMEOUT_S = 0.020
COMMAND_TIMEOUT_PERIODS = 3
#: How long each node stays dead before its restart (s).
DEAD_S = 1.0
#: The stretch of each restart's re-entry compared with the path (s), and the largest
#: distance of the legs from it: the loop's tracking error on the path (0.02-0.76 mm
#: measured, most of it from the 50 ms blend into the law at the resume) with a margin.
#: Without the path the law closes the gap (4-218 mm here) at up to the valves' 0.25 m/s.
REENTRY_WINDOW_S = 1.5
PATH_TOLERANCE_M = 5e-3
#: A path starts from the legs at rest (0.2 mm drift in 0.4 s of safe state measured): the
#: states before its leg state that may stand in for a missing one.
HELD_STATES = 5
#: hexapod_bringup.plan: each node's SCHED_FIFO priority below the plant's.
NODE_PRIORITY_BELOW_PLANT = {'plant_node': 0, 'controller_node': 1, 'kinematics_node': 2, 'trajectory_node': 3}


class _Listener:
    def __init__(self, context):
        import rclpy
        from rclpy.experimental import EventsExecutor

        from hexapod_msgs.msg import ControllerStatus, LegReference, LegState, ValveCommand
        from hexapod_ros import topics
        from hexapod_ros.qos import VOLATILE_STEP_QOS

        self.node = rclpy.create_node('kill_restart_test', context=context)
        self.status, self.cmds, self.states, self.refs = [], [], [], []
        self.answered = 0      # statuses out of the safe state so far (a count: a scan per callback lags)

        def stamp(h):
            return h.stamp.sec + 1e-9 * h.stamp.nanosec
        sub = self.node.create_subscription
        sub(ControllerStatus, topics.CONTROLLER_STATUS,
            lambda m: self._on_status(time.time(), stamp(m.header), bool(m.safe_state), m.message),
            VOLATILE_STEP_QOS)
        sub(ValveCommand, topics.VALVE_COMMAND,
            lambda m: self.cmds.append((stamp(m.header), m.controller, float(np.abs(m.input).max()))),
            VOLATILE_STEP_QOS)
        sub(LegState, topics.LEG_STATE,
            lambda m: self.states.append((stamp(m.header), int(m.sequence), np.array(m.stroke_m))), VOLATILE_STEP_QOS)
        sub(LegReference, topics.LEG_REFERENCE,
            lambda m: self.refs.append((time.time(), stamp(m.header), np.array(
                [m.stroke_m, m.velocity_m_s, m.acceleration_m_s2, m.jerk_m_s3]))), VOLATILE_STEP_QOS)
        self.ex = EventsExecutor(context=context)   # four topics at 500 Hz: the single-threaded one falls behind
        self.ex.add_node(self.node)

    def _on_status(self, t, st, safe, message):
        self.status.append((t, st, safe, message))
        self.answered += not safe

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def _restart(line: str, log, env) -> subprocess.Popen:
    """The printed command line, pasted into a shell, its output appended to ``log``."""
    return subprocess.Popen(['bash', '-c', f'source {REPO}/scripts/env.sh; exec {line}'], env=env,
                            stdout=open(log, 'a'), stderr=subprocess.STDOUT, start_new_session=True)


def _off_the_path(lis: _Listener, starts, t_end: float, limits) -> tuple[float, int, str]:
    """The legs' largest distance (m) from the re-entry paths the controller logged
    (``starts``: :class:`hexapod_tools.run_logs.ReentryStart`), each rebuilt as
    :class:`hexapod_control.reentry.ReentryPath` from the legs at its leg state and the
    reference there, over the samples up to the stamp ``t_end`` it answered out of the
    safe state; and how many samples that was. The reference at a stamp is the one
    received nearest to it, shifted by its derivatives (it jumps where a trajectory
    restarted: no interpolation across). The third item says why nothing was judged
    when the listener lacks what the rebuild needs ('' otherwise)."""
    from hexapod_control import LegReference
    from hexapod_control.reentry import ReentryPath

    refs = sorted(((r[1], r[2]) for r in lis.refs), key=lambda r: r[0])   # stamp, (4, 6): x and 3 rates
    rs = np.array([r[0] for r in refs])
    states = {k: (s, x) for s, k, x in lis.states}
    safe_at = {st: safe for _, st, safe, _ in lis.status}

    def ref_at(stamp):
        i = int(np.clip(np.searchsorted(rs, stamp), 1, len(rs) - 1))
        i -= stamp - rs[i - 1] < rs[i] - stamp
        return LegReference(*refs[i][1]).shifted(stamp - rs[i])
    off, n = 0.0, 0
    for p, nxt in zip(starts, [*starts[1:], None]):
        held = next((states[k] for k in range(p.leg_state, p.leg_state - HELD_STATES, -1) if k in states), None)
        if held is None:
            return off, n, f'the listener has no leg state near {p.leg_state}, where a path starts'
        path = ReentryPath(limits)
        d = path.start(p.leg_state * PERIOD_S, held[1], ref_at(states.get(p.leg_state, held)[0]))
        if not (abs(path.gap_m - p.gap_m) <= 1e-3 and abs(d - p.duration_s) <= 0.1):
            return off, n, (f'the path rebuilt from what the listener received is not the logged one: {p}, '
                            f'gap {path.gap_m:.4f} m, {d:.2f} s')
        for k in range(p.leg_state, nxt.leg_state if nxt else max(states) + 1):
            if k not in states:
                continue
            stamp, x = states[k]
            if stamp > t_end:
                break
            if safe_at.get(stamp, True):              # safe, or its status not received
                continue
            off = max(off, float(np.abs(x - path.apply(k * PERIOD_S, ref_at(stamp)).stroke_m).max()))
            n += 1
    return off, n, ''


@pytest.mark.realtime
@pytest.mark.realtime_graph
def test_kill_9_of_each_node_goes_safe_and_a_restart_re_enters_along_the_path(tmp_path, ros_env, rclpy_context):
    from hexapod_control.reentry import ReentryLimits

    limits = ReentryLimits()
    logs = tmp_path / 'logs'
    out = tmp_path / 'graph.out'
    graph = subprocess.Popen(['bash', str(REPO / 'scripts' / 'graph.sh'), '--mode', 'realtime', '--keep-going',
                              '--scenario', 'paper_sim_nominal', '--controller', 'ncfs', '--log-dir', str(logs)],
                             env=ros_env, start_new_session=True, stdout=open(out, 'w'), stderr=subprocess.STDOUT)
    lis = _Listener(rclpy_context)
    restarted: list[subprocess.Popen] = []
    judged: list[str] = []      # the restarts whose re-entry path was judged


    try:
        spin_until(lis.ex, lambda: lis.answered >= 500, 90, 'the controller running out of its safe state')
        lines = graph_lines(out.read_text())
        # each target node under SCHED_FIFO at its priority once ready, on every thread
        fifo = 'SCHED_FIFO not permitted' not in out.read_text()

        def policy(name: str, pid: int) -> None:
            expected = {(1, AUTO_RT_PRIORITY - NODE_PRIORITY_BELOW_PLANT[name])} if fifo else {(0, 0)}
            assert set(thread_policies(pid)) == expected, (name, thread_policies(pid))
        for name in NODE_PRIORITY_BELOW_PLANT:
            policy(name, lines[name][0])
        ctl_log = logs / 'controller_node.log'
        for name in ('controller_node', 'kinematics_node', 'trajectory_node'):
            pid, line = lines[name]
            spin_for(lis.ex, 1.0)
            t_kill = time.time()
            os.kill(pid, signal.SIGKILL)
            spin_for(lis.ex, DEAD_S)
            if name == 'controller_node':
                # the plant's own watchdog: the held command is stale after 3 periods, u = 0
                stale = [(t, m) for t, m in stamped_lines((logs / 'plant_node.log').read_text())
                         if t > t_kill and m.startswith('stale command')]
                assert stale, f'the plant never held u = 0 after the controller died\n{out.read_text()[-2000:]}'
                age_ms = float(re.search(r'\(([0-9.]+) ms old\)', stale[0][1]).group(1))
                print(f'\n[kill] controller_node: the plant held u = 0 at a command age of {age_ms} ms '
                      f'({1e3 * (stale[0][0] - t_kill):.1f} ms after the kill)')
                assert age_ms <= 1e3 * (COMMAND_TIMEOUT_PERIODS + 1) * PERIOD_S
            else:
                # the reference stops: the controller's safe state once it is older than the timeout
                trips = [(t, why) for t, why in watchdog_trips(ctl_log.read_text()) if t > t_kill]
                assert trips, f'no safe state after {name} died\n{out.read_text()[-2000:]}'
                topic, age_ms = stale_input_age_ms(trips[0][1]) or ('', math.nan)
                assert topic == 'leg_reference', trips[0][1]
                print(f'[kill] {name}: safe at a reference age of {age_ms} ms '
                      f'({1e3 * (trips[0][0] - t_kill):.1f} ms after the kill)')
                assert age_ms <= 1e3 * (REFERENCE_TIMEOUT_S + 2 * PERIOD_S)
                # every command for a sample after the trip: safe, u = 0 (its stamp: the sample's);
                # a listener that a VM stall left behind catches up (the loop stays safe till the restart)
                spin_until(lis.ex, lambda: lis.cmds and lis.cmds[-1][0] > trips[0][0] + PERIOD_S, 10,
                           'a ValveCommand for a sample after the trip')
                safe_cmds = [c for c in lis.cmds if c[0] > trips[0][0] + PERIOD_S]
                assert safe_cmds and all(c[1] == 'safe' and c[2] == 0.0 for c in safe_cmds), \
                    {(c[1], c[2]) for c in safe_cmds}
            t_restart = time.time()
            restarted.append(_restart(line, logs / f'{name}.restart.log', ros_env))
            answered = lis.answered
            spin_until(lis.ex, lambda: lis.answered >= answered + 250, 60, f'the loop back after {name} restarted')
            policy(name, restarted[-1].pid)                 # bash exec'd env, env exec'd the node
            t_resume = next(s for t, s, safe, _ in lis.status if t > t_restart and not safe)
            spin_for(lis.ex, REENTRY_WINDOW_S + 0.2)
            if name == 'controller_node':
                ctl_log = logs / 'controller_node.restart.log'
            starts = [p for p in reentry_starts(ctl_log.read_text()) if p.t_s > t_restart]
            assert starts, f'no re-entry path logged after {name} restarted'
            off, n, why = _off_the_path(lis, starts, t_resume + REENTRY_WINDOW_S, limits)
            if why:     # the listener (normal policy) missed data, in a VM stall: said, not judged
                print(f'[kill] {name} restarted: path not judged: {why}')
                continue
            judged.append(name)
            legs = np.array([x for s, _, x in lis.states if t_resume <= s <= t_resume + REENTRY_WINDOW_S])
            print(f'[kill] {name} restarted: back {t_resume - t_restart:.2f} s after its start, gap '
                  f'{1e3 * starts[0].gap_m:.1f} mm, on a {starts[0].duration_s:.1f} s path ({len(starts)} path(s)); '
                  f'legs within {1e3 * off:.2f} mm of it over {n} samples of {REENTRY_WINDOW_S} s, strokes '
                  f'{1e3 * legs.min():.1f}-{1e3 * legs.max():.1f} mm')
            assert n >= 0.5 * REENTRY_WINDOW_S / PERIOD_S, f'{n} samples of the path received'
            assert off <= PATH_TOLERANCE_M, f'{name}: the legs {1e3 * off:.1f} mm off the re-entry path'
        assert judged, 'no restart\'s re-entry path could be judged from what the listener received'
        # the plant: the controller's LegState watchdog
        pid = lines['plant_node'][0]
        t_kill = time.time()
        os.kill(pid, signal.SIGKILL)
        spin_for(lis.ex, 0.5)
        trips = [(t, why) for t, why in watchdog_trips(ctl_log.read_text()) if t > t_kill]
        assert trips, f'no safe state after the plant died\n{out.read_text()[-2000:]}'
        topic, age_ms = stale_input_age_ms(trips[0][1]) or ('', math.nan)
        print(f'[kill] plant_node: the controller safe at a LegState age of {age_ms} ms')
        assert topic == 'leg_state' and age_ms <= 1e3 * (WATCHDOG_PERIODS + 1) * PERIOD_S, trips[0][1]
        # the runner named each death and left the rest running (it ends once none of its own is left)
        for name in ('controller_node', 'kinematics_node', 'trajectory_node', 'plant_node'):
            spin_until(lis.ex, lambda: f'{name} exited early with status -9 (killed by SIGKILL)' in out.read_text(),
                       5, f'the runner naming {name}')
    finally:
        for p in [graph, *restarted]:
            end_session(p)
        lis.close()
