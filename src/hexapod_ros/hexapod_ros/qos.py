"""QoS profiles.

Per-step topics are RELIABLE with a deep KEEP_LAST queue: in lockstep a dropped
message would stall or corrupt the run, and at 500 Hz a depth of 1000 is two seconds of
slack for a slow subscriber. Realtime consumers only ever use the newest sample, so
the depth costs nothing there. ``/hexapod/run_info`` is latched (TRANSIENT_LOCAL) so a
recorder started late still gets it.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
