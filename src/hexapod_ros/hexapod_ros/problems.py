"""The latest problem of a node and whether it is still recent, without rclpy.

A ``/diagnostics`` status says WARN while problems keep coming and returns to OK once
none came for ``hold_s``: one refused message must not leave a node WARN for good.
"""
from __future__ import annotations

import math

#: How long a problem keeps a status WARN (s): two reports of the 1 Hz diagnostics.
HOLD_S = 2.0


class RecentProblem:
    """The last problem noted and when.

    Parameters
    ----------
    hold_s : float
        A problem is active for this long after it was noted (s), > 0.
    """

    def __init__(self, hold_s: float = HOLD_S) -> None:
        if not (math.isfinite(hold_s) and hold_s > 0.0):
            raise ValueError(f'hold_s = {hold_s!r}: must be > 0')
        self.hold_s = float(hold_s)
        self.message = ''
        self._at_s = -math.inf

    def note(self, message: str, now_s: float) -> None:
        """A problem described by ``message`` happened at ``now_s`` (s, any monotonic clock)."""
        self.message, self._at_s = message, float(now_s)

    def active(self, now_s: float) -> str:
        """The problem's message if it was noted less than ``hold_s`` before ``now_s``, else ''."""
        return self.message if now_s - self._at_s < self.hold_s else ''
