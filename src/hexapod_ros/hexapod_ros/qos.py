"""QoS profiles.

Per-step topics are RELIABLE with a deep KEEP_LAST queue: in lockstep a dropped
message would stall or corrupt the run, and at 500 Hz a depth of 1000 is two seconds of
slack for a slow subscriber. In lockstep they are also TRANSIENT_LOCAL on both ends
(``STEP_QOS``): DDS matches
each publisher/subscriber pair on its own, and on this 2-core machine a pair between
two busy processes was seen to match more than a second after the ROS graph already
listed both ends (a recorder then missed the first 700 leg references of a lockstep
run). With transient-local durability a late-matched subscriber still receives the
publisher's last ``depth`` samples, so nothing of a run is lost. Realtime consumers
must not act on such a history (a controller answering each sample as it arrives would
answer two seconds of old samples at start-up): they subscribe with
``REALTIME_INPUT_QOS``, VOLATILE, as ``ros2 topic echo`` does by default; a VOLATILE
subscriber is compatible with the transient-local publishers and just gets no history.
``/hexapod/run_info`` is latched (TRANSIENT_LOCAL, depth 1).

Realtime writers are VOLATILE (``VOLATILE_STEP_QOS``, still reliable, depth 1000).
DDS sends a transient-local publisher's history to every newly matched transient-local
subscriber (a ``ros2 topic echo`` or ``ros2 bag record`` adapting to the publishers) as
part of the match: with 1000 samples over UDP the plant's LegState ``publish`` was held
~100 ms when such a subscriber joined the running graph (``scripts/bench.sh graph
--joiners``), tripping the controller's watchdog. A volatile writer sends no history; the
depth still bounds how far a slow reader (the recorder writing its bag) may fall behind
before samples are overwritten (2 s). What the history did for the realtime recorder (its
match with a writer came seconds late here: a bag lost its first 1131 ValveCommands
with 40 samples) is done by a start gate instead: the recorder announces on
``/hexapod/recorder/ready`` once it has matched every writer it expects, the writers'
nodes announce once DDS matched their writers to the recorder (``hexapod_ros.gate``),
and the realtime plant starts its clock only then (``realtime.wait_for_ready``).
Realtime readers of these topics, then, must be VOLATILE too (a transient-local reader
is incompatible with a volatile writer): ``step_input_qos`` and ``VOLATILE_STEP_QOS``.
The loop's own realtime readers are best effort (``REALTIME_INPUT_QOS``); the recorder's
stay reliable, to repair what a link lost.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

REALTIME_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""A realtime loop input (the plant's commands, the controller's states and references, the
kinematics node's setpoints): a reader that falls behind keeps the newest 10 samples and
drops older ones, so a flood on the topic cannot build a backlog the valid samples wait behind.
Best effort: a lost sample is a gap the loop bridges (the plant holds its command, the
controller shifts the newest reference, a missing state is a skipped step), where a
reliable reader holds every later sample until the lost one is repaired, a heartbeat
later (100 ms): over a link losing 5 % of its frames the controller was in its safe state
80 % of the time (tests/test_split_netns.py)."""

VOLATILE_STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STEP_QOS.depth,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Per-step QoS without history: the realtime writers, and a reader that must see every
sample in either mode (the recorder, tests, benchmarks): compatible with
the transient-local lockstep writers and the volatile realtime ones, with the writers'
depth of slack; it gets no history, so it must be matched before the data it needs."""


VIEWER_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""A realtime viewer's reader of per-step topics (the marker node, the live Foxglove server):
best effort, so no writer keeps samples or waits for acknowledgements on its account, and
a shallow queue (20: the trajectory node's first burst of 10 preview setpoints fits), so a
viewer that falls behind drops samples instead of building a backlog."""

LOCKSTEP_VIEWER_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""A lockstep viewer's reader: the same shallow queue, reliable and transient-local so that
the writers' history covers the start of the run whichever end of a pair DDS matches
first (a best-effort reader matched after its writer lost the first setpoints). A full
keep-last queue drops its oldest sample and still acknowledges, so the writers (keep-last
1000) are never held by it."""


def viewer_input_qos(lockstep: bool) -> QoSProfile:
    """A viewer's reader: ``LOCKSTEP_VIEWER_INPUT_QOS`` in lockstep, else ``VIEWER_INPUT_QOS``."""
    return LOCKSTEP_VIEWER_INPUT_QOS if lockstep else VIEWER_INPUT_QOS


def step_qos(lockstep: bool) -> QoSProfile:
    """A per-step publisher's QoS, and a reader's that takes every sample: ``STEP_QOS`` in
    lockstep, else ``VOLATILE_STEP_QOS``."""
    return STEP_QOS if lockstep else VOLATILE_STEP_QOS


def step_input_qos(lockstep: bool) -> QoSProfile:
    """A loop input's QoS (a reader acting on fresh samples only): ``STEP_QOS`` in lockstep,
    else ``REALTIME_INPUT_QOS``."""
    return STEP_QOS if lockstep else REALTIME_INPUT_QOS
