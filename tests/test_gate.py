"""hexapod_ros.gate over real DDS: nothing published before the match is lost."""
from __future__ import annotations

import time

import pytest

from hexapod_testing import spin_for

pytestmark = pytest.mark.dds


def test_parse_counts():
    from hexapod_ros.gate import parse_counts

    assert parse_counts(['/a:2', '', '/b/c:0']) == {'/a': 2, '/b/c': 0}
    for bad in (['a:2'], ['/a'], ['/a:x'], ['/a:-1']):
        with pytest.raises(ValueError, match='topic:count'):
            parse_counts(bad)


def test_messages_queued_until_matched_then_sent_in_order(rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Int32

    from hexapod_ros.gate import MatchGate

    # A VOLATILE subscriber: without the gate, messages sent before it matched are gone.
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub_node = rclpy.create_node('gate_pub', context=rclpy_context)
    sub_node = rclpy.create_node('gate_sub', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(pub_node)
    ex.add_node(sub_node)
    opened = []
    gate = MatchGate(pub_node, {'/gate_test': 1}, on_open=lambda: opened.append(True))
    pub = gate.create_publisher(Int32, '/gate_test', qos)
    ungated = pub_node.create_publisher(Int32, '/ungated_test', qos)
    for k in range(5):
        pub.publish(Int32(data=k))
        ungated.publish(Int32(data=k))
    assert not gate.is_open and gate.waiting_for() == ['/gate_test (0/1)']
    got, got_ungated = [], []
    sub_node.create_subscription(Int32, '/gate_test', lambda m: got.append(m.data), qos)
    sub_node.create_subscription(Int32, '/ungated_test', lambda m: got_ungated.append(m.data), qos)
    deadline = time.monotonic() + 20
    while len(got) < 5 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.02)
    pub.publish(Int32(data=5))
    while len(got) < 6 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.02)
    ex.shutdown()
    assert got == [0, 1, 2, 3, 4, 5] and opened == [True]
    assert got_ungated == [], 'control: a plain publisher loses what it sent before the match'


@pytest.mark.parametrize('side', ['none', 'writer', 'reader'])
def test_realtime_gate_holds_nothing_and_announces_once_matched(rclpy_context, side):
    """hold=False: a publication before the match goes out at once (DDS drops it for the
    unmatched reader, as a plain publisher's); the latched announcement comes only once
    the expected end is matched: the gate's writer to a subscriber, or the gate's reader
    to a publisher (at once with nothing expected), exactly once."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Int32, String

    from hexapod_ros.gate import MatchGate
    from hexapod_ros.qos import LATCHED_QOS, VOLATILE_STEP_QOS

    # topics of this case only: the session shares one domain, and a previous case's
    # participant can outlive its context briefly (its publisher matched here once)
    out_t, in_t, ready_t = (f'/rt_gate_{side}_{name}' for name in ('out', 'in', 'ready'))
    gate_node = rclpy.create_node('rt_gate', context=rclpy_context)
    peer = rclpy.create_node('rt_gate_peer', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(gate_node)
    ex.add_node(peer)
    gate = MatchGate(gate_node, {out_t: int(side == 'writer')}, hold=False,
                     announce_topic=ready_t, expected_publishers={in_t: int(side == 'reader')})
    pub = gate.create_publisher(Int32, out_t, VOLATILE_STEP_QOS)
    got_in = []
    gate.create_subscription(Int32, in_t, lambda m: got_in.append(m.data), VOLATILE_STEP_QOS)
    pub.publish(Int32(data=0))
    assert gate.is_open == (side == 'none')
    ready, got = [], []
    peer.create_subscription(String, ready_t, lambda m: ready.append(m.data), LATCHED_QOS)

    if side != 'none':
        spin_for(ex, 1.0)
        assert ready == [] and gate.waiting_for() == [
            f'{out_t} (0/1)' if side == 'writer' else f'{in_t} (0/1 publishers)']
    sub = peer.create_subscription(Int32, out_t, lambda m: got.append(m.data), VOLATILE_STEP_QOS)
    in_pub = peer.create_publisher(Int32, in_t, VOLATILE_STEP_QOS)
    spin_for(ex, 20, lambda: ready and pub.get_subscription_count() and sub.get_publisher_count())
    spin_for(ex, 0.5)
    assert ready == ['/rt_gate'] and gate.is_open and gate.waiting_for() == []
    pub.publish(Int32(data=1))
    spin_for(ex, 10, lambda: 1 in got)
    assert in_pub.get_subscription_count() == 1
    ex.shutdown()
    gate_node.destroy_node()
    peer.destroy_node()
    assert got == [1], 'nothing was held for the late reader'


def test_publish_after_shutdown_is_dropped_but_real_errors_raise(ros_domain_id):
    """A callback still running when Ctrl-C shut the context down publishes into a dead
    context: dropped quietly (no FATAL from the executor). With the context alive a
    publish error still raises."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import Int32, String

    from hexapod_ros.gate import MatchGate

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    node = rclpy.create_node('gate_shutdown', context=ctx)
    pub = MatchGate(node, {}).create_publisher(Int32, '/gate_shutdown_test', 10)
    pub.publish(Int32(data=1))
    with pytest.raises(TypeError):
        pub.publish(String(data='wrong type'))

    class _ShutDownMidPublish:
        # the signal handler shutting the context down between the gate's check and the
        # publish: the race a check before the publish loses
        def __init__(self, inner):
            self.inner = inner

        def publish(self, msg):
            ctx.try_shutdown()
            self.inner.publish(msg)

    real = pub.publisher
    pub.publisher = _ShutDownMidPublish(real)
    pub.publish(Int32(data=2))   # must not raise
    pub.publisher = real
    pub.publish(Int32(data=3))   # nor after
