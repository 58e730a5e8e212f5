"""Kinematics and rigid-body dynamics of the Pi & Wang (2011) hexapod.

The math is the compiled (numba) kernels of :mod:`hexapod_kinematics.kernels`; the
public functions and classes validate their arguments and call them. Frames, units and
conventions: see :mod:`hexapod_kinematics.kinematics` (and ``docs/DESIGN.md``). No ROS
dependency: the ROS nodes live in ``*_node.py`` modules.
"""

from .geometry import DEFAULT_PARAMS, Geometry
from .kinematics import (
    FKResult,
    ForwardKinematicsSolver,
    angular_velocity_matrix,
    force_jacobian,
    forward_kinematics,
    inverse_kinematics,
    is_reachable,
    leg_jacobian,
    leg_vectors,
    rotation_matrix,
    sample_reachable_poses,
    stroke_positions,
)
from .taylor import leg_derivatives, leg_jdot_xdot, leg_series, rotation_series
from .dynamics import PlatformInertia, body_rate_matrix
from .trajectories import TRAJECTORY_TYPES, Trajectory, make_trajectory, smoothstep7

__all__ = [
    "DEFAULT_PARAMS",
    "Geometry",
    "FKResult",
    "ForwardKinematicsSolver",
    "angular_velocity_matrix",
    "force_jacobian",
    "forward_kinematics",
    "inverse_kinematics",
    "is_reachable",
    "leg_jacobian",
    "leg_vectors",
    "rotation_matrix",
    "sample_reachable_poses",
    "stroke_positions",
    "leg_derivatives",
    "leg_jdot_xdot",
    "leg_series",
    "rotation_series",
    "PlatformInertia",
    "body_rate_matrix",
    "TRAJECTORY_TYPES",
    "Trajectory",
    "make_trajectory",
    "smoothstep7",
]
