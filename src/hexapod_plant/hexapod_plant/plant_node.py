"""plant_node: the simulated rig (the paper's target-side DAQ and hydraulics), wiring only.

Subscribes ``/hexapod/valve_command``, realtime also the announcements of
``realtime.wait_for_ready``. Publishes ``/hexapod/leg_state`` (measured) and
``/hexapod/plant/truth``, ``sequence`` = plant step k at t_k = k * control_period_s;
``/clock`` = t_k (lockstep); ``/diagnostics``; ``/hexapod/run_info`` (latched).
Parameters (read-only, :mod:`.node_params`): the plant (``scenario_file``, else
``profile``, ``disturbance``, ``seed``; ``geometry.*``), time (``control_period_s``,
``clock_mode``, ``duration_s``, ``exit_at_end``), realtime commands, start gates, ``publish_truth``.
The plant comes from :mod:`.scenario`; the loop logic (command accounting, realtime
tick, safe state, timed end, start gate, counts) is :mod:`.plant_loop`.
"""
from __future__ import annotations

from rclpy.clock import Clock as RclpyClock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from hexapod_kinematics import DEFAULT_PARAMS, Geometry
from hexapod_msgs.msg import LegState, PlantTruth, ValveCommand
from hexapod_ros import diagnostics, topics
from hexapod_ros.gate import gate_from_parameters, parse_counts
from hexapod_ros.log import log_at
from hexapod_ros.params import declare, declare_group
from hexapod_ros.qos import LATCHED_QOS, STEP_QOS, step_input_qos, step_qos
from hexapod_ros.run_end import RunEnd
from hexapod_ros.spin import run
from hexapod_ros.stamps import set_stamp
from hexapod_ros.wire import Reader, stamp_at, stamp_now
from hexapod_ros.writers import resolve_writer

from . import messages
from .node_params import PARAMS
from .plant_loop import CLOCK_MODES, LoopConfig, StartGate, make_loop, ready_topics
from .scenario import disturbance_onset_s, plant_from_parameters
from .warmup import warm_up


class PlantNode(Node):
    def __init__(self):
        super().__init__('plant_node')
        self.fqn = self.get_fully_qualified_name()   # the messages' writer, asked once
        p = {name: declare(self, name, default, text, read_only=True, **kw) for name, default, text, kw in PARAMS}
        self.period_s, self.mode, self.exit_at_end = p['control_period_s'], p['clock_mode'], p['exit_at_end']
        self.lockstep = lockstep = self.mode == 'lockstep'
        required = {m: parse_counts(p[f'{m}.required_subscribers']) for m in CLOCK_MODES}
        ready = ready_topics(p['realtime.wait_for_ready'])
        self.start_gate = StartGate(required[self.mode], p[f'{self.mode}.start_delay_s'],
                                    () if lockstep else ready, topics.VALVE_COMMAND)
        for t in self.start_gate.not_ready:
            self.create_subscription(String, t, lambda msg, t=t: self._log(self.start_gate.ready(t, msg.data)),
                                     LATCHED_QOS)
        geom = Geometry.from_params(declare_group(self, 'geometry', DEFAULT_PARAMS,
                                                  'Joint geometry (read-only)', read_only=True))
        self.plant, section = plant_from_parameters(p['scenario_file'], p['profile'], p['disturbance'], p['seed'],
                                                    geometry=geom)
        self.q0 = float(geom.q0_m)
        self.loop = make_loop(self.mode, self.plant, LoopConfig(
            self.period_s, p['duration_s'], float(self.plant.params.u_max), p['command_timeout_periods'],
            p['realtime.command_hold'], p['realtime.max_catch_up_periods'],
            resolve_writer(p['command_writer'], self.get_namespace())))
        self.steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self.diag = diagnostics.DiagnosticsReporter(self, 'plant', values=lambda: {**self.loop.counts,
                                                                                   **self.loop.timing})
        self.gate = gate_from_parameters(self, lockstep)
        self.state_pub = self.gate.create_publisher(LegState, topics.LEG_STATE, step_qos(lockstep))
        self.truth_pub = (self.gate.create_publisher(PlantTruth, topics.PLANT_TRUTH, step_qos(lockstep))
                          if p['publish_truth'] else None)
        self.clock_pub = self.gate.create_publisher(Clock, topics.CLOCK, STEP_QOS) if lockstep else None
        # the rig's part of the run metadata (the controller publishes its own part)
        self.run_end = RunEnd(self, self.gate, info={'plant_profile': self.plant.params.name,
                                                     'disturbance_onset_s': disturbance_onset_s(section)})
        # realtime: never apply a replayed history of old commands (VOLATILE)
        self.cmd_sub = self.create_subscription(
            ValveCommand, topics.VALVE_COMMAND, Reader(
                ValveCommand, lambda msg: self._do(self.loop.on_command(msg.sequence, msg.input, self._now_s(),
                                                                        msg.writer)),
                lambda exc, n: self._do(self.loop.on_undecodable(str(exc), self._now_s()))),
            step_input_qos(lockstep), raw=True)
        if lockstep or self.start_gate.needed:
            self._gate_timer = self.create_timer(0.02, self._check_gate, clock=self.steady)
        else:
            self._start()
        self.get_logger().info(f'{self.plant.params.name} plant, disturbance {self.plant.disturbance.kind}, '
                               f'{self.mode} at {1.0 / self.period_s:.0f} Hz')

    def _now_s(self) -> float:
        return 1e-9 * self.steady.now().nanoseconds

    def _check_gate(self) -> None:
        g = self.start_gate
        # the plant's own writers: the subscriptions DDS matched to them (a volatile writer
        # sends to those only); the others as the ROS graph lists them
        own = {topics.LEG_STATE: self.state_pub, topics.PLANT_TRUTH: self.truth_pub}
        have = {t: own[t].get_subscription_count() if own.get(t) else self.count_subscribers(t)
                for t in g.required}
        is_open, missing = g.check(have, self.cmd_sub.get_publisher_count(), self._now_s())
        if missing:
            self.get_logger().info(f'{self.mode} start gate waiting for: {", ".join(missing)}',
                                   throttle_duration_sec=5.0)
        elif is_open:
            self._gate_timer.cancel()
            self.destroy_timer(self._gate_timer)
            self.get_logger().info(f'{self.mode}: all participants present, '
                                   + ('publishing step 0' if self.lockstep else 'starting the clock'))
            self._start()

    def _start(self) -> None:
        self._publish()
        if not self.lockstep:
            self.create_timer(self.period_s, lambda: self._do(self.loop.on_tick(self._now_s())),
                              clock=self.steady)

    def _do(self, d) -> None:
        """Log the loop's notes, publish, and at the end of a timed run shut down."""
        for note in d.notes:
            self._log(note)
        if d.publish:
            self._publish()
        if d.finished and self.exit_at_end:
            self.create_timer(0.1, self._shutdown, clock=self.steady)

    def _log(self, note) -> None:
        """Log a loop note (the loop throttles them); a problem's also sets /diagnostics WARN."""
        if note is not None:
            log_at(self.get_logger(), note.level, note.message)
            if note.level != 'info':
                self.diag.warn(note.message)

    def _publish(self) -> None:
        k = self.loop.k
        t_s = k * self.period_s
        if self.lockstep:
            c = Clock()
            set_stamp(c.clock, t_s)
            self.clock_pub.publish(c)
            stamp = stamp_at(t_s)
        else:   # the wall-clock stamp and the period origin of the command hold: one instant
            stamp = stamp_now(self.get_clock())
        data, header = messages.leg_state(k, self.plant.measure(), self.q0, self.fqn, stamp,
                                          self.loop.published(self._now_s()))
        self.state_pub.publish(data)
        # realtime writers are volatile: with no reader matched nothing would be sent
        if self.truth_pub is not None and (self.lockstep or self.truth_pub.get_subscription_count()):
            self.truth_pub.publish(messages.plant_truth(header, k, self.plant.truth()))

    def _shutdown(self) -> None:
        """The end of a timed run: counts into run_info, last samples acknowledged, exit."""
        self.run_end.finish()
        self.get_logger().info('exiting at the end of the run')
        self.context.try_shutdown()


def main(args=None):
    return run(PlantNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
