"""kinematics_node: Cartesian setpoints -> leg references; leg states -> pose estimate.

Target side of the graph. Wiring only; the logic is :class:`.kinematics_loop.KinematicsLoop`.

Subscribes ``/hexapod/setpoint`` (CartesianSetpoint) and ``/hexapod/leg_state``
(LegState); publishes ``/hexapod/leg_reference`` (LegReference, same sequence as the
setpoint) and ``/hexapod/pose_estimate`` (geometry_msgs/PoseStamped, only when forward
kinematics converged). In realtime the leg states are taken only while the pose estimate
has a reader (looked at every ``POSE_DEMAND_CHECK_S``). Refused setpoints (NaN/Inf,
unreachable, asking a leg to move faster than ``max_leg_*``) are logged with a throttled
error, counted by kind, and answered with the last valid reference held (in realtime only
when no valid setpoint came for 10 ms: :class:`.reference.RefusedAnswer`); FK failures are
counted and logged, and no pose is published for them. Counters go to ``/diagnostics``.

Parameters: ``geometry.*`` (read-only), ``stroke_margin_m`` (dynamic), ``max_leg_velocity_m_s``,
``max_leg_acceleration_m_s2``, ``max_leg_jerk_m_s3``,
``fk.tol_m``, ``fk.max_iter``, ``publish_pose_estimate``, ``lockstep.expected_subscribers``,
``realtime.expected_subscribers`` and ``realtime.expected_publishers`` (read-only,
:func:`hexapod_ros.gate.gate_from_parameters`: realtime announces on
``/hexapod/kinematics/ready`` once DDS matched those readers and writers).
"""
from __future__ import annotations

import math
import time

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from hexapod_msgs.msg import CartesianSetpoint, LegReference, LegState
from hexapod_ros import diagnostics, topics
from hexapod_ros.gate import gate_from_parameters
from hexapod_ros.params import accept, declare, declare_group, reject
from hexapod_ros.qos import step_input_qos, step_qos
from hexapod_ros.run_end import RunEnd
from hexapod_ros.spin import run
from hexapod_ros.wire import HeaderSample, Point, Pose, Quaternion, Reader, wire
from hexapod_ros.writers import resolve_writer

from .geometry import DEFAULT_PARAMS, Geometry
from .kinematics import quaternion_from_rotation, rotation_matrix
from .kinematics_loop import KinematicsLoop
from .node_params import KINEMATICS_PARAMS
from .reference import LegRateLimits, LegReferenceGenerator, PoseEstimator
from .warmup import warm_up

LEG_REFERENCE, POSE_STAMPED = wire(LegReference), wire(PoseStamped)
#: Realtime: how often the node looks whether the pose estimate has a reader (s).
POSE_DEMAND_CHECK_S = 0.25


class KinematicsNode(Node):
    def __init__(self):
        super().__init__('kinematics_node')
        self.fqn = self.get_fully_qualified_name()   # the messages' writer, asked once
        self.geom = Geometry.from_params(declare_group(
            self, 'geometry', DEFAULT_PARAMS, 'Joint geometry (read-only)', read_only=True))
        margin = declare(self, 'stroke_margin_m', 0.01,
                         'Setpoints putting a leg within this distance of an end stop are refused (m).',
                         min_value=0.0, max_value=0.5 * self.geom.stroke_m)
        p = {name: declare(self, name, default, text, read_only=True, **kw) for name, default, text, kw in KINEMATICS_PARAMS}
        self.publish_pose = p['publish_pose_estimate']
        limits = LegRateLimits(p['max_leg_velocity_m_s'], p['max_leg_acceleration_m_s2'], p['max_leg_jerk_m_s3'])
        # Lockstep graphs run on the plant's /clock (use_sim_time); otherwise realtime.
        lockstep = bool(self.get_parameter('use_sim_time').value)
        self.loop = KinematicsLoop(LegReferenceGenerator(self.geom, margin, limits),
                                   PoseEstimator(self.geom, p['fk.tol_m'], p['fk.max_iter']),
                                   resolve_writer(p['setpoint_writer'], self.get_namespace()), lockstep)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.diag = diagnostics.DiagnosticsReporter(self, 'kinematics', values=lambda: self.loop.counts)
        self.gate = gate_from_parameters(self, lockstep, topics.KINEMATICS_READY)
        self.ref_pub = self.gate.create_publisher(LegReference, topics.LEG_REFERENCE,
                                                  step_qos(lockstep))
        # realtime: a shallow queue, so that a late setpoint is dropped (and counted as a
        # sequence gap), never answered behind a backlog (a flood from another writer)
        self.gate.create_subscription(CartesianSetpoint, topics.SETPOINT, self._reader(
            CartesianSetpoint, topics.SETPOINT, self._on_setpoint), step_input_qos(lockstep), raw=True)
        self._state_sub = None
        if self.publish_pose:
            self.pose_pub = self.gate.create_publisher(PoseStamped, topics.POSE_ESTIMATE,
                                                       step_qos(lockstep))
            if lockstep:   # every step's pose, as the lockstep gates count this reader
                self._state_sub = self.gate.create_subscription(LegState, topics.LEG_STATE, self._reader(
                    LegState, topics.LEG_STATE, self._on_leg_state), step_input_qos(lockstep), raw=True)
            else:          # on demand: a LegState taken each period costs CPU the loop needs
                self.create_timer(POSE_DEMAND_CHECK_S, self._pose_on_demand)
        self.run_end = RunEnd(self, self.gate)   # hexapod_ros.spin.run finishes it
        self.get_logger().info(
            f'q0 = {self.geom.q0_m:.4f} m, stroke {self.geom.stroke_m} m, margin {margin} m')

    def _validate(self, params):
        for p in params:
            if p.name == 'stroke_margin_m':
                v = p.value
                if not isinstance(v, float) or not math.isfinite(v):
                    return reject('stroke_margin_m must be a finite float (m)')
                if not 0.0 <= v < 0.5 * self.geom.stroke_m:
                    return reject(f'stroke_margin_m must be in [0, {0.5 * self.geom.stroke_m}) m')
        return accept()

    def _apply(self, params):
        for p in params:
            if p.name == 'stroke_margin_m':
                self.loop.refgen.set_margin(p.value)

    def _log(self, notes) -> None:
        for note in notes:   # throttled by the loop
            self.get_logger().error(note.message)
            self.diag.warn(note.message)

    def _pose_on_demand(self) -> None:
        """Realtime: take leg states (and solve the pose) only while the pose has a reader."""
        wanted = self.pose_pub.get_subscription_count() > 0
        if wanted and self._state_sub is None:
            self._state_sub = self.create_subscription(LegState, topics.LEG_STATE, self._reader(
                LegState, topics.LEG_STATE, self._on_leg_state), step_input_qos(False), raw=True)
            self.get_logger().info(f'{topics.POSE_ESTIMATE} has a reader: estimating the pose')
        elif not wanted and self._state_sub is not None:
            self.destroy_subscription(self._state_sub)
            self._state_sub = None
            self.get_logger().info(f'{topics.POSE_ESTIMATE} has no reader: pose estimate paused')

    def _reader(self, msg_type, topic: str, on) -> Reader:
        return Reader(msg_type, on, lambda exc, n: self._log(self.loop.on_undecodable(topic, str(exc),
                                                                                        time.monotonic()).notes))

    def _on_setpoint(self, msg):
        res, notes = self.loop.on_setpoint(msg.writer, msg.sequence, msg.pose, msg.velocity, msg.acceleration,
                                           msg.jerk, time.monotonic())
        if notes:
            self._log(notes)
        if res is None:
            return
        self.ref_pub.publish(LEG_REFERENCE.encode(
            header=msg.header, sequence=msg.sequence, writer=self.fqn, length_m=res.length_m,
            stroke_m=res.stroke_m, velocity_m_s=res.velocity_m_s, acceleration_m_s2=res.acceleration_m_s2,
            jerk_m_s3=res.jerk_m_s3))

    def _on_leg_state(self, msg):
        res, notes = self.loop.on_leg_state(msg.sequence, msg.stroke_m, time.monotonic())
        if notes:
            self._log(notes)
        if res is None:
            return
        X = res.pose
        qx, qy, qz, qw = quaternion_from_rotation(rotation_matrix(X[3:]))
        self.pose_pub.publish(POSE_STAMPED.encode(
            header=HeaderSample(msg.header.stamp, 'base'),
            pose=Pose(Point(float(X[0]), float(X[1]), float(X[2])), Quaternion(qx, qy, qz, qw))))


def main(args=None):
    return run(KinematicsNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
