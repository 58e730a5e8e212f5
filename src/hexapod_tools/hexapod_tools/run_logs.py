"""What a realtime run's node logs say of its loop: stalls, watchdog trips, resumes and
re-entry paths, from the lines the nodes write (no ROS).

A realtime graph run with ``--log-dir`` leaves one ``<node>.log`` per node. The plant logs
``duration reached`` at its last step and each late tick it caught up; the controller logs
each watchdog trip, each resume and each re-entry path it starts. A trip after the
plant's end is the watchdog doing its job (the plant has stopped, the controller has not
yet), so :func:`loop_stalls` counts only what came before it.
"""
from __future__ import annotations

import pathlib
import re
from dataclasses import dataclass

#: ``[LEVEL] [seconds.nanoseconds] [node]: message``, rclpy's default log line.
_STAMP = re.compile(r'^\[\w+\] \[(\d+\.\d+)\] \[\w+\]: (.*)$')
_TRIP = re.compile(r'^(?:watchdog: )?(.*?): valves to the safe state \(trip \d+\)')
_RESUMED = re.compile(r'^fresh data again')
_REFERENCE_AGE = re.compile(r'no fresh leg_reference for ([0-9.]+) ms')
_STATE_AGE = re.compile(r'no fresh leg_state for ([0-9.]+) ms')
_REENTRY = re.compile(r'^re-entry path \d+ from leg state (\d+): largest gap ([0-9.]+) mm, '
                      r'on the reference in ([0-9.]+) s')
_CAUGHT_UP = re.compile(r'tick [\d.]+ ms late at step \d+: (\d+) period\(s\) caught up')
_END = re.compile(r'duration reached at step')


def stamped_lines(text: str) -> list[tuple[float, str]]:
    """``(wall time (s), message)`` of each log line with rclpy's stamp; others left out."""
    return [(float(m.group(1)), m.group(2)) for m in map(_STAMP.match, text.splitlines()) if m]


def watchdog_trips(text: str) -> list[tuple[float, str]]:
    """The controller's trips to the safe state: ``(wall time (s), reason)``."""
    return [(t, m.group(1)) for t, msg in stamped_lines(text) if (m := _TRIP.match(msg))]


def resumes(text: str) -> list[float]:
    """When (wall time, s) the controller resumed after a trip."""
    return [t for t, msg in stamped_lines(text) if _RESUMED.match(msg)]


def stale_input_age_ms(reason: str) -> tuple[str, float] | None:
    """``('leg_reference' or 'leg_state', age (ms))`` of a trip's reason; None for another."""
    for topic, pattern in (('leg_reference', _REFERENCE_AGE), ('leg_state', _STATE_AGE)):
        m = pattern.search(reason)
        if m:
            return topic, float(m.group(1))
    return None


@dataclass(frozen=True)
class ReentryStart:
    """A re-entry path the controller logged: wall time (s), the leg state it starts on,
    its largest gap (m, to 0.1 mm) and its duration (s, to 10 ms)."""

    t_s: float
    leg_state: int
    gap_m: float
    duration_s: float


def reentry_starts(text: str) -> list[ReentryStart]:
    """The re-entry paths in a controller's log, in order."""
    return [ReentryStart(t, int(m.group(1)), 1e-3 * float(m.group(2)), float(m.group(3)))
            for t, msg in stamped_lines(text) if (m := _REENTRY.match(msg))]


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


def loop_stalls(log_dir: str | pathlib.Path) -> LoopStalls:
    """The stalls of a realtime run from ``plant_node.log`` and ``controller_node.log`` in
    ``log_dir`` (``FileNotFoundError`` if one is missing); without the plant's end line,
    everything logged counts."""
    log_dir = pathlib.Path(log_dir)
    plant = stamped_lines((log_dir / 'plant_node.log').read_text())
    trips = watchdog_trips((log_dir / 'controller_node.log').read_text())
    ends = [t for t, msg in plant if _END.search(msg)]
    end = ends[0] if ends else float('inf')
    late = [int(m.group(1)) for t, msg in plant if t <= end and (m := _CAUGHT_UP.search(msg))]
    return LoopStalls(sum(1 for t, _ in trips if t < end), len(late), sum(late), bool(ends))
