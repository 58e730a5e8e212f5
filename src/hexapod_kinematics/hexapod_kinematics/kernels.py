"""Compiled kinematics and rigid-body kernels of the 6-6 Stewart platform (numba).

The single implementation of the platform's math; the public functions of
:mod:`hexapod_kinematics.kinematics`, :mod:`hexapod_kinematics.taylor` and
:mod:`hexapod_kinematics.dynamics`, the plant and the controllers all call these.
Conventions are DESIGN.md's: pose ``X = [x, y, z, psi_x, psi_y, psi_z]``,
``R = Rz(psi_z) Ry(psi_y) Rx(psi_x)``, ``X'`` the Euler-angle rates, leg ``i`` from
base joint ``a_i`` (row ``i`` of ``A``, (6, 3), m, frame {B}) to platform joint ``b_i``
(row ``i`` of ``B``, (6, 3), m, frame {P}).

Kernels take and fill float64 arrays (outputs are the last arguments) so the callers
own the memory; loops run over the six legs. Body angular velocity
``w_b = Q_b(psi) psi'`` with ``Q_b = [[1, 0, -sy], [0, cx, sx cy], [0, -sx, cx cy]]``;
world angular velocity ``w = R w_b = Q psi'``, ``Q = [Rz Ry e_x, Rz e_y, e_z]``.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import njit


@njit
def rotation(px, py, pz, R):
    """Fill ``R`` (3, 3) with ``Rz(pz) Ry(py) Rx(px)`` (rad)."""
    ca, sa = math.cos(px), math.sin(px)
    cb, sb = math.cos(py), math.sin(py)
    cc, sc = math.cos(pz), math.sin(pz)
    R[0, 0] = cc * cb
    R[0, 1] = cc * sb * sa - sc * ca
    R[0, 2] = cc * sb * ca + sc * sa
    R[1, 0] = sc * cb
    R[1, 1] = sc * sb * sa + cc * ca
    R[1, 2] = sc * sb * ca - cc * sa
    R[2, 0] = -sb
    R[2, 1] = cb * sa
    R[2, 2] = cb * ca


@njit
def leg_lengths(A, B, X, q):
    """Inverse kinematics: fill ``q`` (6,) with ``|p + R b_i - a_i|`` (m)."""
    R = np.empty((3, 3))
    rotation(X[3], X[4], X[5], R)
    for i in range(6):
        s = 0.0
        for k in range(3):
            lk = X[k] + R[k, 0] * B[i, 0] + R[k, 1] * B[i, 1] + R[k, 2] * B[i, 2] - A[i, k]
            s += lk * lk
        q[i] = math.sqrt(s)


@njit
def leg_kinematics(A, B, X, Xd, q, qd, J, qdd_bias):
    """Leg lengths, rates, Jacobian and ``J' X'`` at pose ``X`` moving at ``X'``.

    Fills ``q`` (6,) m, ``qd`` (6,) m/s (``= J X'``), ``J`` (6, 6) with ``q' = J X'``
    (row i: ``[l_i / q_i, (Q^T (r_i x l_i)) / q_i]``) and ``qdd_bias`` (6,) m/s^2, the
    leg accelerations at ``X'' = 0`` (so ``q'' = J X'' + qdd_bias``).
    """
    ca, sa = math.cos(X[3]), math.sin(X[3])
    cb, sb = math.cos(X[4]), math.sin(X[4])
    cc, sc = math.cos(X[5]), math.sin(X[5])
    R = np.empty((3, 3))
    rotation(X[3], X[4], X[5], R)
    ad, bd, cd = Xd[3], Xd[4], Xd[5]
    # body angular velocity w_b = Q_b psi' and its derivative at psi'' = 0
    wbx = ad - sb * cd
    wby = ca * bd + sa * cb * cd
    wbz = -sa * bd + ca * cb * cd
    wdx = -cb * bd * cd
    wdy = -sa * ad * bd + (ca * cb * ad - sa * sb * bd) * cd
    wdz = -ca * ad * bd + (-sa * cb * ad - ca * sb * bd) * cd
    w0 = R[0, 0] * wbx + R[0, 1] * wby + R[0, 2] * wbz
    w1 = R[1, 0] * wbx + R[1, 1] * wby + R[1, 2] * wbz
    w2 = R[2, 0] * wbx + R[2, 1] * wby + R[2, 2] * wbz
    a0 = R[0, 0] * wdx + R[0, 1] * wdy + R[0, 2] * wdz
    a1 = R[1, 0] * wdx + R[1, 1] * wdy + R[1, 2] * wdz
    a2 = R[2, 0] * wdx + R[2, 1] * wdy + R[2, 2] * wdz
    # columns of Q: Q1 = Rz Ry e_x = [cc cb, sc cb, -sb], Q2 = Rz e_y = [-sc, cc, 0], Q3 = e_z
    u0, u1 = cc * cb, sc * cb
    for i in range(6):
        bx, by, bz = B[i, 0], B[i, 1], B[i, 2]
        rx = R[0, 0] * bx + R[0, 1] * by + R[0, 2] * bz
        ry = R[1, 0] * bx + R[1, 1] * by + R[1, 2] * bz
        rz = R[2, 0] * bx + R[2, 1] * by + R[2, 2] * bz
        lx = X[0] + rx - A[i, 0]
        ly = X[1] + ry - A[i, 1]
        lz = X[2] + rz - A[i, 2]
        vx = w1 * rz - w2 * ry          # w x r
        vy = w2 * rx - w0 * rz
        vz = w0 * ry - w1 * rx
        ldx = Xd[0] + vx
        ldy = Xd[1] + vy
        ldz = Xd[2] + vz
        cx = ry * lz - rz * ly          # r x l
        cy = rz * lx - rx * lz
        cz = rx * ly - ry * lx
        qi = math.sqrt(lx * lx + ly * ly + lz * lz)
        iq = 1.0 / qi
        qdi = (lx * ldx + ly * ldy + lz * ldz) * iq
        q[i] = qi
        qd[i] = qdi
        # l . l''(X''=0) = alpha . (r x l) + w . ((w x r) x l); q'' = (l . l'' + |l'|^2 - q'^2) / q
        qdd_bias[i] = (a0 * cx + a1 * cy + a2 * cz + w0 * (vy * lz - vz * ly) + w1 * (vz * lx - vx * lz)
                       + w2 * (vx * ly - vy * lx) + ldx * ldx + ldy * ldy + ldz * ldz - qdi * qdi) * iq
        J[i, 0] = lx * iq
        J[i, 1] = ly * iq
        J[i, 2] = lz * iq
        J[i, 3] = (u0 * cx + u1 * cy - sb * cz) * iq
        J[i, 4] = (cc * cy - sc * cx) * iq
        J[i, 5] = cz * iq


@njit
def mass_matrix(mass_kg, inertia_diag, X, M):
    """Fill ``M`` (6, 6) with ``blockdiag(m I3, Q_b^T diag(I) Q_b)`` (kg, kg m^2)."""
    I1, I2, I3 = inertia_diag[0], inertia_diag[1], inertia_diag[2]
    ca, sa = math.cos(X[3]), math.sin(X[3])
    cb, sb = math.cos(X[4]), math.sin(X[4])
    for i in range(6):
        for j in range(6):
            M[i, j] = 0.0
    M[0, 0] = M[1, 1] = M[2, 2] = mass_kg
    M[3, 3] = I1
    M[3, 5] = M[5, 3] = -I1 * sb
    M[4, 4] = I2 * ca * ca + I3 * sa * sa
    M[4, 5] = M[5, 4] = (I2 - I3) * ca * sa * cb
    M[5, 5] = I1 * sb * sb + (I2 * sa * sa + I3 * ca * ca) * cb * cb


@njit
def bias_force(mass_kg, gravity_m_s2, inertia_diag, X, Xd, out):
    """Fill ``out`` (6,) with ``V(X, X') X' + G`` (N, N m), the Newton-Euler form
    ``[0, 0, m g, Q_b^T (I w_b' + w_b x I w_b)]`` with ``w_b'`` at ``X'' = 0``."""
    I1, I2, I3 = inertia_diag[0], inertia_diag[1], inertia_diag[2]
    ca, sa = math.cos(X[3]), math.sin(X[3])
    cb, sb = math.cos(X[4]), math.sin(X[4])
    ad, bd, cd = Xd[3], Xd[4], Xd[5]
    wbx = ad - sb * cd
    wby = ca * bd + sa * cb * cd
    wbz = -sa * bd + ca * cb * cd
    wdx = -cb * bd * cd
    wdy = -sa * ad * bd + (ca * cb * ad - sa * sb * bd) * cd
    wdz = -ca * ad * bd + (-sa * cb * ad - ca * sb * bd) * cd
    tx = I1 * wdx + (I3 - I2) * wby * wbz
    ty = I2 * wdy + (I1 - I3) * wbz * wbx
    tz = I3 * wdz + (I2 - I1) * wbx * wby
    out[0] = 0.0
    out[1] = 0.0
    out[2] = mass_kg * gravity_m_s2
    out[3] = tx
    out[4] = ca * ty - sa * tz
    out[5] = -sb * tx + sa * cb * ty + ca * cb * tz


@njit
def cholesky_solve(M, b, x):
    """Solve ``M x = b`` for symmetric positive definite ``M`` (n, n); ``M`` is overwritten
    by its lower Cholesky factor. Returns False (``x`` untouched) if ``M`` is not positive
    definite."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= M[i, k] * x[k]
        x[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= M[k, i] * x[k]
        x[i] = s / M[i, i]
    return True
