"""recorder_node: record the hexapod graph's topics into a rosbag2 bag (MCAP, version 9).

Run: ``ros2 run hexapod_tools recorder_node --ros-args -p bag_path:=/tmp/run1``
(or ``python -m hexapod_tools.recorder_node --ros-args ...``).

Parameters (read-only, read at start):

* ``bag_path`` (string): bag directory to create; must not exist (the node refuses to
  start, with a message, when it does).  Empty: ``hexapod_<UTC date_time>`` in the cwd.
* ``topics`` / ``types`` (string arrays of equal length): what to record.  Defaults: every
  topic of the DESIGN.md table plus ``/hexapod/run_info`` (std_msgs/String); ``/clock``
  and ``/diagnostics`` are included, and any topic that never sees a message simply
  does not appear in the bag (connections are created on the first message).
* ``transient_local_topics`` (string array): subscribed with transient-local durability
  so latched messages published before the recorder started are received
  (default ``['/hexapod/run_info']``).
* ``best_effort_topics`` (string array, none): topics subscribed best-effort.  All other
  subscriptions are reliable, so they do not match a best-effort publisher; list such
  topics here (the graph's topics are all reliable).
* ``ready_publishers`` (string array of ``"/topic:count"``, none): the recorder announces
  on ``/hexapod/recorder/ready`` (std_msgs/String, latched: the bag path) once each of
  these subscriptions has that many *matched* publishers (DDS's count, which was seen to
  come seconds after the ROS graph listed both ends); with none, at once.  The realtime
  plant waits for it (``realtime.wait_for_ready``, scripts/graph.sh), with the writers'
  own announcements that they matched the recorder (:mod:`hexapod_ros.gate`), so a
  realtime bag starts with the run although its writers keep no history for late readers.
* ``drain_timeout_s`` (float, 1.0): longest drain after a stop signal (see Shutdown).
* ``qos_depth`` (int, 1000): keep-last depth of the subscriptions; at 500 Hz this is 2 s
  of buffer per topic, so nothing is dropped while the bag is written (measured: 7
  topics x 500 Hz for 10 s, all 35000 messages recorded, 1.9 CPU-s with the
  EventsExecutor, 7.0 with the SingleThreadedExecutor: ``scripts/bench.sh recorder``).

Subscriptions are raw (``raw=True``): the CDR bytes are written without deserialising.
Timestamps: the receive time from the node clock, i.e. system time, or sim time (from
``/clock``) under ``use_sim_time:=true`` (messages arriving before the first /clock get
t = 0).  Join on the messages' ``sequence``, not on bag time.
Each topic's offered QoS (metadata.yaml) is that of its first publisher, as
``ros2 bag record`` does, so ``ros2 bag play`` republishes run_info transient-local.

Shutdown: the node installs its own SIGINT and SIGTERM handlers (rclpy's are disabled
with ``SignalHandlerOptions.NO``: they would shut the context down at once and lose
messages DDS has already delivered but the executor has not yet taken).  The first
signal ends the spin loop (polled every 0.1 s), queued messages are drained until the
subscriptions are idle or ``drain_timeout_s`` passes, and the ``finally`` clause closes
the bag (MCAP summary + metadata.yaml) and logs the per-topic message counts.  A second
signal abandons the drain; the bag is still closed.  Exit status 0; 2 on a bad
parameter or an existing bag_path.
"""
from __future__ import annotations

import datetime
import importlib
import os
import pathlib
import signal
import sys
import time
from collections.abc import Sequence

import rclpy
import rclpy.logging
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.signals import SignalHandlerOptions

from hexapod_ros.gate import MatchGate, parse_counts
from hexapod_ros.spin import freeze_startup_objects, make_executor
from hexapod_ros.topics import RECORDER_READY

from .bag_writer import BagWriter, make_qos, normalize_type
from .typestore import hexapod_typestore

#: (topic, type) recorded by default: DESIGN.md's topic table plus the run_info contract.
DEFAULT_TOPICS: tuple[tuple[str, str], ...] = (
    ('/hexapod/setpoint', 'hexapod_msgs/msg/CartesianSetpoint'),
    ('/hexapod/leg_reference', 'hexapod_msgs/msg/LegReference'),
    ('/hexapod/leg_state', 'hexapod_msgs/msg/LegState'),
    ('/hexapod/plant/truth', 'hexapod_msgs/msg/PlantTruth'),
    ('/hexapod/valve_command', 'hexapod_msgs/msg/ValveCommand'),
    ('/hexapod/controller/status', 'hexapod_msgs/msg/ControllerStatus'),
    ('/hexapod/pose_estimate', 'geometry_msgs/msg/PoseStamped'),
    ('/hexapod/run_info', 'std_msgs/msg/String'),
    ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
    ('/clock', 'rosgraph_msgs/msg/Clock'),
)
DEFAULT_TRANSIENT_LOCAL = ('/hexapod/run_info',)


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
        ro = dict(read_only=True)
        self.declare_parameter('bag_path', '', ParameterDescriptor(
            description='bag directory to create (must not exist); empty: hexapod_<UTC time> in cwd',
            **ro))
        self.declare_parameter('topics', [t for t, _ in DEFAULT_TOPICS], ParameterDescriptor(
            description='topics to record', **ro))
        self.declare_parameter('types', [m for _, m in DEFAULT_TOPICS], ParameterDescriptor(
            description='message type of each topic (pkg/msg/Type), same length as topics', **ro))
        self.declare_parameter('transient_local_topics', list(DEFAULT_TRANSIENT_LOCAL),
                               ParameterDescriptor(
                                   description='topics subscribed with transient-local durability',
                                   **ro))
        self.declare_parameter('best_effort_topics', [''], ParameterDescriptor(
            description='topics subscribed best-effort (their publishers are best-effort)', **ro))
        self.declare_parameter('ready_publishers', [''], ParameterDescriptor(
            description='announce on /hexapod/recorder/ready once these "/topic:count" '
                        'subscriptions have that many matched publishers', **ro))
        self.declare_parameter('drain_timeout_s', 1.0, ParameterDescriptor(
            description='after SIGINT/SIGTERM, keep taking queued messages for at most this long',
            **ro))
        self.declare_parameter('qos_depth', 1000, ParameterDescriptor(
            description='keep-last depth of the reliable subscriptions', **ro))

        path = self.get_parameter('bag_path').value
        if not path:
            path = 'hexapod_' + datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%d_%H%M%S')
        topics = list(self.get_parameter('topics').value)
        types = [normalize_type(t) for t in self.get_parameter('types').value]
        if len(topics) != len(types) or not topics:
            raise ValueError(f'parameters topics ({len(topics)}) and types ({len(types)}) must '
                             'be non-empty and of equal length')
        if len(set(topics)) != len(topics):
            raise ValueError(f'parameter topics has duplicates: {topics}')
        latched = set(self.get_parameter('transient_local_topics').value)
        best_effort = set(self.get_parameter('best_effort_topics').value) - {''}
        self.drain_timeout_s = float(self.get_parameter('drain_timeout_s').value)
        self.received = 0
        depth = int(self.get_parameter('qos_depth').value)
        if depth < 1:
            raise ValueError(f'qos_depth must be >= 1, got {depth}')
        ready_counts = parse_counts(self.get_parameter('ready_publishers').value)
        missing = sorted(set(ready_counts) - set(topics))
        if missing:
            raise ValueError(f'parameter ready_publishers names topics not recorded: {missing}')
        classes = [import_message(t) for t in types]  # fail before creating the bag
        store = hexapod_typestore()
        unknown = [t for t in types if t not in store.fielddefs]
        if unknown:
            raise ValueError(f'message types unknown to the rosbags typestore: {unknown}')

        self.bag = BagWriter(pathlib.Path(path), typestore=store)
        self.bag_path = self.bag.path
        self._types = dict(zip(topics, types))
        try:
            # the announcement: the reader's side of each realtime pair (hexapod_ros.gate)
            self._gate = MatchGate(
                self, {}, on_open=lambda: self.get_logger().info(
                    f'ready: every expected writer matched ({RECORDER_READY})'),
                hold=False, announce_topic=RECORDER_READY, announce_data=str(self.bag_path),
                expected_publishers=ready_counts)
            for topic, cls in zip(topics, classes):
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST, depth=depth,
                    reliability=(ReliabilityPolicy.BEST_EFFORT if topic in best_effort
                                 else ReliabilityPolicy.RELIABLE),
                    durability=(DurabilityPolicy.TRANSIENT_LOCAL if topic in latched
                                else DurabilityPolicy.VOLATILE))
                self._gate.create_subscription(cls, topic, self._make_callback(topic, qos), qos,
                                               raw=True)
        except BaseException:
            self.bag.close()   # leave a valid (empty) bag behind, not a half-written one
            raise
        self.get_logger().info(f'recording {len(topics)} topics into {self.bag_path} (MCAP)')

    def _make_callback(self, topic: str, sub_qos: QoSProfile):
        clock = self.get_clock()
        bag = self.bag

        def callback(data: bytes) -> None:
            if not bag.has_topic(topic):
                offered = None
                try:
                    infos = self.get_publishers_info_by_topic(topic)
                    if infos:
                        offered = [_to_bag_qos(infos[0].qos_profile)]
                except Exception:  # noqa: BLE001 -- graph query is best effort
                    offered = None
                bag.add_topic(topic, self._types[topic], offered_qos=offered or [_to_bag_qos(sub_qos)])
            bag.write(topic, clock.now().nanoseconds, data)
            self.received += 1

        return callback

    def close(self) -> dict[str, int]:
        """Close the bag (idempotent) and log per-topic message counts."""
        counts = dict(self.bag.close())
        lines = [f'  {t}: {counts.get(t, 0)}' for t in self._types]
        msg = f'bag {self.bag_path} closed, {sum(counts.values())} messages:\n' + '\n'.join(lines)
        try:
            # a plain rcutils logger, not the node's: that one also publishes to /rosout,
            # which fails once the context is shut down
            rclpy.logging.get_logger('hexapod_tools.recorder').info(msg)
        except Exception:  # noqa: BLE001 -- logging may be gone after shutdown
            print(msg, file=sys.stderr)
        return counts


class _Stop:
    """SIGINT/SIGTERM handler: the first signal asks the loop to stop (and drain), a second
    one raises KeyboardInterrupt to abandon the drain."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum, frame) -> None:  # noqa: ARG002
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def install(self) -> None:
        signal.signal(signal.SIGINT, self)
        signal.signal(signal.SIGTERM, self)


def run(node: RecorderNode, executor: Executor, stop: _Stop,
        poll_s: float = 0.1) -> None:
    """Spin until a signal, then drain what is queued for at most ``drain_timeout_s``."""
    while stop.signum is None and executor.context.ok():
        executor.spin_once(timeout_sec=poll_s)
    deadline = time.monotonic() + node.drain_timeout_s
    idle = 0
    while idle < 3 and time.monotonic() < deadline and executor.context.ok():
        before = node.received
        executor.spin_once(timeout_sec=0.02)
        idle = idle + 1 if node.received == before else 0


def main(args: Sequence[str] | None = None) -> int:
    # rclpy's own handlers would shut the context down at once, losing what DDS has
    # delivered but the executor not yet taken; ours let run() drain it first.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _Stop()
    stop.install()
    node = None
    rc = 0
    # The EventsExecutor: 1.9 CPU-s for 10 s of 7 topics x 500 Hz, 7.0 with the
    # SingleThreadedExecutor (its wait set is rebuilt in Python for every message);
    # on two cores that is half a core more for the realtime loop beside a bag
    # (scripts/bench.sh recorder measures both; HEXAPOD_EXECUTOR chooses).
    try:
        executor = make_executor(os.environ.get('HEXAPOD_EXECUTOR', 'events'))
    except ValueError as exc:
        print(f'recorder_node: error: HEXAPOD_EXECUTOR: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        node = RecorderNode()
        executor.add_node(node)
        freeze_startup_objects()   # full garbage collections would walk the start-up objects
        run(node, executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (FileExistsError, FileNotFoundError, ValueError, KeyError) as exc:
        print(f'recorder_node: error: {exc}', file=sys.stderr)
        rc = 2
    finally:
        if node is not None:
            node.close()
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
