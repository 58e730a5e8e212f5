"""The per-period messages in their wire form: CDR bytes, encoded and decoded by rosbags.

rclpy converts every message it publishes or takes between its Python class and a C
struct, field by field through the class's property setters and getters (the setters
check each value in Python), and each rosidl message costs 15-20 us to construct here.
On the per-period topics the nodes skip that: they encode rosbags' message dataclasses
into the CDR bytes that ``Publisher.publish`` sends as they are, and decode the bytes
that a ``raw=True`` subscription takes into those dataclasses (the message's field
names; float arrays as read-only numpy arrays), so the loops read a decoded sample as
they read a message. Other readers and writers see the same CDR on the same topic types
(docs/REALTIME.md, "Where the graph's CPU goes").

The types come from :func:`hexapod_ros.typestore.hexapod_typestore`, the store the bags
are written with (the same RIHS01 type hashes as rosidl's).
"""
from __future__ import annotations

import struct

from rosbags.serde import SerdeError

from .stamps import sec_nanosec
from .typestore import hexapod_typestore

#: The one type store of the process (parsing the .msg files takes ~0.2 s: done once).
STORE = hexapod_typestore()


class WireError(ValueError):
    """Bytes that are not a message of the type, or a message its type cannot encode."""


class Wire:
    """The CDR codec of one message type.

    Parameters
    ----------
    msg_class : type
        The rosidl-generated Python class of the topic (e.g. ``hexapod_msgs.msg.LegState``);
        its rosbags dataclass is :attr:`Msg`.
    """

    def __init__(self, msg_class):
        package = msg_class.__module__.split('.')[0]
        self.typename = f'{package}/msg/{msg_class.__name__}'
        #: rosbags' dataclass of the type: what :meth:`encode` takes and :meth:`decode` gives.
        self.Msg = STORE.types[self.typename]
        self._serialize, self._deserialize = STORE.serialize_cdr, STORE.deserialize_cdr

    def encode(self, **fields) -> bytes:
        """The CDR bytes of the message with these fields (every one: rosbags' dataclasses
        have no defaults). A nested message field takes any object with its fields as
        attributes (a dataclass, an rclpy message). Raises :class:`WireError` for a
        missing or unknown field or a value that does not fit (an array of the wrong
        length or not a float64 array, an integer out of range, text that is not a str).
        """
        try:
            return bytes(self._serialize(self.Msg(**fields), self.typename))
        except (SerdeError, struct.error, TypeError, AttributeError, ValueError) as exc:
            raise WireError(f'{self.typename}: {exc}') from None

    def decode(self, data: bytes):
        """The message in ``data`` (CDR bytes of this type) as a :attr:`Msg`.

        Raises :class:`WireError` for bytes that are not such a message (another
        encapsulation, too short, a string that overruns the data or is not UTF-8).
        """
        try:
            return self._deserialize(data, self.typename)
        except (SerdeError, struct.error, ValueError, IndexError) as exc:
            raise WireError(f'{self.typename}: {exc}') from None


_CACHE: dict[type, Wire] = {}


def wire(msg_class) -> Wire:
    """The (cached) :class:`Wire` of ``msg_class``."""
    w = _CACHE.get(msg_class)
    if w is None:
        w = _CACHE[msg_class] = Wire(msg_class)
    return w


class Reader:
    """The callback of a ``raw=True`` subscription to ``msg_class``: each message decoded
    for ``callback``. Bytes that do not decode never reach it: they are counted
    (:attr:`undecodable`) and the error goes to ``on_error(error, count)``.
    """

    def __init__(self, msg_class, callback, on_error=None):
        self._decode = wire(msg_class).decode
        self._callback = callback
        self._on_error = on_error
        self.undecodable = 0

    def __call__(self, data: bytes) -> None:
        try:
            sample = self._decode(data)
        except WireError as exc:
            self.undecodable += 1
            if self._on_error is not None:
                self._on_error(exc, self.undecodable)
            return
        self._callback(sample)


#: The nested types the nodes fill in: ``Stamp(sec, nanosec)``, ``HeaderSample(stamp,
#: frame_id)``, and geometry_msgs' ``Pose(position, orientation)``, ``Point(x, y, z)``,
#: ``Quaternion(x, y, z, w)``.
Stamp = STORE.types['builtin_interfaces/msg/Time']
HeaderSample = STORE.types['std_msgs/msg/Header']
Pose = STORE.types['geometry_msgs/msg/Pose']
Point = STORE.types['geometry_msgs/msg/Point']
Quaternion = STORE.types['geometry_msgs/msg/Quaternion']


def stamp_at(t_s: float):
    """A :data:`Stamp` of ``t_s`` (s, >= 0; :func:`hexapod_ros.stamps.sec_nanosec`)."""
    return Stamp(*sec_nanosec(t_s))


def stamp_now(clock):
    """A :data:`Stamp` of an rclpy ``clock``'s present time (without building an rclpy Time message)."""
    return Stamp(*divmod(clock.now().nanoseconds, 1_000_000_000))
