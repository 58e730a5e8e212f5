"""Compile (or load from numba's cache) and run every kinematics kernel once.

A node calls this before it announces ready or starts its clock, so no kernel is
compiled or loaded inside a control loop; ``scripts/setup.sh`` calls it (through
``hexapod_tools.warm_cache``) to fill the cache after a build.
"""
from __future__ import annotations

import time

import numpy as np

from .dynamics import PlatformInertia
from .geometry import Geometry
from .kinematics import (ForwardKinematicsSolver, force_jacobian, forward_kinematics, inverse_kinematics,
                         is_reachable, leg_jacobian, leg_vectors, rotation_matrix)
from .reference import LegReferenceGenerator, PoseEstimator
from .taylor import leg_derivatives, leg_jdot_xdot, leg_series, rotation_series
from .trajectories import make_trajectory


def warm_up() -> float:
    """Run each public kinematics function once on the default geometry; returns the seconds taken."""
    t0 = time.perf_counter()
    g = Geometry()
    inertia = PlatformInertia()
    X = np.array(g.neutral_pose, dtype=float) + np.array([0.01, -0.01, 0.02, 0.01, -0.02, 0.01])
    Xd = np.full(6, 0.01)
    zero = np.zeros(6)
    rotation_matrix(X[3:])
    q = inverse_kinematics(g, X)
    leg_vectors(g, X)
    leg_jacobian(g, X)
    force_jacobian(g, X)
    is_reachable(g, X)
    leg_derivatives(g, X, Xd, zero, zero)
    leg_jdot_xdot(g, X, Xd)
    rotation_series(np.zeros((4, 3)))
    leg_series(g, np.vstack([X, Xd, zero, zero]))
    forward_kinematics(g, q, g.neutral_pose)
    ForwardKinematicsSolver(g).solve(q, g.neutral_pose)
    inertia.mass_matrix(X)
    inertia.inverse_dynamics(X, Xd, zero)
    inertia.kinetic_energy(X, Xd)
    traj = make_trajectory({"type": "paper_sim"})
    gen = LegReferenceGenerator(g)
    gen.update(*traj.evaluate(0.0))
    gen.update_many(traj.evaluate_many([0.0, 0.002]))   # the offline simulator's stream form
    PoseEstimator(g).update(q - g.q0_m)
    return time.perf_counter() - t0
