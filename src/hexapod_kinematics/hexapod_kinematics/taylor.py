"""Exact time derivatives of the leg lengths by Taylor-mode propagation.

Given the pose and its first three time derivatives, the leg lengths' derivatives
follow by propagating *truncated power series* through the inverse kinematics
``q_i = |p + R(psi) b_i - a_i|``. A series ``f(t0 + h) = sum_k f_k h^k`` is held as
its normalized Taylor coefficients ``f_k = f^(k)(t0) / k!``, truncated at order
``K = 3``. Each step is exact to that order (no finite differences anywhere):

1. ``sin``/``cos`` of each Euler angle ``a(t)``, from ``s' = a' c``, ``c' = -a' s``:
   ``s_k = (1/k) sum_{j=1..k} j a_j c_{k-j}``, ``c_k = -(1/k) sum_{j=1..k} j a_j s_{k-j}``.
2. ``R = Rz Ry Rx`` as a 3x3 matrix of series: each entry is a sum of products of
   the sin/cos series (Cauchy products ``(fg)_k = sum_j f_j g_{k-j}``).
3. ``l_i = p + R b_i - a_i`` per leg; ``d_i = l_i . l_i`` by self-convolution.
4. ``q_i = sqrt(d_i)``: ``q_0 = sqrt(d_0)``,
   ``q_k = (d_k - sum_{j=1..k-1} q_j q_{k-j}) / (2 q_0)``.

The propagation is the compiled kernels ``rotation_series``, ``leg_series`` and
``leg_derivatives`` of :mod:`hexapod_kinematics.kernels`; the functions here check
shapes and call them.

``J'(X, X') X'`` (the plant needs it: ``q'' = J X'' + J' X'``) is the second
derivative at ``X'' = 0``: :func:`leg_jdot_xdot`, from the closed form of
``kernels.leg_kinematics`` (an independent derivation the tests compare with the
series).
"""

from __future__ import annotations

import numpy as np

from . import kernels as _k
from .geometry import Geometry
from .kinematics import _vec6

__all__ = ["leg_series", "leg_derivatives", "leg_jdot_xdot", "rotation_series", "MAX_ORDER"]

#: Highest derivative order propagated.
MAX_ORDER = _k.SERIES_ORDER


def rotation_series(psi_coeffs) -> np.ndarray:
    """Series coefficients of ``R = Rz Ry Rx``.

    Parameters
    ----------
    psi_coeffs : array_like, shape (4, 3)
        ``psi_coeffs[k] = psi^(k)(t0) / k!`` for ``[psi_x, psi_y, psi_z]`` (rad/s^k).

    Returns
    -------
    R_coeffs : ndarray, shape (4, 3, 3)
        ``R_coeffs[k] = R^(k)(t0) / k!``.
    """
    c = np.array(psi_coeffs, dtype=np.float64)
    if c.shape != (4, 3):
        raise ValueError(f"psi_coeffs must have shape (4, 3), got {c.shape}")
    R = np.empty((4, 3, 3))
    _k.rotation_series(c, R)
    return R


def leg_series(geom: Geometry, X_coeffs) -> np.ndarray:
    """Normalized Taylor coefficients of the leg lengths.

    Parameters
    ----------
    geom : Geometry
    X_coeffs : array_like, shape (K + 1, 6), 1 <= K + 1 <= 4
        ``X_coeffs[k] = X^(k)(t0) / k!`` (m or rad, per s^k).

    Returns
    -------
    q_coeffs : ndarray, shape (K + 1, 6)
        ``q_coeffs[k] = q^(k)(t0) / k!`` (m per s^k), one column per leg. Truncation
        is exact: coefficient ``k`` depends only on ``X_coeffs[:k + 1]``.
    """
    Xc = np.asarray(X_coeffs, dtype=np.float64)  # copied into X4 below
    if Xc.ndim != 2 or Xc.shape[1] != 6 or not 1 <= Xc.shape[0] <= MAX_ORDER + 1:
        raise ValueError(f"X_coeffs must have shape (K+1, 6) with K+1 in 1..4, got {Xc.shape}")
    n = Xc.shape[0]
    # Zero-padding is exact: higher coefficients cannot affect lower ones.
    X4 = np.zeros((MAX_ORDER + 1, 6))
    X4[:n] = Xc
    A, B = geom._kernel[:2]
    q = np.empty((MAX_ORDER + 1, 6))
    _k.leg_series(A, B, X4, q)
    return q[:n].copy()


def leg_derivatives(geom: Geometry, X, Xd, Xdd, Xddd):
    """Leg lengths and their first three time derivatives, exactly.

    Parameters
    ----------
    geom : Geometry
    X, Xd, Xdd, Xddd : array_like, shape (6,)
        Pose (m, rad) and its time derivatives (per s, s^2, s^3); the angle entries
        are Euler angles and their rates (not angular velocity).

    Returns
    -------
    q, qd, qdd, qddd : ndarray, shape (6,) each
        Leg lengths (m) and their derivatives (m/s, m/s^2, m/s^3).
    """
    X, Xd = _vec6(X), _vec6(Xd, "Xd")
    Xdd, Xddd = _vec6(Xdd, "Xdd"), _vec6(Xddd, "Xddd")
    A, B = geom._kernel[:2]
    q, qd, qdd, qddd = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    _k.leg_derivatives(A, B, X, Xd, Xdd, Xddd, q, qd, qdd, qddd)
    return q, qd, qdd, qddd


def leg_jdot_xdot(geom: Geometry, X, Xd):
    """``q``, ``q' = J X'`` and the velocity-product term ``J'(X, X') X'``.

    Parameters
    ----------
    geom : Geometry
    X, Xd : array_like, shape (6,)
        Pose (m, rad) and its rate (m/s, rad/s).

    Returns
    -------
    q, qd, jdot_xd : ndarray, shape (6,) each
        ``jdot_xd`` (m/s^2) is ``q''`` at ``X'' = 0``, so ``q'' = J X'' + jdot_xd``.
    """
    X, Xd = _vec6(X), _vec6(Xd, "Xd")
    A, B = geom._kernel[:2]
    q, qd, jdxd, J = np.empty(6), np.empty(6), np.empty(6), np.empty((6, 6))
    _k.leg_kinematics(A, B, X, Xd, q, qd, J, jdxd)
    return q, qd, jdxd
