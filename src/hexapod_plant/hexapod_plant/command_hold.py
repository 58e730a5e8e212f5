"""The realtime plant's valve inputs within a period: the DAQ's analog outputs.

On the rig a command is written to the DAQ when the controller has computed it and
the valve sees it from then on; the platform does not wait for the next sample.  The
realtime ``plant_node`` integrates one period per wall-clock tick, so it must know
when, within the period, each command arrived.  :class:`CommandHold` keeps that
record (no ROS; the node feeds it the steady clock) and turns it into the
piecewise-constant schedule of :meth:`hexapod_plant.HexapodPlant.step_schedule`.

Time origin of a period: the publication of its first sample (LegState k), i.e. the
moment the controller could first react.  A command arriving ``delta`` after it holds
from ``t_k + delta`` (``arrival``), or from the next tick (``tick``: a DAQ that updates
its outputs only at the sample instant).  A period whose newest command is older than
``timeout_periods`` periods runs with u = 0 (the valves' safe state).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HOLDS = ("arrival", "tick")


def validate_command(u, u_max: float) -> tuple[np.ndarray, str, str]:
    """``(u, kind, reason)``: the valve input (6,) V as given, or zeros with the kind of
    refusal (``nonfinite``, ``out_of_range``) and why; ``|u| <= u_max`` V is accepted."""
    u = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(u)):
        return np.zeros(6), "nonfinite", f"non-finite valve input {u.tolist()}"
    if np.any(np.abs(u) > u_max * (1.0 + 1e-9)):
        return np.zeros(6), "out_of_range", f"valve input {np.round(u, 3).tolist()} outside +-{u_max} V"
    return u, "", ""


@dataclass
class PeriodInputs:
    """The inputs for one period.

    Attributes
    ----------
    schedule : list of (offset_s, ndarray (6,))
        For :meth:`HexapodPlant.step_schedule`; offsets ascending from 0.
    stale : bool
        True: no fresh command, the schedule is u = 0 throughout.
    age_s : float
        Age of the newest command at the tick (s); inf before the first one.
    """

    schedule: list
    stale: bool
    age_s: float


@dataclass
class CommandHold:
    """Arrival record of the valve commands of the current period.

    Parameters
    ----------
    period_s : float
        Control period (s), > 0.
    timeout_periods : int
        A command older than this many periods at a tick is stale (>= 1).
    hold : {"arrival", "tick"}
    """

    period_s: float
    timeout_periods: int = 3
    hold: str = "arrival"
    _start_s: float = field(default=-np.inf, init=False)
    _held: np.ndarray = field(default_factory=lambda: np.zeros(6), init=False)
    _arrivals: list = field(default_factory=list, init=False)
    _newest: tuple | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not self.period_s > 0.0:
            raise ValueError(f"period_s must be > 0, got {self.period_s!r}")
        if not (isinstance(self.timeout_periods, int) and self.timeout_periods >= 1):
            raise ValueError(f"timeout_periods must be an int >= 1, got {self.timeout_periods!r}")
        if self.hold not in HOLDS:
            raise ValueError(f"hold must be one of {HOLDS}, got {self.hold!r}")

    def period_started(self, now_s: float) -> None:
        """The period's first sample was published at ``now_s`` (steady clock, s)."""
        self._start_s = float(now_s)

    def command(self, u, now_s: float) -> float:
        """A command (6,) V (already validated; zeros for a refused one) arrived at
        ``now_s``; returns its offset into the period (s)."""
        u = np.array(u, dtype=float).reshape(6)
        now_s = float(now_s)
        self._newest = (u, now_s)
        # at most just below the period: a command can only act within the period it
        # arrived in (a late one lands in the next period, measured from its start)
        offset = min(max(now_s - self._start_s, 0.0), 0.999 * self.period_s)
        if self.hold == "arrival":
            if self._arrivals and offset <= self._arrivals[-1][0]:
                self._arrivals[-1] = (self._arrivals[-1][0], u)   # the same instant: the newer wins
            else:
                self._arrivals.append((offset, u))
        return offset

    def inputs(self, now_s: float) -> PeriodInputs:
        """Close the period at the tick ``now_s`` and return its inputs."""
        arrivals, self._arrivals = self._arrivals, []
        if self._newest is None:
            self._held = np.zeros(6)
            return PeriodInputs([(0.0, self._held)], False, np.inf)
        u, t = self._newest
        age = float(now_s) - t
        if age > self.timeout_periods * self.period_s:
            self._held = np.zeros(6)
            return PeriodInputs([(0.0, self._held)], True, age)
        if self.hold == "tick" or not arrivals:
            self._held = u
            return PeriodInputs([(0.0, u)], False, age)
        sched = arrivals if arrivals[0][0] <= 0.0 else [(0.0, self._held)] + arrivals
        self._held = sched[-1][1]
        return PeriodInputs(sched, False, age)
