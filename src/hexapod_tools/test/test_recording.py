"""recording (ROS-free): the recorder's plan, its accounting of what was written, its shutdown."""
from __future__ import annotations

import datetime
import pathlib
import signal
import subprocess
import sys

import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability

from hexapod_tools.bag_writer import make_qos
from hexapod_tools.recording import (DEFAULT_TOPICS, Recording, RecordingPlan, StopSignal,
                                     default_bag_name, spin_then_drain)
from hexapod_ros.typestore import hexapod_typestore

NOW = datetime.datetime(2025, 3, 4, 5, 6, 7, tzinfo=datetime.timezone.utc)


def _plan(tmp_path, **kw):
    args = dict(bag_path=str(tmp_path / 'bag'), topics=[t for t, _ in DEFAULT_TOPICS],
                types=[m for _, m in DEFAULT_TOPICS])
    args.update(kw)
    return RecordingPlan.from_parameters(**args)


def _yaml(path):
    from ruamel.yaml import YAML
    return YAML(typ='safe').load(pathlib.Path(path).read_text())['rosbag2_bagfile_information']


def test_no_rclpy_imported():
    code = 'import sys, hexapod_tools.recording; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_plan_defaults_qos_per_topic(tmp_path):
    """Node defaults (['']: ROS's empty array): all reliable, keep-last 1000, run_info latched."""
    plan = _plan(tmp_path, best_effort_topics=[''], ready_publishers=[''])
    assert [(t.topic, t.msgtype) for t in plan.topics] == list(DEFAULT_TOPICS)
    assert {t.topic for t in plan.topics if t.transient_local} == {'/hexapod/run_info'}
    assert all(t.reliable and t.depth == 1000 for t in plan.topics)
    assert plan.ready_counts == {} and plan.drain_timeout_s == 1.0
    assert plan.bag_path == tmp_path / 'bag'


def test_plan_qos_choice_and_short_type_names(tmp_path):
    plan = _plan(tmp_path, topics=['/a', '/b', '/c'],
                 types=['std_msgs/String', 'std_msgs/msg/String', ' hexapod_msgs/LegState '],
                 transient_local_topics=['/b', '/not_recorded'], best_effort_topics=['/c', ''],
                 qos_depth=7)
    got = [(t.topic, t.msgtype, t.reliable, t.transient_local, t.depth) for t in plan.topics]
    assert got == [('/a', 'std_msgs/msg/String', True, False, 7),
                   ('/b', 'std_msgs/msg/String', True, True, 7),
                   ('/c', 'hexapod_msgs/msg/LegState', False, False, 7)]
    q = plan.topics[1].bag_qos()
    assert q == make_qos(transient_local=True, depth=7, deadline_ns=0, lifespan_ns=0, lease_ns=0)
    assert plan.topics[2].bag_qos().reliability == QosReliability.BEST_EFFORT


def test_plan_ready_counts_parsed(tmp_path):
    plan = _plan(tmp_path, ready_publishers=['/hexapod/leg_state:1', '', '/hexapod/valve_command:2'])
    assert plan.ready_counts == {'/hexapod/leg_state': 1, '/hexapod/valve_command': 2}


def test_empty_bag_path_named_by_utc_time(tmp_path):
    assert default_bag_name(NOW) == 'hexapod_20250304_050607'
    assert _plan(tmp_path, bag_path='', now=NOW).bag_path == pathlib.Path('hexapod_20250304_050607')


@pytest.mark.parametrize('kw, needle', [
    (dict(ready_publishers=['/hexapod/not_recorded:1']), 'names topics not recorded'),
    (dict(ready_publishers=['/hexapod/leg_state']), 'expected "/topic:count"'),
    (dict(ready_publishers=['/hexapod/leg_state:-1']), 'expected "/topic:count"'),
    (dict(topics=['/a'], types=['std_msgs/msg/String', 'std_msgs/msg/String']), 'equal length'),
    (dict(topics=[], types=[]), 'non-empty'),
    (dict(topics=['/a', '/a'], types=['std_msgs/String'] * 2), 'duplicates'),
    (dict(types=['nope'] * len(DEFAULT_TOPICS)), 'pkg/msg/Type'),
    (dict(qos_depth=0), 'qos_depth must be >= 1'),
], ids=['unrecorded', 'no-count', 'negative', 'lengths', 'empty', 'duplicates', 'type', 'depth'])
def test_bad_parameters_refused(tmp_path, kw, needle):
    with pytest.raises(ValueError, match=needle):
        _plan(tmp_path, **kw)


def test_unknown_type_refused_before_the_bag_exists(tmp_path):
    plan = _plan(tmp_path, topics=['/a'], types=['nope_msgs/msg/X'])
    with pytest.raises(ValueError, match='nope_msgs/msg/X'):
        Recording(plan, hexapod_typestore())
    assert not (tmp_path / 'bag').exists()


def test_existing_bag_path_refused(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(FileExistsError, match='exists already'):
        Recording(_plan(tmp_path), hexapod_typestore())


def test_recording_counts_and_offered_qos(tmp_path):
    """Connections on the first message only, with the publishers' QoS when given, else the
    subscription's; per-topic counts (0 for a silent topic) in the summary and metadata."""
    store = hexapod_typestore()
    plan = _plan(tmp_path, topics=['/info', '/ls', '/silent'],
                 types=['std_msgs/msg/String', 'std_msgs/msg/Int32', 'std_msgs/msg/String'],
                 transient_local_topics=['/info'])
    rec = Recording(plan, store)
    asked = []

    def offered():
        asked.append(1)
        return [make_qos(transient_local=True, depth=1)]

    info = store.serialize_cdr(store.types['std_msgs/msg/String'](data='run'), 'std_msgs/msg/String')
    rec.write('/info', 5, info, offered)
    rec.write('/info', 6, info, offered)
    for k in range(4):
        msg = store.types['std_msgs/msg/Int32'](data=k)
        rec.write('/ls', 10 + k, store.serialize_cdr(msg, 'std_msgs/msg/Int32'), lambda: None)
    assert len(asked) == 1 and rec.received == 6
    counts = rec.close()
    assert counts == {'/info': 2, '/ls': 4, '/silent': 0}
    assert rec.summary(counts) == (f'bag {tmp_path / "bag"} closed, 6 messages:\n'
                                   '  /info: 2\n  /ls: 4\n  /silent: 0')
    rec.write('/ls', 99, b'', None)          # after close: counted, dropped
    rec.write('/silent', 99, b'', None)
    assert rec.received == 8 and rec.close() == counts

    topics = {t['topic_metadata']['name']: t for t in _yaml(tmp_path / 'bag' / 'metadata.yaml')
              ['topics_with_message_count']}
    assert {n: t['message_count'] for n, t in topics.items()} == {'/info': 2, '/ls': 4}
    assert 'transient_local' in str(topics['/info']['topic_metadata']['offered_qos_profiles'])
    with AnyReader([tmp_path / 'bag']) as reader:
        ls = [reader.deserialize(raw, c.msgtype).data for c, t, raw in reader.messages()
              if c.topic == '/ls']
        conn = next(c for c in reader.connections if c.topic == '/ls')
        qos = conn.ext.offered_qos_profiles[0]
    assert ls == [0, 1, 2, 3]
    # no publisher QoS known: the subscription's (reliable, volatile, keep-last 1000)
    assert (qos.reliability, qos.durability, qos.depth) == (
        QosReliability.RELIABLE, QosDurability.VOLATILE, 1000)


def test_stop_signal_first_stops_second_abandons():
    stop = StopSignal()
    assert stop.signum is None
    stop(signal.SIGTERM)
    assert stop.signum == signal.SIGTERM
    with pytest.raises(KeyboardInterrupt):
        stop(signal.SIGINT)
    assert stop.signum == signal.SIGTERM


class _FakeExecutor:
    """spin_once on a fake clock: the stop comes at spin ``stop_at``; each later spin takes
    one message while ``backlog`` lasts."""

    def __init__(self, stop, stop_at, backlog, ok_until=None):
        self.t_s, self.spins, self.timeouts = 0.0, 0, []
        self.stop, self.stop_at, self.backlog, self.received = stop, stop_at, backlog, 0
        self.ok_until = ok_until

    def spin_once(self, timeout_s):
        self.spins += 1
        self.timeouts.append(timeout_s)
        self.t_s += timeout_s
        if self.spins == self.stop_at:
            self.stop(signal.SIGINT)
        elif self.stop.signum is not None and self.backlog:
            self.backlog -= 1
            self.received += 1

    def ok(self):
        return self.ok_until is None or self.spins < self.ok_until


def _drain(ex, timeout_s):
    spin_then_drain(ex.spin_once, ex.ok, ex.stop, lambda: ex.received, timeout_s,
                    poll_s=0.1, drain_poll_s=0.02, clock=lambda: ex.t_s)


def test_drain_takes_the_backlog_then_three_idle_polls():
    ex = _FakeExecutor(StopSignal(), stop_at=5, backlog=10)
    _drain(ex, timeout_s=10.0)
    assert ex.received == 10
    assert ex.timeouts == [0.1] * 5 + [0.02] * 13    # 10 with a message, 3 idle


def test_drain_bounded_by_its_timeout():
    ex = _FakeExecutor(StopSignal(), stop_at=2, backlog=10**6)
    _drain(ex, timeout_s=0.2)
    assert ex.timeouts[:2] == [0.1, 0.1]
    assert 9 <= ex.received <= 11      # 0.2 s of 0.02 s polls (float rounding either way)


def test_shutdown_context_ends_both_phases():
    ex = _FakeExecutor(StopSignal(), stop_at=None, backlog=0, ok_until=4)
    _drain(ex, timeout_s=10.0)
    assert ex.spins == 4 and ex.stop.signum is None
