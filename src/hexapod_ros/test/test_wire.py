"""hexapod_ros.wire (rosbags' CDR) against rclpy's own serializer (rmw_fastrtps'), both ways."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from geometry_msgs.msg import PoseStamped
from hexapod_msgs.msg import (CartesianSetpoint, ControllerStatus, LegReference, LegState, PlantTruth,
                              ValveCommand)
from hexapod_ros.wire import HeaderSample, Reader, Stamp, WireError, stamp_at, stamp_now, wire

TYPES = (LegState, LegReference, CartesianSetpoint, ValveCommand, ControllerStatus, PlantTruth, PoseStamped)
#: Strings of every length mod 8 (each shifts the alignment of what follows), and non-ASCII.
TEXTS = ('', 'a', 'ab', 'abc', '/plant', '/ncfs_x', 'ünïcode', '/hexapod/controller_node')


def _random_message(cls, rng: np.random.Generator, i: int):
    """A message of ``cls`` with every field set: extreme integers, NaN/inf floats, texts."""
    m = cls()
    for field, kind in cls.get_fields_and_field_types().items():
        if kind == 'string':
            setattr(m, field, TEXTS[(i + len(field)) % len(TEXTS)])
        elif kind.startswith('double['):
            a = rng.normal(size=int(kind[7:-1])) * 10.0 ** rng.integers(-9, 9)
            a[rng.integers(a.size)] = (np.nan, np.inf, -np.inf, 0.0, -0.0)[i % 5]
            setattr(m, field, a)
        elif kind == 'double':
            setattr(m, field, float(rng.normal()) * 1e6)
        elif kind == 'uint64':
            setattr(m, field, (0, 1, 2**64 - 1, int(rng.integers(2**62)))[i % 4])
        elif kind == 'boolean':
            setattr(m, field, bool(i % 2))
        elif '/' in kind:
            setattr(m, field, _random_message(type(getattr(m, field)), rng, i + 1))
        elif kind in ('int32', 'uint32'):
            setattr(m, field, int(rng.integers(0, 2**31 - 1)))
    return m


def _names(m) -> list[str]:
    """The field names of an rclpy message or a rosbags dataclass."""
    if dataclasses.is_dataclass(m):
        return [f.name for f in dataclasses.fields(m) if f.name != '__msgtype__']
    return list(m.get_fields_and_field_types())


def _fields(m) -> dict:
    """A message (rclpy's or rosbags') as nested plain values, for comparing."""
    out = {}
    for field in _names(m):
        v = getattr(m, field)
        if hasattr(v, 'get_fields_and_field_types') or dataclasses.is_dataclass(v):
            out[field] = _fields(v)
        elif isinstance(v, (np.ndarray, list, tuple)):
            out[field] = [repr(float(x)) for x in v]   # repr: NaN equals NaN, -0.0 differs from 0.0
        elif isinstance(v, float):
            out[field] = repr(v)
        else:
            out[field] = v
    return out


def _kwargs(m) -> dict:
    """An rclpy message's top-level fields, as :meth:`Wire.encode` takes them."""
    return {f: getattr(m, f) for f in m.get_fields_and_field_types()}


@pytest.mark.parametrize('cls', TYPES, ids=lambda c: c.__name__)
def test_encoded_bytes_are_what_rclpy_reads_back(cls):
    rng = np.random.default_rng(1)
    w = wire(cls)
    for i in range(40):
        m = _random_message(cls, rng, i)
        data = w.encode(**_kwargs(m))        # nested fields: the rclpy messages themselves
        assert isinstance(data, bytes) and len(data) == len(serialize_message(m))
        assert _fields(deserialize_message(data, cls)) == _fields(m)


@pytest.mark.parametrize('cls', TYPES, ids=lambda c: c.__name__)
def test_decoded_message_is_what_rclpy_wrote(cls):
    rng = np.random.default_rng(2)
    w = wire(cls)
    for i in range(40):
        m = _random_message(cls, rng, i)
        sample = w.decode(serialize_message(m))
        assert type(sample) is w.Msg
        assert _fields(sample) == _fields(m)


def test_nested_fields_take_the_stores_types():
    w = wire(ValveCommand)
    data = w.encode(header=HeaderSample(Stamp(3, 5), 'base'), sequence=2, writer='/c', input=np.ones(6),
                    controller='ncfs')
    back = deserialize_message(data, ValveCommand)
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == (3, 5, 'base')
    assert type(w.decode(data).header) is HeaderSample


def test_decoded_arrays_are_read_only():
    m = LegState()
    m.stroke_m = np.arange(6.0)
    s = wire(LegState).decode(serialize_message(m))
    assert s.stroke_m.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    with pytest.raises(ValueError):
        s.stroke_m[0] = 1.0


def _leg_state(**change) -> dict:
    kw = _kwargs(LegState())
    kw.update(change)
    return kw


@pytest.mark.parametrize('change', [
    dict(stroke_m=np.zeros(5)), dict(stroke_m=[0.0] * 6), dict(sequence=-1), dict(sequence=2**64),
    dict(sequence=1.5), dict(writer=3), dict(header=object()), dict(stamp=1),
], ids=['short array', 'list', 'negative uint', 'uint overflow', 'float uint', 'int text', 'no header',
        'unknown field'])
def test_values_that_do_not_fit_are_refused_naming_the_type(change):
    with pytest.raises(WireError, match='hexapod_msgs/msg/LegState: '):
        wire(LegState).encode(**_leg_state(**change))


def test_a_missing_field_is_refused():
    kw = _leg_state()
    del kw['command_offset_s']
    with pytest.raises(WireError, match='command_offset_s'):
        wire(LegState).encode(**kw)


def _good() -> bytes:
    m = LegState(writer='/plant_node')
    m.stroke_m = np.ones(6)
    return bytes(serialize_message(m))


@pytest.mark.parametrize('bad', [
    b'junk', b'\x00', _good()[:20], _good()[:-9],
    _good().replace(b'/plant_node', b'/plant\xffnode'),
    _good()[:28] + (4000).to_bytes(4, 'little') + _good()[32:],
], ids=['junk', 'one byte', 'cut in the header', 'cut in the arrays', 'not UTF-8', 'string overruns'])
def test_bytes_that_are_not_the_message_are_refused(bad):
    assert _good()[28:32] == (12).to_bytes(4, 'little'), 'the writer\'s length field moved'
    with pytest.raises(WireError, match='hexapod_msgs/msg/LegState: '):
        wire(LegState).decode(bad)


def test_the_reader_decodes_and_counts_what_it_cannot():
    got, errors = [], []
    r = Reader(LegState, got.append, lambda exc, n: errors.append((str(exc), n)))
    r(_good())
    r(b'junk')
    r(_good()[:-9])
    r(_good())
    assert [m.writer for m in got] == ['/plant_node', '/plant_node']
    assert r.undecodable == 2 and [n for _, n in errors] == [1, 2]
    assert all(e.startswith('hexapod_msgs/msg/LegState: ') for e, _ in errors)
    quiet = Reader(LegState, got.append)          # no error callback: counted all the same
    quiet(b'junk')
    assert quiet.undecodable == 1 and len(got) == 2


def test_floats_round_trip_bit_for_bit():
    w = wire(CartesianSetpoint)
    m = CartesianSetpoint()
    v = np.array([math.pi, -0.0, 5e-324, 1.7976931348623157e308, math.nan, -math.inf])
    m.pose = v
    assert w.decode(serialize_message(m)).pose.tobytes() == v.tobytes()
    kw = _kwargs(m)
    assert deserialize_message(w.encode(**kw), CartesianSetpoint).pose.tobytes() == v.tobytes()


def test_stamps_of_a_step_time_and_of_a_clock():
    assert stamp_at(3.25) == Stamp(3, 250_000_000)
    assert stamp_at(1.9999999999) == Stamp(1, 999_999_999)      # never a nanosec of 1e9

    class _Now:
        nanoseconds = 5_000_000_123

    class _Clock:
        def now(self):
            return _Now()

    assert stamp_now(_Clock()) == Stamp(5, 123)
