"""controller_node: leg states + leg references -> valve commands at 500 Hz.

Target side of the graph. Wiring only: the laws are the library's
(:mod:`.sliding_mode`, :mod:`.pid`), supervised by :class:`.mode_switch.Supervisor`
(mode switch with blend, safe state, gain updates), timed by :mod:`.loop_timing`.

Subscribes ``/hexapod/leg_state`` (LegState) and ``/hexapod/leg_reference``
(LegReference); publishes ``/hexapod/valve_command`` (ValveCommand) and
``/hexapod/controller/status`` (ControllerStatus) once per step, ``/diagnostics`` at 1 Hz.

Clock modes (``clock_mode``, read-only):

* ``realtime`` (the node's clock, ``use_sim_time`` must be false), with the newest
  LegReference.  ``realtime.trigger = sample`` (default): each LegState is answered the
  moment it arrives, as the xPC target's DAQ interrupt reads, computes and writes in one
  tick, so the sample-to-command delay is the transport plus the compute time; a
  wall-clock timer of ``control_period_s`` only runs the watchdog.  ``timer``: the
  timer steps with the newest LegState (the two nodes' clocks then add an unsynchronised
  delay of up to a period).  Watchdog (:class:`.sampling.RealtimeSampler`): if the
  newest LegState was received more than ``watchdog_periods`` periods ago (steady
  clock), or the newest LegReference more than ``realtime.reference_timeout_s`` ago
  (its derivatives bridge shorter gaps, see below), the valves go to the safe state
  (``u = 0``, ``controller = 'safe'``, ``status.safe_state`` with the reason), logged (throttled) and counted; fresh data
  ends it by itself, the controller being re-initialised from the measurements (no
  kick).  Nothing is published before the first LegState and LegReference arrive.
  ``realtime.align_reference`` (default true): the reference is moved to the
  LegState's stamp by its own derivatives (:meth:`LegReference.shifted`; both stamps
  are wall-clock sampling instants), so the error is taken at one instant, not between
  two unsynchronised timers (a reference delayed upstream, e.g. a starved reference
  source, is bridged the same way); stamps further apart than
  ``realtime.max_reference_shift_s`` (clocks not synchronised, or replayed old data)
  give the safe output, counted in ``reference_stamp_mismatch``.  Realtime
  subscriptions are VOLATILE (``REALTIME_INPUT_QOS``): a late-matched publisher's
  history is not replayed.
  ``realtime.delay_compensation`` (default true, dynamic): the sliding-mode laws
  predict the cancelled hydraulic term over the loop's sample-to-command delay
  (:meth:`Supervisor.set_command_delay`), per block of 50 samples
  (:class:`.loop_timing.CommandDelayEstimator`): the plant's own measurement of it when
  the LegStates carry one (``command_offset_s``), else from the sample stamps and this
  node's receive and publish times (the return hop taken equal to the inbound one:
  0.05-0.2 ms high here); ``/diagnostics``: ``command_delay_estimate_ms``,
  ``command_delay_source``, beside the plant's ``command_offset_p50_ms``.
* ``lockstep`` (sets ``use_sim_time`` true, /clock from the plant): one step per
  LegState (:class:`.sampling.LockstepSequencer`).  On LegState ``k`` the node waits
  for LegReference ``k`` (references are buffered by sequence, they normally arrive
  first), steps, and publishes ValveCommand
  ``k``: exactly one command per LegState, in order.  A LegState whose sequence is
  not above the last one answered is a duplicate and is ignored (counted).  If
  reference ``k`` can no longer come (a newer one is buffered and the reliable
  publisher delivers in order), command ``k`` is the safe output (counted), so the
  plant never stalls.  No time watchdog (the node waits).  A LegState with sequence 0
  after later ones starts a new run: every controller is reset at its first sample.

In both modes, ``t_s = sequence * control_period_s`` (the LegState's step), and
``dt_s`` is the plant's sample time between the LegStates the controller steps on:
always ``control_period_s`` in lockstep; in realtime a step on the sample after a
missing one steps over both periods (counted as ``samples_skipped``), and with the
``timer`` trigger a tick that finds no new LegState does not step (the plant keeps the
last command; counted as ``ticks_without_new_sample``). The measured wall-clock period
is reported, not used.
A NaN/Inf sample (or one the library refuses) gives the safe output with the
library's reason, counted in ``rejected_inputs``; the node never raises on input.

ValveCommand: ``header.stamp`` = the stamp of the LegState used (safe outputs of the
watchdog: the node's time), ``sequence`` = that LegState's sequence, so the consumer can
measure sensor-to-command latency; the node's own receive->publish latency is in
``/diagnostics`` (``latency_*_ms``).

Mode switches (``ros2 param set /controller_node mode pid``) and gain changes are
validated in the on-set callback (reason returned, nothing applied) and applied by the
supervisor at the start of the next step.  Into ``pid`` the hand-over is exact; into
``ncfs``/``ncfo`` the input is blended linearly from the last applied one over
``switch_blend_s`` (see :mod:`.mode_switch`): in the closed-loop tests the largest
step-to-step change around such a switch is <= 10 x the largest in the 0.2 s before
it (measured 6-8 x with the library's default gains, > 100 x without the blend).

Parameters (``ros2 param describe /controller_node <name>`` gives units and ranges):
``control_period_s``, ``clock_mode``, ``controllers_file``, ``scenario_file``,
``scenario_variant``, ``watchdog_periods``, ``realtime.*``, ``geometry.*`` (read-only); ``mode``
(ncfs | ncfo | pid), ``switch_blend_s`` and the gains ``ncfs.*``, ``ncfo.*``, ``pid.*``
(dynamic, validated as a whole by the params dataclasses, applied between steps);
``hydraulics.*``, ``estimators.*`` (read-only); ``lockstep.expected_subscribers``,
``realtime.expected_subscribers`` and ``realtime.expected_publishers`` (read-only,
:func:`hexapod_ros.gate.gate_from_parameters`: realtime announces on
``/hexapod/controller/ready`` once DDS matched those readers and writers).
The defaults of the controller sections come from ``controllers_file``, or, when
``scenario_file`` is set, from the scenario's ``controllers`` variants exactly as
``hexapod_tools.simulate`` builds them (so a lockstep graph reproduces the offline
run); a params file or ``-p`` overrides them.  ``/hexapod/run_info`` (latched JSON:
scenario, controller, control_period_s, theta_min/max, clock_mode) is published at start
and again after a mode switch; the plant node publishes the rig's part on the same topic.

Executor: ``hexapod_ros.spin.run`` with the EventsExecutor (measured: tighter 500 Hz
periods than SingleThreadedExecutor); the environment variable ``HEXAPOD_EXECUTOR``
(``events`` | ``single``) chooses another one for measurements.
"""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from hexapod_kinematics.config import config_dir
from hexapod_kinematics.scenario import load_scenario
from hexapod_msgs.msg import ControllerStatus, LegReference as LegReferenceMsg, LegState, ValveCommand
from hexapod_ros import diagnostics, topics
from hexapod_ros.gate import gate_from_parameters
from hexapod_ros.params import accept, declare, declare_group, reject
from hexapod_ros.qos import LATCHED_QOS, step_input_qos, step_qos
from hexapod_ros.spin import run
from hexapod_ros.stamps import stamp_ns

from .interface import LegReference, LegSensors
from .loop_timing import CommandDelayEstimator, LoopTimer, RollingStats
from .mode_switch import MODES, Supervisor, build_controllers
from .node_config import DYNAMIC_SECTIONS, SECTIONS, build_section, choices, flatten, parameter_range
from .params import ControllerConfig, load_controller_config
from .sampling import LockstepSequencer, RealtimeSampler, SamplerConfig
from .scenario import node_config
from .warmup import warm_up

CLOCK_MODES = ('realtime', 'lockstep')
TRIGGERS = ('sample', 'timer')


#: How each kind of loop note (:class:`.sampling.Note`) is logged: level, throttle (s, 0 none).
_NOTE_LOG = {'restart': ('info', 0.0), 'duplicate': ('warning', 1.0), 'reference_missing': ('error', 1.0),
             'no_reference': ('warning', 1.0), 'trip': ('warning', 0.0), 'watchdog': ('warning', 1.0),
             'resumed': ('info', 0.0), 'mismatch': ('warning', 5.0)}


def default_controllers_file() -> str:
    """``controllers.yaml`` of the configuration directory
    (:func:`hexapod_kinematics.config.config_dir`); '' if there is none."""
    try:
        path = config_dir() / 'controllers.yaml'
    except ValueError:
        return ''
    return str(path) if path.is_file() else ''


class _Diagnostics(diagnostics.DiagnosticsReporter):
    """The shared reporter, refreshing the timing percentiles just before each publish."""

    def __init__(self, node, name, refresh):
        self._refresh = refresh
        super().__init__(node, name)

    def publish(self) -> None:
        self._refresh()
        super().publish()


class ControllerNode(Node):
    def __init__(self):
        super().__init__('controller_node')
        try:
            self._setup()
        except ParameterException as exc:   # a value out of range / of the wrong type at start
            raise ValueError(str(exc)) from None

    def _setup(self):
        self.period_s = declare(self, 'control_period_s', 0.002, 'Control period (s), 500 Hz.',
                                read_only=True, min_value=1e-4, max_value=1.0)
        self.clock_mode = declare(self, 'clock_mode', 'realtime',
                                  'realtime: wall-clock timer, newest samples; lockstep: one step per '
                                  'LegState under /clock.', read_only=True, choices=CLOCK_MODES)
        path = declare(self, 'controllers_file', default_controllers_file(),
                       'controllers.yaml giving the defaults of hydraulics.*, estimators.*, ncfs.*, '
                       'ncfo.*, pid.*.', read_only=True)
        mode = declare(self, 'mode', 'ncfs', 'Active control law (switchable at run time, bumpless).',
                       choices=MODES)
        blend_s = declare(self, 'switch_blend_s', 0.05,
                          'Blend from the last input to a sliding-mode law after a switch or a '
                          'safe state (s); switches into pid are exact and need none.',
                          min_value=0.0, max_value=1.0)
        watchdog_periods = declare(self, 'watchdog_periods', 3,
                                   'realtime: safe state when the newest LegState is older than this '
                                   'many periods.', read_only=True, min_value=1, max_value=10000)
        reference_timeout_s = declare(
            self, 'realtime.reference_timeout_s', 0.02,
            'realtime: safe state when the newest LegReference is older than this (s); up to it its '
            'derivatives bridge the gap (at most realtime.max_reference_shift_s).', read_only=True,
            min_value=1e-4, max_value=1.0)
        align_reference = declare(
            self, 'realtime.align_reference', True,
            'realtime: move the newest LegReference to the LegState\'s stamp by its own derivatives '
            '(both wall-clock stamps; at most realtime.max_reference_shift_s).', read_only=True)
        self.delay_compensation = declare(
            self, 'realtime.delay_compensation', True,
            'realtime: NCFS/NCFO predict the cancelled hydraulic term over the estimated '
            'sample-to-command delay (diagnostics: command_delay_estimate_ms).')
        max_shift_s = declare(
            self, 'realtime.max_reference_shift_s', 0.03,
            'realtime: the largest stamp difference between a LegState and the LegReference it is '
            'paired with that the reference\'s derivatives bridge (s); beyond it the pair gives '
            'the safe output (clocks not synchronised, old data).', read_only=True,
            min_value=0.0, max_value=1.0)
        self.trigger = declare(self, 'realtime.trigger', 'sample',
                               'realtime: step on each LegState as it arrives (sample) or on a '
                               'wall-clock timer with the newest one (timer).', read_only=True,
                               choices=TRIGGERS)
        self.sampler = RealtimeSampler(SamplerConfig(
            period_s=self.period_s, state_timeout_s=watchdog_periods * self.period_s,
            reference_timeout_s=reference_timeout_s, align_reference=align_reference,
            max_reference_shift_s=max_shift_s))
        self.sequencer = LockstepSequencer()
        import hexapod_kinematics as hk
        geom = hk.Geometry.from_params(declare_group(
            self, 'geometry', hk.DEFAULT_PARAMS, 'Joint geometry (read-only)', read_only=True))
        scenario_file = declare(self, 'scenario_file', '',
                                'Scenario YAML (config/scenarios/): its controllers section gives the '
                                'defaults of the controller parameters, exactly as the offline simulator '
                                'builds them (controllers_file is then not used), and /hexapod/run_info '
                                'its metadata. Empty: controllers_file only.', read_only=True)
        variant = declare(self, 'scenario_variant', '',
                          "Variant of the scenario's controllers section for the start mode "
                          "('' = the variant named like mode; its law must be mode).", read_only=True)
        self._run_info = {'scenario': '', 'controller': mode, 'control_period_s': self.period_s,
                          'clock_mode': self.clock_mode}
        if scenario_file:
            file_cfg, path = self._scenario_config(scenario_file, variant or mode, mode)
        else:
            if not path:
                raise ValueError('controllers_file: no config/controllers.yaml found; set the parameter')
            try:
                file_cfg = load_controller_config(path)
            except ValueError as exc:
                raise ValueError(f'controllers_file {path}: {exc}') from None
            except Exception as exc:  # noqa: BLE001  (missing file, YAML syntax: a user error)
                raise ValueError(f'controllers_file {path}: {type(exc).__name__}: {exc}') from None

        self._flat: dict[str, dict] = {}
        for section in SECTIONS:
            ro = section not in DYNAMIC_SECTIONS
            values = {}
            for key, default in flatten(getattr(file_cfg, section)).items():
                name = f'{section}.{key}'
                rng = parameter_range(key, default)
                values[key] = declare(
                    self, name, Parameter.Type.DOUBLE_ARRAY if default is None else default,
                    f'{section} parameter {key} ({"read-only" if ro else "dynamic"}); meaning and '
                    f'units: hexapod_control.params / controllers.yaml.', read_only=ro,
                    min_value=None if rng is None else rng[0], max_value=None if rng is None else rng[1],
                    choices=choices(key))
            self._flat[section] = values
        self.config = ControllerConfig(**{s: build_section(s, v) for s, v in self._flat.items()})
        if not math.isclose(self.config.estimators.sample_time_s, self.period_s, rel_tol=1e-9):
            raise ValueError(f'estimators.sample_time_s = {self.config.estimators.sample_time_s} must equal '
                             f'control_period_s = {self.period_s}')

        use_sim_time = self.get_parameter('use_sim_time').value
        if self.clock_mode == 'lockstep' and not use_sim_time:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        elif self.clock_mode == 'realtime' and use_sim_time:
            raise ValueError('clock_mode realtime runs on the wall clock: use_sim_time must be false')

        self.sup = Supervisor(build_controllers(self.config, geom), mode, self.period_s, blend_s)
        self.loop_timer = LoopTimer(self.period_s, period_overruns=self.clock_mode == 'realtime')
        self.latency = RollingStats()
        self.delay = CommandDelayEstimator(self.period_s) if self.clock_mode == 'realtime' else None
        self.diag = _Diagnostics(self, 'controller', self._refresh_diagnostics)
        # the loop's own counters (sampling.py), read when /diagnostics is published
        self._loop_counts = self.sampler.counts if self.clock_mode == 'realtime' else self.sequencer.counts
        for key in ('steps', 'safe_steps', 'rejected_inputs', 'mode_switches', 'gain_updates'):
            self.diag.set(key, 0)
        self.diag.set('mode', mode)
        self.diag.set('clock_mode', self.clock_mode)

        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        lockstep = self.clock_mode == 'lockstep'
        self.gate = gate_from_parameters(self, lockstep, topics.CONTROLLER_READY)
        self.cmd_pub = self.gate.create_publisher(ValveCommand, topics.VALVE_COMMAND, step_qos(lockstep))
        self.status_pub = self.gate.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS,
                                                     step_qos(lockstep))
        in_qos = step_input_qos(lockstep)   # realtime: no history replay
        self.gate.create_subscription(LegState, topics.LEG_STATE, self._on_leg_state, in_qos)
        self.gate.create_subscription(LegReferenceMsg, topics.LEG_REFERENCE, self._on_reference,
                                      in_qos)

        self._state_wall_ns = 0       # realtime: the newest LegState's receive time, wall clock
        self._safe_reason = ''
        self._note_logged: dict[str, float] = {}   # note kind -> when last logged (monotonic s)
        if self.clock_mode == 'realtime':
            self.create_timer(self.period_s, self._on_tick)
        self.run_info_pub = self.create_publisher(String, topics.RUN_INFO, LATCHED_QOS)
        self._publish_run_info(self._run_info['controller'])
        self.get_logger().info(
            f'{mode} at {1.0 / self.period_s:.0f} Hz, {self.clock_mode}, gains from {path}')

    def _scenario_config(self, scenario_file: str, variant: str, mode: str):
        """ControllerConfig of a scenario as the offline simulator builds it
        (:func:`hexapod_control.scenario.node_config`), and the file it came from."""
        sc = load_scenario(scenario_file)            # ScenarioError is a ValueError
        config = node_config(sc, variant, mode, self.period_s)
        self._run_info.update(scenario=sc.name, controller=variant)
        return config, str(sc.path)

    def _publish_run_info(self, controller: str) -> None:
        """/hexapod/run_info (latched JSON, hexapod_tools.report's contract); again on a switch."""
        mode = controller if controller in MODES else self.sup.mode
        sm = self.config.ncfo if mode == 'ncfo' else self.config.ncfs
        info = dict(self._run_info, controller=controller,
                    theta_min=[float(v) for v in sm.adaptation.theta_min],
                    theta_max=[float(v) for v in sm.adaptation.theta_max])
        self.run_info_pub.publish(String(data=json.dumps(info)))

    # --- parameters -------------------------------------------------------------
    def _validate(self, params):
        changed: dict[str, dict] = {}
        for p in params:
            if p.name == 'mode':
                if p.value not in MODES:
                    return reject(f'mode {p.value!r} refused: must be one of {", ".join(MODES)}')
            elif p.name == 'switch_blend_s':
                if not (isinstance(p.value, float) and math.isfinite(p.value) and p.value >= 0.0):
                    return reject('switch_blend_s must be a finite float >= 0 (s)')
            elif p.name == 'realtime.delay_compensation':
                if not isinstance(p.value, bool):
                    return reject('realtime.delay_compensation must be a bool')
            elif p.name == 'use_sim_time':
                if bool(p.value) != (self.clock_mode == 'lockstep'):
                    return reject(f'use_sim_time must stay {self.clock_mode == "lockstep"} '
                                  f'in clock_mode {self.clock_mode}')
            else:
                section, _, key = p.name.partition('.')
                if section in DYNAMIC_SECTIONS and key in self._flat.get(section, {}):
                    changed.setdefault(section, {})[key] = p.value
        for section, values in changed.items():
            try:
                build_section(section, {**self._flat[section], **values})
            except ValueError as exc:
                return reject(str(exc))
        return accept()

    def _apply(self, params):
        changed = set()
        for p in params:
            if p.name == 'mode':
                if p.value != self.sup.target_mode:
                    self.sup.request_mode(p.value)
                    self.diag.increment('mode_switches')
                    self.diag.set('mode', p.value)
                    self.get_logger().info(f'mode -> {p.value} (bumpless, from the next step)')
                    self._publish_run_info(p.value)
            elif p.name == 'switch_blend_s':
                self.sup.set_blend(p.value)
            elif p.name == 'realtime.delay_compensation':
                self.delay_compensation = p.value
                if self.delay is not None:
                    self.sup.set_command_delay(self.delay.estimate_s if p.value else 0.0)
                    self.get_logger().info(f'delay compensation {"on" if p.value else "off"}')
            else:
                section, _, key = p.name.partition('.')
                if section in DYNAMIC_SECTIONS and key in self._flat.get(section, {}):
                    self._flat[section][key] = p.value
                    changed.add(section)
        for section in sorted(changed):
            self.sup.update_params(section, build_section(section, self._flat[section]))
            self.diag.increment('gain_updates')
            self.get_logger().info(f'{section} gains updated (from the next step)')

    # --- inputs -----------------------------------------------------------------
    def _on_leg_state(self, msg: LegState):
        now = time.perf_counter()
        if self.clock_mode == 'realtime':
            self._state_wall_ns = time.time_ns()
            self.sampler.on_state(msg, msg.sequence, stamp_ns(msg.header.stamp), now)
            if self.trigger == 'sample':
                self._do(self.sampler.step(now))
            return
        self._do(self.sequencer.on_state(msg, msg.sequence, now))

    def _on_reference(self, msg: LegReferenceMsg):
        if self.clock_mode == 'realtime':
            self.sampler.on_reference(msg, stamp_ns(msg.header.stamp), time.perf_counter())
            return
        self._do(self.sequencer.on_reference(msg, msg.sequence))

    def _on_tick(self):
        now = time.perf_counter()
        if self.trigger == 'timer' or self.sampler.watchdog_due(now):
            self._do(self.sampler.step(now))   # (sample trigger: no sample for too long)

    def _do(self, d) -> None:
        """Log the loop's notes, reset on a new run, run its steps (:mod:`.sampling`)."""
        for note in d.notes:
            self._log_note(note)
        if d.restart:
            self.sup.restart()
        for s in d.steps:
            self._step(s.state, s.t_recv_s, s.reference, s.reason, s.stale, s.dt_s, s.ref_shift_s)

    def _log_note(self, note) -> None:
        """Log a loop note, throttled per kind so one kind cannot hide another (here, not by
        rclpy: its throttle inspects the caller's frame on every call, ~0.1 ms)."""
        level, throttle_s = _NOTE_LOG.get(note.kind, ('warning', 1.0))
        now = time.monotonic()
        if throttle_s and now - self._note_logged.get(note.kind, -math.inf) < throttle_s:
            return
        self._note_logged[note.kind] = now
        logger = self.get_logger()
        if level == 'info':        # (one call site per severity: rclpy ties a site to one)
            logger.info(note.message)
        elif level == 'warning':
            logger.warning(note.message)
        else:
            logger.error(note.message)

    # --- the step ---------------------------------------------------------------
    def _step(self, state: LegState, t_recv: float, ref_msg, reason: str, stale: bool = False,
              dt_s: float | None = None, ref_shift_s: float = 0.0):
        self.loop_timer.start(time.perf_counter())
        if reason:
            so = self.sup.safe(reason)
        else:
            try:
                sensors = LegSensors(state.stroke_m, state.cap_pressure_pa, state.rod_pressure_pa,
                                     state.load_force_n, state.supply_pressure_pa)
                ref = LegReference(ref_msg.stroke_m, ref_msg.velocity_m_s, ref_msg.acceleration_m_s2,
                                   ref_msg.jerk_m_s3)
                if ref_shift_s:
                    ref = ref.shifted(ref_shift_s)
                so = self.sup.step(state.sequence * self.period_s,
                                   self.period_s if dt_s is None else dt_s, sensors, ref)
            except Exception as exc:  # noqa: BLE001  (never die on input; the reason is reported)
                so = self.sup.safe(f'malformed input: {exc}', rejected=True)
        if so.rejected:
            n = self.diag.increment('rejected_inputs')
            self.get_logger().error(f'leg state {state.sequence} refused ({n} so far): {so.reason}; '
                                    'safe output', throttle_duration_sec=1.0)
        if so.safe_state:
            self.diag.increment('safe_steps')
            if so.reason != self._safe_reason:
                self.diag.status(diagnostics.WARN, f'safe state: {so.reason}')
        elif self._safe_reason:
            self.diag.status(diagnostics.OK, 'ok')
        self._safe_reason = so.reason if so.safe_state else ''
        self.diag.increment('steps')

        cmd = ValveCommand()   # a new one: a closed MatchGate queues the object itself
        cmd.header.stamp = self.get_clock().now().to_msg() if stale else state.header.stamp
        cmd.sequence = state.sequence
        cmd.input = so.u
        cmd.controller = so.controller
        self.cmd_pub.publish(cmd)
        t_pub = time.perf_counter()
        if not stale:
            self.latency.add(t_pub - t_recv)
            if self.delay is not None and not so.safe_state:
                self._update_delay(state.header.stamp, state.command_offset_s)
        timing = self.loop_timer.stop(t_pub)

        out = so.output
        st = ControllerStatus()
        st.header.stamp = cmd.header.stamp
        st.sequence = state.sequence
        st.mode = so.mode
        st.safe_state = so.safe_state
        if so.safe_state:
            st.message = so.reason
        elif so.blend_weight < 1.0:
            st.message = f'blending into {so.mode}: w = {so.blend_weight:.3f}'
        else:
            st.message = out.message
        st.tracking_error_m = out.e
        st.sliding_variable = out.s
        st.parameter_estimates = np.ascontiguousarray(out.theta_hat, dtype=float).reshape(24)
        st.load_force_used_n = out.load_force_used_n
        st.period_s = 0.0 if math.isnan(timing.period_s) else timing.period_s
        st.compute_time_s = timing.compute_time_s
        st.overruns = self.loop_timer.overruns
        self.status_pub.publish(st)

    def _update_delay(self, stamp, measured_offset_s: float) -> None:
        """Feed the delay estimator (stamps are wall-clock sampling instants in realtime;
        ``measured_offset_s`` the plant's LegState.command_offset_s, -1 if none); a new
        estimate goes to the laws when compensation is on."""
        t_ns = stamp_ns(stamp)
        if self.delay.add(1e-9 * (self._state_wall_ns - t_ns), 1e-9 * (time.time_ns() - t_ns),
                          measured_offset_s) and self.delay_compensation:
            self.sup.set_command_delay(self.delay.estimate_s)

    def _refresh_diagnostics(self):
        for k, v in self._loop_counts.items():
            self.diag.set(k, v)
        for k, v in self.loop_timer.summary().items():
            self.diag.set(k, v)
        for k, v in self.latency.summary('latency', 1e3, '_ms').items():
            self.diag.set(k, v)
        self.diag.set('active_mode', self.sup.mode)
        if self.delay is not None:
            self.diag.set('command_delay_estimate_ms', round(1e3 * self.delay.estimate_s, 4))
            self.diag.set('sample_to_receive_p50_ms', round(1e3 * self.delay.inbound_s, 4))
            self.diag.set('sample_to_publish_p50_ms', round(1e3 * self.delay.sample_to_publish_s, 4))
            self.diag.set('measured_command_offset_p50_ms', round(1e3 * self.delay.measured_s, 4))
            self.diag.set('command_delay_source', self.delay.source)
            self.diag.set('delay_compensation', self.delay_compensation)
            self.diag.set('delay_samples_rejected', self.delay.rejected)
        self.diag.set('safe_state', bool(self._safe_reason))
        if self.clock_mode == 'lockstep':
            self.diag.set('pending_leg_states', self.sequencer.pending)
            self.diag.set('buffered_references', self.sequencer.buffered)


def main(args=None):
    return run(ControllerNode, args, executor=os.environ.get('HEXAPOD_EXECUTOR', 'events'), warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
