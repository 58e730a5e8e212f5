"""trajectory_node: the host side's reference source, CartesianSetpoint at 500 Hz.

Publishes ``/hexapod/setpoint`` with the pose and its first three derivatives of a
reference trajectory (analytic, :mod:`.trajectories`), sequence k.  Wiring only: the
trajectory's source, the start and which setpoint when are :mod:`.setpoint_source`'s.

Clock modes (read-only parameter ``clock_mode``):

* ``realtime``: a wall-clock timer at ``control_period_s``; k counts timer ticks from
  the first at which ``wait_for_subscribers`` subscribers are matched, the topic
  ``start_when_published`` (the valve commands) has a publisher and, with
  ``start_on_leg_state`` (default), a LegState has arrived (docs/REALTIME.md: why); its
  LegState reader opens only once the rest held, so the plant's start gate, which counts
  it, holds the clock until then.  The start's log line says when each part held.  The
  trajectory runs on the steady clock from that tick; ``header.stamp`` is the wall-clock
  time of the tick, so a consumer can align it with a measurement on the same clock.
* ``lockstep``: driven by ``/clock`` (run with ``use_sim_time:=true``): setpoint k is at
  t_k = k * period, stamped t_k; each clock tick publishes every setpoint up to
  ``preview_steps`` ahead of it not yet published, which keeps the trajectory and
  kinematics hops off the plant-controller critical path.

The trajectory comes from ``scenario_file`` (its ``trajectory:`` section) when set,
else from ``trajectory.spec_yaml``, else from ``trajectory.type`` and
``trajectory.ramp_s``. ``duration_s`` > 0 stops publishing after that time.
(``/hexapod/run_info``: only its published counts at the end, :mod:`hexapod_ros.run_end`.)
``end_with_writers`` (node names; the host side of a split graph: the target's nodes):
once each has stated the end of its run on run_info, the node ends its run and exits.
"""
from __future__ import annotations

import time

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from hexapod_msgs.msg import CartesianSetpoint, LegState
from hexapod_ros import topics
from hexapod_ros.counts import WritersEnded
from hexapod_ros.gate import gate_from_parameters
from hexapod_ros.log import Throttle
from hexapod_ros.params import declare
from hexapod_ros.qos import LATCHED_QOS, REALTIME_INPUT_QOS, STEP_QOS, step_qos
from hexapod_ros.run_end import RunEnd
from hexapod_ros.spin import run
from hexapod_ros.wire import HeaderSample, stamp_at, stamp_now, wire

from .node_params import TRAJECTORY_PARAMS
from .setpoint_source import SetpointSchedule, StartCondition, StartWait, load_trajectory_spec
from .trajectories import make_trajectory
from .warmup import warm_up

SETPOINT = wire(CartesianSetpoint)


class TrajectoryNode(Node):
    def __init__(self):
        super().__init__('trajectory_node')
        self.fqn = self.get_fully_qualified_name()   # the messages' writer, asked once
        p = {name: declare(self, name, default, text, read_only=True, **kw)
             for name, default, text, kw in TRAJECTORY_PARAMS}
        self.period_s, self.mode, self.preview = p['control_period_s'], p['clock_mode'], p['preview_steps']
        self.duration_s = p['duration_s']
        self.start = StartCondition.from_parameters(p['wait_for_subscribers'], p['start_when_published'],
                                                    p['start_on_leg_state'])
        spec, scenario = load_trajectory_spec(p['scenario_file'], p['trajectory.spec_yaml'], p['trajectory.type'],
                                              p['trajectory.ramp_s'])
        self.trajectory = make_trajectory(spec)

        self.gate = gate_from_parameters(self, self.mode == 'lockstep')
        self.pub = self.gate.create_publisher(CartesianSetpoint, topics.SETPOINT,
                                              step_qos(self.mode == 'lockstep'))
        self.run_end = RunEnd(self, self.gate)   # hexapod_ros.spin.run finishes it
        self.end_with = WritersEnded(declare(
            self, 'end_with_writers', [''], 'End the run once each of these nodes stated the end of '
            'its run on /hexapod/run_info ([\'\']: never).', read_only=True))
        self._ending = False
        if self.end_with.names:
            # several latched writers share one instance: a keep-last 1 reader would hold one
            # sample of them all and lose an end that came just after another
            self.create_subscription(String, topics.RUN_INFO, self._on_run_info,
                                     QoSProfile(depth=50, reliability=LATCHED_QOS.reliability,
                                                durability=LATCHED_QOS.durability))
        self.schedule = SetpointSchedule(self.period_s, self.duration_s, self.preview)
        self._leg_state_seen = False
        self._leg_state_sub = None
        self.wait = None
        self._waiting_note = Throttle()
        if self.mode == 'realtime':
            self.create_timer(self.period_s, self._on_timer)
        else:
            if not self.get_parameter('use_sim_time').value:
                self.get_logger().warn('lockstep without use_sim_time:=true: stamps are wall time')
            self.create_subscription(Clock, topics.CLOCK, self._on_clock, STEP_QOS)
        self.get_logger().info(f'{spec} in {self.mode} mode at {1.0 / self.period_s:.0f} Hz')

    def _publish(self, k: int, t: float | None = None) -> None:
        """Setpoint k at trajectory time t (s); default k * period, stamped with it."""
        if t is None:
            t = self.schedule.time_of(k)
            stamp = stamp_at(t)
        else:
            stamp = stamp_now(self.get_clock())
        X, Xd, Xdd, Xddd = self.trajectory.evaluate(t)
        self.pub.publish(SETPOINT.encode(header=HeaderSample(stamp, 'base'), sequence=k, writer=self.fqn,
                                         pose=X, velocity=Xd, acceleration=Xdd, jerk=Xddd))

    def _on_run_info(self, msg: String) -> None:
        if self.end_with.on_run_info(msg.data) and self.end_with.all_ended and not self._ending:
            self._ending = True
            self.get_logger().info(f'{", ".join(self.end_with.names)} ended their run: ending mine')
            self.create_timer(0.05, self._shutdown)

    def _shutdown(self) -> None:
        """The end of the run with the target's: counts into run_info, acknowledged, exit."""
        self.run_end.finish()
        self.context.try_shutdown()

    def _on_leg_state(self, msg) -> None:
        self._leg_state_seen = True

    def _ready(self) -> bool:
        now_s = time.monotonic()
        if self.wait is None:
            self.wait = StartWait(self.start, now_s)
        topic = self.start.publisher_topic
        met = self.wait.update(now_s, self.pub.get_subscription_count(), self._leg_state_seen,
                               self.count_publishers(topic) if topic else 0)
        if self.wait.listening and self.start.leg_state and self._leg_state_sub is None:
            # only now: the plant's start gate counts this reader, so its clock waits for the rest
            self._leg_state_sub = self.create_subscription(
                LegState, topics.LEG_STATE, self._on_leg_state, REALTIME_INPUT_QOS)
        if not met and now_s - self.wait.since_s >= 1.0 and self._waiting_note.due('waiting', now_s, 5.0):
            self.get_logger().info(f'realtime start: waiting for {", ".join(self.wait.missing())}')
        return met

    def _on_timer(self) -> None:
        step = self.schedule.realtime_tick(time.monotonic(), self._ready)
        if step is None:
            return
        if step[0] == 0:
            self.get_logger().info(self.wait.summary(self.schedule.t0_s))
            if self._leg_state_sub is not None:
                # needed only to start (destroyed here, not in its own callback)
                self.destroy_subscription(self._leg_state_sub)
                self._leg_state_sub = None
        self._publish(*step)

    def _on_clock(self, msg: Clock) -> None:
        for k in self.schedule.lockstep_due(msg.clock.sec + 1e-9 * msg.clock.nanosec):
            self._publish(k)


def main(args=None):
    return run(TrajectoryNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
