"""Faults of real processes: a recorder killed with SIGKILL, its bag recovered.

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

import pathlib
import signal
import subprocess
import time

import pytest
from rosbags.highlevel import AnyReader

from hexapod_testing import installed_executable, start_process

pytestmark = [pytest.mark.dds, pytest.mark.system]

N_LEG_STATES = 750                      # 1.5 s at 500 Hz


def _counts(bag: pathlib.Path) -> dict[str, int]:
    with AnyReader([bag]) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def test_recorder_sigkill_then_recover_loses_at_most_one_chunk(tmp_path, ros_env, rclpy_context):
    import rclpy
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


FLOOD_S = 2.0
FLOOD_RATE_HZ = 5000.0     # 10x the loop rate


@pytest.mark.realtime
def test_flood_from_a_rogue_writer_moves_nothing_and_is_counted(tmp_path, ros_env, rclpy_context):
    """The realtime graph under a flood on each of its four inputs in turn from a writer
    that is not the bound one, as ``ros2 topic pub -r`` would send them (``writer``
    empty), at up to 10x the loop rate (the rate the flooder reaches is printed):
    full-scale (+10 V, in range) ValveCommands, then LegStates, LegReferences and
    CartesianSetpoints (all zero). Each is refused before it is sampled, stepped or
    tracked, and counted; had the plant applied the commands the legs would run to their
    end stops (~250 mm). The timing figures under a flood are scripts/bench.sh flood's."""
    import os
    import sys

    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from hexapod_msgs.msg import ControllerStatus
    from hexapod_ros import topics
    from hexapod_ros.qos import VOLATILE_STEP_QOS
    from hexapod_testing import REPO, spin_for, spin_until

    sys.path.insert(0, str(REPO / 'scripts'))
    from bench_flood import FLOODER

    node = rclpy.create_node('flood_test', context=rclpy_context)
    status, diag = [], {}
    node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS,
                             lambda m: status.append((time.monotonic(), m.safe_state,
                                                      float(np.abs(m.tracking_error_m).max()))),
                             VOLATILE_STEP_QOS)

    def on_diag(arr):
        for st in arr.status:
            for who in ('plant', 'controller', 'kinematics'):
                if st.name.endswith(who):
                    diag[who] = {kv.key: int(kv.value) for kv in st.values if kv.value.lstrip('-').isdigit()}
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag, 50)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    graph = subprocess.Popen(['bash', str(REPO / 'scripts' / 'graph.sh'), '--mode', 'realtime',
                              '--scenario', 'paper_sim_nominal', '--controller', 'ncfs',
                              '--log-dir', str(tmp_path / 'logs')], env=ros_env, start_new_session=True,
                             stdout=open(tmp_path / 'graph.out', 'w'), stderr=subprocess.STDOUT)
    try:
        spin_until(ex, lambda: sum(not s for _, s, _ in status) > 500 and len(diag) == 3, 60,
                   'the controller running out of its safe state')
        sent = {}
        for topic, counter in ((topics.VALVE_COMMAND, ('plant', 'rejected_writer')),
                               (topics.LEG_STATE, ('controller', 'rejected_writer_states')),
                               (topics.LEG_REFERENCE, ('controller', 'rejected_writer_references')),
                               (topics.SETPOINT, ('kinematics', 'refused_writer'))):
            before = dict(diag[counter[0]])
            t0 = time.monotonic()
            flooder = subprocess.Popen([sys.executable, '-c', FLOODER, topic, str(FLOOD_RATE_HZ), str(FLOOD_S),
                                        'full'], env=ros_env, stdout=subprocess.PIPE, text=True)
            while flooder.poll() is None:
                spin_for(ex, 0.1)
            words = flooder.stdout.read().split()
            assert flooder.returncode == 0 and words[:1] == ['start'] and 'end' in words, words
            n = sent[topic] = int(words[words.index('end') + 1])
            t_end = time.monotonic()
            # counts from /diagnostics (once a second): wait for the refusals to show
            spin_until(ex, lambda: diag[counter[0]].get(counter[1], 0) > before.get(counter[1], 0), 5,
                       f'{counter[1]} counted')
            spin_for(ex, 1.5)
            after = diag[counter[0]]
            refused = after.get(counter[1], 0) - before.get(counter[1], 0)
            window = [(s, e) for t, s, e in status if t0 <= t <= t_end + 1.0]
            err_mm = 1e3 * max(e for s, e in window if not s)
            print(f'[flood] {topic}: {n} sent at {n / FLOOD_S:.0f} Hz, {refused} refused as another writer\'s; '
                  f'max leg error {err_mm:.3f} mm, safe-state fraction {np.mean([s for s, _ in window]):.4f}')
            # every refusal is one of the flood's: at most what was sent (the QoS depth
            # may drop the rest before the callback); none was used
            assert 0 < refused <= n
            for k in ('rejected_nonfinite', 'rejected_out_of_range', 'rejected_inputs', 'rejected_references',
                      'refused_nonfinite', 'refused_unreachable', 'refused_too_fast'):
                assert after.get(k, 0) == before.get(k, 0), f'{k}: a rogue message got past the writer check'
            assert err_mm < 100.0, 'the platform moved: a rogue command was applied'
        assert graph.poll() is None, 'a node of the graph ended under the flood'
    finally:
        os.killpg(graph.pid, signal.SIGINT)
        try:
            graph.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(graph.pid, signal.SIGKILL)
        ex.shutdown()
        node.destroy_node()
