"""recorder_node end to end over DDS: a subprocess records what this process publishes."""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytestmark = pytest.mark.dds

N = 300


def _recorder_env(ros_env):
    import hexapod_control
    import hexapod_tools
    env = dict(ros_env)
    extra = [str(pathlib.Path(m.__file__).resolve().parents[1]) for m in (hexapod_tools, hexapod_control)]
    env['PYTHONPATH'] = os.pathsep.join(extra + [env.get('PYTHONPATH', '')])
    return env


def _start(ros_env, bag, *params):
    args = [sys.executable, '-m', 'hexapod_tools.recorder_node', '--ros-args',
            '-p', f'bag_path:={bag}', *params]
    return subprocess.Popen(args, env=_recorder_env(ros_env), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _wait_matched(node, pubs, proc, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if all(p.get_subscription_count() > 0 for p in pubs):
            return
        if proc.poll() is not None:
            pytest.fail(f'recorder exited early:\n{proc.stdout.read()}')
        time.sleep(0.05)
    pytest.fail('recorder subscriptions never matched')


def _wait_acked(pubs, timeout_s=30.0):
    """Every reliable sample reached the recorder's reader; the recorder drains the rest."""
    from rclpy.duration import Duration
    for p in pubs:
        assert p.wait_for_all_acked(Duration(seconds=timeout_s)), p.topic_name


def _stop(proc, sig):
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f'recorder did not exit on {sig!r}:\n{out}')
    return proc.returncode, out


def _read(bag):
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        msgs = {}
        for c, _, raw in reader.messages():
            msgs.setdefault(c.topic, []).append(reader.deserialize(raw, c.msgtype))
    return msgs


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_records_exactly_what_was_published(tmp_path, ros_env, rclpy_context, sig):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from hexapod_msgs.msg import ControllerStatus, LegState, PlantTruth, ValveCommand

    from rclpy.node import Node
    node = Node('recorder_test_pub', context=rclpy_context)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    # run_info is published (latched) *before* the recorder starts
    pub_info = node.create_publisher(String, '/hexapod/run_info', latched)
    info = {'scenario': 's', 'controller': 'ncfs', 'theta_min': [0, 0, 0, 0]}
    pub_info.publish(String(data=json.dumps(info)))
    pubs = {
        '/hexapod/leg_state': (node.create_publisher(LegState, '/hexapod/leg_state', qos), LegState),
        '/hexapod/plant/truth': (node.create_publisher(PlantTruth, '/hexapod/plant/truth', qos), PlantTruth),
        '/hexapod/valve_command': (node.create_publisher(ValveCommand, '/hexapod/valve_command', qos), ValveCommand),
        '/hexapod/controller/status': (node.create_publisher(ControllerStatus, '/hexapod/controller/status', qos),
                                       ControllerStatus),
    }
    bag = tmp_path / 'bag'
    proc = _start(ros_env, bag)
    try:
        _wait_matched(node, [p for p, _ in pubs.values()] + [pub_info], proc)
        rng = np.random.default_rng(42)
        sent = {t: [] for t in pubs}
        for k in range(N):
            for topic, (pub, cls) in pubs.items():
                m = cls()
                m.sequence = k
                m.header.stamp.sec = k
                if cls is LegState:
                    m.stroke_m = rng.standard_normal(6).tolist()
                    m.supply_pressure_pa = float(rng.standard_normal())
                elif cls is PlantTruth:
                    m.pose = rng.standard_normal(6).tolist()
                    m.disturbance_n = rng.standard_normal(6).tolist()
                elif cls is ValveCommand:
                    m.input = rng.standard_normal(6).tolist()
                    m.controller = 'ncfo'
                else:
                    m.parameter_estimates = rng.standard_normal(24).tolist()
                    m.mode = 'ncfs'
                    m.overruns = k
                pub.publish(m)
                sent[topic].append(m)
            if k % 50 == 0:
                time.sleep(0.01)
        _wait_acked([p for p, _ in pubs.values()])
    finally:
        rc, out = _stop(proc, sig)
        node.destroy_node()
    assert rc == 0, out   # a clean exit, not death by the signal
    assert (bag / 'metadata.yaml').exists(), out
    from ruamel.yaml import YAML
    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts == {**{t: N for t in pubs}, '/hexapod/run_info': 1}, out
    qos_info = next(t['topic_metadata']['offered_qos_profiles'] for t in meta['topics_with_message_count']
                    if t['topic_metadata']['name'] == '/hexapod/run_info')
    assert 'transient_local' in str(qos_info)
    assert f'/hexapod/leg_state: {N}' in out

    got = _read(bag)
    assert json.loads(got['/hexapod/run_info'][0].data) == info
    for topic in pubs:
        assert [m.sequence for m in got[topic]] == list(range(N)), topic
    for a, b in zip(sent['/hexapod/leg_state'], got['/hexapod/leg_state']):
        np.testing.assert_array_equal(np.array(a.stroke_m), b.stroke_m)
        assert a.supply_pressure_pa == b.supply_pressure_pa and b.header.stamp.sec == a.header.stamp.sec
    for a, b in zip(sent['/hexapod/plant/truth'], got['/hexapod/plant/truth']):
        np.testing.assert_array_equal(np.array(a.pose), b.pose)
        np.testing.assert_array_equal(np.array(a.disturbance_n), b.disturbance_n)
    for a, b in zip(sent['/hexapod/valve_command'], got['/hexapod/valve_command']):
        np.testing.assert_array_equal(np.array(a.input), b.input)
        assert b.controller == 'ncfo'
    for a, b in zip(sent['/hexapod/controller/status'], got['/hexapod/controller/status']):
        np.testing.assert_array_equal(np.array(a.parameter_estimates), b.parameter_estimates)
        assert (b.mode, b.overruns) == ('ncfs', a.overruns)


def test_refuses_existing_bag_path(tmp_path, ros_env):
    bag = tmp_path / 'bag'
    bag.mkdir()
    proc = _start(ros_env, bag)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2, out
    assert 'exists already' in out
    assert list(bag.iterdir()) == []


def test_bad_types_parameter(tmp_path, ros_env):
    proc = _start(ros_env, tmp_path / 'bag', '-p', 'topics:=[/a]', '-p', 'types:=[nope_msgs/msg/X]')
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2, out
    assert 'nope_msgs/msg/X' in out
    assert not (tmp_path / 'bag').exists()


def test_bad_executor_refused(tmp_path, ros_env):
    env = _recorder_env(ros_env)
    env['HEXAPOD_EXECUTOR'] = 'multi'
    proc = subprocess.run([sys.executable, '-m', 'hexapod_tools.recorder_node', '--ros-args',
                           '-p', f'bag_path:={tmp_path / "bag"}'], env=env, capture_output=True,
                          text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert "HEXAPOD_EXECUTOR: executor 'multi': must be events or single" in proc.stderr, proc.stderr
    assert not (tmp_path / 'bag').exists()


@pytest.mark.parametrize('bad, needle', [
    ("['/hexapod/not_recorded:1']", 'names topics not recorded'),
    ("['/hexapod/leg_state']", 'expected "/topic:count"'),
], ids=['unrecorded-topic', 'no-count'])
def test_bad_ready_publishers_refused(tmp_path, ros_env, bad, needle):
    proc = _start(ros_env, tmp_path / 'bag', '-p', f'ready_publishers:={bad}')
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2, out
    assert needle in out


def test_ready_announced_once_every_expected_writer_matched(tmp_path, ros_env, rclpy_context):
    """ready_publishers: nothing on /hexapod/recorder/ready while a listed topic has fewer
    matched publishers than listed; the latched bag path once it has them."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from hexapod_msgs.msg import LegState, ValveCommand
    from hexapod_ros import topics
    from hexapod_ros.qos import LATCHED_QOS, VOLATILE_STEP_QOS

    node = rclpy.create_node('ready_test', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    ready = []
    node.create_subscription(String, topics.RECORDER_READY, ready.append, LATCHED_QOS)
    bag = tmp_path / 'bag'
    proc = _start(ros_env, bag, '-p',
                  "ready_publishers:=['/hexapod/leg_state:1','/hexapod/valve_command:2']")
    try:
        state_pub = node.create_publisher(LegState, topics.LEG_STATE, VOLATILE_STEP_QOS)
        cmd_pubs = [node.create_publisher(ValveCommand, topics.VALVE_COMMAND, VOLATILE_STEP_QOS)]
        _wait_matched(node, [state_pub, *cmd_pubs], proc)
        end = time.monotonic() + 1.5      # one of two ValveCommand writers: not ready
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        assert ready == []
        cmd_pubs.append(node.create_publisher(ValveCommand, topics.VALVE_COMMAND, VOLATILE_STEP_QOS))
        end = time.monotonic() + 20.0
        while not ready and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        assert [m.data for m in ready] == [str(bag)]
        rc, out = _stop(proc, signal.SIGINT)
        assert rc == 0, out
        assert 'ready: every expected writer matched' in out
    finally:
        if proc.poll() is None:
            proc.kill()
        ex.shutdown()
        node.destroy_node()


def _to_rclpy(src, cls):
    """Copy a rosbags message object into a fresh rclpy message of class ``cls``."""
    dst = cls()
    for name in src.__dataclass_fields__:
        if name.startswith('__'):
            continue   # __msgtype__ (a ClassVar)
        v = getattr(src, name)
        if hasattr(v, '__dataclass_fields__'):
            setattr(dst, name, _to_rclpy(v, type(getattr(dst, name))))
        elif isinstance(v, np.ndarray):
            setattr(dst, name, v.tolist())
        else:
            setattr(dst, name, v)
    return dst


def test_recorded_graph_run_reports_same_metrics(tmp_path, ros_env, rclpy_context, record_factory,
                                                 metrics_close):
    """Record -> per-step messages over DDS -> recorder_node bag -> report == compute_metrics."""
    import hexapod_msgs.msg as hm
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from hexapod_tools.results import compute_metrics
    from hexapod_tools.report import RUN_INFO_TOPIC, STEP_TOPICS, main
    from hexapod_tools.record_bag import step_messages
    from hexapod_ros.typestore import hexapod_typestore

    rec = record_factory(n=250, onset=0.2, seed=17, controller='ncfs', scenario='dds')
    store = hexapod_typestore()
    node = Node('recorder_test_graph', context=rclpy_context)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {t: (node.create_publisher(getattr(hm, m.split('/')[-1]), t, qos), getattr(hm, m.split('/')[-1]))
            for t, m in STEP_TOPICS.items()}
    pub_info = node.create_publisher(String, RUN_INFO_TOPIC, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    bag = tmp_path / 'bag'
    proc = _start(ros_env, bag)
    try:
        _wait_matched(node, [p for p, _ in pubs.values()] + [pub_info], proc)
        pub_info.publish(String(data=json.dumps(rec.metadata())))
        for k in range(rec.n_steps):
            for topic, msg in step_messages(rec, store, k, k).items():
                pub, cls = pubs[topic]
                pub.publish(_to_rclpy(msg, cls))
            if k % 50 == 0:
                time.sleep(0.01)
        _wait_acked([p for p, _ in pubs.values()])
    finally:
        rc, out = _stop(proc, signal.SIGINT)
        node.destroy_node()
    assert rc == 0, out
    assert main([str(bag), '--out', str(tmp_path / 'out'), '--wall-time', '2']) == 0
    got = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    metrics_close(compute_metrics(rec, 2.0), got)


def _burst(tmp_path, ros_env, rclpy_context, *params, n=1000, n_topics=8):
    """Publish n messages on each of n_topics topics as fast as possible, signal once acked."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from hexapod_msgs.msg import LegState

    node = Node('recorder_test_burst', context=rclpy_context)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    topics = [f'/burst/ls{i}' for i in range(n_topics)]
    pubs = [node.create_publisher(LegState, t, qos) for t in topics]
    bag = tmp_path / 'bag'
    proc = _start(ros_env, bag, '-p', f'topics:={topics}'.replace("'", ''),
                  '-p', 'types:=[' + ','.join(['hexapod_msgs/msg/LegState'] * n_topics) + ']', *params)
    try:
        _wait_matched(node, pubs, proc)
        for k in range(n):
            for p in pubs:
                p.publish(LegState(sequence=k))
        _wait_acked(pubs)
    finally:
        rc, out = _stop(proc, signal.SIGINT)
        node.destroy_node()
    assert rc == 0, out
    got = _read(bag)
    return {t: [m.sequence for m in got.get(t, [])] for t in topics}


def test_burst_recorded_without_loss(tmp_path, ros_env, rclpy_context):
    """A burst of 8 topics x 1000 messages (= qos_depth), stopped as soon as acknowledged,
    is recorded completely and in order (with qos_depth:=2 about 3/4 are lost)."""
    seqs = _burst(tmp_path, ros_env, rclpy_context)
    assert {t: len(s) for t, s in seqs.items()} == {t: 1000 for t in seqs}
    assert all(s == list(range(1000)) for s in seqs.values())
