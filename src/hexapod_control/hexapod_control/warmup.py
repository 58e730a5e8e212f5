"""Compile (or load from numba's cache) and run every controller kernel once.

For the controller node's ``hexapod_ros.spin.run(..., warm_up=warm_up)``, as the plant's
and kinematics' nodes do; each controller also warms its own kernels when it is built.
"""
from __future__ import annotations

import time

import numpy as np


def warm_up() -> float:
    """Build one controller per law (each runs its step, reset and hand-over kernels on a
    scratch state) and call the public law functions once; returns the seconds taken."""
    import hexapod_kinematics as hk

    from .interface import LegReference
    from .mode_switch import build_controllers
    from .params import ControllerConfig
    from .sliding_mode import adaptation_step, sliding_mode_law

    t0 = time.perf_counter()
    cfg = ControllerConfig()
    build_controllers(cfg, hk.Geometry(), hk.PlatformInertia())
    x = np.full(6, 0.25)
    law = sliding_mode_law(cfg.hydraulics, cfg.ncfs, np.tile(cfg.ncfs.adaptation.theta_hat0, (6, 1)), x, 0 * x,
                           0 * x, 1e6 + x, 0.9e6 + x, 0 * x, LegReference.hold(x))
    adaptation_step(np.tile(cfg.ncfs.adaptation.theta_hat0, (6, 1)), np.zeros((6, 4)), cfg.ncfs.adaptation, 0.002)
    del law
    from .controller_loop import reference_bounds, reference_violation   # the node's reference check
    from hexapod_kinematics.reference import LegRateLimits
    reference_violation(LegReference.hold(x), reference_bounds(0.5, LegRateLimits()))
    from .reentry import ReentryPath                  # the first resume after a safe state
    path = ReentryPath()
    path.start(0.0, x + 0.01, LegReference(x, 0.1 + 0 * x, 0 * x, 0 * x))
    path.apply(0.01, LegReference.hold(x))
    return time.perf_counter() - t0
