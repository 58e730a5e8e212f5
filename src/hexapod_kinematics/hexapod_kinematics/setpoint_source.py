"""The trajectory node's logic without ROS: its trajectory, its start, which setpoint when.

* :func:`load_trajectory_spec`: the trajectory spec from a scenario file, a YAML text or
  a type and ramp, in that order of precedence.
* :class:`StartCondition`: realtime, what must hold before setpoint 0 is published
  (subscribers matched, a controller publishing, the plant's clock running);
  :class:`StartWait`: when each part of it first held.
* :class:`SetpointSchedule`: the sequence numbers k to publish and their trajectory time,
  ahead of ``/clock`` in lockstep, on the steady clock from the start in realtime, and the
  end of a timed run (``duration_s``).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from typing import Any

import yaml

from .scenario import Scenario, load_scenario

__all__ = ['load_trajectory_spec', 'StartCondition', 'StartWait', 'SetpointSchedule']


def load_trajectory_spec(scenario_file: str, spec_yaml: str, traj_type: str,
                         ramp_s: float) -> tuple[dict[str, Any], Scenario | None]:
    """The trajectory spec dict and the :class:`Scenario` it came from (or None).

    Parameters
    ----------
    scenario_file : str
        Scenario name or YAML path (its ``trajectory:`` section); '' to skip.
    spec_yaml : str
        A trajectory spec as a YAML mapping (e.g. a sum of sines); '' to skip.
    traj_type : str
        Trajectory type, used when neither of the above is given.
    ramp_s : float
        Its smooth start-up ramp (s).

    Raises
    ------
    ValueError
        ``spec_yaml`` is not a mapping; :class:`~.scenario.ScenarioError` (a ValueError)
        for a bad scenario file.
    """
    if scenario_file:
        scenario = load_scenario(scenario_file)
        return scenario.trajectory.as_dict(), scenario
    if spec_yaml:
        spec = yaml.safe_load(spec_yaml)
        if not isinstance(spec, dict):
            raise ValueError('trajectory.spec_yaml must be a YAML mapping')
        return spec, None
    return {'type': traj_type, 'ramp_s': ramp_s}, None


#: The name of :class:`StartCondition`'s LegState part (the node listens for it last).
LEG_STATE_PART = "the plant's first LegState"


@dataclasses.dataclass(frozen=True)
class StartCondition:
    """Realtime: what must hold before t = 0 (setpoint 0).

    Attributes
    ----------
    subscribers : int
        Matched subscribers the setpoint topic needs.
    publisher_topic : str or None
        A topic that needs a publisher (the valve commands: the loop is closed); None: none.
    leg_state : bool
        A LegState must have arrived (the plant's clock runs).
    """

    subscribers: int = 1
    publisher_topic: str | None = None
    leg_state: bool = True

    @classmethod
    def from_parameters(cls, wait_for_subscribers: int, start_when_published: str,
                        start_on_leg_state: bool) -> StartCondition:
        """From the node's parameters (``start_when_published`` "none": no such wait)."""
        return cls(int(wait_for_subscribers),
                   None if start_when_published == 'none' else start_when_published,
                   bool(start_on_leg_state))

    def parts(self, subscribers: int, leg_state_seen: bool, publishers: int) -> dict[str, bool]:
        """Each part of the condition that applies, by name, and whether it holds now
        (``publishers``: of ``publisher_topic``; :data:`LEG_STATE_PART` last)."""
        parts = {f'{self.subscribers} setpoint reader(s)': subscribers >= self.subscribers}
        if self.publisher_topic is not None:
            parts[f'a writer of {self.publisher_topic}'] = publishers > 0
        if self.leg_state:
            parts[LEG_STATE_PART] = leg_state_seen
        return parts

    def met(self, subscribers: int, leg_state_seen: bool, publishers: int) -> bool:
        """Start now?  Every part holds."""
        return all(self.parts(subscribers, leg_state_seen, publishers).values())


class StartWait:
    """Realtime: when each part of a :class:`StartCondition` first held, for the start's log.

    The node asks :meth:`update` on each tick before the start; it opens its LegState
    reader only once :attr:`listening` (the rest of the condition held), so the plant,
    whose start gate counts that reader, starts its clock only when the reference can
    start on its first LegState.

    Parameters
    ----------
    condition : StartCondition
    now_s : float
        Steady time (s) the wait starts.
    """

    def __init__(self, condition: StartCondition, now_s: float):
        self.condition = condition
        self.since_s = float(now_s)
        self.listening = not condition.leg_state
        self.first_s: dict[str, float] = {}

    def update(self, now_s: float, subscribers: int, leg_state_seen: bool, publishers: int) -> bool:
        """Start now?  Records the first time each part held (see :meth:`summary`)."""
        parts = self.condition.parts(subscribers, leg_state_seen, publishers)
        for name, held in parts.items():
            if held:
                self.first_s.setdefault(name, now_s - self.since_s)
        self.listening = self.listening or all(held for name, held in parts.items() if name != LEG_STATE_PART)
        return all(parts.values())

    def missing(self) -> list[str]:
        """The parts that have not held yet."""
        return [name for name in self.condition.parts(0, False, 0) if name not in self.first_s]

    def summary(self, now_s: float) -> str:
        """``t = 0 S s after the first tick: PART at T s, ...`` (each part's first time, in
        the order they held), the line the node logs at its start."""
        held = ', '.join(f'{name} at {t:.3f} s' for name, t in sorted(self.first_s.items(), key=lambda i: i[1]))
        return f't = 0 {now_s - self.since_s:.3f} s after the first tick: {held}'


class SetpointSchedule:
    """Which setpoint k to publish when, and at which trajectory time.

    Parameters
    ----------
    period_s : float
        Setpoint period (s).
    duration_s : float
        A timed run: the last setpoint is k = floor(duration_s / period_s); 0: never ends.
    preview_steps : int
        Lockstep: setpoints published ahead of the clock.

    Attributes
    ----------
    next_k : int
        The next setpoint to publish.
    last_k : int or float
        The last setpoint of the run (``math.inf`` without a duration).
    t0_s : float or None
        Realtime: the steady time of setpoint 0 (s), None before the start.
    """

    def __init__(self, period_s: float, duration_s: float = 0.0, preview_steps: int = 10):
        self.period_s = float(period_s)
        self.preview_steps = int(preview_steps)
        self.next_k = 0
        # 1e-9: a duration of an exact number of periods includes its last setpoint
        self.last_k = (math.inf if duration_s <= 0.0
                       else int(math.floor(duration_s / self.period_s + 1e-9)))
        self.t0_s: float | None = None

    @property
    def done(self) -> bool:
        """Every setpoint of a timed run published."""
        return self.next_k > self.last_k

    def time_of(self, k: int) -> float:
        """Lockstep: trajectory time (and stamp) of setpoint k, k * period (s)."""
        return k * self.period_s

    def lockstep_due(self, clock_s: float) -> Iterator[int]:
        """Lockstep, at clock time ``clock_s`` (s): every setpoint up to the clock's step
        plus ``preview_steps`` (and at most ``last_k``) not yet published, in order.

        Each k counts as published when the next one is asked for, so a publish that
        raises leaves it due.
        """
        limit = min(int(round(clock_s / self.period_s)) + self.preview_steps, self.last_k)
        while self.next_k <= limit:
            yield self.next_k
            self.next_k += 1

    def realtime_tick(self, now_s: float, ready: Callable[[], bool]) -> tuple[int, float] | None:
        """Realtime timer tick at steady time ``now_s`` (s): the setpoint to publish.

        Before the start, ``ready()`` (e.g. :meth:`StartCondition.met` on the graph's
        counts) is asked on each tick and the first tick it is true is t = 0; after it,
        never.  Returns (k, t_s), t_s = now_s - t0_s (time since the start, not k * period:
        a late tick does not stretch the trajectory), or None: not started, or run ended.
        """
        if self.next_k == 0 and not ready():
            return None
        if self.done:
            return None
        if self.next_k == 0:
            self.t0_s = now_s
        k, self.next_k = self.next_k, self.next_k + 1
        return k, now_s - self.t0_s
