"""The plant node's loop logic, without ROS: which command steps which period, the
realtime tick, the end of a timed run, the start gate, and the ``/diagnostics`` counts.

:class:`LockstepLoop` integrates one period per ValveCommand whose sequence is the
plant's step k; any other sequence (future, past, a duplicate) is dropped without
stepping. :class:`RealtimeLoop` records each command's arrival
(:class:`~hexapod_plant.command_hold.CommandHold`) and, on each wall-clock tick, integrates
the periods due (:class:`~hexapod_plant.realtime_clock.RealtimeClock`), a stale command
giving the valves' safe state (u = 0). In both, a refused command (NaN/Inf, or
``|u| > u_max``) steps its period with u = 0. :class:`StartGate` decides when the clock
may start. Times are arguments (steady clock, s); the methods return a
:class:`Decision` (publish or not, the run ended, :class:`Note` s to log), and the node
converts, publishes and logs.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexapod_ros.log import Note, Throttle
from hexapod_ros.writers import accepts

from .command_hold import CommandHold, validate_command
from .realtime_clock import RealtimeClock

CLOCK_MODES = ('realtime', 'lockstep')
COUNTERS = ('steps', 'commands', 'rejected_nonfinite', 'rejected_out_of_range', 'rejected_writer',
            'rejected_undecodable', 'late_commands', 'stale_steps',
            'out_of_sequence', 'step_overruns', 'caught_up_periods', 'lost_periods')
WINDOW = 500           # samples per percentile window of the timing statistics
PUBLISHED_KEPT = 1000  # publish times kept for the command latency


THROTTLE_S = 1.0       # at most one note per this many seconds of each problem kind


class Decision(NamedTuple):
    """What the node does after a call: ``publish`` the state of step ``loop.k``; the
    timed run just ended (``finished``); log ``notes`` (in order)."""

    publish: bool = False
    finished: bool = False
    notes: tuple[Note, ...] = ()


@dataclass(frozen=True)
class LoopConfig:
    """The loop's settings.

    Parameters
    ----------
    period_s : float
        Control period (s), > 0.
    duration_s : float
        Stop stepping at step floor(duration_s / period_s) (s); 0: never.
    u_max : float
        Largest accepted valve input magnitude (V).
    timeout_periods : int
        Realtime: a command older than this many periods at a tick is stale.
    command_hold : {"arrival", "tick"}
        Realtime: a command holds from its arrival or from the next tick.
    max_catch_up : int
        Realtime: most periods one late tick integrates beyond its own.
    command_writer : str
        The controller this plant is bound to (fully qualified node name): a command
        from another writer is refused (:func:`hexapod_ros.writers.accepts`); '' any.
    """

    period_s: float = 0.002
    duration_s: float = 0.0
    u_max: float = 10.0
    timeout_periods: int = 3
    command_hold: str = 'arrival'
    max_catch_up: int = 10
    command_writer: str = ''

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f'period_s = {self.period_s!r}: must be > 0')
        if not (math.isfinite(self.duration_s) and self.duration_s >= 0.0):
            raise ValueError(f'duration_s = {self.duration_s!r}: must be >= 0')

    @property
    def last_k(self) -> float:
        """The step at which the run ends (inf: never)."""
        if self.duration_s <= 0.0:
            return math.inf
        return int(math.floor(self.duration_s / self.period_s + 1e-9))


class _Window:
    """Percentiles (ms) of ``WINDOW`` samples (s) at a time, written into ``into`` as
    ``{prefix}_{name}_ms`` once a window is full (100 = max)."""

    def __init__(self, prefix: str, percentiles: dict[str, float]) -> None:
        self.prefix, self.percentiles, self.samples = prefix, percentiles, []

    def add(self, sample_s: float, into: dict) -> None:
        self.samples.append(sample_s)
        if len(self.samples) >= WINDOW:
            ms = 1e3 * np.array(self.samples)
            for name, q in self.percentiles.items():
                into[f'{self.prefix}_{name}_ms'] = round(float(np.percentile(ms, q)), 4)
            self.samples.clear()


class PlantLoop:
    """What the two clock modes share: stepping the plant, the counts, the timed end,
    the command latency.

    Parameters
    ----------
    plant : HexapodPlant
        Or anything with ``step(u, dt_s)`` and ``step_schedule(schedule, dt_s)``.
    config : LoopConfig
    perf_counter : callable
        The clock (s) that times each integration for ``step_overruns``.

    Attributes
    ----------
    k : int
        The plant's step: the state last integrated is that of t_k = k * period_s.
    counts : dict
        The counters of :data:`COUNTERS` (ints).
    timing : dict
        ``command_latency_{p50,p99}_ms`` (and, realtime, ``command_offset_{p50,max}_ms``)
        of the last full window.
    warning : str
        The latest problem ('' until one).
    """

    progress = False   # a progress line every 1 % of a timed run

    def __init__(self, plant, config: LoopConfig, perf_counter=time.perf_counter) -> None:
        self.plant, self.config, self._perf = plant, config, perf_counter
        self.k = 0
        self.last_k = config.last_k
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.timing: dict[str, float] = {}
        self.warning = ''
        self._progress_steps = (max(1, self.last_k // 100)
                                if self.progress and config.duration_s > 0 else 0)
        self._published_s: dict[int, float] = {}
        self._throttle = Throttle()
        self._latency = _Window('command_latency', {'p50': 50, 'p99': 99})

    @property
    def done(self) -> bool:
        """True once the timed run reached its last step."""
        return self.k >= self.last_k

    def published(self, now_s: float) -> float:
        """The state of step k was published at ``now_s``; returns the ``command_offset_s``
        that LegState carries (-1: none)."""
        self._published_s[self.k] = now_s
        if len(self._published_s) > PUBLISHED_KEPT:
            self._published_s.pop(next(iter(self._published_s)))
        return -1.0

    def _received(self, sequence: int, now_s: float) -> None:
        """A command from the bound controller (counted in ``commands``, timed if it answers a state)."""
        self.counts['commands'] += 1
        sent = self._published_s.get(sequence)
        if sent is not None:
            self._latency.add(now_s - sent, self.timing)

    def _due(self, kind: str, now_s: float) -> bool:
        """True when a note of problem ``kind`` may be logged at ``now_s`` (throttle)."""
        return self._throttle.due(kind, now_s, THROTTLE_S)

    def _validated(self, sequence: int, u, now_s: float, notes: list,
                   held: str = 'valves held at u = 0 for this period') -> tuple[np.ndarray, bool]:
        """``(u, refused)``: the valve input (6,) V, zeros for a refused one (counted and
        noted, ``held`` saying what the valves do instead)."""
        u, kind, reason = validate_command(u, self.config.u_max)
        if kind:
            self.counts[f'rejected_{kind}'] += 1
            self._refused(kind, f'command {sequence} refused: {reason}', now_s, notes, held)
        return u, bool(kind)

    def _foreign(self, sequence: int, writer: str, now_s: float, notes: list, held: str) -> bool:
        """True (counted, noted) if a command comes from a writer other than the bound controller."""
        if accepts(self.config.command_writer, writer):
            return False
        self.counts['rejected_writer'] += 1
        self._refused('writer', f'command {sequence} from {writer or "an unnamed writer"!r}, not the bound '
                                f'controller {self.config.command_writer!r}: dropped', now_s, notes, held)
        return True

    def on_undecodable(self, reason: str, now_s: float) -> Decision:
        """Bytes on the command topic that are not a ValveCommand (``reason``): dropped and
        counted, whatever the command held before does stays."""
        notes: list[Note] = []
        self.counts['rejected_undecodable'] += 1
        self._refused('undecodable', f'undecodable command refused ({reason})', now_s, notes,
                      held='the last command holds')
        return Decision(notes=tuple(notes))

    def _refused(self, kind: str, what: str, now_s: float, notes: list,
                 held: str = 'valves held at u = 0 for this period') -> None:
        self.warning = what
        if self._due(kind, now_s):
            notes.append(Note(kind, f'{what}: {held}', 'error'))

    def _step(self, u, schedule, notes: list) -> None:
        """Integrate one period with ``u`` (6,) V, or with ``schedule`` when u is None."""
        t0 = self._perf()
        if u is None:
            self.plant.step_schedule(schedule, self.config.period_s)
        else:
            self.plant.step(u, self.config.period_s)
        if self._perf() - t0 > self.config.period_s:
            self.counts['step_overruns'] += 1
        self.k += 1
        self.counts['steps'] += 1
        t_s = self.k * self.config.period_s
        if self._progress_steps and self.k % self._progress_steps == 0:
            notes.append(Note('progress', f'progress: t = {t_s:.3f} s'))
        if self.done:
            notes.append(Note('end', f'duration reached at step {self.k} (t = {t_s:.3f} s)'))


class LockstepLoop(PlantLoop):
    """The plant is the clock: the command with sequence k steps period k, once."""

    progress = True

    def on_command(self, sequence: int, u, now_s: float, writer: str = '') -> Decision:
        """ValveCommand ``sequence`` with input ``u`` (6,) V from ``writer`` received at ``now_s``;
        one from another writer than the bound controller steps nothing."""
        notes: list[Note] = []
        if self._foreign(sequence, writer, now_s, notes, held='the plant waits for the controller'):
            return Decision(notes=tuple(notes))
        self._received(sequence, now_s)
        if self.done:
            return Decision()   # the run is over: the answer to the last state is not integrated
        if sequence != self.k:
            self.counts['out_of_sequence'] += 1
            n = self.counts['out_of_sequence']
            self.warning = f'out-of-sequence command {sequence}'
            if not self._due('out_of_sequence', now_s):
                return Decision()
            return Decision(notes=(Note('out_of_sequence', f'command with sequence {sequence} while '
                                        f'waiting for {self.k}: dropped, not integrated ({n} so far)',
                                        'error'),))
        self._step(self._validated(sequence, u, now_s, notes)[0], None, notes)
        return Decision(True, self.done, tuple(notes))


class RealtimeLoop(PlantLoop):
    """A wall-clock tick steps the periods due; commands hold from their arrival (or the
    tick); a stale one gives u = 0."""

    def __init__(self, plant, config: LoopConfig, perf_counter=time.perf_counter) -> None:
        super().__init__(plant, config, perf_counter)
        self.hold = CommandHold(config.period_s, config.timeout_periods, config.command_hold)
        self.clock = RealtimeClock(config.period_s, config.max_catch_up)
        self._offsets = _Window('command_offset', {'p50': 50, 'max': 100})
        self._command_offset_s = -1.0     # the next LegState's command_offset_s

    def published(self, now_s: float) -> float:
        """Also the origin of the period's command hold; returns the arrival offset (s) of
        the command that answered the previous state (-1: none)."""
        super().published(now_s)
        self.hold.period_started(now_s)
        offset, self._command_offset_s = self._command_offset_s, -1.0
        return offset

    def on_command(self, sequence: int, u, now_s: float, writer: str = '') -> Decision:
        """ValveCommand ``sequence`` with input ``u`` (6,) V from ``writer`` arrived at ``now_s``:
        it holds from then. A command from another writer than the bound controller, a
        refused one (non-finite, out of range) or one that answers no state of the last
        ``timeout_periods`` periods (a future sequence, an old one) is dropped and counted:
        the command held before stays, so junk cannot replace the controller's command,
        and the stale watchdog bounds how long it holds."""
        notes: list[Note] = []
        if self._foreign(sequence, writer, now_s, notes, held='the last command holds'):
            return Decision(notes=tuple(notes))
        self._received(sequence, now_s)
        if not self.k - self.config.timeout_periods <= sequence <= self.k:
            self.counts['out_of_sequence'] += 1
            self._refused('out_of_sequence', f'command {sequence} answers no recent state (now {self.k}): '
                                             'dropped', now_s, notes, held='the last command holds')
            return Decision(notes=tuple(notes))
        u, refused = self._validated(sequence, u, now_s, notes, held='the last command holds')
        if refused:
            return Decision(notes=tuple(notes))
        offset_s = self.hold.command(u, now_s)
        # measured from the stamp of the sample it answers, the latest one (the
        # controller's delay compensation reads it from the next LegState); one that
        # answers an older state came after the next tick: counted, its offset from this
        # period's start is not its sample's
        if sequence == self.k:
            self._offsets.add(offset_s, self.timing)
            self._command_offset_s = offset_s
        else:
            self.counts['late_commands'] += 1
        return Decision(notes=tuple(notes))

    def on_tick(self, now_s: float) -> Decision:
        """The timer tick at ``now_s``: integrate the periods due, publish the last state."""
        if self.done:
            return Decision()
        tick = self.clock.tick(now_s, self.k)
        notes: list[Note] = []
        self.counts['lost_periods'] += tick.lost
        if tick.caught_up:
            self.counts['caught_up_periods'] += tick.caught_up
            if self._due('caught_up', now_s):
                notes.append(Note('caught_up', f'tick {1e3 * tick.late_s:.1f} ms late at step {self.k}: '
                                               f'{tick.caught_up} period(s) caught up', 'warning'))
        for i in range(tick.periods):
            if i and self.done:
                break
            inp = self.hold.inputs(now_s)
            if inp.stale:
                self.counts['stale_steps'] += 1
                self._refused('stale', f'stale command ({1e3 * inp.age_s:.1f} ms old)', now_s, notes)
            self._step(None, inp.schedule, notes)
        return Decision(True, self.done, tuple(notes))


def make_loop(mode: str, plant, config: LoopConfig) -> PlantLoop:
    """The loop of clock mode ``mode`` (:data:`CLOCK_MODES`)."""
    if mode not in CLOCK_MODES:
        raise ValueError(f'clock mode {mode!r}: must be one of {", ".join(CLOCK_MODES)}')
    return (LockstepLoop if mode == 'lockstep' else RealtimeLoop)(plant, config)


def ready_topics(items) -> list[str]:
    """The topics of ``realtime.wait_for_ready``: stripped, '' entries dropped, each once;
    ValueError for a name that is not absolute."""
    topics = [str(t).strip() for t in items if str(t).strip()]
    for t in topics:
        if not t.startswith('/'):
            raise ValueError(f'realtime.wait_for_ready: {t!r} is not an absolute topic name')
    return list(dict.fromkeys(topics))


class StartGate:
    """When the clock may start: every required subscriber count reached, a ValveCommand
    publisher matched, an announcement on each ``wait_for_ready`` topic, and all of that
    for ``delay_s`` without a break.

    Parameters
    ----------
    required : dict
        topic -> subscribers that must exist.
    delay_s : float
        Wait this long (s) after everything is present.
    wait_for_ready : list of str
        Topics that must each carry an announcement (:func:`ready_topics`).
    command_topic : str
        The ValveCommand topic, as named in the waiting list.
    """

    def __init__(self, required: dict[str, int], delay_s: float, wait_for_ready=(),
                 command_topic: str = '/hexapod/valve_command') -> None:
        self.required = dict(required)
        self.delay_s = float(delay_s)
        self.not_ready = ready_topics(wait_for_ready)
        self.command_topic = command_topic
        self._present_since_s: float | None = None

    @property
    def needed(self) -> bool:
        """False: nothing to wait for, the clock starts at once."""
        return bool(self.required or self.not_ready)

    def ready(self, topic: str, data: str) -> Note | None:
        """An announcement ``data`` came on ``topic``; a note the first time."""
        if topic not in self.not_ready:
            return None
        self.not_ready.remove(topic)
        return Note('ready', f'realtime: ready on {topic} ({data})')

    def check(self, subscribers: dict[str, int], command_publishers: int, now_s: float
              ) -> tuple[bool, list[str]]:
        """``(open, missing)`` at ``now_s`` with these subscriber counts (topic -> count of
        :attr:`required`'s topics) and matched ValveCommand publishers; ``missing`` lists
        what is not there yet, in order."""
        missing = [f'{t} ({subscribers.get(t, 0)}/{n} subscribers)'
                   for t, n in self.required.items() if subscribers.get(t, 0) < n]
        if command_publishers < 1:
            missing.append(f'a {self.command_topic} publisher')
        missing += [f'an announcement on {t}' for t in self.not_ready]
        if missing:
            self._present_since_s = None
            return False, missing
        if self._present_since_s is None:
            self._present_since_s = now_s
        return now_s - self._present_since_s >= self.delay_s, []
