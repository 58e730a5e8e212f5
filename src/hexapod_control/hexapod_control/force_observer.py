"""Force observer (3) used by NCFO: ``F_d_hat = (J_f^T)^-1 (M X'' + V X' + G)``.

``tau_r`` (the external load on the platform) is omitted on purpose, as in the paper:
under an unknown external load the observed leg force is wrong, which is why NCFO
degrades once the disturbance (43) starts while NCFS (load cells) does not.

Signals: the pose ``X`` by forward kinematics of ``q = q0 + x_L`` (warm-started at
the previous pose), ``X' = J^-1 q'`` and ``X'' = J^-1 (q'' - J' X')`` with ``J' X'`` the
leg acceleration at ``X'' = 0`` (``hexapod_kinematics.leg_jdot_xdot``).

The leg acceleration ``q''`` itself is not measured.  :meth:`ForceObserver.from_pressures`
closes the algebraic loop between the observer and the piston force balance (2),
``q'' = a_p - F/m`` with ``a_p = (A1 P1 - A2 P2)/m``: substituting in (3),

    (I + K/m) F = K (a_p - J'X') + J_f^-T (V X' + G),   K = J_f^-T M J^-1,

a 6x6 linear solve, so ``F_d_hat`` and ``q''`` are mutually consistent at the same
sample, with no one-step delay.  :meth:`ForceObserver.from_legs` takes ``q''`` from
elsewhere, and :meth:`ForceObserver.estimate` is eq. (3) itself.

``inertia`` is any object with ``mass_matrix(X)``, ``coriolis_matrix(X, Xd)`` and
``gravity_vector(X)`` (``hexapod_kinematics.PlatformInertia``).
"""
from __future__ import annotations

import numpy as np

from .hydraulics import HydraulicConstants


class ForceObserver:
    """Leg forces from platform motion, eq. (3), shape (6,) in N.

    Parameters
    ----------
    geometry : hexapod_kinematics.Geometry
    inertia : object
        Provides ``mass_matrix(X) (6,6)``, ``coriolis_matrix(X, Xd) (6,6)``,
        ``gravity_vector(X) (6,)`` in the generalized coordinates of ``docs/DESIGN.md``.
    hydraulics : HydraulicConstants
        For ``A1``, ``A2``, ``m`` in :meth:`from_pressures`.
    fk_tol_m : float
        Forward-kinematics residual tolerance (m).
    fk_max_iter : int

    Attributes
    ----------
    pose : ndarray, shape (6,)
        Last pose used (m, rad); the warm start of the next FK.
    fk_ok : bool
        False if the last FK failed; the previous good pose was used instead.
    """

    def __init__(self, geometry, inertia, hydraulics: HydraulicConstants,
                 fk_tol_m: float = 1e-10, fk_max_iter: int = 20) -> None:
        import hexapod_kinematics as hk

        self._hk = hk
        self.geometry, self.inertia, self.hydraulics = geometry, inertia, hydraulics
        self.fk_tol_m, self.fk_max_iter = float(fk_tol_m), int(fk_max_iter)
        self.pose = np.array(geometry.neutral_pose, dtype=float)
        self.fk_ok = True

    def reset(self, x_L0=None) -> None:
        """Warm start at the neutral pose, then solve FK for ``x_L0`` if given (m, (6,))."""
        self.pose = np.array(self.geometry.neutral_pose, dtype=float)
        self.fk_ok = True
        if x_L0 is not None:
            self.pose_from_strokes(x_L0)

    def pose_from_strokes(self, x_L) -> np.ndarray:
        """Pose (6,) from strokes by warm-started FK; keeps the last pose on failure."""
        q = self.geometry.q0_m + np.asarray(x_L, dtype=float)
        res = self._hk.forward_kinematics(self.geometry, q, self.pose, self.fk_tol_m, self.fk_max_iter)
        self.fk_ok = bool(res.success)
        if res.success:
            self.pose = np.array(res.pose, dtype=float)
        return self.pose.copy()

    def estimate(self, X, Xd, Xdd) -> np.ndarray:
        """Eq. (3): ``(J_f^T)^-1 (M X'' + V X' + G)`` (N, (6,)) at pose ``X`` with rates."""
        X, Xd, Xdd = (np.asarray(a, dtype=float) for a in (X, Xd, Xdd))
        Jf = self._hk.force_jacobian(self.geometry, X)
        rhs = (self.inertia.mass_matrix(X) @ Xdd + self.inertia.coriolis_matrix(X, Xd) @ Xd
               + self.inertia.gravity_vector(X))
        return np.linalg.solve(Jf.T, rhs)

    def _twist(self, x_L, x_L_d):
        X = self.pose_from_strokes(x_L)
        J = self._hk.leg_jacobian(self.geometry, X)
        Xd = np.linalg.solve(J, np.asarray(x_L_d, dtype=float))
        jdxd = self._hk.leg_jdot_xdot(self.geometry, X, Xd)[2]
        return X, Xd, J, jdxd

    def from_legs(self, x_L, x_L_d, x_L_dd) -> np.ndarray:
        """``F_d_hat`` (N, (6,)) from stroke (m), its rate (m/s) and acceleration (m/s^2)."""
        X, Xd, J, jdxd = self._twist(x_L, x_L_d)
        Xdd = np.linalg.solve(J, np.asarray(x_L_dd, dtype=float) - jdxd)
        return self.estimate(X, Xd, Xdd)

    def from_pressures(self, x_L, x_L_d, P1, P2) -> tuple[np.ndarray, np.ndarray]:
        """``F_d_hat`` and the consistent leg acceleration from pressures.

        Parameters
        ----------
        x_L, x_L_d : array_like, shape (6,)
            Stroke (m) and its rate (m/s).
        P1, P2 : array_like, shape (6,)
            Cap and rod pressures (Pa).

        Returns
        -------
        F_hat : ndarray, shape (6,)
            Observed leg force (N).
        x_L_dd : ndarray, shape (6,)
            ``(A1 P1 - A2 P2 - F_hat)/m`` (m/s^2).
        """
        hc = self.hydraulics
        m = hc.piston_mass_kg
        a_p = (hc.cap_area_m2 * np.asarray(P1, float) - hc.rod_area_m2 * np.asarray(P2, float)) / m
        X, Xd, J, jdxd = self._twist(x_L, x_L_d)
        Jf = self._hk.force_jacobian(self.geometry, X)
        M = self.inertia.mass_matrix(X)
        MJinv = np.linalg.solve(J.T, M.T).T                 # M J^-1
        K = np.linalg.solve(Jf.T, MJinv)                     # J_f^-T M J^-1
        b = np.linalg.solve(Jf.T, self.inertia.coriolis_matrix(X, Xd) @ Xd + self.inertia.gravity_vector(X))
        F = np.linalg.solve(np.eye(6) + K / m, K @ (a_p - jdxd) + b)
        return F, a_p - F / m
