"""Which LegState the controller steps on, with which reference, over which ``dt``, and
when it gives the safe output instead: the controller node's loop logic, without ROS.

:class:`LockstepSequencer` answers every LegState once, in order, with the reference of
the same sequence. :class:`RealtimeSampler` pairs the newest LegState with the newest
LegReference, steps over sequence gaps, moves the reference to the state's stamp and runs
the watchdog. Both take times as arguments (receive times in seconds on a steady clock,
stamps in integer nanoseconds on the wall clock) and return :class:`Step` s and
:class:`Note` s; the node does them (publishes, logs, counts in ``/diagnostics``).
Messages are opaque here: the caller passes their sequence and stamp.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, NamedTuple

from .mode_switch import ReferenceBuffer


class Step(NamedTuple):
    """One controller step to run.

    ``reference`` None or ``reason`` non-empty: the safe output with that reason.
    ``stale``: a watchdog output (stamped with the node's time, no latency sample).
    ``dt_s``: the plant's sample time since the state last stepped on (s).
    ``ref_shift_s``: move the reference by this much to the state's stamp (s).
    """

    state: Any
    t_recv_s: float
    reference: Any
    reason: str = ''
    stale: bool = False
    dt_s: float | None = None
    ref_shift_s: float = 0.0


class Note(NamedTuple):
    """Something to log: ``kind`` names the event (and the throttle group), ``count`` is
    the event's counter after it (0: not counted)."""

    kind: str
    message: str
    count: int = 0


class Decision(NamedTuple):
    steps: tuple[Step, ...] = ()
    notes: tuple[Note, ...] = ()
    restart: bool = False       # lockstep: a new run began, reset every controller


class _Counters(dict):
    def add(self, key: str, n: int = 1) -> int:
        self[key] = self.get(key, 0) + n
        return self[key]


class LockstepSequencer:
    """One step per LegState, in sequence order, each with LegReference of its sequence.

    A state waits until its reference is there; if a newer reference is buffered the
    reliable, in-order publisher will never send it, and the state is answered with the
    safe output (``references_missing``). A state not after the last one is a duplicate
    (ignored, ``duplicate_leg_states``); sequence 0 after later ones starts a new run.
    """

    def __init__(self) -> None:
        self._pending: deque = deque()      # (state, sequence, receive time)
        self._refs = ReferenceBuffer()
        self._last_seq = -1
        self.counts = _Counters(references_missing=0, duplicate_leg_states=0, restarts=0)

    @property
    def pending(self) -> int:
        """LegStates waiting for their reference."""
        return len(self._pending)

    @property
    def buffered(self) -> int:
        """LegReferences waiting for their state."""
        return len(self._refs)

    def on_state(self, state, sequence: int, t_recv_s: float) -> Decision:
        last = self._pending[-1][1] if self._pending else self._last_seq
        notes, restart = (), False
        if sequence == 0 and last >= 0:
            n = self.counts.add('restarts')
            notes = (Note('restart', f'leg state 0 after {last}: a new run, controllers reset at '
                                     f'its first sample ({len(self._pending)} pending states dropped)', n),)
            self._pending.clear()
            self._last_seq = -1
            restart = True
        elif sequence <= last:
            n = self.counts.add('duplicate_leg_states')
            return Decision(notes=(Note('duplicate', f'leg state {sequence} not after {last}: '
                                                     f'ignored ({n} so far)', n),))
        self._pending.append((state, sequence, t_recv_s))
        steps, more = self._drain()
        return Decision(steps, notes + more, restart)

    def on_reference(self, reference, sequence: int) -> Decision:
        self._refs.put(sequence, reference)
        steps, notes = self._drain()
        return Decision(steps, notes)

    def _drain(self) -> tuple[tuple[Step, ...], tuple[Note, ...]]:
        steps, notes = [], []
        while self._pending:
            state, seq, t_recv = self._pending[0]
            ref = self._refs.pop(seq)
            reason = ''
            if ref is None:
                if not self._refs.newer_than(seq):
                    break   # wait for it
                n = self.counts.add('references_missing')
                reason = f'leg reference {seq} missing'
                notes.append(Note('reference_missing', f'{reason} ({n} so far): safe output', n))
            self._pending.popleft()
            self._last_seq = seq
            steps.append(Step(state, t_recv, ref, reason))
        return tuple(steps), tuple(notes)


@dataclass(frozen=True)
class SamplerConfig:
    """The realtime sampler's settings (seconds).

    ``state_timeout_s``: the safe output once the newest LegState was received longer ago
    (the plant's measurements: ``watchdog_periods`` periods). ``reference_timeout_s``: the
    same for the newest LegReference; up to it the reference's derivatives bridge the
    gap, so it is at most ``max_reference_shift_s`` when ``align_reference``.
    ``max_reference_shift_s``: the largest stamp difference of a state and its reference
    that is bridged; beyond it the pair is refused (old data, or clocks not synchronised).
    """

    period_s: float = 0.002
    state_timeout_s: float = 0.006
    reference_timeout_s: float = 0.02
    align_reference: bool = True
    max_reference_shift_s: float = 0.03

    def __post_init__(self) -> None:
        for name in ('period_s', 'state_timeout_s', 'reference_timeout_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'{name} = {v!r}: must be a positive number of seconds')
        if not (math.isfinite(self.max_reference_shift_s) and self.max_reference_shift_s >= 0.0):
            raise ValueError(f'max_reference_shift_s = {self.max_reference_shift_s!r}: must be >= 0')
        if self.align_reference and self.reference_timeout_s > self.max_reference_shift_s:
            raise ValueError(f'reference_timeout_s = {self.reference_timeout_s} must not exceed '
                             f'max_reference_shift_s = {self.max_reference_shift_s}: a reference that '
                             'old could not be paired')


class RealtimeSampler:
    """The newest LegState and LegReference, and what a step on them is.

    :meth:`step` (on each LegState with the ``sample`` trigger, on each tick with the
    ``timer`` trigger) gives: nothing before the first state and reference (a state
    without any reference is counted, ``references_missing``); the watchdog's safe
    output while either is older than its timeout (one ``watchdog_trips`` per trip;
    fresh data ends it, and the next step is over one period, the controllers being
    re-initialised); nothing when no new state came since the last step
    (``ticks_without_new_sample``); else a step over the sample time since the last
    state stepped on (``samples_skipped`` counts the gap), with the reference moved to
    the state's stamp, or the safe output when the stamps are further apart than
    ``max_reference_shift_s`` (``reference_stamp_mismatch``).
    """

    def __init__(self, config: SamplerConfig) -> None:
        self.config = config
        self._state = None         # (message, sequence, stamp ns, receive time s)
        self._ref = None           # (message, stamp ns, receive time s)
        self._last_seq: int | None = None
        self._tripped = ''
        self.counts = _Counters(references_missing=0, watchdog_trips=0, samples_skipped=0,
                                ticks_without_new_sample=0, reference_stamp_mismatch=0)

    @property
    def safe(self) -> bool:
        """True while the watchdog holds the safe output."""
        return bool(self._tripped)

    def on_state(self, state, sequence: int, stamp_ns: int, t_recv_s: float) -> None:
        self._state = (state, int(sequence), int(stamp_ns), float(t_recv_s))

    def on_reference(self, reference, stamp_ns: int, t_recv_s: float) -> None:
        self._ref = (reference, int(stamp_ns), float(t_recv_s))

    def watchdog_due(self, now_s: float) -> bool:
        """True when a step now gives the watchdog's output (a tick must run it: no sample
        comes to trigger one)."""
        return self._stale(now_s) != ''

    def _stale(self, now_s: float) -> str:
        c = self.config
        if self._state is not None and now_s - self._state[3] > c.state_timeout_s:
            return f'watchdog: no fresh leg_state for {1e3 * (now_s - self._state[3]):.1f} ms'
        if self._ref is not None and now_s - self._ref[2] > c.reference_timeout_s:
            return f'watchdog: no fresh leg_reference for {1e3 * (now_s - self._ref[2]):.1f} ms'
        return ''

    def step(self, now_s: float) -> Decision:
        if self._state is None:
            return Decision()
        state, seq, stamp, t_state = self._state
        if self._ref is None:
            n = self.counts.add('references_missing')
            return Decision(notes=(Note('no_reference', f'leg state {seq} unanswered: no leg_reference '
                                        f'yet ({n} so far; the plant holds its valves safe while commands '
                                        'are stale)', n),))
        ref, ref_stamp, _ = self._ref
        reason = self._stale(now_s)
        if reason:
            notes = ()
            if not self._tripped:
                n = self.counts.add('watchdog_trips')
                notes = (Note('trip', f'{reason}: valves to the safe state (trip {n})', n),)
            self._tripped = reason
            return Decision((Step(state, t_state, None, reason, stale=True),),
                            notes + (Note('watchdog', reason),))
        notes = ()
        if self._tripped:
            self._tripped = ''
            self._last_seq = None
            notes = (Note('resumed', 'fresh data again: controller re-initialised, resuming'),)
        c = self.config
        if self._last_seq is not None:
            gap = seq - self._last_seq
            if gap <= 0:
                self.counts.add('ticks_without_new_sample')
                return Decision(notes=notes)
            if gap > 1:
                self.counts.add('samples_skipped', gap - 1)
            dt = gap * c.period_s
        else:
            dt = c.period_s
        self._last_seq = seq
        shift = 0.0
        if c.align_reference:
            shift = 1e-9 * (stamp - ref_stamp)
            if abs(shift) > c.max_reference_shift_s:
                n = self.counts.add('reference_stamp_mismatch')
                why = (f'leg_reference sampled {1e3 * shift:.1f} ms from the leg_state (old data, '
                       'or clocks not synchronised): safe output')
                return Decision((Step(state, t_state, ref, why),),
                                notes + (Note('mismatch', f'{why} ({n} so far)', n),))
        return Decision((Step(state, t_state, ref, '', dt_s=dt, ref_shift_s=shift),), notes)
