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
