"""controller_node: leg states + leg references -> valve commands at 500 Hz (target side).

Wiring only: the loop is :class:`.controller_loop.ControllerLoop` (sampling, watchdog,
laws, timing, counters); docs/REALTIME.md ("The controller node") describes its modes.
Subscribes ``/hexapod/leg_state``, ``/hexapod/leg_reference``; publishes
``/hexapod/valve_command``, ``/hexapod/controller/status`` per step, ``/hexapod/run_info``
(latched) and ``/diagnostics`` (1 Hz). ``ros2 param describe /controller_node <name>``
gives every parameter's units and range; ``mode``, ``switch_blend_s``,
``realtime.delay_compensation`` and the gains ``ncfs.*``, ``ncfo.*``, ``pid.*`` are
dynamic (checked as a whole, applied between steps).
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

import hexapod_kinematics as hk
from hexapod_msgs.msg import ControllerStatus, LegReference as LegReferenceMsg, LegState, ValveCommand
from hexapod_ros import diagnostics, topics
from hexapod_ros.gate import gate_from_parameters
from hexapod_ros.log import log_at
from hexapod_ros.params import accept, declare, declare_group, reject
from hexapod_ros.qos import LATCHED_QOS, step_input_qos, step_qos
from hexapod_ros.run_end import RunEnd
from hexapod_ros.spin import run
from hexapod_ros.stamps import stamp_ns
from hexapod_ros.wire import HeaderSample, Reader, stamp_now, wire

from .controller_loop import ControllerLoop, ControllerParameters, LoopSettings, theta_bounds
from .mode_switch import MODES, Supervisor, build_controllers
from .node_config import (DYNAMIC_SECTIONS, LOOP_PARAMETERS, SECTIONS, build_section, choices,
                          default_controllers_file, flatten, parameter_range, start_config)
from .params import ControllerConfig
from .reentry import ReentryLimits
from .warmup import warm_up

VALVE_COMMAND, CONTROLLER_STATUS = wire(ValveCommand), wire(ControllerStatus)


class ControllerNode(Node):
    def __init__(self):
        super().__init__('controller_node')
        self.fqn = self.get_fully_qualified_name()   # the messages' writer, asked once
        try:
            self._setup()
        except ParameterException as exc:   # a value out of range / of the wrong type at start
            raise ValueError(str(exc)) from None

    def _setup(self):
        p = {name: declare(self, name, default, text, **opts) for name, default, text, opts in LOOP_PARAMETERS}
        path = declare(self, 'controllers_file', default_controllers_file(),
                       'controllers.yaml: the defaults of the controller sections.', read_only=True)
        self.period_s, self.clock_mode = p['control_period_s'], p['clock_mode']
        geom = hk.Geometry.from_params(declare_group(self, 'geometry', hk.DEFAULT_PARAMS,
                                                     'Joint geometry (read-only)', read_only=True))
        file_cfg, path, self._run_info = start_config(p['scenario_file'], p['scenario_variant'], p['mode'],
                                                      self.period_s, path)
        self._run_info.update(clock_mode=self.clock_mode)
        flat = {s: {k: _declare_gain(self, s, k, v) for k, v in flatten(getattr(file_cfg, s)).items()}
                for s in SECTIONS}
        self.config = ControllerConfig(**{s: build_section(s, v) for s, v in flat.items()})
        if not math.isclose(self.config.estimators.sample_time_s, self.period_s, rel_tol=1e-9):
            raise ValueError(f'estimators.sample_time_s = {self.config.estimators.sample_time_s} must equal '
                             f'control_period_s = {self.period_s}')
        lockstep = self.clock_mode == 'lockstep'
        if lockstep and not self.get_parameter('use_sim_time').value:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        elif not lockstep and self.get_parameter('use_sim_time').value:
            raise ValueError('clock_mode realtime runs on the wall clock: use_sim_time must be false')
        settings = LoopSettings.from_parameters(p, self.config.hydraulics.stroke_m, self.get_namespace())
        self.sup = Supervisor(build_controllers(self.config, geom), p['mode'], self.period_s, p['switch_blend_s'],
                              ReentryLimits.from_parameters(p))
        self.loop = ControllerLoop(settings, self.sup, ControllerParameters(flat), self,
                                   delay_compensation=p['realtime.delay_compensation'])
        self.diag = diagnostics.DiagnosticsReporter(
            self, 'controller', values=lambda: {**self.loop.diagnostics(), 'clock_mode': self.clock_mode})
        self.diag.set('mode', p['mode'])
        self.add_on_set_parameters_callback(self._check)
        self.add_post_set_parameters_callback(self._apply)
        self.gate = gate_from_parameters(self, lockstep, topics.CONTROLLER_READY)
        self.cmd_pub = self.gate.create_publisher(ValveCommand, topics.VALVE_COMMAND, step_qos(lockstep))
        self.status_pub = self.gate.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS, step_qos(lockstep))
        in_qos = step_input_qos(lockstep)   # realtime: no history replay
        for msg_type, topic, on in ((LegState, topics.LEG_STATE, self.loop.on_state),
                                    (LegReferenceMsg, topics.LEG_REFERENCE, self.loop.on_reference)):
            self.gate.create_subscription(msg_type, topic, Reader(
                msg_type, lambda m, on=on: on(m, stamp_ns(m.header.stamp), time.perf_counter()),
                lambda exc, n, topic=topic: self.loop.on_undecodable(topic, str(exc))), in_qos, raw=True)
        if not lockstep:
            self.create_timer(self.period_s, self.loop.on_tick)
        self.run_info_pub = self.create_publisher(String, topics.RUN_INFO, LATCHED_QOS)
        self._publish_run_info(self._run_info['controller'])
        self.run_end = RunEnd(self, self.gate, run_info_pub=self.run_info_pub)
        self.get_logger().info(f'{p["mode"]} at {1.0 / self.period_s:.0f} Hz, {self.clock_mode}, gains from {path}')

    def _check(self, params):
        reason = self.loop.check([(q.name, q.value) for q in params])
        return reject(reason) if reason else accept()

    def _apply(self, params):
        if self.loop.apply([(q.name, q.value) for q in params]):
            mode = next(q.value for q in params if q.name == 'mode')
            self.diag.set('mode', mode)
            self._publish_run_info(mode)

    def _publish_run_info(self, controller: str) -> None:
        """/hexapod/run_info (latched JSON, hexapod_tools.report's contract); again on a switch."""
        mode = controller if controller in MODES else self.sup.mode
        self.run_info_pub.publish(String(data=json.dumps(
            dict(self._run_info, controller=controller, **theta_bounds(self.config, mode)))))

    # --- the loop's LoopIO --------------------------------------------------------
    def command(self, step) -> None:
        stamp = stamp_now(self.get_clock()) if step.stamp is None else step.stamp
        self._stamp = stamp
        self.cmd_pub.publish(VALVE_COMMAND.encode(
            header=HeaderSample(stamp, ''), sequence=step.sequence, writer=self.fqn, input=step.output.u,
            controller=step.output.controller))

    def status(self, step, timing, overruns: int) -> None:
        if self.clock_mode == 'realtime' and not self.status_pub.get_subscription_count():
            return   # a volatile writer with no reader matched would send nothing
        so, out = step.output, step.output.output
        self.status_pub.publish(CONTROLLER_STATUS.encode(
            header=HeaderSample(self._stamp, ''), sequence=step.sequence, mode=so.mode, safe_state=so.safe_state,
            message=step.message, tracking_error_m=out.e, sliding_variable=out.s,
            parameter_estimates=np.ascontiguousarray(out.theta_hat, dtype=float).reshape(24),
            load_force_used_n=out.load_force_used_n,
            period_s=0.0 if math.isnan(timing.period_s) else timing.period_s,
            compute_time_s=timing.compute_time_s, overruns=overruns))

    def log(self, level: str, message: str) -> None:
        log_at(self.get_logger(), level, message)

    def health(self, ok: bool, message: str) -> None:
        self.diag.status(diagnostics.OK if ok else diagnostics.WARN, message)


def _declare_gain(node, section: str, key: str, default):
    """Declare ``section.key`` of the controller configuration with its range and choices."""
    ro, rng = section not in DYNAMIC_SECTIONS, parameter_range(key, default)
    return declare(node, f'{section}.{key}', Parameter.Type.DOUBLE_ARRAY if default is None else default,
                   f'{section} parameter {key} ({"read-only" if ro else "dynamic"}); meaning and units: '
                   'hexapod_control.params / controllers.yaml.', read_only=ro, choices=choices(key),
                   min_value=None if rng is None else rng[0], max_value=None if rng is None else rng[1])


def main(args=None):
    return run(ControllerNode, args, executor=os.environ.get('HEXAPOD_EXECUTOR', 'events'), warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
