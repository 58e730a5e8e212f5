"""Logging without rclpy's per-call cost: a message whose severity is data (the loop
classes' notes), and a per-kind throttle cheap enough for a per-message path."""
from __future__ import annotations

import math
from typing import NamedTuple


class Note(NamedTuple):
    """Something a loop class asks its node to log: ``kind`` names the event; ``level`` is
    ``info``, ``warning`` or ``error``. A problem's notes are throttled per kind (so one
    kind cannot hide another); the counts beside them are exact."""

    kind: str
    message: str
    level: str = 'info'


def log_at(logger, level: str, message: str) -> None:
    """Log ``message`` on an rclpy ``logger`` at ``level`` (``info``, ``warning``, else
    error). One call site per severity: rclpy ties a call site to the first severity it
    logs at."""
    if level == 'info':
        logger.info(message)
    elif level == 'warning':
        logger.warning(message)
    else:
        logger.error(message)


class Throttle:
    """At most one event of each kind per interval.

    rclpy's own ``throttle_duration_sec`` looks up its caller's frame and source line on
    every call (~0.5 ms here), too slow for a callback that a flood calls at kHz rates;
    this is a dict lookup. Per kind, so one kind of problem cannot hide another.
    """

    def __init__(self) -> None:
        self._last_s: dict[str, float] = {}

    def due(self, kind: str, now_s: float, interval_s: float) -> bool:
        """True (and the kind's time restarts) if no event of ``kind`` was due in the
        ``interval_s`` (s, 0: every one) before ``now_s`` (s, any monotonic clock)."""
        if interval_s > 0.0 and now_s - self._last_s.get(kind, -math.inf) < interval_s:
            return False
        self._last_s[kind] = now_s
        return True
