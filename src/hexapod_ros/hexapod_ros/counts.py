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
