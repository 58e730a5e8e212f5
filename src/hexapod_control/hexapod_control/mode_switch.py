"""Supervision of the leg controllers for the 500 Hz node (pure numpy, no rclpy).

:class:`Supervisor` owns one controller per mode (``ncfs``, ``ncfo``, ``pid``, built by
:func:`build_controllers`), steps the active one and handles everything around it:

* **Start** (and :meth:`Supervisor.restart`, a new run). The first usable sample
  resets every controller at the measured strokes (``reset(x_L)``: estimators at rest,
  ``theta_hat = theta_hat0``) and steps the active one directly, exactly as the offline simulator
  does, so a lockstep run of the node reproduces the library to rounding.
* **Mode switch** (:meth:`Supervisor.request_mode`, applied at the start of the next
  step with that step's sample).  The hand-over is
  :func:`~hexapod_control.interface.bumpless_switch` with the *applied* last input:

  - into ``pid`` it is exact: the integrator is set so that the PID's first output is
    the last applied input, and later outputs continue from there (no blend needed);
  - into ``ncfs``/``ncfo``, with warm standby (the default), the inactive laws' estimators
    have followed every sample (``shadow``; output and ``theta_hat`` untouched), so the
    law takes over estimators that agree with the legs (``take_over``); without it
    (``warm_standby=False``, or the first sample after a safe state) they restart at the
    switch (``initialize_from``). The law has no integrator (its output is fixed by the
    state), so where the two laws disagree about u (a large tracking error, restarted
    estimators) the supervisor **blends**: with ``N = round(blend_s / period)`` steps
    and the new law's output ``u_law,k``, it applies
    ``u_k = (1 - w_k) u_from + w_k u_law,k`` with ``w_k = min(1, k / N)``, ``k = 1..N``,
    ``u_from`` the input applied just before the switch.  A gap ``D = u_law - u_from``
    between the laws is thus spread over N steps (``D / N`` per step instead of ``D``
    at once), a linear ramp being the blend of least peak slope.  ``blend_s = 0``
    switches at once.  A switch during a blend starts a new blend from the input
    applied last.
* **Safe state.** :meth:`Supervisor.safe` (watchdog, missing reference) and any
  rejected sample (NaN/Inf: :func:`~hexapod_control.interface.check_inputs`) give
  ``u = 0`` with a reason; the controllers' states are not touched.  The first good
  sample after a safe period is a hand-over from ``u = 0`` (a "safe controller"): the
  active controller is re-initialised from the measurements (``initialize_from``) and,
  for the sliding-mode laws, blended in from 0, so there is no kick.
* **Gain updates** (:meth:`Supervisor.update_params`, validated dataclasses, applied at
  the start of the next step, i.e. atomically between steps).  PID: a new
  :class:`~hexapod_control.pid.PIDController` with the new gains takes over bumplessly
  (exact, as a mode switch).  NCFS/NCFO: the new :class:`SlidingModeParams` replace
  the old ones in the running controller (``set_params`` if the controller has it,
  else its ``params`` attribute, which the law reads every step); ``theta_hat`` is
  clipped into the new bounds; estimators and ``theta_hat`` are kept.

``t_s`` and ``dt_s`` are the caller's: the node passes ``t_s = k * period`` (the
LegState sequence) and ``dt_s = period``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .interface import ControlOutput, LegReference, LegSensors, bumpless_switch, check_inputs, safe_output
from .params import ControllerConfig, PIDParams, SlidingModeParams
from .reentry import ReentryLimits, ReentryPath

MODES = ('ncfs', 'ncfo', 'pid')
SAFE = 'safe'


def build_controller(law: str, config: ControllerConfig, geometry=None, inertia=None):
    """The controller of ``law`` (ncfs, ncfo, pid) from ``config``; NCFO's observer needs
    the geometry and inertia (default: ``hexapod_kinematics.Geometry()`` and
    ``PlatformInertia()``, paper Table 1)."""
    from .force_observer import ForceObserver
    from .pid import PIDController
    from .sliding_mode import NCFOController, NCFSController

    if law == 'ncfs':
        return NCFSController(config.ncfs, config.hydraulics, config.estimators)
    if law == 'ncfo':
        import hexapod_kinematics as hk
        return NCFOController(config.ncfo, config.hydraulics, config.estimators,
                              ForceObserver(geometry if geometry is not None else hk.Geometry(),
                                            inertia if inertia is not None else hk.PlatformInertia(),
                                            config.hydraulics))
    if law == 'pid':
        return PIDController(config.pid)
    raise ValueError(f'law must be one of {", ".join(MODES)}, got {law!r}')


def build_controllers(config: ControllerConfig, geometry=None, inertia=None) -> dict:
    """One controller per mode from ``config`` (:func:`build_controller`)."""
    return {mode: build_controller(mode, config, geometry, inertia) for mode in MODES}


@dataclass(frozen=True)
class SupervisedOutput:
    """What the node publishes for one step.

    ``u`` the applied input (V, (6,)); ``controller`` the ValveCommand.controller
    (a mode or ``'safe'``); ``output`` the active law's ControlOutput (or the safe
    output); ``safe_state``/``reason``; ``blend_weight`` w of the blend (1 = none);
    ``rejected`` True when the sample itself was refused (NaN/Inf); ``reentry_s`` the
    duration (s) of a re-entry path started at this step (0: none).
    """

    u: np.ndarray
    controller: str
    mode: str
    output: ControlOutput
    safe_state: bool
    reason: str
    blend_weight: float = 1.0
    rejected: bool = False
    reentry_s: float = 0.0


class ReferenceBuffer:
    """LegReferences by sequence for lockstep (references arrive ahead of the states).

    ``max_size`` bounds the memory if no state ever comes: the oldest are dropped.
    """

    def __init__(self, max_size: int = 10000) -> None:
        self._refs: dict[int, object] = {}
        self.max_size = int(max_size)
        self.dropped = 0

    def put(self, seq: int, ref) -> None:
        self._refs[int(seq)] = ref
        while len(self._refs) > self.max_size:
            del self._refs[min(self._refs)]
            self.dropped += 1

    def pop(self, seq: int):
        """The reference ``seq`` (removed) or None; drops every older one."""
        ref = self._refs.pop(int(seq), None)
        for k in [k for k in self._refs if k < seq]:
            del self._refs[k]
        return ref

    def newer_than(self, seq: int) -> bool:
        """True if a reference with a sequence above ``seq`` is buffered (so ``seq``
        itself, delivered in order by a reliable publisher, will never come)."""
        return any(k > seq for k in self._refs)

    def __len__(self) -> int:
        return len(self._refs)


class Supervisor:
    """Active-controller selection, bumpless hand-over, blend, safe state, gain updates.

    Parameters
    ----------
    controllers : dict mode -> LegController (see :func:`build_controllers`)
    mode : initial mode, one of :data:`MODES`
    period_s : nominal control period (s), > 0
    blend_s : blend duration into a sliding-mode law (s), >= 0
    reentry : ReentryLimits or None
        How the law rejoins the reference after a start or a safe state
        (:class:`~hexapod_control.reentry.ReentryPath`); None: at once.
    warm_standby : bool
        Step the inactive sliding-mode laws' estimators on every sample (``shadow``), so
        that a switch into one takes over warm estimators; False: they restart at the
        switch.
    """

    def __init__(self, controllers: dict, mode: str, period_s: float, blend_s: float,
                 reentry: ReentryLimits | None = ReentryLimits(), warm_standby: bool = True) -> None:
        if mode not in MODES:
            raise ValueError(f'mode {mode!r}: must be one of {", ".join(MODES)}')
        missing = [m for m in MODES if m not in controllers]
        if missing:
            raise ValueError(f'controllers missing for {missing}')
        if not period_s > 0.0:
            raise ValueError(f'period_s must be > 0, got {period_s}')
        self.controllers = dict(controllers)
        self.mode = mode
        self.period_s = float(period_s)
        self.blend_s = 0.0
        self.set_blend(blend_s)
        self.started = False
        self.in_safe = False
        self.u_applied = np.zeros(6)
        self.last_output: Optional[ControlOutput] = None
        self._blend_from: Optional[np.ndarray] = None
        self._blend_k = 0
        self._blend_n = 0
        self._pending_mode: Optional[str] = None
        self._pending_params: dict[str, object] = {}
        self.switches = 0
        self.warm_standby = bool(warm_standby)
        self._warm: set[str] = set()   # inactive laws shadowed on every sample since the start or a safe state
        self.reentry = ReentryPath(ReentryLimits(min_gap_m=math.inf) if reentry is None else reentry)

    # --- requests (applied at the start of the next step) ----------------------
    def set_blend(self, blend_s: float) -> None:
        if not (np.isfinite(blend_s) and blend_s >= 0.0):
            raise ValueError(f'switch_blend_s must be finite and >= 0, got {blend_s}')
        self.blend_s = float(blend_s)

    @property
    def blend_steps(self) -> int:
        return int(round(self.blend_s / self.period_s))

    def set_command_delay(self, delay_s: float) -> None:
        """The loop's sample-to-command delay (s) for every controller that predicts over
        it (the sliding-mode laws' ``set_command_delay``; the PID has none). Immediate:
        call it between steps. ``ValueError`` for a non-finite or out-of-range value."""
        for ctl in self.controllers.values():
            setter = getattr(ctl, 'set_command_delay', None)
            if setter is not None:
                setter(delay_s)

    def request_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f'mode {mode!r}: must be one of {", ".join(MODES)}')
        self._pending_mode = mode

    def update_params(self, section: str, params) -> None:
        """Queue new gains for ``section`` (``ncfs``/``ncfo``: SlidingModeParams,
        ``pid``: PIDParams)."""
        want = PIDParams if section == 'pid' else SlidingModeParams
        if section not in MODES or not isinstance(params, want):
            raise ValueError(f'update_params({section!r}): need a {want.__name__}')
        self._pending_params[section] = params

    @property
    def target_mode(self) -> str:
        """The mode in effect once pending requests are applied."""
        return self._pending_mode or self.mode

    # --- internals ---------------------------------------------------------------
    def _handover(self, mode: str, sensors: LegSensors, ref: LegReference, from_u: np.ndarray) -> None:
        """Hand the valves (last input ``from_u``) to ``mode``; start a blend if needed. A
        law shadowed on every sample so far keeps its warm estimators (``take_over``)."""
        ctl = self.controllers[mode]
        if mode in self._warm:
            ctl.take_over(np.asarray(from_u, float))
        else:
            base = self.last_output if self.last_output is not None else safe_output(mode, 'hand-over')
            bumpless_switch(ctl, dataclasses.replace(base, u=np.asarray(from_u, float).copy()), sensors, ref)
        if mode != 'pid' and self.blend_steps > 0:
            self._blend_from = np.asarray(from_u, float).copy()
            self._blend_k, self._blend_n = 0, self.blend_steps
        else:
            self._blend_from = None

    def _apply_params(self, sensors: LegSensors, ref: LegReference) -> None:
        from .pid import PIDController

        for section, params in self._pending_params.items():
            if section == 'pid':
                new = PIDController(params)
                self.controllers['pid'] = new
                if self.started and not self.in_safe and self.mode == 'pid':
                    # exact bumpless gain change (an inactive PID is handed over when activated)
                    bumpless_switch(new, dataclasses.replace(self.last_output, u=self.u_applied.copy()),
                                    sensors, ref)
            else:
                ctl = self.controllers[section]
                setter = getattr(ctl, 'set_params', None)
                if setter is not None:
                    setter(params)
                else:
                    ctl.params = params
                th = getattr(ctl, 'theta_hat', None)
                if th is not None:
                    ctl.theta_hat = np.clip(th, params.adaptation.theta_min, params.adaptation.theta_max)
        self._pending_params.clear()

    def _shadow(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> None:
        """Warm standby of the inactive sliding-mode laws on this (accepted) sample, so that
        a switch into one starts from estimators that followed the legs."""
        if not self.warm_standby:
            return
        for mode, ctl in self.controllers.items():
            if mode != self.mode and hasattr(ctl, 'shadow'):
                ctl.shadow(t_s, dt_s, sensors, ref)
                self._warm.add(mode)
        self._warm.discard(self.mode)

    def restart(self) -> None:
        """A new run: the next good sample resets every controller, as at start."""
        self.started = False
        self.in_safe = False
        self._warm.clear()
        self.u_applied = np.zeros(6)
        self.last_output = None
        self._blend_from = None

    # --- the step ---------------------------------------------------------------
    def safe(self, reason: str, rejected: bool = False) -> SupervisedOutput:
        """``u = 0`` for this step; the next good sample re-initialises the controller."""
        th = None
        if self.started:
            th = getattr(self.controllers[self.mode], 'theta_hat', None)
        out = safe_output(self.target_mode, reason, th)
        if self.started:
            self.in_safe = True
        self._warm.clear()           # a sample missed: the standby estimators are stale
        self.u_applied = np.zeros(6)
        self._blend_from = None
        return SupervisedOutput(u=np.zeros(6), controller=SAFE, mode=self.target_mode, output=out,
                                safe_state=True, reason=reason, rejected=rejected)

    def step(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> SupervisedOutput:
        why = check_inputs(t_s, dt_s, sensors, ref)
        if why:
            return self.safe(why, rejected=True)
        pending_mode, self._pending_mode = self._pending_mode, None
        switching = pending_mode is not None and pending_mode != self.mode
        if switching:
            self.mode = pending_mode
            self.switches += 1
        if self._pending_params:
            self._apply_params(sensors, ref)
        ctl = self.controllers[self.mode]
        reentry_s = 0.0
        if not self.started or self.in_safe:   # resuming: the path from the legs to the reference
            reentry_s = self.reentry.start(t_s, sensors.stroke_m, ref)
        ref = self.reentry.apply(t_s, ref)
        if not self.started:
            for c in self.controllers.values():
                c.reset(sensors.stroke_m)
            self.started = True
            self.in_safe = False
            self._blend_from = None
        elif self.in_safe:
            self._handover(self.mode, sensors, ref, np.zeros(6))
            self.in_safe = False
        elif switching:
            self._handover(self.mode, sensors, ref, self.u_applied)
        # checked above: the controller's own check would repeat it (step_checked skips it)
        step = getattr(ctl, 'step_checked', ctl.step)
        out = step(t_s, dt_s, sensors, ref)
        if out.safe_state:   # the controller refused the sample itself
            return self.safe(out.message or 'controller refused the sample', rejected=out.input_rejected)
        u = np.asarray(out.u, float)
        w = 1.0
        if self._blend_from is not None:
            self._blend_k += 1
            w = min(1.0, self._blend_k / self._blend_n)
            u = (1.0 - w) * self._blend_from + w * u
            if w >= 1.0:
                self._blend_from = None
        self.u_applied = u.copy()
        self.last_output = out
        self._shadow(t_s, dt_s, sensors, ref)
        return SupervisedOutput(u=u, controller=self.mode, mode=self.mode, output=out, safe_state=False,
                                reason='', blend_weight=w, reentry_s=reentry_s)
