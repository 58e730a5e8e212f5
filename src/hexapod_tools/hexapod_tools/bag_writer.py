"""Write serialized (CDR) messages into a rosbag2 bag with the ``rosbags`` library (ROS-free).

The bag is rosbag2 format version 9 (``rosbags.rosbag2.Writer.VERSION_LATEST``) with the
MCAP storage plugin: a directory ``<name>`` holding ``<name>.mcap`` and ``metadata.yaml``.  Each
connection carries its full message definition (``typestore.generate_msgdef``, the
``ros2msg`` concatenated format) and RIHS01 type hash, so ``ros2 bag info``/``play``,
Foxglove, PlotJuggler and rosbags' ``AnyReader`` open it without the hexapod_msgs
package.  ``metadata.yaml`` is written only by :meth:`BagWriter.close`; a bag whose writer
was killed (SIGKILL) has an MCAP file without summary and no metadata.yaml, which
:mod:`.recover` turns into a readable bag.

Chunks (MCAP): rosbags closes a chunk at 1 MiB (about 1 s of the graph's topics); a
killed writer loses its open chunk, so :class:`BagWriter` also closes one before a
message that would make it span ``max_chunk_s`` of bag time or more (default
:data:`MAX_CHUNK_S`) and flushes it to the file: a SIGKILL loses less than
``max_chunk_s`` of what reached the writer.

Thread-safe: all methods take one lock, so a signal handler may close while callbacks run.
"""
from __future__ import annotations

import pathlib
import threading
from collections.abc import Mapping

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from hexapod_ros.typestore import hexapod_typestore

__all__ = ['BagWriter', 'make_qos', 'qos_time', 'normalize_type', 'INFINITE_NS', 'MAX_CHUNK_S']

#: RMW_DURATION_INFINITE of Jazzy's rmw (INT64_MAX ns), what ``ros2 bag record`` stores.
INFINITE_NS = 2**63 - 1
#: Longest bag-time span of one MCAP chunk (s): what a killed recorder loses at most.
MAX_CHUNK_S = 0.25


def qos_time(ns: int) -> QosTime:
    ns = int(ns)
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)




def make_qos(*, reliable: bool = True, transient_local: bool = False, depth: int = 1000,
             keep_all: bool = False, deadline_ns: int = INFINITE_NS,
             lifespan_ns: int = INFINITE_NS, lease_ns: int = INFINITE_NS) -> Qos:
    """A rosbags ``Qos`` (the offered QoS profile stored with a topic in metadata.yaml)."""
    return Qos(
        history=QosHistory.KEEP_ALL if keep_all else QosHistory.KEEP_LAST,
        depth=int(depth),
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=qos_time(deadline_ns),
        lifespan=qos_time(lifespan_ns),
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=qos_time(lease_ns),
        avoid_ros_namespace_conventions=False,
    )


class BagWriter:
    """A rosbag2 (MCAP, version 9) bag being written.

    ``BagWriter(path)`` refuses an existing ``path`` (``FileExistsError``) and creates
    the directory (and missing parents).  ``add_topic(topic, msgtype)`` registers a connection (the type must
    be in the typestore; by default ROS2_JAZZY + hexapod_msgs), ``write(topic, t_ns,
    cdr_bytes)`` appends a message (CDR with its 4-byte encapsulation header, as rclpy's
    raw subscriptions deliver it), ``close()`` finalises MCAP and writes
    ``metadata.yaml`` (idempotent).  Also a context manager.

    ``max_chunk_s`` (s, > 0; MCAP only): an open chunk is closed and flushed before a
    message stamped ``max_chunk_s`` or more after the chunk's first message.
    """

    def __init__(self, path: str | pathlib.Path, *, typestore: Typestore | None = None,
                 version: int = Writer.VERSION_LATEST,
                 storage: StoragePlugin = StoragePlugin.MCAP,
                 max_chunk_s: float = MAX_CHUNK_S) -> None:
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise FileExistsError(f'bag path {self.path} exists already; refusing to overwrite '
                                  '(choose a new bag_path or remove the old bag)')
        if not max_chunk_s > 0.0:
            raise ValueError(f'max_chunk_s must be > 0 s, got {max_chunk_s!r}')
        self._max_chunk_ns = int(round(max_chunk_s * 1e9))
        self.typestore = typestore if typestore is not None else hexapod_typestore()
        self._lock = threading.Lock()
        self._writer = Writer(self.path, version=version, storage_plugin=storage)
        self._writer.open()
        # rosbags' MCAP storage (its public attributes chunk, close_chunk, bio); sqlite: None
        self._mcap = self._writer.storage if storage == StoragePlugin.MCAP else None
        self._chunks = 0      # chunks closed by time
        self._connections: dict[str, object] = {}
        self._types: dict[str, str] = {}
        self._counts: dict[str, int] = {}
        self._closed = False

    def add_topic(self, topic: str, msgtype: str, *, offered_qos: list[Qos] | None = None) -> None:
        """Register ``topic`` of ``msgtype`` (e.g. ``hexapod_msgs/msg/LegState``)."""
        msgtype = normalize_type(msgtype)
        with self._lock:
            if self._closed:
                raise RuntimeError(f'bag {self.path} is closed')
            if topic in self._connections:
                if self._types[topic] != msgtype:
                    raise ValueError(f'topic {topic} already added with type {self._types[topic]}')
                return
            if msgtype not in self.typestore.fielddefs:
                raise KeyError(f'message type {msgtype} of topic {topic} is unknown to the typestore')
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.typestore,
                offered_qos_profiles=list(offered_qos) if offered_qos else [make_qos()])
            self._types[topic] = msgtype
            self._counts[topic] = 0

    def has_topic(self, topic: str) -> bool:
        with self._lock:
            return topic in self._connections

    def write(self, topic: str, timestamp_ns: int, data: bytes | bytearray | memoryview) -> bool:
        """Append one serialized message; returns False (and drops it) after close."""
        with self._lock:
            if self._closed:
                return False
            conn = self._connections.get(topic)
            if conn is None:
                raise KeyError(f'topic {topic} was not added to bag {self.path}')
            t_ns = int(timestamp_ns)
            if self._mcap is not None:
                chunk = self._mcap.chunk
                if chunk.msgs and t_ns - chunk.message_start_time >= self._max_chunk_ns:
                    self._mcap.close_chunk()
                    self._mcap.bio.flush()   # to the OS: survives the process
                    self._chunks += 1
            self._writer.write(conn, t_ns, data)
            self._counts[topic] += 1
            return True

    @property
    def chunks_by_time(self) -> int:
        """Chunks closed because they reached ``max_chunk_s`` (not counting close())."""
        with self._lock:
            return self._chunks

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        with self._lock:
            return dict(self._counts)

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> Mapping[str, int]:
        """Finalise the bag (idempotent); returns the per-topic counts."""
        with self._lock:
            if not self._closed:
                self._closed = True
                self._writer.close()
            return dict(self._counts)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def normalize_type(msgtype: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    parts = msgtype.strip().split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    if len(parts) == 3 and all(parts):
        return msgtype.strip()
    raise ValueError(f'message type must be pkg/msg/Type, got {msgtype!r}')
