"""The recorder's logic without rclpy: what to record, how to subscribe, what was written.

:class:`RecordingPlan` is the recorder node's parameters, checked (all read-only, read
at start):

* ``bag_path``: bag directory to create; must not exist.  Empty: ``hexapod_<UTC
  date_time>`` in the cwd (:func:`default_bag_name`).
* ``topics`` / ``types`` (equal length): what to record.  Defaults
  (:data:`DEFAULT_TOPICS`): DESIGN.md's topic table plus ``/hexapod/run_info``,
  ``/clock`` and ``/diagnostics``; a topic that never sees a message does not appear in
  the bag (its connection is made on the first message).
* ``transient_local_topics``: subscribed transient-local, so latched messages published
  before the recorder started are received (default ``['/hexapod/run_info']``).
* ``best_effort_topics``: subscribed best-effort; all others are reliable, which does
  not match a best-effort publisher (the graph's topics are all reliable).
* ``ready_publishers`` (``"/topic:count"``): the node announces on
  ``/hexapod/recorder/ready`` once each of these subscriptions has that many matched
  publishers; with none, at once (docs/REALTIME.md: why the realtime plant waits for it).
* ``drain_timeout_s``: longest drain after a stop signal (:func:`spin_then_drain`).
* ``qos_depth``: keep-last depth of the subscriptions (1000: 2 s per topic at 500 Hz).

:class:`Recording` writes the raw CDR messages into a :class:`~.bag_writer.BagWriter`:
each topic's connection on its first message, with the offered QoS of its first
publisher (as ``ros2 bag record`` does, so ``ros2 bag play`` republishes run_info
transient-local), else of the subscription.  Join a bag on the messages' ``sequence``,
not on bag time (the receive time).

Shutdown (:class:`hexapod_ros.stop.StopSignal`, :func:`spin_then_drain`): the first SIGINT/SIGTERM ends the spin
loop, queued messages are taken until the subscriptions are idle or
``drain_timeout_s`` passes, then the bag is closed (MCAP summary + metadata.yaml) and
:meth:`Recording.summary` logged.  A second signal abandons the drain; the bag is still
closed.
"""
from __future__ import annotations

import dataclasses
import datetime
import pathlib
import time
from collections.abc import Callable, Iterable, Mapping

from rosbags.interfaces import Qos
from rosbags.typesys.store import Typestore

from hexapod_ros.topics import (CLOCK, CONTROLLER_STATUS, DIAGNOSTICS, LEG_REFERENCE, LEG_STATE, MARKERS,
                                 PLANT_TRUTH, POSE_ESTIMATE, RUN_INFO, SETPOINT, VALVE_COMMAND)
from hexapod_ros.counts import parse_counts
from hexapod_ros.stop import StopSignal

from .bag_writer import BagWriter, make_qos, normalize_type

__all__ = ['DEFAULT_TOPICS', 'DEFAULT_TRANSIENT_LOCAL', 'TopicPlan', 'RecordingPlan',
           'Recording', 'StopSignal', 'spin_then_drain', 'default_bag_name']

#: (topic, type) recorded by default: DESIGN.md's topic table plus the run_info contract.
DEFAULT_TOPICS: tuple[tuple[str, str], ...] = (
    (SETPOINT, 'hexapod_msgs/msg/CartesianSetpoint'),
    (LEG_REFERENCE, 'hexapod_msgs/msg/LegReference'),
    (LEG_STATE, 'hexapod_msgs/msg/LegState'),
    (PLANT_TRUTH, 'hexapod_msgs/msg/PlantTruth'),
    (VALVE_COMMAND, 'hexapod_msgs/msg/ValveCommand'),
    (CONTROLLER_STATUS, 'hexapod_msgs/msg/ControllerStatus'),
    (POSE_ESTIMATE, 'geometry_msgs/msg/PoseStamped'),
    (MARKERS, 'visualization_msgs/msg/MarkerArray'),
    (RUN_INFO, 'std_msgs/msg/String'),
    (DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray'),
    (CLOCK, 'rosgraph_msgs/msg/Clock'),
)
#: topics subscribed transient-local by default (the latched run_info)
DEFAULT_TRANSIENT_LOCAL: tuple[str, ...] = (RUN_INFO,)


def default_bag_name(now: datetime.datetime | None = None) -> str:
    """``hexapod_<YYYYmmdd_HHMMSS>`` of ``now`` (default: the current UTC time)."""
    now = now if now is not None else datetime.datetime.now(datetime.timezone.utc)
    return 'hexapod_' + now.strftime('%Y%m%d_%H%M%S')


@dataclasses.dataclass(frozen=True)
class TopicPlan:
    """One recorded topic and the QoS of its (keep-last) subscription."""

    topic: str
    msgtype: str          # pkg/msg/Type
    reliable: bool
    transient_local: bool
    depth: int            # keep-last depth, messages

    def bag_qos(self) -> Qos:
        """The subscription's QoS as rosbags stores it (used when no publisher's is known).

        Deadline, lifespan and lease are 0 ns, rmw's "system default", as an rclpy
        ``QoSProfile`` that does not set them carries them.
        """
        return make_qos(reliable=self.reliable, transient_local=self.transient_local,
                        depth=self.depth, deadline_ns=0, lifespan_ns=0, lease_ns=0)


@dataclasses.dataclass(frozen=True)
class RecordingPlan:
    """The recorder's checked parameters (see the module docstring for each)."""

    bag_path: pathlib.Path
    topics: tuple[TopicPlan, ...]
    ready_counts: Mapping[str, int]   # topic -> matched publishers to wait for
    drain_timeout_s: float

    @classmethod
    def from_parameters(cls, *, bag_path: str, topics: Iterable[str], types: Iterable[str],
                        transient_local_topics: Iterable[str] = DEFAULT_TRANSIENT_LOCAL,
                        best_effort_topics: Iterable[str] = (),
                        ready_publishers: Iterable[str] = (), drain_timeout_s: float = 1.0,
                        qos_depth: int = 1000,
                        now: datetime.datetime | None = None) -> RecordingPlan:
        """The plan from the node's parameter values (keyword names = parameter names).

        ``''`` entries of the string arrays (ROS's empty-array placeholder) are ignored;
        ``now`` names an empty ``bag_path``.  Raises ValueError on a bad type name,
        ``topics``/``types`` empty or of unequal length, a duplicate topic, ``qos_depth``
        < 1, a malformed ``ready_publishers`` entry or one naming a topic not recorded.
        """
        topics = list(topics)
        types = [normalize_type(t) for t in types]
        if len(topics) != len(types) or not topics:
            raise ValueError(f'parameters topics ({len(topics)}) and types ({len(types)}) must '
                             'be non-empty and of equal length')
        if len(set(topics)) != len(topics):
            raise ValueError(f'parameter topics has duplicates: {topics}')
        depth = int(qos_depth)
        if depth < 1:
            raise ValueError(f'qos_depth must be >= 1, got {depth}')
        ready = parse_counts(ready_publishers)
        missing = sorted(set(ready) - set(topics))
        if missing:
            raise ValueError(f'parameter ready_publishers names topics not recorded: {missing}')
        latched, best_effort = set(transient_local_topics), set(best_effort_topics) - {''}
        return cls(
            bag_path=pathlib.Path(bag_path or default_bag_name(now)),
            topics=tuple(TopicPlan(topic, msgtype, reliable=topic not in best_effort,
                                   transient_local=topic in latched, depth=depth)
                         for topic, msgtype in zip(topics, types)),
            ready_counts=ready, drain_timeout_s=float(drain_timeout_s))


class Recording:
    """The bag of a :class:`RecordingPlan` being written, and the count of what came.

    Parameters
    ----------
    plan : RecordingPlan
    typestore : rosbags Typestore
        Must know every planned type (checked before the bag directory is created).

    Raises
    ------
    ValueError
        A planned type unknown to ``typestore``.
    FileExistsError
        ``plan.bag_path`` exists.
    """

    def __init__(self, plan: RecordingPlan, typestore: Typestore) -> None:
        unknown = [t.msgtype for t in plan.topics if t.msgtype not in typestore.fielddefs]
        if unknown:
            raise ValueError(f'message types unknown to the rosbags typestore: {unknown}')
        self._topics = {t.topic: t for t in plan.topics}
        self.bag = BagWriter(plan.bag_path, typestore=typestore)
        self.path = self.bag.path
        self.received = 0     # messages handed to write(), also after close (drain idleness)

    def write(self, topic: str, timestamp_ns: int, data: bytes | bytearray | memoryview,
              offered_qos: Callable[[], list[Qos] | None] | None = None) -> None:
        """Write one CDR message of a planned ``topic`` received at ``timestamp_ns`` (ns).

        On the topic's first message its connection is added with ``offered_qos()``
        (the publishers' offered QoS; None or empty: :meth:`TopicPlan.bag_qos`).  After
        :meth:`close` the message is counted in ``received`` and dropped.
        """
        if not self.bag.has_topic(topic) and not self.bag.closed:
            spec = self._topics[topic]
            offered = offered_qos() if offered_qos is not None else None
            self.bag.add_topic(topic, spec.msgtype, offered_qos=offered or [spec.bag_qos()])
        self.bag.write(topic, timestamp_ns, data)   # dropped after close
        self.received += 1

    def close(self) -> dict[str, int]:
        """Close the bag (idempotent); messages written per planned topic, 0 for silent ones."""
        written = self.bag.close()
        return {topic: written.get(topic, 0) for topic in self._topics}

    def summary(self, counts: Mapping[str, int]) -> str:
        """The closing log line: bag path, total, then ``  /topic: n`` per planned topic."""
        lines = [f'  {t}: {counts.get(t, 0)}' for t in self._topics]
        return f'bag {self.path} closed, {sum(counts.values())} messages:\n' + '\n'.join(lines)


def spin_then_drain(spin_once: Callable[[float], object], ok: Callable[[], bool],
                    stop: StopSignal, received: Callable[[], int], drain_timeout_s: float, *,
                    poll_s: float = 0.1, drain_poll_s: float = 0.02, idle_polls: int = 3,
                    clock: Callable[[], float] = time.monotonic) -> None:
    """Spin until ``stop`` has a signal, then drain what is queued.

    Parameters
    ----------
    spin_once : callable
        ``spin_once(timeout_s)``: take at most one ready callback, waiting up to timeout_s.
    ok : callable
        False once the context is shut down: ends either phase.
    stop : StopSignal
        Its ``signum`` ends the spin phase (polled every ``poll_s``, s).
    received : callable
        The running count of messages received.
    drain_timeout_s : float
        Longest drain (s); it ends earlier after ``idle_polls`` polls in a row (each of
        ``drain_poll_s``, s) that received nothing.
    clock : callable
        Monotonic time (s).
    """
    while stop.signum is None and ok():
        spin_once(poll_s)
    deadline_s = clock() + drain_timeout_s
    idle = 0
    while idle < idle_polls and clock() < deadline_s and ok():
        before = received()
        spin_once(drain_poll_s)
        idle = idle + 1 if received() == before else 0
