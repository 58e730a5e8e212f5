"""The realtime plant's clock: how many periods a wall-clock tick integrates (no ROS).

Simulated time keeps to the wall clock, as the rig's physics does: a tick that comes
late (a loaded machine) integrates the periods due at once, the newest command held, and
only the last state is published (the controller sees a sample gap). Beyond
``max_catch_up`` periods the run falls behind instead: those periods are lost, and the
clock's origin moves by them.
"""
from __future__ import annotations

import math
from typing import NamedTuple


class Tick(NamedTuple):
    """What one tick does: integrate ``periods`` (1 + ``caught_up``); ``lost`` periods
    skipped for good; ``late_s`` how late the tick came (s) after any loss."""

    periods: int
    caught_up: int
    lost: int
    late_s: float


class RealtimeClock:
    """Steps due at wall-clock time ``now_s`` (s, steady clock) after ``k`` steps.

    Parameters
    ----------
    period_s : float
        The plant's period (s), > 0.
    max_catch_up : int
        Most periods one late tick integrates beyond its own (>= 0).
    """

    def __init__(self, period_s: float, max_catch_up: int) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f'period_s = {period_s!r}: must be > 0')
        if max_catch_up < 0:
            raise ValueError(f'max_catch_up = {max_catch_up!r}: must be >= 0')
        self.period_s = float(period_s)
        self.max_catch_up = int(max_catch_up)
        self._origin_s: float | None = None    # steady time of simulated t = 0

    def tick(self, now_s: float, k: int) -> Tick:
        """The tick at ``now_s`` that closes period ``k`` (the first tick sets t = 0)."""
        T = self.period_s
        if self._origin_s is None:
            self._origin_s = now_s - T * (k + 1)
        behind = int((now_s - self._origin_s) / T + 1e-6) - (k + 1)
        extra = min(max(behind, 0), self.max_catch_up)
        lost = max(behind - self.max_catch_up, 0)
        self._origin_s += lost * T
        return Tick(1 + extra, extra, lost, now_s - self._origin_s - T * (k + 1))
