"""The end of a node's run: its published counts into run_info, its last samples acknowledged.

Why: a recorder can only tell whether its bag holds everything if each writer states what
it published (``published_by_<node>`` in ``/hexapod/run_info``, which the report compares
with the bag), and a process that exits with samples its readers have not acknowledged
takes them along (a starved recorder then misses the run's last messages).  :func:`hexapod_ros.spin.run`
calls a node's ``run_end.finish()`` after the first SIGINT/SIGTERM, while the context is
valid; the plant calls it at the end of a timed run.
"""
from __future__ import annotations

import json
import time

from rclpy.duration import Duration
from std_msgs.msg import String

from hexapod_ros.gate import MatchGate
from hexapod_ros.qos import LATCHED_QOS
from hexapod_ros.topics import RUN_INFO

__all__ = ['RunEnd', 'ACK_TIMEOUT_S', 'INTERRUPT_ACK_TIMEOUT_S']

#: Longest wait for the readers' acknowledgements at the end of a run, all writers (s).
ACK_TIMEOUT_S = 5.0
#: The same after a SIGINT/SIGTERM: the graph ends within 3 s of a Ctrl-C (the recorder,
#: stopped last, is still there to acknowledge).
INTERRUPT_ACK_TIMEOUT_S = 0.5


class RunEnd:
    """A node's latched ``/hexapod/run_info`` writer and its end of run.

    Parameters
    ----------
    node : rclpy Node
    gate : MatchGate
        Made the node's per-step publishers; counts what they published.
    run_info_pub : rclpy Publisher, optional
        The node's run_info publisher (latched); default: one made here (made at start,
        so DDS matches it to the recorder during the run, not as the node exits).
    info : dict, optional
        Published on run_info at once: the node's part of the run metadata.
    """

    def __init__(self, node, gate: MatchGate, run_info_pub=None, info: dict | None = None,
                 ack_timeout_s: float = ACK_TIMEOUT_S) -> None:
        self._node, self._gate, self._timeout_s = node, gate, float(ack_timeout_s)
        self.run_info_pub = run_info_pub or node.create_publisher(String, RUN_INFO, LATCHED_QOS)
        if info is not None:
            self.run_info_pub.publish(String(data=json.dumps(info)))

    def finish(self, timeout_s: float | None = None) -> list[str]:
        """Publish ``published_by_<node>`` on run_info, then wait (at most ``timeout_s``,
        default ``ack_timeout_s``, in all) until every matched reliable reader acknowledged
        every sample of run_info, then of the gate's publishers; returns the topics left
        unacknowledged (logged)."""
        counts = self._gate.published.run_info(self._node.get_name())
        self.run_info_pub.publish(String(data=json.dumps(counts)))
        # run_info first, the per-step topics in the time left: a starved per-step reader must
        # not use up the wait the counts need (the report's completeness, the host's end)
        deadline = time.monotonic() + (self._timeout_s if timeout_s is None else float(timeout_s))
        unacked = []
        for p in (self.run_info_pub, *self._gate.publishers):
            left = Duration(seconds=max(0.0, deadline - time.monotonic()))
            if not p.wait_for_all_acked(left):
                unacked.append(p.topic_name)
        log = self._node.get_logger()
        if unacked:
            log.warning(f'finishing with samples not acknowledged on {", ".join(unacked)}')
        log.info(f'finished: published {json.dumps(counts)}')
        return unacked
