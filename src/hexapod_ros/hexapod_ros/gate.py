"""Hold a node's publications until DDS has matched its expected subscribers.

Why: in lockstep every message of a run matters, and DDS matches each
publisher/subscriber pair on its own. On this 2-core machine a pair was seen to match
seconds after the ROS graph already listed both ends (a lost SPDP announcement waits for
the next one), and transient-local history (depth 1000) does not reach back that far.
``publisher.get_subscription_count()`` is the count of *matched* subscriptions, so a
node that queues its messages until each of its publishers has the number of
subscribers the launcher expects, and then sends the queue in order, loses nothing.

With nothing expected (a node run by hand) the gate is open from the start and
``publish`` is a plain publish.

Realtime (``hold=False``): nothing is held (a queued command flushed late would be
stale), the gate only *announces* on a latched topic once every publisher made through
it has its subscribers and every subscription made through it its publishers, and the
realtime plant starts its clock after the announcements (``realtime.wait_for_ready``).
Why: the realtime writers are volatile, so a writer sends nothing to a reader DDS has
not matched to it yet, and the two ends of a pair match on their own: a recorder that
had matched the controller's ValveCommand writer (its ``get_publisher_count``, the
recorder's own announcement) received nothing from it for the first 1016 periods of a
CI run, the writer not having matched the recorder yet.
"""
from __future__ import annotations

from rclpy.clock import Clock, ClockType
from std_msgs.msg import String

from hexapod_ros.counts import PublishCounts, parse_counts
from hexapod_ros.params import declare
from hexapod_ros.qos import LATCHED_QOS


class MatchGate:
    """Queues the publications of the publishers it made until all are matched (lockstep),
    or only announces once they are (realtime, ``hold=False``).

    Parameters
    ----------
    node : rclpy Node
    expected : dict
        topic -> number of matched subscribers to wait for (missing = 0).
    expected_publishers : dict, optional
        topic -> number of matched publishers the subscriptions it made wait for (the
        reader's side of a pair, which DDS matches on its own).
    on_open : callable, optional
        Called once when the gate opens (after the queue is flushed).
    hold : bool
        Queue publications while closed (lockstep); False: publish them at once.
    announce_topic : str, optional
        Publish ``announce_data`` there (std_msgs/String, latched) when the gate opens
        (at once if nothing is expected).
    announce_data : str, optional
        What to announce; default the node's fully qualified name.
    """

    def __init__(self, node, expected: dict[str, int], on_open=None, *, hold: bool = True,
                 announce_topic: str | None = None, announce_data: str | None = None,
                 expected_publishers: dict[str, int] | None = None):
        self._node = node
        self._expected = dict(expected)
        self._expected_pubs = dict(expected_publishers or {})
        self._pubs: list[tuple[object, int]] = []
        self._subs: list[tuple[object, int]] = []
        self._queue: list[tuple[object, object]] = []
        self.published = PublishCounts()   # what reached DDS, per topic (queued: not yet)
        self._names: dict[int, str] = {}   # id(publisher) -> topic, asked once (not per publish)
        self._on_open = on_open
        self._hold = hold
        self._announce_data = (node.get_fully_qualified_name() if announce_data is None
                               else announce_data)
        self._announce = (node.create_publisher(String, announce_topic, LATCHED_QOS)
                          if announce_topic else None)
        self.is_open = not any(self._expected.values()) and not any(self._expected_pubs.values())
        self._timer = None
        if self.is_open:
            self._announce_open()
        else:
            self._timer = node.create_timer(0.01, self._check,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def create_publisher(self, msg_type, topic: str, qos) -> 'GatedPublisher':
        pub = self._node.create_publisher(msg_type, topic, qos)
        self._pubs.append((pub, self._expected.get(topic, 0)))
        self._names[id(pub)] = pub.topic_name
        return GatedPublisher(self, pub)

    def create_subscription(self, msg_type, topic: str, callback, qos, **kwargs):
        """A plain subscription (``kwargs`` go to ``Node.create_subscription``), counted in
        the gate's ``expected_publishers``."""
        sub = self._node.create_subscription(msg_type, topic, callback, qos, **kwargs)
        self._subs.append((sub, self._expected_pubs.get(topic, 0)))
        return sub

    @property
    def publishers(self) -> list:
        """The rclpy publishers made through the gate."""
        return [p for p, _ in self._pubs]

    def waiting_for(self) -> list[str]:
        out = []   # each count queried once: the same numbers decide and are logged
        for p, n in self._pubs:
            have = p.get_subscription_count()
            if have < n:
                out.append(f'{p.topic_name} ({have}/{n})')
        for sub, n in self._subs:
            have = sub.get_publisher_count()
            if have < n:
                out.append(f'{sub.topic_name} ({have}/{n} publishers)')
        return out

    def _check(self) -> None:
        if self.is_open:
            return
        waiting = self.waiting_for()
        if waiting:
            self._node.get_logger().info(f'waiting for matches: {", ".join(waiting)}',
                                         throttle_duration_sec=5.0)
            return
        self.is_open = True
        self._timer.cancel()
        self._node.destroy_timer(self._timer)
        queued, self._queue = self._queue, []
        for pub, msg in queued:
            pub.publish(msg)
            self.published.add(self._names[id(pub)])
        self._node.get_logger().info(
            f'all expected matches made; sent {len(queued)} queued messages')
        self._announce_open()
        if self._on_open is not None:
            self._on_open()

    def _announce_open(self) -> None:
        if self._announce is not None:
            self._announce.publish(String(data=self._announce_data))
            self._node.get_logger().info(f'ready: announced on {self._announce.topic_name}')

    def publish(self, pub, msg) -> None:
        if self.is_open or not self._hold:
            try:
                pub.publish(msg)
            except Exception:
                # A callback still running when a signal shut the context down (the
                # signal handler runs between any two lines, so a check before the
                # publish races it): drop the message quietly instead of rclpy's error
                # reaching the executor, which logs it as FATAL.
                if self._node.context.ok():
                    raise
                return
            self.published.add(self._names[id(pub)])
        else:
            self._queue.append((pub, msg))


def gate_from_parameters(node, lockstep: bool, announce_topic: str | None = None) -> MatchGate:
    """The node's gate from its read-only parameters (scripts/graph.sh sets them).

    ``lockstep.expected_subscribers`` ("/topic:count" list): in lockstep the publications
    are held until matched. With ``announce_topic``, ``realtime.expected_subscribers``
    and ``realtime.expected_publishers`` (for the subscriptions made through the gate)
    too: in realtime the gate announces there once both sides are matched (at once with
    nothing expected); without it the realtime gate is open.
    """
    lock = parse_counts(declare(node, 'lockstep.expected_subscribers', [''],
        'Lockstep: hold publications until these topics have this many matched '
        'subscribers ("/topic:count").', read_only=True))
    if announce_topic is None:
        return MatchGate(node, lock if lockstep else {})
    real = parse_counts(declare(node, 'realtime.expected_subscribers', [''],
        f'Realtime: announce on {announce_topic} once these topics have this many matched '
        'subscribers ("/topic:count"); nothing is held.', read_only=True))
    real_pubs = parse_counts(declare(node, 'realtime.expected_publishers', [''],
        'Realtime: and once the subscriptions to these topics have this many matched '
        'publishers ("/topic:count").', read_only=True))
    if lockstep:
        return MatchGate(node, lock)
    return MatchGate(node, real, hold=False, announce_topic=announce_topic,
                     expected_publishers=real_pubs)


class GatedPublisher:
    """A publisher whose ``publish`` goes through its :class:`MatchGate`."""

    def __init__(self, gate: MatchGate, pub):
        self._gate = gate
        self.publisher = pub

    def publish(self, msg) -> None:
        self._gate.publish(self.publisher, msg)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name
