"""The kinematics node's read-only parameters as data (no rclpy): name, default,
description and the descriptor keywords of :func:`hexapod_ros.params.declare`, in
declaration order. The geometry group (``geometry.*``), the dynamic ``stroke_margin_m``
(its range depends on the stroke) and the gate's parameters are declared by the node.
"""
from __future__ import annotations

from .reference import LegRateLimits

_LIMITS = LegRateLimits()
PARAMS = (   # (name, default, description, descriptor keywords)
    ('fk.tol_m', 1e-10, 'Forward-kinematics tolerance on leg lengths (m).', dict(min_value=1e-14, max_value=1e-3)),
    ('fk.max_iter', 20, 'Forward-kinematics Newton iteration cap.', dict(min_value=1, max_value=1000)),
    ('publish_pose_estimate', True, 'Publish the forward-kinematics pose of each LegState.', {}),
    ('max_leg_velocity_m_s', _LIMITS.velocity_m_s,
     'Setpoints asking a leg for a larger |velocity| are refused (m/s).', dict(min_value=1e-9)),
    ('max_leg_acceleration_m_s2', _LIMITS.acceleration_m_s2,
     'Setpoints asking a leg for a larger |acceleration| are refused (m/s^2).', dict(min_value=1e-9)),
    ('max_leg_jerk_m_s3', _LIMITS.jerk_m_s3,
     'Setpoints asking a leg for a larger |jerk| are refused (m/s^3).', dict(min_value=1e-9)),
    ('setpoint_writer', 'trajectory_node', 'The trajectory source this node is bound to: setpoints from any '
     "other writer are dropped and counted (relative: in this node's namespace; empty: any).", {}),
)
