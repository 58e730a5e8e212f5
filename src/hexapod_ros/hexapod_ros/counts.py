"""Counts without rclpy: the ``"/topic:count"`` match parameters, and what a node published.

The gates (:mod:`.gate`) and the recorder's ``ready_publishers`` read the match lists;
:class:`PublishCounts` is what each writer of per-step topics states at the end of a run
in ``/hexapod/run_info`` (``published_by_<node>``), for the report to compare with the
bag.  Apart from rclpy so ROS-free classes and their unit tests can use them.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping

#: run_info key prefix of a writer's published counts: ``published_by_<node name>``
PUBLISHED_PREFIX = 'published_by_'


def parse_counts(items: Iterable[object]) -> dict[str, int]:
    """['/topic:2', ...] -> {'/topic': 2}; '' entries are ignored; ValueError otherwise."""
    out: dict[str, int] = {}
    for item in items:
        item = str(item).strip()
        if not item:
            continue
        topic, sep, count = item.rpartition(':')
        if not sep or not topic.startswith('/') or not count.isdigit():
            raise ValueError(f'match count {item!r}: expected "/topic:count"')
        out[topic] = int(count)
    return out


class PublishCounts:
    """Messages handed to DDS per topic by one node (a publish that raised is not counted)."""

    def __init__(self) -> None:
        self._counts: dict[str, int] = {}

    def add(self, topic: str) -> None:
        self._counts[topic] = self._counts.get(topic, 0) + 1

    def snapshot(self) -> dict[str, int]:
        """A copy: topic -> messages published."""
        return dict(self._counts)

    def run_info(self, node_name: str) -> dict[str, dict[str, int]]:
        """``{"published_by_<node_name>": {topic: n}}``: this writer's part of run_info."""
        return {PUBLISHED_PREFIX + node_name: self.snapshot()}


def published_counts(run_info: Mapping[str, object]) -> dict[str, int] | None:
    """Messages published per topic, summed over the ``published_by_*`` entries of a
    merged run_info; None when it has none (writers that did not state them).
    ValueError for an entry that is not a mapping of topic to a count >= 0."""
    total: dict[str, int] = {}
    found = False
    for key, entry in run_info.items():
        if not key.startswith(PUBLISHED_PREFIX):
            continue
        found = True
        if not isinstance(entry, Mapping):
            raise ValueError(f'run_info {key}: expected {{topic: count}}, got {entry!r}')
        for topic, n in entry.items():
            if not isinstance(n, int) or isinstance(n, bool) or n < 0:
                raise ValueError(f'run_info {key}: count of {topic} is {n!r}, not an integer >= 0')
            total[topic] = total.get(topic, 0) + n
    return total if found else None


class WritersEnded:
    """Which of the named nodes have stated the end of their run on run_info.

    A writer ends its run by publishing ``published_by_<node>`` (:mod:`hexapod_ros.run_end`);
    a node that must end with others (the host side's trajectory node, with the target's
    nodes) feeds every run_info message's data here and ends once :attr:`all_ended`.
    """

    def __init__(self, names: Iterable[str]) -> None:
        self.names = tuple(dict.fromkeys(str(n).strip() for n in names if str(n).strip()))
        for n in self.names:
            if '/' in n:
                raise ValueError(f'end_with_writers: {n!r}: a node name, without namespace')
        self.ended: set[str] = set()

    def on_run_info(self, data: str) -> bool:
        """Take one run_info message's JSON text; True when it ended one of the names
        (text that is not a JSON object, e.g. a foreign writer's, is ignored)."""
        import json
        try:
            info = json.loads(data)
        except ValueError:
            return False
        if not isinstance(info, Mapping):
            return False
        new = {n for n in self.names if PUBLISHED_PREFIX + n in info} - self.ended
        self.ended |= new
        return bool(new)

    @property
    def all_ended(self) -> bool:
        """Every named node has ended (False when none is named: never)."""
        return bool(self.names) and self.ended >= set(self.names)

    @property
    def waiting_for(self) -> list[str]:
        """The names that have not ended yet, in their order."""
        return [n for n in self.names if n not in self.ended]


class SequenceGaps:
    """Sequences missing from a stream numbered one by one (a realtime reader with a
    shallow queue drops the oldest samples when it falls behind): :meth:`add` returns how
    many were skipped just before ``sequence``."""

    def __init__(self) -> None:
        self._last: int | None = None

    def add(self, sequence: int) -> int:
        """Skipped before ``sequence``: 0 for the first, the next, a repeat or an older one."""
        last = self._last
        if last is None or sequence > last:
            self._last = sequence
        return 0 if last is None or sequence <= last else sequence - last - 1
