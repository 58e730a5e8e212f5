"""QoS profiles.

Per-step topics are RELIABLE with a deep KEEP_LAST queue: in lockstep a dropped
message would stall or corrupt the run, and at 500 Hz a depth of 1000 is two seconds of
slack for a slow subscriber. They are also TRANSIENT_LOCAL on both ends: DDS matches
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

The 1000 samples have a cost in realtime: DDS sends a publisher's history to a newly
matched transient-local subscriber (a ``ros2 topic echo`` or ``ros2 bag record``
adapting to the publishers) as part of the match, and with 1000 samples over UDP the
plant's LegState ``publish`` was held ~100 ms when such a subscriber joined the running
graph (``scripts/bench.sh graph --joiners``).  A shorter realtime history (40, 10
samples) was tried and reverted: the recorder's match with a writer can come seconds
late here, and the history covers up to 2 s of that (with 40 samples a realtime bag
lost the first 1131 ValveCommands; with 1000, 1 of 7 test runs still lost 1123, its
match coming later still: tests/test_graph_realtime_bag.py reports, does not assert it).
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
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
