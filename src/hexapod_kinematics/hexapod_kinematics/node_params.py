"""The read-only parameters of the kinematics and trajectory nodes as data (no rclpy):
name, default, description and the descriptor keywords of
:func:`hexapod_ros.params.declare`, in declaration order. The geometry group
(``geometry.*``), the kinematics node's dynamic ``stroke_margin_m`` (its range depends on
the stroke) and the gates' parameters are declared by the nodes.
"""
from __future__ import annotations

from hexapod_ros import topics

from .reference import LegRateLimits

CLOCK_MODES = ('realtime', 'lockstep')

_LIMITS = LegRateLimits()
KINEMATICS_PARAMS = (   # (name, default, description, descriptor keywords)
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

TRAJECTORY_PARAMS = (
    ('control_period_s', 0.002, 'Setpoint period (s).', dict(min_value=1e-4, max_value=0.1)),
    ('clock_mode', 'realtime', 'How time advances.', dict(choices=CLOCK_MODES)),
    ('preview_steps', 10, 'Lockstep: setpoints published ahead of /clock.', dict(min_value=1, max_value=500)),
    ('duration_s', 0.0, 'Stop publishing after this time; 0 = never (s).', dict(min_value=0.0)),
    ('wait_for_subscribers', 1, 'Realtime: hold t = 0 until the setpoint topic has this many subscribers.',
     dict(min_value=0, max_value=100)),
    ('start_when_published', topics.VALVE_COMMAND, 'Realtime: hold t = 0 until this topic has a publisher (the '
     'controller), so a ramped reference starts when the loop is closed; "none" disables.', {}),
    ('start_on_leg_state', True, 'Realtime: hold t = 0 until a LegState arrives (the plant\'s clock is running).',
     {}),
    ('scenario_file', '', 'Scenario YAML (trajectory: section).', {}),
    ('trajectory.spec_yaml', '', 'Trajectory spec as YAML.', {}),
    ('trajectory.type', 'paper_sim', 'Trajectory type.', {}),
    ('trajectory.ramp_s', 0.0, 'Smooth start-up ramp (s).', dict(min_value=0.0)),
)
