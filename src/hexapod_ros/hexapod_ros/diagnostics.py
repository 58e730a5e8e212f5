"""A small ``/diagnostics`` reporter: counters and a status level, published at 1 Hz."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .problems import RecentProblem
from .topics import DIAGNOSTICS

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR


class DiagnosticsReporter:
    """Collects named values and publishes them as one DiagnosticStatus.

    The timer runs on the node's clock, so under ``use_sim_time`` it follows /clock.
    ``values()``, when given, is read just before each publish: a mapping of key to value
    merged into the set ones (the loop's counts and timing, read on demand).
    The level is WARN with the latest :meth:`warn` message while that is recent
    (:class:`~hexapod_ros.problems.RecentProblem`), else the one :meth:`status` set (OK).
    """

    def __init__(self, node, name: str, period_s: float = 1.0, values=None):
        self._node = node
        self._read_values = values
        self._name = f'{node.get_name()}: {name}'
        self._values: dict[str, object] = {}
        self._level = OK
        self._message = 'ok'
        self._problem = RecentProblem()
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self._timer = node.create_timer(period_s, self.publish)

    def set(self, key: str, value) -> None:
        self._values[key] = value

    def increment(self, key: str, by: int = 1) -> int:
        self._values[key] = int(self._values.get(key, 0)) + by
        return self._values[key]

    def get(self, key: str, default=None):
        return self._values.get(key, default)

    def status(self, level, message: str) -> None:
        """A lasting status (e.g. the safe state), until the next call."""
        self._level, self._message = level, message

    def warn(self, message: str) -> None:
        """A problem now: WARN with ``message`` until none came for ``RecentProblem.hold_s``."""
        self._problem.note(message, self._now_s())

    def _now_s(self) -> float:
        return 1e-9 * self._node.get_clock().now().nanoseconds

    def publish(self) -> None:
        if self._read_values is not None:
            self._values.update(self._read_values())
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        problem = self._problem.active(self._now_s())
        level, message = (WARN, problem) if problem and self._level == OK else (self._level, self._message)
        st = DiagnosticStatus(level=level, name=self._name, message=message, hardware_id='hexapod')
        st.values = [KeyValue(key=k, value=str(v)) for k, v in self._values.items()]
        msg.status = [st]
        self._pub.publish(msg)
