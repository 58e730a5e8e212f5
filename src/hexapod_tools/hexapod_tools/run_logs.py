"""What a realtime run's node logs say of its loop: the stalls before the plant's end (no ROS).

A realtime graph run with ``--log-dir`` leaves one ``<node>.log`` per node. The plant logs
``duration reached`` at its last step and each late tick it caught up; the controller logs
each watchdog trip. A trip after the plant's end is the watchdog doing its job (the
plant has stopped, the controller has not yet), so :func:`loop_stalls` counts only what
came before it.
"""
from __future__ import annotations

import pathlib
import re
from dataclasses import dataclass

#: ``[LEVEL] [seconds.nanoseconds] [node]: ...``, rclpy's default log line.
_STAMP = re.compile(r'^\[\w+\] \[(\d+\.\d+)\] \[\w+\]: ')
_TRIP = re.compile(r'valves to the safe state \(trip \d+\)')
_CAUGHT_UP = re.compile(r'tick [\d.]+ ms late at step \d+: (\d+) period\(s\) caught up')
_END = re.compile(r'duration reached at step')


@dataclass(frozen=True)
class LoopStalls:
    """Before the plant's last step: the controller's watchdog ``trips`` and the plant's
    late ticks (``late_ticks``, together ``caught_up_periods`` periods integrated, not
    published). ``ended``: the plant's log says it reached its duration."""

    trips: int
    late_ticks: int
    caught_up_periods: int
    ended: bool

    @property
    def any(self) -> bool:
        return bool(self.trips or self.late_ticks)


def _stamped(text: str):
    for line in text.splitlines():
        m = _STAMP.match(line)
        if m:
            yield float(m.group(1)), line


def loop_stalls(log_dir: str | pathlib.Path) -> LoopStalls:
    """The stalls of a realtime run from ``plant_node.log`` and ``controller_node.log`` in
    ``log_dir`` (``FileNotFoundError`` if one is missing); without the plant's end line,
    everything logged counts."""
    log_dir = pathlib.Path(log_dir)
    plant = list(_stamped((log_dir / 'plant_node.log').read_text()))
    ctl = list(_stamped((log_dir / 'controller_node.log').read_text()))
    ends = [t for t, line in plant if _END.search(line)]
    end = ends[0] if ends else float('inf')
    late = [int(m.group(1)) for t, line in plant if t <= end and (m := _CAUGHT_UP.search(line))]
    trips = sum(1 for t, line in ctl if t < end and _TRIP.search(line))
    return LoopStalls(trips, len(late), sum(late), bool(ends))
