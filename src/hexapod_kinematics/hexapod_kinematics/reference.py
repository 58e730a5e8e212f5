"""Leg references from Cartesian setpoints, and pose estimates from leg lengths.

The stateful bits that the kinematics node needs, kept free of ROS so they are tested
as plain math:

* :class:`LegReferenceGenerator`: setpoint (X and three derivatives) -> stroke
  reference x_Ld and its exact derivatives to jerk; refuses non-finite or unreachable
  setpoints and holds the last valid reference (with zero derivatives: a held
  position, not a frozen motion).
* :class:`PoseEstimator`: measured strokes -> forward-kinematics pose, warm-started
  from the previous solution; a failed solve is reported, never published as a pose.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import Geometry
from .kinematics import FKResult, ForwardKinematicsSolver
from .taylor import leg_derivatives


@dataclass(frozen=True)
class LegReferenceResult:
    """One step of :class:`LegReferenceGenerator`.

    Attributes
    ----------
    length_m, stroke_m, velocity_m_s, acceleration_m_s2, jerk_m_s3 : ndarray, shape (6,)
        q_d, x_Ld = q_d - q0, and x_Ld', x_Ld'', x_Ld'''.
    accepted : bool
        False when the setpoint was refused and the last valid reference is held.
    reason : str
        Why it was refused ('' when accepted).
    """

    length_m: np.ndarray
    stroke_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    jerk_m_s3: np.ndarray
    accepted: bool
    reason: str = ''


class LegReferenceGenerator:
    """Exact leg references with a reachability check and hold-last-valid.

    Parameters
    ----------
    geom : Geometry
    stroke_margin_m : float
        A setpoint is refused if any leg's stroke is within this margin of an end stop
        (0 or L). Must be in [0, L/2).
    """

    def __init__(self, geom: Geometry, stroke_margin_m: float = 0.01):
        self.geom = geom
        self.set_margin(stroke_margin_m)
        q_n = np.full(6, geom.neutral_leg_length_m)
        zero = np.zeros(6)
        # Before any valid setpoint, hold the neutral pose (mid-stroke).
        self._held = LegReferenceResult(q_n, q_n - geom.q0_m, zero, zero, zero, False,
                                        'no valid setpoint yet')

    def set_margin(self, stroke_margin_m: float) -> None:
        m = float(stroke_margin_m)
        if not (np.isfinite(m) and 0.0 <= m < 0.5 * self.geom.stroke_m):
            raise ValueError(f'stroke_margin_m must be in [0, {0.5 * self.geom.stroke_m}) m, got {stroke_margin_m!r}')
        self.stroke_margin_m = m

    def check(self, X, Xd, Xdd, Xddd) -> str:
        """Reason the setpoint is unusable, or '' if it is fine."""
        for name, v in (('pose', X), ('velocity', Xd), ('acceleration', Xdd), ('jerk', Xddd)):
            a = np.asarray(v, dtype=float)
            if a.shape != (6,):
                return f'{name} has shape {a.shape}, expected (6,)'
            if not np.all(np.isfinite(a)):
                return f'{name} is not finite: {a.tolist()}'
        return ''

    def update(self, X, Xd, Xdd, Xddd) -> LegReferenceResult:
        """Reference for one setpoint; refused setpoints return the held reference."""
        reason = self.check(X, Xd, Xdd, Xddd)
        if not reason:
            q, qd, qdd, qddd = leg_derivatives(self.geom, X, Xd, Xdd, Xddd)
            x = q - self.geom.q0_m
            lo, hi = self.stroke_margin_m, self.geom.stroke_m - self.stroke_margin_m
            bad = np.flatnonzero((x < lo) | (x > hi) | ~np.isfinite(x))
            if bad.size:
                reason = (f'unreachable: leg(s) {bad.tolist()} stroke '
                          f'{np.round(x[bad], 4).tolist()} m outside [{lo:.3f}, {hi:.3f}] m')
            else:
                self._held = LegReferenceResult(q, x, np.zeros(6), np.zeros(6), np.zeros(6),
                                                False, '')
                return LegReferenceResult(q, x, qd, qdd, qddd, True, '')
        h = self._held
        return LegReferenceResult(h.length_m, h.stroke_m, h.velocity_m_s,
                                  h.acceleration_m_s2, h.jerk_m_s3, False, reason)


class PoseEstimator:
    """Forward kinematics of measured strokes, warm-started from the last solution.

    Parameters
    ----------
    geom : Geometry
    tol_m : float
        Newton tolerance on max |IK(X) - q| (m).
    max_iter : int
        Newton iteration cap per solve.
    """

    def __init__(self, geom: Geometry, tol_m: float = 1e-10, max_iter: int = 20):
        if not (np.isfinite(tol_m) and tol_m > 0):
            raise ValueError(f'fk tol_m must be > 0, got {tol_m!r}')
        if int(max_iter) < 1:
            raise ValueError(f'fk max_iter must be >= 1, got {max_iter!r}')
        self.geom = geom
        self.tol_m = float(tol_m)
        self.max_iter = int(max_iter)
        # The stateful solver keeps the last Jacobian factorization: along a 500 Hz
        # stream most solves need no new factorization (scripts/bench.sh kinematics).
        self._solver = ForwardKinematicsSolver(geom, tol_m=self.tol_m, max_iter=self.max_iter)
        self._guess = geom.neutral_pose.copy()

    def update(self, stroke_m) -> FKResult:
        q = np.asarray(stroke_m, dtype=float) + self.geom.q0_m
        res = self._solver.solve(q, self._guess)
        if res.success:
            # Only a converged pose may seed the next solve; after a failure the last
            # good pose is the best guess we have.
            self._guess = res.pose.copy()
        return res
