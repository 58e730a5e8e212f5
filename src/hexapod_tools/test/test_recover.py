"""Chunks bounded by bag time, and recover: a killed writer's MCAP file made a readable bag."""
from __future__ import annotations

import pathlib
import shutil

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosbags.rosbag2.storage_mcap import McapReader

from hexapod_tools.bag_writer import BagWriter, make_qos
from hexapod_tools.recover import RecoverError, main, recover

PERIOD_NS = 2_000_000     # 500 Hz
T0_NS = 1_700_000_000 * 10**9


def _leg_state(store, k: int) -> bytes:
    T = store.types
    hdr = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=k // 500, nanosec=0),
                                   frame_id='base')
    msg = T['hexapod_msgs/msg/LegState'](
        header=hdr, sequence=k, writer='/plant_node', stroke_m=np.full(6, 0.25 + 1e-6 * k),
        cap_pressure_pa=np.full(6, 1e6),
        rod_pressure_pa=np.full(6, 2e6), load_force_n=np.full(6, float(k)), supply_pressure_pa=2.1e7,
        command_offset_s=-1.0)
    return bytes(store.serialize_cdr(msg, 'hexapod_msgs/msg/LegState'))


def _run_info(store, text: str) -> bytes:
    return bytes(store.serialize_cdr(store.types['std_msgs/msg/String'](data=text), 'std_msgs/msg/String'))


def _write(bag: BagWriter, n: int) -> list[tuple[str, int, bytes]]:
    """n periods of leg_state, run_info first; returns what was written."""
    store = bag.typestore
    bag.add_topic('/hexapod/run_info', 'std_msgs/msg/String',
                  offered_qos=[make_qos(transient_local=True, depth=1)])
    bag.add_topic('/hexapod/leg_state', 'hexapod_msgs/msg/LegState')
    written = [('/hexapod/run_info', T0_NS, _run_info(store, '{"scenario": "x"}'))]
    written += [('/hexapod/leg_state', T0_NS + k * PERIOD_NS, _leg_state(store, k)) for k in range(n)]
    for topic, t_ns, data in written:
        bag.write(topic, t_ns, data)
    return written


def _read(path: pathlib.Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([path]) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def _chunks(mcap: pathlib.Path):
    reader = McapReader(mcap)
    reader.open()
    try:
        return list(reader.chunks)
    finally:
        reader.close()


def _chunk_spans_ns(mcap: pathlib.Path) -> list[tuple[int, int]]:
    return [(c.message_start_time, c.message_end_time) for c in _chunks(mcap)]


def test_chunks_span_less_than_max_chunk_s(tmp_path):
    with BagWriter(tmp_path / 'bag', max_chunk_s=0.25) as bag:
        _write(bag, 1000)        # 2 s at 500 Hz
        assert bag.chunks_by_time == 7   # the 8th chunk is closed by close()
    spans = _chunk_spans_ns(tmp_path / 'bag' / 'bag.mcap')
    assert len(spans) == 8
    assert all(end - start < 250_000_000 for start, end in spans)
    assert spans[0][0] == T0_NS and spans[-1][1] == T0_NS + 999 * PERIOD_NS


def test_a_bad_max_chunk_s_is_refused(tmp_path):
    with pytest.raises(ValueError, match='max_chunk_s'):
        BagWriter(tmp_path / 'bag', max_chunk_s=0.0)
    assert not (tmp_path / 'bag').exists()


def test_recover_from_an_unclosed_writer_loses_only_the_open_chunk(tmp_path):
    bag = BagWriter(tmp_path / 'bag', max_chunk_s=0.25)
    try:
        written = _write(bag, 1060)   # 2.12 s: the open chunk holds the last 0.12 s
        # the file as a SIGKILL would leave it: what the process handed to the OS
        (tmp_path / 'killed').mkdir()
        shutil.copy(tmp_path / 'bag' / 'bag.mcap', tmp_path / 'killed' / 'killed.mcap')
    finally:
        bag.close()
    with pytest.raises(Exception):
        _read(tmp_path / 'killed')          # no summary, no metadata.yaml
    result = recover(tmp_path / 'killed')
    assert result.bag == tmp_path / 'killed_recovered'
    assert (result.bag / 'metadata.yaml').is_file()
    got = _read(result.bag)
    # every message of the closed chunks, byte for byte; none of the open one
    assert got == written[:1 + 1000]
    assert result.counts == {'/hexapod/run_info': 1, '/hexapod/leg_state': 1000}
    assert result.lost_bytes == 0     # the open chunk never reached the file


def test_recover_keeps_the_offered_qos(tmp_path):
    with BagWriter(tmp_path / 'bag') as bag:
        _write(bag, 10)
    result = recover(tmp_path / 'bag', tmp_path / 'out')
    with AnyReader([result.bag]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert qos['/hexapod/run_info'].durability == QosDurability.TRANSIENT_LOCAL
    assert qos['/hexapod/leg_state'].durability == QosDurability.VOLATILE


def test_recover_of_a_closed_bag_gets_everything(tmp_path):
    with BagWriter(tmp_path / 'bag') as bag:
        written = _write(bag, 600)
    result = recover(tmp_path / 'bag' / 'bag.mcap')     # the file, not the directory
    assert result.bag == tmp_path / 'bag' / 'bag_recovered'
    assert _read(result.bag) == written


@pytest.mark.parametrize('fraction', [0.0, 1e-6, 0.05, 0.3, 0.5, 0.77, 0.999])
def test_recover_of_a_file_cut_anywhere_keeps_the_complete_chunks(tmp_path, fraction):
    with BagWriter(tmp_path / 'bag', max_chunk_s=0.25) as bag:
        written = _write(bag, 1000)
    data = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
    chunks = _chunks(tmp_path / 'bag' / 'bag.mcap')
    cut = int(fraction * len(data))
    (tmp_path / 'cut.mcap').write_bytes(data[:cut])
    if cut < chunks[0].chunk_start_offset + chunks[0].chunk_length:   # no complete chunk
        with pytest.raises(RecoverError):
            recover(tmp_path / 'cut.mcap')
        return
    result = recover(tmp_path / 'cut.mcap')
    got = _read(result.bag)
    assert got == written[:len(got)]            # a prefix, byte for byte
    complete = [c.message_end_time for c in chunks
                if c.chunk_start_offset + c.chunk_length <= cut]
    assert complete
    # what is kept ends with the last message of the last chunk complete in the file
    assert T0_NS + (result.counts['/hexapod/leg_state'] - 1) * PERIOD_NS == complete[-1]


def test_recover_refuses_what_it_cannot_read(tmp_path, capsys):
    (tmp_path / 'not.mcap').write_bytes(b'hello world, not an mcap file')
    with pytest.raises(RecoverError, match='not an MCAP file'):
        recover(tmp_path / 'not.mcap')
    assert main([str(tmp_path / 'not.mcap')]) == 1
    assert 'not an MCAP file' in capsys.readouterr().err
    (tmp_path / 'empty').mkdir()
    assert main([str(tmp_path / 'empty')]) == 1
    assert 'expected one .mcap file' in capsys.readouterr().err


def test_recover_main_prints_counts_and_refuses_an_existing_out(tmp_path, capsys):
    with BagWriter(tmp_path / 'bag') as bag:
        _write(bag, 5)
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')]) == 0
    out = capsys.readouterr().out
    assert '/hexapod/leg_state: 5' in out and '/hexapod/run_info: 1' in out
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')]) == 2
    assert 'exists already' in capsys.readouterr().err
