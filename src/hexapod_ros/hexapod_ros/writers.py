"""Which node a per-step input must come from, without rclpy.

Every message that can move the platform (CartesianSetpoint, LegReference, LegState,
ValveCommand) carries ``writer``, the fully qualified name of the node that published
it; each reader is bound to one writer by a parameter and refuses, counts and never
applies a message from any other (a ``ros2 topic pub`` leaves ``writer`` empty).
"""
from __future__ import annotations


def resolve_writer(name: str, namespace: str = '/') -> str:
    """The fully qualified node name a ``*_writer`` parameter binds to: an absolute name
    as given, a relative one in the reader's ``namespace``; '' binds to any writer."""
    name = str(name).strip()
    if not name or name.startswith('/'):
        return name
    return f'{namespace.rstrip("/")}/{name}'


def accepts(bound: str, writer: str) -> bool:
    """True if a message from ``writer`` may be used by a reader bound to ``bound``."""
    return not bound or writer == bound
