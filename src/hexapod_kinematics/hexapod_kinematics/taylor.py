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
3. ``R b_i`` for all six legs at once as one batched matrix product of the
   coefficient matrices ``R_k`` (shape (4, 3, 3)) with the constant joints;
   ``l_i = p + R b_i - a_i``; ``d_i = l_i . l_i`` by self-convolution.
4. ``q_i = sqrt(d_i)``: ``q_0 = sqrt(d_0)``,
   ``q_k = (d_k - sum_{j=1..k-1} q_j q_{k-j}) / (2 q_0)``.

Steps 1-2 involve only three angles and run on Python floats (numpy's ~1 us per-call
overhead would dominate on scalars); steps 3-4 are vectorized over the legs, about
ten numpy calls. Measured about 50 us per call on the 2-core development
machine (2.5 % of a 2 ms control period).

``J'(X, X') X'`` (the plant needs it: ``q'' = J X'' + J' X'``) is the second
derivative at ``X'' = 0``: :func:`leg_jdot_xdot`.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import Geometry

__all__ = ["leg_series", "leg_derivatives", "leg_jdot_xdot", "rotation_series", "MAX_ORDER"]

#: Highest derivative order propagated.
MAX_ORDER = 3


def _mul(a, b):
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return (
        a0 * b0,
        a0 * b1 + a1 * b0,
        a0 * b2 + a1 * b1 + a2 * b0,
        a0 * b3 + a1 * b2 + a2 * b1 + a3 * b0,
    )


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3])


def _sin_cos(a0, a1, a2, a3):
    s0 = math.sin(a0)
    c0 = math.cos(a0)
    s1 = a1 * c0
    c1 = -a1 * s0
    s2 = 0.5 * (a1 * c1 + 2.0 * a2 * c0)
    c2 = -0.5 * (a1 * s1 + 2.0 * a2 * s0)
    s3 = (a1 * c2 + 2.0 * a2 * c1 + 3.0 * a3 * c0) / 3.0
    c3 = -(a1 * s2 + 2.0 * a2 * s1 + 3.0 * a3 * s0) / 3.0
    return (s0, s1, s2, s3), (c0, c1, c2, c3)


def rotation_series(psi_coeffs):
    """Series coefficients of ``R = Rz Ry Rx``.

    Parameters
    ----------
    psi_coeffs : sequence of 4 sequences of 3 floats
        ``psi_coeffs[k] = psi^(k)(t0) / k!`` for ``[psi_x, psi_y, psi_z]`` (rad/s^k).

    Returns
    -------
    R_coeffs : ndarray, shape (4, 3, 3)
        ``R_coeffs[k] = R^(k)(t0) / k!``.
    """
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = psi_coeffs
    sx, cx = _sin_cos(x0, x1, x2, x3)
    sy, cy = _sin_cos(y0, y1, y2, y3)
    sz, cz = _sin_cos(z0, z1, z2, z3)
    czsy = _mul(cz, sy)
    szsy = _mul(sz, sy)
    entries = (
        _mul(cz, cy), _sub(_mul(czsy, sx), _mul(sz, cx)), _add(_mul(czsy, cx), _mul(sz, sx)),
        _mul(sz, cy), _add(_mul(szsy, sx), _mul(cz, cx)), _sub(_mul(szsy, cx), _mul(cz, sx)),
        (-sy[0], -sy[1], -sy[2], -sy[3]), _mul(cy, sx), _mul(cy, cx),
    )
    # entries[e][k] -> R[k].flat[e]
    return np.array(entries).T.reshape(4, 3, 3)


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
    Xc = np.asarray(X_coeffs, dtype=float)
    if Xc.ndim != 2 or Xc.shape[1] != 6 or not 1 <= Xc.shape[0] <= MAX_ORDER + 1:
        raise ValueError(f"X_coeffs must have shape (K+1, 6) with K+1 in 1..4, got {Xc.shape}")
    n = Xc.shape[0]
    if n < MAX_ORDER + 1:
        # Zero-padding is exact: unknown higher coefficients cannot affect lower ones.
        Xc = np.concatenate((Xc, np.zeros((MAX_ORDER + 1 - n, 6))))
    return _leg_series4(geom, Xc)[:n]


def _leg_series4(geom: Geometry, Xc: np.ndarray) -> np.ndarray:
    Rk = rotation_series(Xc[:, 3:6].tolist())
    l = Rk @ geom.platform_joints_m.T  # (4, 3, 6): R_k b_i
    l += Xc[:, 0:3, None]
    l[0] -= geom.base_joints_m.T
    # P[i, j, leg] = l_i . l_j, flattened to 16 rows; d_k = sum_{i+j=k} P[i, j]
    # (self-convolution) via a constant selector matrix: one call instead of ten.
    d = _ANTIDIAG @ np.einsum("ixn,jxn->ijn", l, l).reshape(16, 6)
    q = np.empty((4, 6))
    q0 = np.sqrt(d[0], out=q[0])
    h = 0.5 / q0
    q1 = np.multiply(d[1], h, out=q[1])
    q2 = np.multiply(d[2] - q1 * q1, h, out=q[2])
    np.multiply(d[3] - 2.0 * q1 * q2, h, out=q[3])
    return q


_ANTIDIAG = np.zeros((4, 16))
for _i in range(4):
    for _j in range(4 - _i):
        _ANTIDIAG[_i + _j, 4 * _i + _j] = 1.0
del _i, _j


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
    Xc = np.empty((4, 6))
    Xc[0] = X
    Xc[1] = Xd
    Xc[2] = Xdd
    Xc[3] = Xddd
    Xc[2] *= 0.5
    Xc[3] *= 1.0 / 6.0
    qc = _leg_series4(geom, Xc)
    return qc[0], qc[1], 2.0 * qc[2], 6.0 * qc[3]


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
    Xc = np.zeros((4, 6))
    Xc[0] = X
    Xc[1] = Xd
    qc = _leg_series4(geom, Xc)
    return qc[0], qc[1], 2.0 * qc[2]
