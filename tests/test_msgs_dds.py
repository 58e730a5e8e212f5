"""Every hexapod_msgs type crosses between two processes over real DDS, field for field."""
from __future__ import annotations

import time

import numpy as np
import pytest

from hexapod_testing import PYTHON, REPO, start_process, stop_process

pytestmark = pytest.mark.dds

TYPES = ['CartesianSetpoint', 'LegReference', 'LegState', 'ValveCommand',
         'ControllerStatus', 'PlantTruth']


def _fill(msg, rng: np.random.Generator):
    """Give every field of msg a distinctive random value; return msg."""
    for field, ftype in msg.get_fields_and_field_types().items():
        if field == 'header':
            msg.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
            msg.header.stamp.nanosec = int(rng.integers(0, 10**9 - 1))
            msg.header.frame_id = 'base'
        elif ftype.startswith('double['):
            n = int(ftype[len('double['):-1])
            setattr(msg, field, rng.normal(size=n) * 1e3)
        elif ftype == 'double':
            setattr(msg, field, float(rng.normal()))
        elif ftype in ('uint64', 'uint32'):
            setattr(msg, field, int(rng.integers(0, 2**31)))
        elif ftype == 'boolean':
            setattr(msg, field, bool(rng.integers(0, 2)))
        elif ftype == 'string':
            setattr(msg, field, f'value-{int(rng.integers(0, 1000))}')
        else:
            raise AssertionError(f'{type(msg).__name__}.{field}: untested field type {ftype}')
    return msg


def _equal(a, b) -> bool:
    for field in a.get_fields_and_field_types():
        va, vb = getattr(a, field), getattr(b, field)
        if isinstance(va, np.ndarray):
            if not np.array_equal(va, vb):
                return False
        elif va != vb:
            return False
    return True


def test_fill_covers_every_field_and_detects_difference():
    import hexapod_msgs.msg as hm

    rng = np.random.default_rng(0)
    for name in TYPES:
        a = _fill(getattr(hm, name)(), rng)
        b = _fill(getattr(hm, name)(), rng)
        assert not _equal(a, b), name


def test_every_type_round_trips_between_processes(rclpy_context, ros_env, tmp_path):
    import rclpy
    import hexapod_msgs.msg as hm
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    peer = start_process([PYTHON, str(REPO / 'tests' / '_msg_echo_peer.py')], ros_env,
                         tmp_path / 'peer.log')
    node = rclpy.create_node('msg_roundtrip_test', context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    rng = np.random.default_rng(42)
    sent = {name: [_fill(getattr(hm, name)(), rng) for _ in range(5)] for name in TYPES}
    received = {name: [] for name in TYPES}
    pubs = {}
    try:
        for name in TYPES:
            cls = getattr(hm, name)
            pubs[name] = node.create_publisher(cls, f'/echo_in/{name}', qos)
            node.create_subscription(cls, f'/echo_out/{name}',
                                     lambda m, n=name: received[n].append(m), qos)
        deadline = time.monotonic() + 30.0
        # Wait until the peer has matched every topic both ways.
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in pubs.values()) and all(
                    node.count_publishers(f'/echo_out/{n}') > 0 for n in TYPES):
                break
            executor.spin_once(timeout_sec=0.05)
        else:
            pytest.fail('echo peer never matched: ' + (tmp_path / 'peer.log').read_text())
        time.sleep(0.5)  # let the peer's subscriptions to our publishers match as well
        for name in TYPES:
            for msg in sent[name]:
                pubs[name].publish(msg)
        while time.monotonic() < deadline and any(
                len(received[n]) < len(sent[n]) for n in TYPES):
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
        stop_process(peer)
    for name in TYPES:
        assert len(received[name]) == len(sent[name]), f'{name}: {len(received[name])} received'
        for a, b in zip(sent[name], received[name]):
            assert _equal(a, b), name
