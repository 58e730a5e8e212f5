"""The controller node's loop without ROS: samples in, commands and status out.

:class:`ControllerLoop` joins the loop logic (:mod:`.sampling`: which LegState is
stepped, with which reference, or the safe output), the supervised laws
(:class:`.mode_switch.Supervisor`), the loop's timing and the sample-to-command delay
estimate (:mod:`.loop_timing`), the run-time parameters (:class:`ControllerParameters`),
the counters of ``/diagnostics`` and what to log. The node converts messages and hands
them here; the loop answers through a :class:`LoopIO` (publish a command, then its
status; log). Messages are read by attribute only (``stroke_m``, ``sequence``,
``header.stamp``, ...), so tests drive the loop with plain objects.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from hexapod_kinematics.reference import LegRateLimits
from hexapod_ros.log import Throttle
from hexapod_ros.stamps import stamp_ns
from hexapod_ros.writers import accepts, resolve_writer

from .interface import LegReference, LegSensors
from .kernels import first_out_of_bounds
from .loop_timing import CommandDelayEstimator, LoopTimer, RollingStats, StepTiming
from .mode_switch import MODES, Supervisor, SupervisedOutput
from .node_config import CLOCK_MODES, DYNAMIC_SECTIONS, TRIGGERS, build_section
from .sampling import Decision, LockstepSequencer, Note, RealtimeSampler, SamplerConfig

#: How each kind of note is logged: level, throttle (s, 0: every one). Per kind, so one
#: kind cannot hide another.
NOTE_LOG = {'restart': ('info', 0.0), 'duplicate': ('warning', 1.0), 'reference_missing': ('error', 1.0),
            'no_reference': ('warning', 1.0), 'trip': ('warning', 0.0), 'watchdog': ('warning', 1.0),
            'resumed': ('info', 0.0), 'mismatch': ('warning', 5.0), 'rejected': ('error', 1.0),
            'reference_refused': ('error', 1.0), 'writer_state': ('error', 1.0), 'writer_reference': ('error', 1.0),
            'reentry': ('info', 0.0)}


class LoopIO(Protocol):
    """Where the loop's results go (the node: messages and its logger)."""

    def command(self, step: 'StepResult') -> None:
        """Publish ValveCommand ``step`` (stamp None: the node's time, a watchdog output)."""

    def status(self, step: 'StepResult', timing: StepTiming, overruns: int) -> None:
        """Publish the ControllerStatus of ``step``."""

    def log(self, level: str, message: str) -> None:
        """Log at ``level`` (info, warning, error)."""

    def health(self, ok: bool, message: str) -> None:
        """The diagnostics status changed (safe state entered with a reason, or left)."""


@dataclass(frozen=True)
class StepResult:
    """One answered sample: what the command and the status carry."""

    sequence: int
    stamp: Any                 # the LegState's stamp, None for a watchdog output
    output: SupervisedOutput

    @property
    def message(self) -> str:
        """The status text: the safe state's reason, the blend, or the law's message."""
        so = self.output
        if so.safe_state:
            return so.reason
        if so.blend_weight < 1.0:
            return f'blending into {so.mode}: w = {so.blend_weight:.3f}'
        return so.output.message


@dataclass(frozen=True)
class LoopSettings:
    """The loop's read-only settings.

    Parameters
    ----------
    period_s : float
        Control period (s) > 0.
    clock_mode : str
        ``realtime`` (wall clock, newest samples) or ``lockstep`` (one step per LegState).
    trigger : str
        realtime: ``sample`` (step on each LegState as it arrives) or ``timer``.
    sampler : SamplerConfig
        The realtime sampler's watchdog and stamp-alignment limits.
    stroke_m : float
        The cylinders' stroke L (m): a reference outside [0, L] is refused.
    reference_limits : LegRateLimits
        A reference whose leg velocity, acceleration or jerk exceeds these is refused
        (the kinematics node's limits: a reference from elsewhere is held to them too).
    state_writer, reference_writer : str
        The plant and the kinematics node this controller is bound to (fully qualified
        node names): a LegState or LegReference from another writer is refused and
        counted (:func:`hexapod_ros.writers.accepts`); '' accepts any.
    """

    period_s: float
    clock_mode: str
    trigger: str
    sampler: SamplerConfig
    stroke_m: float = 0.5
    reference_limits: LegRateLimits = LegRateLimits()
    state_writer: str = ''
    reference_writer: str = ''

    def __post_init__(self) -> None:
        if self.clock_mode not in CLOCK_MODES:
            raise ValueError(f'clock_mode must be one of {", ".join(CLOCK_MODES)}, got {self.clock_mode!r}')
        if self.trigger not in TRIGGERS:
            raise ValueError(f'realtime.trigger must be one of {", ".join(TRIGGERS)}, got {self.trigger!r}')

    @classmethod
    def from_parameters(cls, p: Mapping[str, Any], stroke_m: float, namespace: str) -> 'LoopSettings':
        """The settings from the node's loop parameters ``p`` (``node_config.LOOP_PARAMETERS``
        by name); writer names relative to ``namespace``."""
        period_s = p['control_period_s']
        return cls(period_s, p['clock_mode'], p['realtime.trigger'], SamplerConfig(
            period_s=period_s, state_timeout_s=p['watchdog_periods'] * period_s,
            reference_timeout_s=p['realtime.reference_timeout_s'], align_reference=p['realtime.align_reference'],
            max_reference_shift_s=p['realtime.max_reference_shift_s']), stroke_m=stroke_m,
            state_writer=resolve_writer(p['state_writer'], namespace),
            reference_writer=resolve_writer(p['reference_writer'], namespace))


class ControllerParameters:
    """The dynamic gain sections as flat ``section.key`` values: checks a change as a
    whole and rebuilds the section's dataclass (:mod:`.node_config`)."""

    def __init__(self, flat: Mapping[str, Mapping[str, Any]]) -> None:
        self.flat = {section: dict(values) for section, values in flat.items()}

    def changes(self, params) -> dict[str, dict]:
        """``{section: {key: value}}`` of the gain parameters among ``(name, value)`` pairs."""
        out: dict[str, dict] = {}
        for name, value in params:
            section, _, key = name.partition('.')
            if section in DYNAMIC_SECTIONS and key in self.flat.get(section, {}):
                out.setdefault(section, {})[key] = value
        return out

    def check(self, changes: Mapping[str, Mapping]) -> str:
        """'' when every changed section still builds, else the reason."""
        for section, values in changes.items():
            try:
                build_section(section, {**self.flat[section], **values})
            except ValueError as exc:
                return str(exc)
        return ''

    def apply(self, changes: Mapping[str, Mapping]) -> dict[str, Any]:
        """Take ``changes`` and return ``{section: its new dataclass}``."""
        for section, values in changes.items():
            self.flat[section].update(values)
        return {section: build_section(section, self.flat[section]) for section in sorted(changes)}


class ControllerLoop:
    """Leg states and references in, valve commands and status out (see the module).

    Parameters
    ----------
    settings : LoopSettings
    supervisor : Supervisor
        The laws, their switching and the safe state.
    parameters : ControllerParameters
        The dynamic gains as flat parameters.
    io : LoopIO
    delay_compensation : bool
        realtime: tell the sliding-mode laws the estimated sample-to-command delay.
    perf_s, wall_ns, monotonic_s : callable
        The clocks: step timing (s), wall time (ns, the stamps' clock), log throttle (s).
    """

    def __init__(self, settings: LoopSettings, supervisor: Supervisor, parameters: ControllerParameters,
                 io: LoopIO, *, delay_compensation: bool = True, perf_s: Callable[[], float] = time.perf_counter,
                 wall_ns: Callable[[], int] = time.time_ns, monotonic_s: Callable[[], float] = time.monotonic) -> None:
        self.settings, self.sup, self.parameters, self.io = settings, supervisor, parameters, io
        self.period_s = settings.period_s
        self.realtime = settings.clock_mode == 'realtime'
        self.sampler = RealtimeSampler(settings.sampler) if self.realtime else None
        self.sequencer = None if self.realtime else LockstepSequencer()
        self.timer = LoopTimer(self.period_s, period_overruns=self.realtime)
        self.latency = RollingStats()
        self.delay = CommandDelayEstimator(self.period_s) if self.realtime else None
        self.delay_compensation = bool(delay_compensation)
        self.counts = dict(safe_steps=0, rejected_inputs=0, rejected_references=0, rejected_writer_states=0,
                           rejected_writer_references=0, mode_switches=0, gain_updates=0,
                           reentry_paths=0, rejected_undecodable=0)   # steps: the timer's
        self.safe_reason = ''
        self._perf_s, self._wall_ns, self._monotonic = perf_s, wall_ns, monotonic_s
        self._ref_bounds = reference_bounds(settings.stroke_m, settings.reference_limits)
        self._throttle = Throttle()
        self._state_wall_ns = 0

    # --- inputs -----------------------------------------------------------------
    def _foreign(self, what: str, msg, bound: str) -> bool:
        """True (counted, noted) if ``msg`` (a LegState or LegReference) is not from ``bound``."""
        if accepts(bound, msg.writer):
            return False
        n = self.counts[f'rejected_writer_{what}s'] = self.counts[f'rejected_writer_{what}s'] + 1
        self._note(Note(f'writer_{what}', f'{what.replace("_", " ")} {msg.sequence} from '
                                          f'{msg.writer or "an unnamed writer"!r}, not {bound!r}: dropped '
                                          f'({n} so far)'))
        return True

    def on_undecodable(self, topic: str, reason: str) -> None:
        """Bytes on input ``topic`` that are not its message (``reason``): dropped, counted."""
        n = self.counts['rejected_undecodable'] = self.counts['rejected_undecodable'] + 1
        self._note(Note('undecodable', f'undecodable message on {topic} dropped ({n} so far): {reason}'))

    def on_state(self, msg, stamp_ns: int, now_s: float) -> None:
        """A LegState received at ``now_s`` (the ``perf_s`` clock); ``stamp_ns``: its
        header stamp (the wall-clock sampling instant in realtime). One from another
        writer than the bound plant is dropped before it is sampled."""
        if self._foreign('state', msg, self.settings.state_writer):
            return
        if self.realtime:
            self._state_wall_ns = self._wall_ns()
            self.sampler.on_state(msg, msg.sequence, stamp_ns, now_s)
            if self.settings.trigger == 'sample':
                self._do(self.sampler.step(now_s))
            return
        self._do(self.sequencer.on_state(msg, msg.sequence, now_s))

    def on_reference(self, msg, stamp_ns: int, now_s: float) -> None:
        """A LegReference received at ``now_s`` (the ``perf_s`` clock); one from another
        writer than the bound kinematics node is dropped. In realtime one outside the
        stroke or the rate limits is refused here, counted, and the sampler keeps the
        last valid one (shifted to each sample, until the reference timeout); in lockstep
        its step gets the safe output."""
        if self._foreign('reference', msg, self.settings.reference_writer):
            return
        if self.realtime:
            if not self._refused_reference(msg)[1]:
                self.sampler.on_reference(msg, stamp_ns, now_s)
            return
        self._do(self.sequencer.on_reference(msg, msg.sequence))

    def on_tick(self) -> None:
        """The realtime timer: the timer trigger's step, else only the watchdog."""
        now_s = self._perf_s()
        if self.settings.trigger == 'timer' or self.sampler.watchdog_due(now_s):
            self._do(self.sampler.step(now_s))

    # --- parameters -------------------------------------------------------------
    def check(self, params) -> str:
        """'' if every ``(name, value)`` may be applied, else the reason (nothing changes)."""
        for name, value in params:
            if name == 'mode' and value not in MODES:
                return f'mode {value!r} refused: must be one of {", ".join(MODES)}'
            if name == 'switch_blend_s' and not (isinstance(value, float) and math.isfinite(value) and value >= 0.0):
                return 'switch_blend_s must be a finite float >= 0 (s)'
            if name == 'realtime.delay_compensation' and not isinstance(value, bool):
                return 'realtime.delay_compensation must be a bool'
            if name == 'use_sim_time' and bool(value) != (not self.realtime):
                return f'use_sim_time must stay {not self.realtime} in clock_mode {self.settings.clock_mode}'
        return self.parameters.check(self.parameters.changes(params))

    def apply(self, params) -> bool:
        """Apply checked ``(name, value)`` pairs from the next step; True if the mode changed."""
        switched = False
        for name, value in params:
            if name == 'mode' and value != self.sup.target_mode:
                self.sup.request_mode(value)
                self.counts['mode_switches'] += 1
                self.io.log('info', f'mode -> {value} (bumpless, from the next step)')
                switched = True
            elif name == 'switch_blend_s':
                self.sup.set_blend(value)
            elif name == 'realtime.delay_compensation':
                self.delay_compensation = value
                if self.delay is not None:
                    self.sup.set_command_delay(self.delay.estimate_s if value else 0.0)
                    self.io.log('info', f'delay compensation {"on" if value else "off"}')
        for section, params_obj in self.parameters.apply(self.parameters.changes(params)).items():
            self.sup.update_params(section, params_obj)
            self.counts['gain_updates'] += 1
            self.io.log('info', f'{section} gains updated (from the next step)')
        return switched

    # --- the loop ---------------------------------------------------------------
    def _do(self, decision: Decision) -> None:
        for note in decision.notes:
            self._note(note)
        if decision.restart:
            self.sup.restart()
        for s in decision.steps:
            self._step(s)

    def _note(self, note: Note) -> None:
        level, throttle_s = NOTE_LOG.get(note.kind, ('warning', 1.0))
        if self._throttle.due(note.kind, self._monotonic(), throttle_s):
            self.io.log(level, note.message)

    def _refused_reference(self, r, check: bool = True) -> tuple[LegReference | None, str]:
        """``(the reference of message r, '')``, or ``(None, why)`` counted and noted when it
        is outside the stroke or the leg rate limits (or malformed); ``check=False``: a
        message already checked on arrival."""
        try:
            ref = LegReference(r.stroke_m, r.velocity_m_s, r.acceleration_m_s2, r.jerk_m_s3)
            why = reference_violation(ref, self._ref_bounds) if check else ''
        except (TypeError, ValueError) as exc:
            ref, why = None, f'malformed: {exc}'
        if not why:
            return ref, ''
        self.counts['rejected_references'] += 1
        self._note(Note('reference_refused', f'leg reference {r.sequence} refused '
                                             f'({self.counts["rejected_references"]} so far): {why}; '
                                             + ('the last valid one held' if self.realtime else 'safe output')))
        return None, why

    def _step(self, s) -> None:
        self.timer.start(self._perf_s())
        state = s.state
        if s.reason:
            so = self.sup.safe(s.reason)
        else:
            try:
                sensors = LegSensors(state.stroke_m, state.cap_pressure_pa, state.rod_pressure_pa,
                                     state.load_force_n, state.supply_pressure_pa)
                # realtime: only references that passed the check on arrival are sampled
                ref, why = self._refused_reference(s.reference, check=not self.realtime)
                if why:
                    so = self.sup.safe(f'reference refused: {why}')
                else:
                    if s.ref_shift_s:
                        ref = ref.shifted(s.ref_shift_s)
                    so = self.sup.step(state.sequence * self.period_s,
                                       self.period_s if s.dt_s is None else s.dt_s, sensors, ref)
            except Exception as exc:  # noqa: BLE001  (never die on input; the reason is reported)
                so = self.sup.safe(f'malformed input: {exc}', rejected=True)
        if so.rejected:
            self.counts['rejected_inputs'] += 1
            self._note(Note('rejected', f'leg state {state.sequence} refused '
                                        f'({self.counts["rejected_inputs"]} so far): {so.reason}; safe output'))
        if so.reentry_s > 0.0:
            n = self.counts['reentry_paths'] = self.counts['reentry_paths'] + 1
            self._note(Note('reentry', f're-entry path {n} from leg state {state.sequence}: largest gap '
                                       f'{1e3 * self.sup.reentry.gap_m:.1f} mm, on the reference in '
                                       f'{so.reentry_s:.2f} s'))
        if so.safe_state:
            self.counts['safe_steps'] += 1
            if so.reason != self.safe_reason:
                self.io.health(False, f'safe state: {so.reason}')
        elif self.safe_reason:
            self.io.health(True, 'ok')
        self.safe_reason = so.reason if so.safe_state else ''

        result = StepResult(state.sequence, None if s.stale else state.header.stamp, so)
        self.io.command(result)
        t_pub = self._perf_s()
        if not s.stale:
            self.latency.add(t_pub - s.t_recv_s)
            if self.delay is not None and not so.safe_state:
                self._update_delay(state)
        self.io.status(result, self.timer.stop(t_pub), self.timer.overruns)

    def _update_delay(self, state) -> None:
        """Feed the delay estimator (realtime stamps are wall-clock sampling instants); a new
        estimate goes to the laws when compensation is on."""
        t_ns = stamp_ns(state.header.stamp)
        if self.delay.add(1e-9 * (self._state_wall_ns - t_ns), 1e-9 * (self._wall_ns() - t_ns),
                          state.command_offset_s) and self.delay_compensation:
            self.sup.set_command_delay(self.delay.estimate_s)

    # --- diagnostics ------------------------------------------------------------
    def diagnostics(self) -> dict[str, Any]:
        """Every ``/diagnostics`` value of the loop (counters, timing, delay, state)."""
        out: dict[str, Any] = dict(self.counts)
        out.update((self.sampler or self.sequencer).counts)
        out.update(self.timer.summary())
        out.update(self.latency.summary('latency', 1e3, '_ms'))
        out['active_mode'] = self.sup.mode
        if self.delay is not None:
            out.update(command_delay_estimate_ms=round(1e3 * self.delay.estimate_s, 4),
                       sample_to_receive_p50_ms=round(1e3 * self.delay.inbound_s, 4),
                       sample_to_publish_p50_ms=round(1e3 * self.delay.sample_to_publish_s, 4),
                       measured_command_offset_p50_ms=round(1e3 * self.delay.measured_s, 4),
                       command_delay_source=self.delay.source, delay_compensation=self.delay_compensation,
                       delay_samples_rejected=self.delay.rejected)
        out['safe_state'] = bool(self.safe_reason)
        if self.sequencer is not None:
            out.update(pending_leg_states=self.sequencer.pending, buffered_references=self.sequencer.buffered)
        return out


def reference_bounds(stroke_m: float, limits: LegRateLimits) -> np.ndarray:
    """The (4, 2) bounds of a LegReference's rows: stroke in [0, L] (m), velocity,
    acceleration and jerk within +-``limits`` (m/s^k)."""
    v, a, j = limits.velocity_m_s, limits.acceleration_m_s2, limits.jerk_m_s3
    return np.array([[0.0, stroke_m], [-v, v], [-a, a], [-j, j]])


def reference_violation(ref: LegReference, bounds: np.ndarray) -> str:
    """'' if every row of ``ref`` lies in ``bounds`` (:func:`reference_bounds`), else the
    first leg and value outside them."""
    k = first_out_of_bounds(ref._kernel, bounds)
    if k < 0:
        return ''
    row, leg = divmod(int(k), 6)
    name, unit = (('stroke', 'm'), ('velocity', 'm/s'), ('acceleration', 'm/s^2'), ('jerk', 'm/s^3'))[row]
    return (f'leg {leg} {name} {ref._kernel[row, leg]:.6g} {unit} outside '
            f'[{bounds[row, 0]:g}, {bounds[row, 1]:g}] {unit}')


def theta_bounds(config, mode: str) -> dict[str, list[float]]:
    """run_info's adaptation bounds of ``mode``'s sliding-mode law (NCFS's for the PID)."""
    sm = config.ncfo if mode == 'ncfo' else config.ncfs
    return {'theta_min': [float(v) for v in np.asarray(sm.adaptation.theta_min)],
            'theta_max': [float(v) for v in np.asarray(sm.adaptation.theta_max)]}
