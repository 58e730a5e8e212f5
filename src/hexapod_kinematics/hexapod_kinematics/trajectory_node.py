"""trajectory_node: the host side's reference source, CartesianSetpoint at 500 Hz.

Publishes ``/hexapod/setpoint`` with the pose and its first three derivatives of a
reference trajectory (analytic, :mod:`.trajectories`), sequence k.

Clock modes (read-only parameter ``clock_mode``):

* ``realtime``: a wall-clock timer at ``control_period_s``; k counts timer ticks,
  from the first tick at which ``wait_for_subscribers`` subscribers are matched, the
  topic ``start_when_published`` (the valve commands) has a publisher and, with
  ``start_on_leg_state`` (default), a LegState has arrived (the plant's clock runs;
  it may start after a gate of its own), so the reference starts when the loop can
  follow it (measured before this last condition: a reference started ~1 s before the
  plant's clock gave 11-14 mm start-up errors).  The trajectory runs on the steady
  clock from that tick (t = time since it, not k * period, so a late tick does not
  stretch it), and ``header.stamp`` is the wall-clock time of that instant, so that a
  consumer can align the setpoint with a measurement stamped on the same clock (the
  controller node does).
* ``lockstep``: driven by ``/clock`` (run with ``use_sim_time:=true``): setpoint k is
  at t_k = k * period, stamped t_k; on each clock tick at t = k * period it publishes
  every setpoint up to ``k + preview_steps`` not yet published. The reference does not
  depend on the plant, so running ahead keeps the trajectory and kinematics hops off
  the plant-controller critical path.

The trajectory comes from ``scenario_file`` (its ``trajectory:`` section) when set,
else from ``trajectory.spec_yaml`` (a YAML mapping, e.g. a sum of sines), else from
``trajectory.type`` and ``trajectory.ramp_s``. ``duration_s`` > 0 stops publishing
after that time. (``/hexapod/run_info`` is the controller node's: it knows the
controller, its bounds and the disturbance onset that reports need.)
"""
from __future__ import annotations

import math
import time

import yaml
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from hexapod_msgs.msg import CartesianSetpoint, LegState
from hexapod_ros import topics
from hexapod_ros.gate import gate_from_parameters
from hexapod_ros.params import declare
from hexapod_ros.qos import REALTIME_INPUT_QOS, STEP_QOS, step_qos
from hexapod_ros.spin import run
from hexapod_ros.stamps import set_stamp

from .scenario import load_scenario
from .trajectories import make_trajectory
from .warmup import warm_up

CLOCK_MODES = ('realtime', 'lockstep')


def load_trajectory_spec(scenario_file: str, spec_yaml: str, traj_type: str, ramp_s: float):
    """The trajectory spec dict and the :class:`Scenario` it came from (or None)."""
    if scenario_file:
        scenario = load_scenario(scenario_file)
        return scenario.trajectory.as_dict(), scenario
    if spec_yaml:
        spec = yaml.safe_load(spec_yaml)
        if not isinstance(spec, dict):
            raise ValueError('trajectory.spec_yaml must be a YAML mapping')
        return spec, None
    return {'type': traj_type, 'ramp_s': ramp_s}, None


class TrajectoryNode(Node):
    def __init__(self):
        super().__init__('trajectory_node')
        self.period_s = declare(self, 'control_period_s', 0.002, 'Setpoint period (s).',
                                read_only=True, min_value=1e-4, max_value=0.1)
        self.mode = declare(self, 'clock_mode', 'realtime', 'How time advances.',
                            read_only=True, choices=CLOCK_MODES)
        self.preview = declare(self, 'preview_steps', 10,
                               'Lockstep: setpoints published ahead of /clock.',
                               read_only=True, min_value=1, max_value=500)
        self.duration_s = declare(self, 'duration_s', 0.0,
                                  'Stop publishing after this time; 0 = never (s).',
                                  read_only=True, min_value=0.0)
        self.wait_for = declare(self, 'wait_for_subscribers', 1,
                                'Realtime: hold t = 0 until the setpoint topic has this many subscribers.',
                                read_only=True, min_value=0, max_value=100)
        self.start_when = declare(
            self, 'start_when_published', topics.VALVE_COMMAND,
            'Realtime: hold t = 0 until this topic has a publisher (the controller), so a '
            'ramped reference starts when the loop is closed; "none" disables.', read_only=True)
        self.start_on_leg_state = declare(
            self, 'start_on_leg_state', True,
            'Realtime: hold t = 0 until a LegState arrives (the plant\'s clock is running).',
            read_only=True)
        scenario_file = declare(self, 'scenario_file', '', 'Scenario YAML (trajectory: section).',
                                read_only=True)
        spec_yaml = declare(self, 'trajectory.spec_yaml', '', 'Trajectory spec as YAML.',
                            read_only=True)
        traj_type = declare(self, 'trajectory.type', 'paper_sim', 'Trajectory type.',
                            read_only=True)
        ramp_s = declare(self, 'trajectory.ramp_s', 0.0, 'Smooth start-up ramp (s).',
                         read_only=True, min_value=0.0)
        spec, scenario = load_trajectory_spec(scenario_file, spec_yaml, traj_type, ramp_s)
        self.trajectory = make_trajectory(spec)

        self.gate = gate_from_parameters(self, self.mode == 'lockstep')
        self.pub = self.gate.create_publisher(CartesianSetpoint, topics.SETPOINT,
                                              step_qos(self.mode == 'lockstep'))
        self.next_k = 0
        self.last_k = (math.inf if self.duration_s <= 0.0
                       else int(math.floor(self.duration_s / self.period_s + 1e-9)))
        self._leg_state_seen = False
        self._leg_state_sub = None
        if self.mode == 'realtime':
            if self.start_on_leg_state:
                self._leg_state_sub = self.create_subscription(
                    LegState, topics.LEG_STATE, self._on_leg_state, REALTIME_INPUT_QOS)
            self.create_timer(self.period_s, self._on_timer)
        else:
            if not self.get_parameter('use_sim_time').value:
                self.get_logger().warn('lockstep without use_sim_time:=true: stamps are wall time')
            self.create_subscription(Clock, topics.CLOCK, self._on_clock, STEP_QOS)
        self.get_logger().info(f'{spec} in {self.mode} mode at {1.0 / self.period_s:.0f} Hz')

    def _publish(self, k: int, t: float | None = None) -> None:
        """Setpoint k at trajectory time t (default k * period, stamped with it)."""
        msg = CartesianSetpoint()
        if t is None:
            t = k * self.period_s
            set_stamp(msg.header.stamp, t)
        else:
            msg.header.stamp = self.get_clock().now().to_msg()
        X, Xd, Xdd, Xddd = self.trajectory.evaluate(t)
        msg.header.frame_id = 'base'
        msg.sequence = k
        msg.pose, msg.velocity, msg.acceleration, msg.jerk = X, Xd, Xdd, Xddd
        self.pub.publish(msg)

    def _on_leg_state(self, msg) -> None:
        self._leg_state_seen = True

    def _ready(self) -> bool:
        if self.pub.get_subscription_count() < self.wait_for:
            return False
        if self.start_on_leg_state and not self._leg_state_seen:
            return False
        return self.start_when == 'none' or self.count_publishers(self.start_when) > 0

    def _on_timer(self) -> None:
        if self.next_k == 0 and not self._ready():
            return
        if self.next_k <= self.last_k:
            now = time.monotonic()
            if self.next_k == 0:
                self._t0 = now
                if self._leg_state_sub is not None:   # needed only to start (not in its callback)
                    self.destroy_subscription(self._leg_state_sub)
                    self._leg_state_sub = None
            self._publish(self.next_k, now - self._t0)
            self.next_k += 1

    def _on_clock(self, msg: Clock) -> None:
        k_now = int(round((msg.clock.sec + 1e-9 * msg.clock.nanosec) / self.period_s))
        while self.next_k <= min(k_now + self.preview, self.last_k):
            self._publish(self.next_k)
            self.next_k += 1


def main(args=None):
    return run(TrajectoryNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
