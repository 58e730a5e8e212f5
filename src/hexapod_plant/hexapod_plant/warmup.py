"""Compile (or load from numba's cache) and run every plant kernel once.

A node calls this before it announces ready or starts its clock, so no kernel is
compiled or loaded inside a control loop; ``scripts/setup.sh`` calls it (through
``hexapod_tools.warm_cache``) to fill the cache after a build.
"""
from __future__ import annotations

import time

import numpy as np


def warm_up() -> float:
    """Step a plant of each profile once with each path (step, step_schedule, the right-hand
    side, the disturbance); returns the seconds taken."""
    import hexapod_kinematics as hk

    from .disturbance import DisturbanceSpec, make_disturbance
    from .params import load_profile
    from .plant import HexapodPlant

    t0 = time.perf_counter()
    geom, inertia = hk.Geometry(), hk.PlatformInertia()
    for profile in ("paper", "realistic"):
        for flows in (False, True):
            pl = HexapodPlant(geom, inertia, load_profile(profile), DisturbanceSpec(kind="payload_step", mass_kg=1.0),
                              track_flows=flows)
            pl.step(np.full(6, 0.1))
            pl.step_schedule([(0.0, np.zeros(6)), (0.001, np.full(6, 0.1))])
            pl.measure()
            pl.truth()
            pl.plant_rhs(0.0, pl.state, np.zeros(6))
            pl.diagnostics()
            pl.static_leg_force(geom.neutral_pose)
    make_disturbance(DisturbanceSpec(kind="random", std_n=1.0))(0.0)
    return time.perf_counter() - t0
