"""Message stamps from step times."""
from __future__ import annotations

import math


def set_stamp(stamp, t_s: float) -> None:
    """Write ``t_s`` (s, >= 0) into a builtin_interfaces/Time ``stamp`` in place.

    ``nanosec`` is clamped below 1e9: rounding a time just under a whole second would
    otherwise produce an invalid stamp.
    """
    sec = int(math.floor(t_s))
    stamp.sec = sec
    stamp.nanosec = min(int(round((t_s - sec) * 1e9)), 999_999_999)


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (exact: a float of epoch seconds
    resolves only ~0.2 us, too coarse for sub-millisecond delays)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec
