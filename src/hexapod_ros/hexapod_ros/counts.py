"""The ``"/topic:count"`` lists of the match parameters, parsed without rclpy.

The gates (:mod:`.gate`) and the recorder's ``ready_publishers`` read these lists; the
parsing is here, apart from rclpy, so ROS-free classes and their unit tests can use it.
"""
from __future__ import annotations

from collections.abc import Iterable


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
