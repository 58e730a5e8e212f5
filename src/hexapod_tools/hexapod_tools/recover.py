"""recover: a readable bag from the MCAP file of a recorder that was killed (ROS-free).

Usage::

    recover DAMAGED [--out DIR]

``DAMAGED`` is a bag directory (its one ``*.mcap``) or an ``.mcap`` file; ``--out`` the
bag directory to write (must not exist; default ``<bag>_recovered`` beside the bag).
Prints the messages recovered per topic; exit status 0, 1 when nothing could be read
(not MCAP, no complete chunk), 2 for bad arguments.

Why: a recorder killed with SIGKILL leaves an MCAP file without its summary and footer
and no ``metadata.yaml``; indexed readers (rosbags' ``AnyReader``, mcap's
``make_reader``) refuse it.  Its data section is intact up to the last record the
process handed to the OS, and :class:`~.bag_writer.BagWriter` closes a chunk every
``MAX_CHUNK_S`` of bag time, so all but the last (open) chunk are there.

How: :func:`complete_records_end` walks the MCAP record framing (opcode, uint64 length)
from the header to the first record that runs past the end of the file (the one being
written) or to the data end; rosbags' MCAP reader then scans that prefix as it scans an
unindexed file (``McapReader.meta_scan`` / ``messages_scan``: schemas, channels and the
messages of each chunk), and a new :class:`~.bag_writer.BagWriter` writes them with each
topic's offered QoS, giving the MCAP summary and ``metadata.yaml``.
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib
import struct
import sys
from collections.abc import Sequence
from typing import BinaryIO

from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.storage_mcap import McapReader

from .bag_writer import BagWriter

__all__ = ['MCAP_MAGIC', 'RecoverError', 'Recovered', 'complete_records_end', 'mcap_file',
           'recover', 'main']

MCAP_MAGIC = b'\x89MCAP0\r\n'
_OP_HEADER, _OP_FOOTER, _OP_DATA_END = 0x01, 0x02, 0x0F
_RECORD = struct.Struct('<BQ')   # opcode, record length


class RecoverError(RuntimeError):
    """Nothing recoverable: not an MCAP file of the ros2 profile, or no complete record."""


@dataclasses.dataclass(frozen=True)
class Recovered:
    """What :func:`recover` wrote."""

    source: pathlib.Path          # the damaged .mcap file
    bag: pathlib.Path             # the new bag directory
    counts: dict[str, int]        # messages recovered per topic
    data_end: int                 # bytes of the source that were complete records
    size: int                     # bytes of the source

    @property
    def lost_bytes(self) -> int:
        """Bytes after the last complete record (the open chunk, a partial record)."""
        return self.size - self.data_end

    def summary(self) -> str:
        """Per-topic counts, as ``recover`` prints them."""
        lines = [f'  {t}: {n}' for t, n in sorted(self.counts.items())]
        return (f'recovered {sum(self.counts.values())} messages from {self.source} into '
                f'{self.bag} ({self.lost_bytes} trailing bytes of {self.size} not readable):\n'
                + '\n'.join(lines))


def mcap_file(path: pathlib.Path) -> pathlib.Path:
    """The .mcap file of ``path`` (itself, or the one .mcap in a bag directory)."""
    if path.is_dir():
        files = sorted(path.glob('*.mcap'))
        if len(files) != 1:
            raise RecoverError(f'{path}: expected one .mcap file in the bag directory, '
                               f'found {len(files)}')
        return files[0]
    if not path.is_file():
        raise RecoverError(f'{path}: no such file or bag directory')
    return path


def complete_records_end(bio: BinaryIO) -> tuple[int, int]:
    """``(data_start, data_end)`` of the MCAP file ``bio``: the offsets after its header
    record and after the last complete record of its data section (before a footer, a
    data-end record or a record that runs past the end of the file).  Raises
    RecoverError for a file that does not start with the MCAP magic and a header record
    of the ``ros2`` profile."""
    size = bio.seek(0, 2)
    bio.seek(0)
    if bio.read(8) != MCAP_MAGIC:
        raise RecoverError('not an MCAP file (no MCAP magic at its start)')
    head = bio.read(_RECORD.size + 4)
    if len(head) < _RECORD.size + 4:
        raise RecoverError('MCAP file ends within its header')
    op, length = _RECORD.unpack_from(head)
    start = 8 + _RECORD.size + length
    if op != _OP_HEADER or start > size:
        raise RecoverError('MCAP file has no complete header record')
    (profile_len,) = struct.unpack_from('<I', head, _RECORD.size)
    if bio.read(profile_len) != b'ros2':
        raise RecoverError('MCAP header does not name the ros2 profile')
    end = start
    while end + _RECORD.size <= size:
        bio.seek(end)
        op, length = _RECORD.unpack(bio.read(_RECORD.size))
        nxt = end + _RECORD.size + length
        if op in (_OP_FOOTER, _OP_DATA_END) or nxt > size:
            break
        end = nxt
    return start, end


def recover(damaged: str | pathlib.Path, out: str | pathlib.Path | None = None) -> Recovered:
    """Write the messages of the complete records of ``damaged`` into a new bag ``out``.

    Parameters
    ----------
    damaged : path
        A bag directory holding one ``.mcap`` file, or the file.
    out : path, optional
        The bag directory to create (must not exist); default ``<bag>_recovered``
        beside the bag directory (beside the file for a bare ``.mcap``).

    Returns
    -------
    Recovered

    Raises
    ------
    RecoverError
        Not an MCAP ros2 file, or its complete records hold no channel.
    FileExistsError
        ``out`` exists.
    """
    src = mcap_file(pathlib.Path(damaged))
    base = src.parent if pathlib.Path(damaged).is_dir() else src.with_suffix('')
    dst = pathlib.Path(out) if out is not None else base.with_name(base.name + '_recovered')
    if dst.exists():
        raise FileExistsError(f'{dst} exists already; choose another --out')
    reader = McapReader(src)
    reader.bio = src.open('rb')
    try:
        start, end = complete_records_end(reader.bio)
        size = reader.bio.seek(0, 2)
        reader.data_start, reader.data_end = start, end
        try:
            reader.meta_scan()
        except ReaderError as exc:
            raise RecoverError(f'{src}: {exc}') from None
        if not reader.connections:
            raise RecoverError(f'{src}: no channel in its {end - start} bytes of complete records')
        counts = {c.topic: 0 for c in reader.connections}
        with BagWriter(dst) as bag:
            for conn in reader.connections:
                bag.add_topic(conn.topic, conn.msgtype,
                              offered_qos=list(conn.ext.offered_qos_profiles) or None)
            for conn, t_ns, raw in reader.messages_scan(reader.connections):
                bag.write(conn.topic, t_ns, raw)
                counts[conn.topic] += 1
    finally:
        reader.bio.close()
    return Recovered(source=src, bag=dst, counts=counts, data_end=end, size=size)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='recover', description=(
        'Make a readable rosbag2 bag (MCAP + metadata.yaml) from the MCAP file of a '
        'recorder that was killed: every complete chunk is kept.'))
    ap.add_argument('damaged', type=pathlib.Path, metavar='DAMAGED',
                    help='bag directory or .mcap file')
    ap.add_argument('--out', type=pathlib.Path, metavar='DIR',
                    help='bag directory to create (default <bag>_recovered beside it)')
    args = ap.parse_args(argv)
    try:
        result = recover(args.damaged, args.out)
    except FileExistsError as exc:
        print(f'recover: error: {exc}', file=sys.stderr)
        return 2
    except (RecoverError, KeyError, OSError) as exc:
        print(f'recover: error: {exc}', file=sys.stderr)
        return 1
    print(result.summary())
    return 0


if __name__ == '__main__':
    sys.exit(main())
