"""Message stamps from step times."""
from __future__ import annotations

import math


def sec_nanosec(t_s: float) -> tuple[int, int]:
    """``t_s`` (s, >= 0) as a builtin_interfaces/Time's ``(sec, nanosec)``.

    ``nanosec`` is clamped below 1e9: rounding a time just under a whole second would
    otherwise produce an invalid stamp.
    """
    sec = int(math.floor(t_s))
    return sec, min(int(round((t_s - sec) * 1e9)), 999_999_999)


def set_stamp(stamp, t_s: float) -> None:
    """Write ``t_s`` (s, >= 0) into a builtin_interfaces/Time ``stamp`` in place."""
    stamp.sec, stamp.nanosec = sec_nanosec(t_s)


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (exact: a float of epoch seconds
    resolves only ~0.2 us, too coarse for sub-millisecond delays)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec
