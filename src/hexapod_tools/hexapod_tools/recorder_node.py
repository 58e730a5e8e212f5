"""recorder_node: record the hexapod graph's topics into a rosbag2 bag (MCAP, version 9).

Run: ``ros2 run hexapod_tools recorder_node --ros-args -p bag_path:=/tmp/run1``
(or ``python -m hexapod_tools.recorder_node --ros-args ...``).

Wiring only: the parameters (:data:`PARAMETERS`), the bag's contents and the shutdown
are :mod:`.recording`'s.  Raw subscriptions (CDR bytes, not deserialised) hand each
message with its receive time on the node clock (sim time under use_sim_time) to a
:class:`~.recording.Recording`; a :class:`hexapod_ros.gate.MatchGate` announces the bag
path on ``/hexapod/recorder/ready`` (latched) once the ``ready_publishers`` are matched.
Exit status 0; 2 on a bad parameter or an existing bag_path.
"""
from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Sequence

import rclpy
import rclpy.logging
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rcl_interfaces.msg import ParameterDescriptor

from hexapod_ros.gate import MatchGate
from hexapod_ros.spin import run
from hexapod_ros.topics import RECORDER_READY

from .bag_writer import make_qos, normalize_type
from .recording import (DEFAULT_TOPICS, DEFAULT_TRANSIENT_LOCAL, Recording, RecordingPlan,
                        StopSignal, spin_then_drain)
from hexapod_ros.typestore import hexapod_typestore

#: (name, default, description) of the parameters, all read-only; the names are
#: RecordingPlan.from_parameters' keywords ([''] is an empty string array)
PARAMETERS = (
    ('bag_path', '', 'bag directory to create (must not exist); empty: hexapod_<UTC time> in cwd'),
    ('topics', [t for t, _ in DEFAULT_TOPICS], 'topics to record'),
    ('types', [m for _, m in DEFAULT_TOPICS],
     'message type of each topic (pkg/msg/Type), same length as topics'),
    ('transient_local_topics', list(DEFAULT_TRANSIENT_LOCAL),
     'topics subscribed with transient-local durability'),
    ('best_effort_topics', [''], 'topics subscribed best-effort (their publishers are best-effort)'),
    ('ready_publishers', [''], 'announce on /hexapod/recorder/ready once these "/topic:count" '
                               'subscriptions have that many matched publishers'),
    ('drain_timeout_s', 1.0, 'after SIGINT/SIGTERM, keep taking queued messages for at most this long'),
    ('qos_depth', 1000, 'keep-last depth of the reliable subscriptions'),
)


def import_message(msgtype: str) -> type:
    """``pkg/msg/Type`` -> the rclpy message class."""
    pkg, kind, name = normalize_type(msgtype).split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'cannot import message type {msgtype}: {exc}') from None


def _to_bag_qos(profile: QoSProfile):
    return make_qos(
        reliable=profile.reliability != ReliabilityPolicy.BEST_EFFORT,
        transient_local=profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
        depth=max(int(profile.depth), 1),
        keep_all=profile.history == HistoryPolicy.KEEP_ALL,
        deadline_ns=profile.deadline.nanoseconds,
        lifespan_ns=profile.lifespan.nanoseconds,
        lease_ns=profile.liveliness_lease_duration.nanoseconds,
    )


class RecorderNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('recorder', **kwargs)
        values = {name: self.declare_parameter(name, default, ParameterDescriptor(
            description=text, read_only=True)).value for name, default, text in PARAMETERS}
        self.plan = RecordingPlan.from_parameters(**values)
        classes = [import_message(t.msgtype) for t in self.plan.topics]  # fail before the bag
        self.recording = Recording(self.plan, hexapod_typestore())
        self.bag_path = self.recording.path
        try:
            # the announcement: the reader's side of each realtime pair (hexapod_ros.gate)
            self._gate = MatchGate(
                self, {}, on_open=lambda: self.get_logger().info(
                    f'ready: every expected writer matched ({RECORDER_READY})'),
                hold=False, announce_topic=RECORDER_READY, announce_data=str(self.bag_path),
                expected_publishers=dict(self.plan.ready_counts))
            for spec, cls in zip(self.plan.topics, classes):
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST, depth=spec.depth,
                    reliability=(ReliabilityPolicy.RELIABLE if spec.reliable
                                 else ReliabilityPolicy.BEST_EFFORT),
                    durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
                                else DurabilityPolicy.VOLATILE))
                self._gate.create_subscription(cls, spec.topic, self._make_callback(spec.topic),
                                               qos, raw=True)
        except BaseException:
            self.recording.close()   # leave a valid (empty) bag behind, not a half-written one
            raise
        self.get_logger().info(f'recording {len(self.plan.topics)} topics into {self.bag_path} (MCAP)')

    def _make_callback(self, topic: str):
        clock, write = self.get_clock(), self.recording.write

        def offered():
            """The first publisher's offered QoS (None if unknown): asked once per topic."""
            try:
                infos = self.get_publishers_info_by_topic(topic)
                return [_to_bag_qos(infos[0].qos_profile)] if infos else None
            except Exception:  # noqa: BLE001 -- graph query is best effort
                return None

        def callback(data: bytes) -> None:
            write(topic, clock.now().nanoseconds, data, offered)

        return callback

    def close(self) -> dict[str, int]:
        """Close the bag (idempotent) and log per-topic message counts."""
        counts = self.recording.close()
        msg = self.recording.summary(counts)
        try:
            # a plain rcutils logger, not the node's: that one also publishes to /rosout,
            # which fails once the context is shut down
            rclpy.logging.get_logger('hexapod_tools.recorder').info(msg)
        except Exception:  # noqa: BLE001 -- logging may be gone after shutdown
            print(msg, file=sys.stderr)
        return counts


def _spin_then_drain(executor, node: RecorderNode, stop: StopSignal) -> None:
    """Spin until a signal, then take what DDS has delivered but the executor not yet
    (rclpy's own signal handlers would shut the context down at once and lose it)."""
    spin_then_drain(lambda timeout_s: executor.spin_once(timeout_sec=timeout_s), executor.context.ok, stop,
                    lambda: node.recording.received, node.plan.drain_timeout_s)


def main(args: Sequence[str] | None = None) -> int:
    # the EventsExecutor: docs/REALTIME.md (HEXAPOD_EXECUTOR chooses)
    return run(RecorderNode, args, executor=os.environ.get('HEXAPOD_EXECUTOR', 'events'), spin=_spin_then_drain,
               build_errors=(FileExistsError, FileNotFoundError, ValueError, KeyError), error_code=2)


if __name__ == '__main__':
    sys.exit(main())
