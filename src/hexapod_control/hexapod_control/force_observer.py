"""Force observer (3) used by NCFO: ``F_d_hat = (J_f^T)^-1 (M X'' + V X' + G)``.

``tau_r`` (the external load on the platform) is omitted on purpose, as in the paper:
under an unknown external load the observed leg force is wrong, which is why NCFO
degrades once the disturbance (43) starts while NCFS (load cells) does not.

Signals: the pose ``X`` by forward kinematics of ``q = q0 + x_L`` (warm-started at
the previous pose), ``X' = J^-1 q'`` and ``X'' = J^-1 (q'' - J' X')`` with ``J' X'`` the
leg acceleration at ``X'' = 0``.  ``J_f = J`` in these coordinates.

The leg acceleration ``q''`` itself is not measured.  :meth:`ForceObserver.from_pressures`
closes the algebraic loop between the observer and the piston force balance (2),
``q'' = a_p - F/m`` with ``a_p = (A1 P1 - A2 P2)/m``: with ``q'' = J X'' + J'X'`` in (3),

    (M + m J^T J) X'' = m J^T (a_p - J'X') - (V X' + G),   F = m (a_p - J'X' - J X''),

a symmetric positive definite 6x6 solve, so ``F_d_hat`` and ``q''`` are mutually
consistent at the same sample, with no one-step delay.  :meth:`ForceObserver.from_legs`
takes ``q''`` from elsewhere, and :meth:`ForceObserver.estimate` is eq. (3) itself.
The arithmetic is :func:`hexapod_control.kernels.observer_from_pressures` and its
neighbours, on :mod:`hexapod_kinematics.kernels`; the forward kinematics is
:func:`hexapod_control.kernels.observer_pose` (the compiled
:func:`hexapod_kinematics.kernels.fk_solve` with its factorization kept between solves,
as :class:`hexapod_kinematics.ForwardKinematicsSolver` does), called inside NCFO's step
kernel.  The observer's parameters, last pose and FK workspace are one array,
:attr:`ForceObserver.kernel_state`.

``inertia`` is a ``hexapod_kinematics.PlatformInertia`` (``mass_kg``,
``inertia_diag_kg_m2``, ``gravity_m_s2``).
"""
from __future__ import annotations

import numpy as np

from . import _validation as _v
from . import kernels as _k
from .hydraulics import HydraulicConstants


class ForceObserver:
    """Leg forces from platform motion, eq. (3), shape (6,) in N.

    Parameters
    ----------
    geometry : hexapod_kinematics.Geometry
    inertia : hexapod_kinematics.PlatformInertia
        Platform mass (kg), principal moments (kg m^2) and gravity (m/s^2).
    hydraulics : HydraulicConstants
        For ``A1``, ``A2``, ``m`` in :meth:`from_pressures`.
    fk_tol_m : float
        Forward-kinematics residual tolerance (m).
    fk_max_iter : int

    Attributes
    ----------
    pose : ndarray, shape (6,)
        Last pose used (m, rad); the warm start of the next FK (a copy).
    fk_ok : bool
        False if the last FK failed; the previous good pose was used instead.
    fk_status : int
        Status of the last FK (``hexapod_kinematics.kernels.FK_*``, 0 = converged).
    kernel_state : ndarray, shape (OBS_ROWS, 6)
        The kernels' observer state (rows ``hexapod_control.kernels.O_*``): platform
        mass, gravity, principal moments, ``q0``, the joints, the last good pose and the
        FK workspace; updated in place by the kernels.
    hydraulics_vector : ndarray, shape (8,)
        :meth:`HydraulicConstants.vector` of ``hydraulics``.
    """

    def __init__(self, geometry, inertia, hydraulics: HydraulicConstants,
                 fk_tol_m: float = 1e-10, fk_max_iter: int = 20) -> None:
        from hexapod_kinematics import kernels as kk

        self.geometry, self.inertia, self.hydraulics = geometry, inertia, hydraulics
        self.fk_tol_m, self.fk_max_iter = float(fk_tol_m), int(fk_max_iter)
        if not 0.0 < self.fk_tol_m < np.inf:
            raise ValueError(f"fk_tol_m must be finite and > 0, got {fk_tol_m!r}")
        if self.fk_max_iter < 0:
            raise ValueError(f"fk_max_iter must be >= 0, got {fk_max_iter!r}")
        A, B, q_min, q_max = geometry._kernel       # the kinematics kernels' joints and leg-length range
        st = np.zeros((_k.OBS_ROWS, 6))
        st[_k.O_PRM] = (float(inertia.mass_kg), float(inertia.gravity_m_s2),
                        *np.asarray(inertia.inertia_diag_kg_m2, dtype=float).reshape(3), float(geometry.q0_m))
        st[_k.O_A:_k.O_A + 3] = A.reshape(3, 6)
        st[_k.O_B:_k.O_B + 3] = B.reshape(3, 6)
        kk.fk_workspace(A, B, q_min, q_max, self.fk_tol_m, self.fk_max_iter, st[_k.O_FKW:])
        self.kernel_state = st
        self.hydraulics_vector = hydraulics.vector()
        self.reset()

    @property
    def pose(self) -> np.ndarray:
        return self.kernel_state[_k.O_POSE].copy()

    @property
    def fk_ok(self) -> bool:
        return bool(self.kernel_state[_k.O_FK, 0] != 0.0)

    @property
    def fk_status(self) -> int:
        return int(self.kernel_state[_k.O_FK, 1])

    def reset(self, x_L0=None) -> None:
        """Warm start at the neutral pose (no stored factorization), then solve FK for
        ``x_L0`` if given (m, (6,))."""
        from hexapod_kinematics import kernels as kk

        st = self.kernel_state
        st[_k.O_POSE] = self.geometry.neutral_pose
        st[_k.O_FK] = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        st[_k.O_FKW + kk.W_STATE] = 0.0
        if x_L0 is not None:
            self.pose_from_strokes(x_L0)

    def pose_from_strokes(self, x_L) -> np.ndarray:
        """Pose (6,) from strokes (m) by warm-started FK (:func:`hexapod_control.kernels.observer_pose`,
        as in NCFO's step); keeps the last pose on failure (:attr:`fk_ok` False)."""
        _k.observer_pose(self.kernel_state, np.array(x_L, dtype=float).reshape(6))
        return self.pose

    @staticmethod
    def _check(ok: bool) -> None:
        if not ok:
            raise np.linalg.LinAlgError("singular leg Jacobian")

    def estimate(self, X, Xd, Xdd) -> np.ndarray:
        """Eq. (3): ``(J_f^T)^-1 (M X'' + V X' + G)`` (N, (6,)) at pose ``X`` with rates.

        Raises ``numpy.linalg.LinAlgError`` at a singular Jacobian."""
        F = np.empty(6)
        self._check(_k.observer_estimate(self.kernel_state, _v.legs(X), _v.legs(Xd), _v.legs(Xdd), F))
        return F

    def from_legs(self, x_L, x_L_d, x_L_dd) -> np.ndarray:
        """``F_d_hat`` (N, (6,)) from stroke (m), its rate (m/s) and acceleration (m/s^2)."""
        X = self.pose_from_strokes(x_L)
        F = np.empty(6)
        self._check(_k.observer_from_legs(self.kernel_state, _v.legs(X), _v.legs(x_L_d), _v.legs(x_L_dd), F))
        return F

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
        X = self.pose_from_strokes(x_L)
        F, acc = np.empty(6), np.empty(6)
        self._check(_k.observer_from_pressures(self.kernel_state, self.hydraulics_vector, _v.legs(X),
                                               _v.legs(x_L_d), _v.legs(P1), _v.legs(P2), F, acc))
        return F, acc
