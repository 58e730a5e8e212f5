"""bag_writer: what is written is read back by rosbags exactly, definitions embedded."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from hexapod_tools.bag_writer import BagWriter, make_qos
from hexapod_ros.typestore import HEXAPOD_TYPES, find_msg_dir, hexapod_typestore


def _yaml(path):
    from ruamel.yaml import YAML
    return YAML(typ='safe').load(pathlib.Path(path).read_text())


def _messages(store, rng, n):
    T = store.types
    out = []
    for k in range(n):
        hdr = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=k, nanosec=7), frame_id='b')
        r = lambda m=6: rng.standard_normal(m)  # noqa: E731
        out.append(('/hexapod/leg_state', 'hexapod_msgs/msg/LegState', T['hexapod_msgs/msg/LegState'](
            header=hdr, sequence=k, writer='/plant_node', stroke_m=r(), cap_pressure_pa=r(), rod_pressure_pa=r(),
            load_force_n=r(), supply_pressure_pa=float(rng.standard_normal()),
            command_offset_s=float(rng.uniform(0.0, 0.002)))))
        if k % 2 == 0:
            out.append(('/hexapod/controller/status', 'hexapod_msgs/msg/ControllerStatus',
                        T['hexapod_msgs/msg/ControllerStatus'](
                            header=hdr, sequence=k, mode='ncfo', safe_state=bool(k % 4), message=f'm{k}',
                            tracking_error_m=r(), sliding_variable=r(), parameter_estimates=r(24),
                            load_force_used_n=r(), period_s=0.002, compute_time_s=1e-4, overruns=k)))
        if k % 3 == 0:
            out.append(('/hexapod/valve_command', 'hexapod_msgs/msg/ValveCommand',
                        T['hexapod_msgs/msg/ValveCommand'](header=hdr, sequence=k, writer='', input=r(),
                                                           controller='pid')))
    return out


def _fields(msg):
    return {k: getattr(msg, k) for k in msg.__dataclass_fields__}


def _assert_same(a, b):
    fa, fb = _fields(a), _fields(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        if isinstance(fa[k], np.ndarray):
            np.testing.assert_array_equal(fa[k], fb[k], err_msg=k)
        elif hasattr(fa[k], '__dataclass_fields__'):
            _assert_same(fa[k], fb[k])
        else:
            assert fa[k] == fb[k], k


def test_write_read_back(tmp_path):
    store = hexapod_typestore()
    rng = np.random.default_rng(11)
    msgs = _messages(store, rng, 60)
    path = tmp_path / 'bag'
    with BagWriter(path) as bag:
        for topic, typ, _ in msgs:
            if not bag.has_topic(topic):
                bag.add_topic(topic, typ)
        bag.add_topic('/hexapod/run_info', 'std_msgs/msg/String',
                      offered_qos=[make_qos(transient_local=True, depth=1)])
        bag.write('/hexapod/run_info', 5, store.serialize_cdr(
            store.types['std_msgs/msg/String'](data=json.dumps({'a': 1})), 'std_msgs/msg/String'))
        for i, (topic, typ, m) in enumerate(msgs):
            bag.write(topic, 1000 + i, store.serialize_cdr(m, typ))
    expected_counts = {'/hexapod/leg_state': 60, '/hexapod/controller/status': 30,
                       '/hexapod/valve_command': 20, '/hexapod/run_info': 1}
    assert bag.counts == expected_counts

    meta = _yaml(path / 'metadata.yaml')['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['version'] == 9
    assert meta['message_count'] == 111
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == expected_counts
    assert (path / meta['relative_file_paths'][0]).suffix == '.mcap'

    # No default typestore: the reader must find the definitions in the bag itself.
    with AnyReader([path]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == expected_counts
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert got[0][0] == '/hexapod/run_info' and json.loads(got[0][2].data) == {'a': 1}
    got = got[1:]
    assert [g[0] for g in got] == [m[0] for m in msgs]
    assert [g[1] for g in got] == [1000 + i for i in range(len(msgs))]
    for (topic, typ, m), (_, _, g) in zip(msgs, got):
        assert g.__msgtype__ == typ
        _assert_same(m, g)


def test_refuses_existing_path(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(FileExistsError, match='exists already'):
        BagWriter(tmp_path / 'bag')


def test_unknown_type_and_topic(tmp_path):
    with BagWriter(tmp_path / 'bag') as bag:
        with pytest.raises(KeyError, match='unknown to the typestore'):
            bag.add_topic('/x', 'nope_msgs/msg/Nothing')
        with pytest.raises(KeyError, match='not added'):
            bag.write('/y', 0, b'\x00\x01\x00\x00')
    assert bag.closed and bag.write('/y', 0, b'') is False


def test_typestore_hashes_match_rosidl():
    store = hexapod_typestore()
    assert set(HEXAPOD_TYPES) <= set(store.fielddefs)
    # std types keep Jazzy's definitions
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert store.hash_rihs01('std_msgs/msg/Header') == jazzy.hash_rihs01('std_msgs/msg/Header')
    d = find_msg_dir()
    jsons = list(d.glob('*.json'))
    if not jsons:
        pytest.skip('hexapod_msgs not built: no rosidl type description json to compare')
    for p in jsons:
        desc = json.loads(p.read_text())
        want = desc['type_hashes'][0]
        assert want['type_name'] == f'hexapod_msgs/msg/{p.stem}'
        assert store.hash_rihs01(want['type_name']) == want['hash_string'], p.stem
