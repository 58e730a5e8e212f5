"""kinematics_node: Cartesian setpoints -> leg references; leg states -> pose estimate.

Target side of the graph. Wiring only; the logic is :class:`.kinematics_loop.KinematicsLoop`.

Subscribes ``/hexapod/setpoint`` (CartesianSetpoint) and ``/hexapod/leg_state``
(LegState); publishes ``/hexapod/leg_reference`` (LegReference, same sequence as the
setpoint) and ``/hexapod/pose_estimate`` (geometry_msgs/PoseStamped, only when forward
kinematics converged). Refused setpoints (NaN/Inf, unreachable, asking a leg to move
faster than ``max_leg_*``) are logged with a throttled error, counted by kind, and
answered with the last valid reference held (in realtime only when no valid setpoint came
for 10 ms: :class:`.reference.RefusedAnswer`); FK failures are counted and logged, and no
pose is published for them. Counters go to ``/diagnostics``.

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
from hexapod_ros.writers import resolve_writer

from .geometry import DEFAULT_PARAMS, Geometry
from .kinematics import quaternion_from_rotation, rotation_matrix
from .kinematics_loop import KinematicsLoop
from .node_params import KINEMATICS_PARAMS
from .reference import LegRateLimits, LegReferenceGenerator, PoseEstimator
from .warmup import warm_up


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
        self.gate.create_subscription(CartesianSetpoint, topics.SETPOINT, self._on_setpoint,
                                      step_input_qos(lockstep))
        if self.publish_pose:
            self.pose_pub = self.gate.create_publisher(PoseStamped, topics.POSE_ESTIMATE,
                                                       step_qos(lockstep))
            self.gate.create_subscription(LegState, topics.LEG_STATE, self._on_leg_state,
                                          step_input_qos(lockstep))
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

    def _on_setpoint(self, msg: CartesianSetpoint):
        res, notes = self.loop.on_setpoint(msg.writer, msg.sequence, msg.pose, msg.velocity, msg.acceleration,
                                           msg.jerk, time.monotonic())
        if notes:
            self._log(notes)
        if res is None:
            return
        out = LegReference()
        out.header = msg.header
        out.sequence, out.writer = msg.sequence, self.fqn
        out.length_m = res.length_m
        out.stroke_m = res.stroke_m
        out.velocity_m_s = res.velocity_m_s
        out.acceleration_m_s2 = res.acceleration_m_s2
        out.jerk_m_s3 = res.jerk_m_s3
        self.ref_pub.publish(out)

    def _on_leg_state(self, msg: LegState):
        res, notes = self.loop.on_leg_state(msg.sequence, msg.stroke_m, time.monotonic())
        if notes:
            self._log(notes)
        if res is None:
            return
        X = res.pose
        out = PoseStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = 'base'
        out.pose.position.x, out.pose.position.y, out.pose.position.z = (float(v) for v in X[:3])
        qx, qy, qz, qw = quaternion_from_rotation(rotation_matrix(X[3:]))
        out.pose.orientation.x, out.pose.orientation.y = qx, qy
        out.pose.orientation.z, out.pose.orientation.w = qz, qw
        self.pose_pub.publish(out)


def main(args=None):
    return run(KinematicsNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
