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
    leg_lengths_r(A, B, X, np.empty((3, 3)), q)


@njit
def leg_lengths_r(A, B, X, R, q):
    """:func:`leg_lengths` with the rotation's scratch ``R`` (3, 3) supplied: in a loop
    the small allocation costs about as much as the arithmetic."""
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
    _leg_rows(A, B, X, Xd, math.cos(X[3]), math.sin(X[3]), math.cos(X[4]), math.sin(X[4]), math.cos(X[5]),
              math.sin(X[5]), q, qd, J, qdd_bias)


@njit
def _body_rates(ca, sa, cb, sb, Xd):
    """Body angular velocity ``w_b = Q_b psi'`` and its derivative at ``psi'' = 0``
    (rad/s, rad/s^2), from the cosines and sines of psi_x, psi_y and ``X'`` (6,)."""
    ad, bd, cd = Xd[3], Xd[4], Xd[5]
    return (ad - sb * cd, ca * bd + sa * cb * cd, -sa * bd + ca * cb * cd, -cb * bd * cd,
            -sa * ad * bd + (ca * cb * ad - sa * sb * bd) * cd, -ca * ad * bd + (-sa * cb * ad - ca * sb * bd) * cd)


@njit
def _leg_rows(A, B, X, Xd, ca, sa, cb, sb, cc, sc, q, qd, J, qdd_bias):
    """:func:`leg_kinematics` with the pose angles' cosines and sines given."""
    r00, r01, r02 = cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa
    r10, r11, r12 = sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa
    r20, r21, r22 = -sb, cb * sa, cb * ca
    wbx, wby, wbz, wdx, wdy, wdz = _body_rates(ca, sa, cb, sb, Xd)
    w0 = r00 * wbx + r01 * wby + r02 * wbz
    w1 = r10 * wbx + r11 * wby + r12 * wbz
    w2 = r20 * wbx + r21 * wby + r22 * wbz
    a0 = r00 * wdx + r01 * wdy + r02 * wdz
    a1 = r10 * wdx + r11 * wdy + r12 * wdz
    a2 = r20 * wdx + r21 * wdy + r22 * wdz
    # columns of Q: Q1 = Rz Ry e_x = [cc cb, sc cb, -sb], Q2 = Rz e_y = [-sc, cc, 0], Q3 = e_z
    u0, u1 = cc * cb, sc * cb
    for i in range(6):
        bx, by, bz = B[i, 0], B[i, 1], B[i, 2]
        rx = r00 * bx + r01 * by + r02 * bz
        ry = r10 * bx + r11 * by + r12 * bz
        rz = r20 * bx + r21 * by + r22 * bz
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
    _mass_rows(mass_kg, inertia_diag, math.cos(X[3]), math.sin(X[3]), math.cos(X[4]), math.sin(X[4]), M)


@njit
def _mass_rows(mass_kg, inertia_diag, ca, sa, cb, sb, M):
    """:func:`mass_matrix` with the cosines and sines of psi_x, psi_y given."""
    I1, I2, I3 = inertia_diag[0], inertia_diag[1], inertia_diag[2]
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
    _bias_rows(mass_kg, gravity_m_s2, inertia_diag, math.cos(X[3]), math.sin(X[3]), math.cos(X[4]),
               math.sin(X[4]), Xd, out)


@njit
def _bias_rows(mass_kg, gravity_m_s2, inertia_diag, ca, sa, cb, sb, Xd, out):
    """:func:`bias_force` with the cosines and sines of psi_x, psi_y given."""
    I1, I2, I3 = inertia_diag[0], inertia_diag[1], inertia_diag[2]
    wbx, wby, wbz, wdx, wdy, wdz = _body_rates(ca, sa, cb, sb, Xd)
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
def platform_terms(A, B, mass_kg, gravity_m_s2, inertia_diag, X, Xd, q, qd, J, qdd_bias, M, bias):
    """:func:`leg_kinematics`, :func:`mass_matrix` and :func:`bias_force` at one (X, X') in one
    call (the trigonometry shared): fills ``q``, ``qd``, ``J``, ``qdd_bias``, ``M``, ``bias``."""
    ca, sa = math.cos(X[3]), math.sin(X[3])
    cb, sb = math.cos(X[4]), math.sin(X[4])
    _leg_rows(A, B, X, Xd, ca, sa, cb, sb, math.cos(X[5]), math.sin(X[5]), q, qd, J, qdd_bias)
    _mass_rows(mass_kg, inertia_diag, ca, sa, cb, sb, M)
    _bias_rows(mass_kg, gravity_m_s2, inertia_diag, ca, sa, cb, sb, Xd, bias)


@njit
def piston_coupled_acceleration(J, qdd_bias, f, mass_kg, M, bias, Xdd, qdd):
    """The platform's ``X''`` with a piston of mass ``m`` moving with each leg.

    Solves ``(M + m J^T J) X'' = J^T (f - m J'X') - (V X' + G)`` (Cholesky) and fills
    ``qdd`` (6,) m/s^2 with ``q'' = J X'' + J'X'``; the force the rods pass to the platform
    is then ``F - m q''`` for a leg force ``F``.

    Parameters
    ----------
    J : (6, 6) leg Jacobian; qdd_bias : (6,) ``J'X'`` (m/s^2).
    f : (6,) N, the axial force on each piston besides its inertia (push positive); it
        may be the same array as ``qdd`` (read before ``qdd`` is written).
    mass_kg : piston mass ``m``.
    M : (6, 6) the platform's mass matrix, bias : (6,) its ``V X' + G`` (both overwritten).
    Xdd : (6,) filled with ``X''``.

    Returns False (``Xdd``, ``qdd`` untouched) if the system is not positive definite.
    """
    for k in range(6):
        bias[k] = -bias[k]
    # lower triangle, leg by leg (independent sums)
    for i in range(6):
        fi = f[i] - mass_kg * qdd_bias[i]
        for k in range(6):
            Jik = J[i, k]
            bias[k] += Jik * fi
            mJ = mass_kg * Jik
            for l in range(k + 1):
                M[k, l] += mJ * J[i, l]
    if not cholesky_solve(M, bias, Xdd):
        return False
    for i in range(6):
        a = qdd_bias[i]
        for k in range(6):
            a += J[i, k] * Xdd[k]
        qdd[i] = a
    return True


@njit
def cholesky_solve(M, b, x):
    """Solve ``M x = b`` for symmetric positive definite ``M`` (n, n), reading its lower triangle;
    ``M`` is overwritten by the lower Cholesky factor, its diagonal by the factor's reciprocals
    (one division per column). Returns False (``x`` untouched) if ``M`` is not positive definite."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        if not s > 0.0:
            return False
        r = 1.0 / math.sqrt(s)
        M[j, j] = r
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s * r
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= M[i, k] * x[k]
        x[i] = s * M[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= M[k, i] * x[k]
        x[i] = s * M[i, i]
    return True


@njit
def leg_vectors(A, B, X, L):
    """Fill ``L`` (6, 3) with the leg vectors ``l_i = p + R b_i - a_i`` (m), frame {B}."""
    R = np.empty((3, 3))
    rotation(X[3], X[4], X[5], R)
    for i in range(6):
        for k in range(3):
            L[i, k] = X[k] + R[k, 0] * B[i, 0] + R[k, 1] * B[i, 1] + R[k, 2] * B[i, 2] - A[i, k]


# ---------------------------------------------------------------- Taylor mode, order 3
# A series f(t0 + h) = sum_k f_k h^k is held as its normalized coefficients
# f_k = f^(k)(t0) / k!, k = 0..3, in a (4,) array; products are Cauchy products.

#: Highest derivative order the series kernels propagate.
SERIES_ORDER = 3


@njit
def _series_mul(a, b, out):
    # (ab)_k = sum_j a_j b_{k-j}, truncated at order 3
    for k in range(4):
        s = 0.0
        for j in range(k + 1):
            s += a[j] * b[k - j]
        out[k] = s


@njit
def _series_sin_cos(a, s, c):
    # s = sin(a), c = cos(a) from s' = a' c, c' = -a' s:
    # s_k = (1/k) sum_{j=1..k} j a_j c_{k-j},  c_k = -(1/k) sum_{j=1..k} j a_j s_{k-j}
    s[0] = math.sin(a[0])
    c[0] = math.cos(a[0])
    for k in range(1, 4):
        ss = 0.0
        cs = 0.0
        for j in range(1, k + 1):
            ss += j * a[j] * c[k - j]
            cs += j * a[j] * s[k - j]
        s[k] = ss / k
        c[k] = -cs / k


@njit
def rotation_series(psi_c, R_c):
    """Series coefficients of ``R = Rz Ry Rx``.

    Parameters
    ----------
    psi_c : ndarray, shape (4, 3)
        ``psi_c[k] = psi^(k)(t0) / k!`` for ``[psi_x, psi_y, psi_z]`` (rad/s^k).
    R_c : ndarray, shape (4, 3, 3)
        Filled with ``R^(k)(t0) / k!`` (1/s^k).
    """
    # the eleven (4,) series are views of one allocation (small allocations cost about as
    # much as the arithmetic here); R_c is written element by element, no temporaries
    w = np.empty(44)
    a, sx, cx, sy, cy, sz, cz = w[0:4], w[4:8], w[8:12], w[12:16], w[16:20], w[20:24], w[24:28]
    czsy, szsy, t1, t2 = w[28:32], w[32:36], w[36:40], w[40:44]
    for k in range(4):
        a[k] = psi_c[k, 0]
    _series_sin_cos(a, sx, cx)
    for k in range(4):
        a[k] = psi_c[k, 1]
    _series_sin_cos(a, sy, cy)
    for k in range(4):
        a[k] = psi_c[k, 2]
    _series_sin_cos(a, sz, cz)
    _series_mul(cz, sy, czsy)
    _series_mul(sz, sy, szsy)
    _series_mul(cz, cy, t1)
    for k in range(4):
        R_c[k, 0, 0] = t1[k]
    _series_mul(czsy, sx, t1)
    _series_mul(sz, cx, t2)
    for k in range(4):
        R_c[k, 0, 1] = t1[k] - t2[k]
    _series_mul(czsy, cx, t1)
    _series_mul(sz, sx, t2)
    for k in range(4):
        R_c[k, 0, 2] = t1[k] + t2[k]
    _series_mul(sz, cy, t1)
    for k in range(4):
        R_c[k, 1, 0] = t1[k]
    _series_mul(szsy, sx, t1)
    _series_mul(cz, cx, t2)
    for k in range(4):
        R_c[k, 1, 1] = t1[k] + t2[k]
    _series_mul(szsy, cx, t1)
    _series_mul(cz, sx, t2)
    for k in range(4):
        R_c[k, 1, 2] = t1[k] - t2[k]
        R_c[k, 2, 0] = -sy[k]
    _series_mul(cy, sx, t1)
    for k in range(4):
        R_c[k, 2, 1] = t1[k]
    _series_mul(cy, cx, t1)
    for k in range(4):
        R_c[k, 2, 2] = t1[k]


@njit
def leg_series(A, B, X_c, q_c):
    """Normalized Taylor coefficients of the leg lengths, exact to order 3.

    Parameters
    ----------
    A, B : ndarray, shape (6, 3)
        Base joints in {B}, platform joints in {P} (m).
    X_c : ndarray, shape (4, 6)
        ``X_c[k] = X^(k)(t0) / k!`` (m or rad, per s^k).
    q_c : ndarray, shape (4, 6)
        Filled with ``q^(k)(t0) / k!`` (m/s^k), one column per leg. Coefficient ``k``
        depends only on ``X_c[:k + 1]``.
    """
    w = np.empty(12 + 36 + 12)           # psi_c, R_c and l: views of one allocation
    psi_c = w[0:12].reshape(4, 3)
    for k in range(4):
        for j in range(3):
            psi_c[k, j] = X_c[k, 3 + j]
    R_c = w[12:48].reshape(4, 3, 3)
    rotation_series(psi_c, R_c)
    l = w[48:60].reshape(4, 3)
    for i in range(6):
        # l_i = p + R b_i - a_i as a series
        for k in range(4):
            for x in range(3):
                l[k, x] = R_c[k, x, 0] * B[i, 0] + R_c[k, x, 1] * B[i, 1] + R_c[k, x, 2] * B[i, 2] + X_c[k, x]
        for x in range(3):
            l[0, x] -= A[i, x]
        # d = l . l (self-convolution); q = sqrt(d): q_0 = sqrt(d_0),
        # q_k = (d_k - sum_{j=1..k-1} q_j q_{k-j}) / (2 q_0)
        q0 = 0.0
        for x in range(3):
            q0 += l[0, x] * l[0, x]
        q0 = math.sqrt(q0)
        q_c[0, i] = q0
        h = 0.5 / q0
        for k in range(1, 4):
            d = 0.0
            for j in range(k + 1):
                d += l[j, 0] * l[k - j, 0] + l[j, 1] * l[k - j, 1] + l[j, 2] * l[k - j, 2]
            for j in range(1, k):
                d -= q_c[j, i] * q_c[k - j, i]
            q_c[k, i] = d * h


@njit
def leg_derivatives(A, B, X, Xd, Xdd, Xddd, q, qd, qdd, qddd):
    """Leg lengths and their first three time derivatives (via :func:`leg_series`).

    Parameters
    ----------
    A, B : ndarray, shape (6, 3)
        Base and platform joints (m).
    X, Xd, Xdd, Xddd : ndarray, shape (6,)
        Pose (m, rad) and its time derivatives (per s, s^2, s^3; Euler-angle rates).
    q, qd, qdd, qddd : ndarray, shape (6,)
        Filled with the leg lengths (m) and their derivatives (m/s, m/s^2, m/s^3).
    """
    w = np.empty((2, 4, 6))              # X_c and q_c: one allocation
    X_c = w[0]
    for j in range(6):
        X_c[0, j] = X[j]
        X_c[1, j] = Xd[j]
        X_c[2, j] = 0.5 * Xdd[j]
        X_c[3, j] = Xddd[j] / 6.0
    q_c = w[1]
    leg_series(A, B, X_c, q_c)
    for i in range(6):
        q[i] = q_c[0, i]
        qd[i] = q_c[1, i]
        qdd[i] = 2.0 * q_c[2, i]
        qddd[i] = 6.0 * q_c[3, i]


# ---------------------------------------------------------------- forward kinematics

#: Status codes of :func:`fk_solve` (messages: ``kinematics._fk_message``).
FK_CONVERGED = 0
FK_LEFT_REGION = 1       # iterate outside the plausible pose region
FK_MAX_ITER = 3          # no convergence within max_iter
FK_SINGULAR = 4          # exact zero pivot
FK_NEAR_SINGULAR = 5     # pivot ratio below FK_PIVOT_RATIO_MIN
FK_Q_NONFINITE = 6
FK_Q_RANGE = 7           # some q_i outside (q_min, q_max]
FK_GUESS_NONFINITE = 8
FK_BAD_SHAPE = 9         # q or X_guess not of length 6 (nothing else done)

# Reciprocal LU pivot ratio (min |u_kk| / max |u_kk|, roughly 1/cond(J)) below which J is
# treated as singular: beyond cond ~1e7 double-precision leg lengths (~1e-16 relative)
# no longer pin the pose to the 1e-9 the solver promises.
FK_PIVOT_RATIO_MIN = 1e-7
# Plausible pose region; bounding the iterate keeps every residual finite.
FK_PSI_Y_MAX = math.radians(89.0)   # ~1 deg short of gimbal lock
FK_XY_MAX_M = 100.0
# A stored factorization is reused only for warm starts within this distance (max over
# the pose coordinates, m or rad) of the pose it belongs to.
FK_CHORD_REUSE_MAX = 0.02

# Rows of the (FK_WORK_ROWS, 6) workspace of fk_solve (see fk_workspace). Rows 0-15
# persist between solves (settings, joints, the stored factorization); the rest is
# scratch. Row W_ZERO must stay zero.
W_LU = 0            # rows 0-5: LU factors of J (lu_factor)
W_PIV = 6           # pivot indices (exact small integers as floats)
W_XLU = 7           # pose the stored factorization belongs to
W_STATE = 8         # [has factorization, its pivot ratio, factorizations in the last solve]
W_PRM = 9           # [q_min, q_max, tol, max_iter]
W_A = 10            # rows 10-12: A (6, 3), C order
W_B = 13            # rows 13-15: B (6, 3), C order
W_L = 16
W_E = 17
W_DX = 18
W_BACK = 19
W_ZERO = 20
W_QD = 21
W_QDD = 22
FK_WORK_ROWS = 23


@njit
def lu_factor(M, piv):
    """LU factorization with partial pivoting, in place: ``P M = L U``.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Overwritten by ``U`` (upper triangle) and the unit lower ``L`` (below).
    piv : ndarray, shape (n,)
        Filled: row ``k`` was swapped with row ``piv[k]`` at step ``k`` (int or float).

    Returns
    -------
    float
        Pivot ratio ``min |u_kk| / max |u_kk|`` (1 is perfect); 0.0 at an exact zero
        pivot (the factorization stops there). NaN if ``M`` holds NaN.
    """
    n = M.shape[0]
    for k in range(n):
        p = k
        amax = abs(M[k, k])
        for i in range(k + 1, n):
            a = abs(M[i, k])
            if a > amax:
                amax = a
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                t = M[k, j]
                M[k, j] = M[p, j]
                M[p, j] = t
        if amax == 0.0:
            return 0.0
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            f = M[i, k] * inv
            M[i, k] = f
            for j in range(k + 1, n):
                M[i, j] -= f * M[k, j]
    dmin = abs(M[0, 0])
    dmax = dmin
    for k in range(1, n):
        d = abs(M[k, k])
        dmin = min(dmin, d)
        dmax = max(dmax, d)
    return dmin / dmax


@njit
def lu_solve(LU, piv, b, x):
    """Solve ``M x = b`` with the factorization of :func:`lu_factor`; fills ``x`` (n,)."""
    n = LU.shape[0]
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = int(piv[k])
        if p != k:
            t = x[k]
            x[k] = x[p]
            x[p] = t
    for i in range(n):
        s = x[i]
        for k in range(i):
            s -= LU[i, k] * x[k]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= LU[i, k] * x[k]
        x[i] = s / LU[i, i]


@njit
def _in_pose_region(X):
    return (X[2] > 0.0 and -FK_PSI_Y_MAX < X[4] < FK_PSI_Y_MAX and -math.pi < X[3] < math.pi
            and -2.0 * math.pi < X[5] < 2.0 * math.pi
            and -FK_XY_MAX_M < X[0] < FK_XY_MAX_M and -FK_XY_MAX_M < X[1] < FK_XY_MAX_M)


@njit
def fk_workspace(A, B, q_min, q_max, tol, max_iter, W):
    """Initialize the workspace ``W`` (FK_WORK_ROWS, 6) of :func:`fk_solve`: settings
    and joints stored, no factorization.

    Parameters
    ----------
    A, B : ndarray, shape (6, 3)
        Base and platform joints (m).
    q_min, q_max : float
        Plausible leg-length range (m): every ``q_i`` must lie in ``(q_min, q_max]``.
    tol : float
        Residual tolerance on the leg lengths (m), > 0.
    max_iter : int
        Maximum steps per solve (Newton plus chord).
    W : ndarray, shape (FK_WORK_ROWS, 6)
        Filled.
    """
    W[:] = 0.0
    W[W_PRM, 0] = q_min
    W[W_PRM, 1] = q_max
    W[W_PRM, 2] = tol
    W[W_PRM, 3] = max_iter
    Aw = W[W_A:W_A + 3].reshape(6, 3)
    Bw = W[W_B:W_B + 3].reshape(6, 3)
    Aw[:] = A
    Bw[:] = B


# Explicit signatures: compiled (or loaded from the cache) at import, and any other
# argument type is refused with TypeError rather than compiled, so the Python wrappers
# pass their arguments straight through and convert only on that error.
_FK_RESULT = "Tuple((int64, int64, float64))"


@njit(_FK_RESULT + "(float64[::1], float64[::1], float64[::1], float64[:, ::1])")
def fk_solve(q, X_guess, X, W):
    """Pose from leg lengths: Newton-Raphson with chord steps, from a warm start.

    A Newton step factors ``J(X)`` (:func:`leg_kinematics`, :func:`lu_factor`) and sets
    ``X <- X - J^-1 (IK(X) - q)``; a chord step reuses the last factorization. A chord
    step is taken when predicted to finish, i.e. when ``r^2 / r_prev <= tol`` (2-norms
    of the residual, the last contraction ratio applied once more), and as the first
    step when ``W`` holds a factorization from within :data:`FK_CHORD_REUSE_MAX` of
    ``X_guess``; a chord step that increases the residual, or leaves the plausible pose
    region, is undone and replaced by a Newton step. Converged when ``max_i |IK_i(X) -
    q_i| <= tol`` at the current iterate and the last factorization's pivot ratio is at
    least :data:`FK_PIVOT_RATIO_MIN` (``J`` is factored at the solution if no step was
    needed).

    Parameters
    ----------
    q : ndarray, shape (6,)
        Leg lengths (m); each must lie in ``(q_min, q_max]``.
    X_guess : ndarray, shape (6,)
        Warm start (m, rad).
    X : ndarray, shape (6,)
        Filled with the last iterate (the solution on success); NaN for non-finite
        input, ``X_guess`` for leg lengths out of range.
    W : ndarray, shape (FK_WORK_ROWS, 6)
        Workspace (rows ``W_*``) set up by :func:`fk_workspace`, which holds the joints
        and settings (``q_min``, ``q_max``, ``tol``, ``max_iter``). After a success it
        holds the factorization used (kept for the next solve); after a failure none.
        ``W[W_STATE, 2]`` counts the factorizations of this solve.

    Returns
    -------
    status : int
        ``FK_CONVERGED`` or a failure code (``FK_*``). A failure right after a
        near-singular factorization reports ``FK_NEAR_SINGULAR``, its root cause;
        ``FK_BAD_SHAPE`` (``X`` untouched) if ``q`` or ``X_guess`` is not of length 6.
    iterations : int
        Steps taken (Newton and chord).
    residual_m : float
        ``max |IK(X) - q|`` at the returned ``X`` (m); inf if not evaluated there.
    """
    if q.shape[0] != 6 or X_guess.shape[0] != 6:
        return FK_BAD_SHAPE, 0, np.inf
    A = W[W_A:W_A + 3].reshape(6, 3)
    B = W[W_B:W_B + 3].reshape(6, 3)
    q_min, q_max, tol, max_iter = W[W_PRM, 0], W[W_PRM, 1], W[W_PRM, 2], int(W[W_PRM, 3])
    LU = W[W_LU:W_LU + 6]
    piv = W[W_PIV]
    X_lu = W[W_XLU]
    st = W[W_STATE]
    L = W[W_L]
    e = W[W_E]
    dX = W[W_DX]
    back = W[W_BACK]
    R = np.empty((3, 3))  # scratch of leg_lengths_r, one per solve
    st[2] = 0.0
    has_lu = st[0] != 0.0
    st[0] = 0.0  # set again on success
    for i in range(6):
        if not math.isfinite(q[i]):
            X[:] = np.nan
            return FK_Q_NONFINITE, 0, np.inf
    for i in range(6):
        if not q_min < q[i] <= q_max:
            X[:] = X_guess
            return FK_Q_RANGE, 0, np.inf
    for j in range(6):
        if not math.isfinite(X_guess[j]):
            X[:] = np.nan
            return FK_GUESS_NONFINITE, 0, np.inf
    if has_lu:
        for j in range(6):
            if not abs(X_guess[j] - X_lu[j]) <= FK_CHORD_REUSE_MAX:
                has_lu = False
    ratio = st[1] if has_lu else 1.0  # pivot ratio of the factorization in LU
    X[:] = X_guess
    tol2 = tol * tol
    ss_prev = np.inf            # the first step is a chord step iff a factorization is held
    have_back = False           # the last step was a chord step from `back`
    it = 0
    res = np.inf
    status = FK_MAX_ITER
    while True:
        if not _in_pose_region(X):
            if not have_back:
                status = FK_LEFT_REGION
                res = np.inf
                break
            X[:] = back
            have_back = False
            continue
        leg_lengths_r(A, B, X, R, L)
        res = 0.0
        ss = 0.0
        for i in range(6):
            e[i] = L[i] - q[i]
            res = max(res, abs(e[i]))
            ss += e[i] * e[i]
        if res <= tol:
            if not has_lu:
                leg_kinematics(A, B, X, W[W_ZERO], L, W[W_QD], LU, W[W_QDD])
                ratio = lu_factor(LU, piv)
                st[2] += 1.0
                has_lu = ratio > 0.0
            if ratio >= FK_PIVOT_RATIO_MIN:
                status = FK_CONVERGED
            elif ratio == 0.0:
                status = FK_SINGULAR
            else:
                status = FK_NEAR_SINGULAR
            break
        if have_back and ss > ss_prev:
            # The chord step made things worse: undo it, take a Newton step there.
            X[:] = back
            have_back = False
            continue
        # Chord iff predicted to finish: (r^2 / r_prev)^2 <= tol^2 (ss = r^2).
        newton = (not has_lu) or ss * ss > ss_prev * tol2
        if it >= max_iter:
            status = FK_MAX_ITER
            break
        if newton:
            leg_kinematics(A, B, X, W[W_ZERO], L, W[W_QD], LU, W[W_QDD])
            ratio = lu_factor(LU, piv)
            st[2] += 1.0
            if ratio == 0.0:
                has_lu = False
                status = FK_SINGULAR
                break
            has_lu = True
            have_back = False
        else:
            back[:] = X
            have_back = True
        lu_solve(LU, piv, e, dX)
        ss_prev = ss
        for j in range(6):
            X[j] -= dX[j]
        it += 1
    if status == FK_CONVERGED:
        st[0] = 1.0
        if st[2] > 0.0:
            X_lu[:] = X
            st[1] = ratio
    elif (status == FK_LEFT_REGION or status == FK_MAX_ITER) and has_lu and not ratio >= FK_PIVOT_RATIO_MIN:
        status = FK_NEAR_SINGULAR
    return status, it, res


@njit(_FK_RESULT + "(float64[:, ::1], float64[:, ::1], float64[::1], float64[::1], float64, float64, float64,"
      " int64, float64[::1])")
def forward_kinematics(A, B, q, X_guess, q_min, q_max, tol, max_iter, X):
    """:func:`fk_solve` with a fresh workspace (no stored factorization): the same
    arguments without ``W``, the same ``(status, iterations, residual_m)``."""
    W = np.empty((FK_WORK_ROWS, 6))
    fk_workspace(A, B, q_min, q_max, tol, max_iter, W)
    return fk_solve(q, X_guess, X, W)


# ---------------------------------------------------------------- rigid body


@njit
def inverse_dynamics(mass_kg, gravity_m_s2, inertia_diag, X, Xd, Xdd, out):
    """Fill ``out`` (6,) with ``M(X) X'' + V(X, X') X' + G`` (N, N m)."""
    M = np.empty((6, 6))
    mass_matrix(mass_kg, inertia_diag, X, M)
    bias_force(mass_kg, gravity_m_s2, inertia_diag, X, Xd, out)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += M[i, j] * Xdd[j]
        out[i] += s


# ---------------------------------------------------------------- reference trajectories
# A reference is X(t) = X_n + w(t) D(t) (hexapod_kinematics.trajectories): D a sum of
# sines given as a table, one row per component, w the septic ramp. Results are (4, 6)
# blocks, rows X, X', X'', X'''.

#: Columns of a sum-of-sines table row: the axis index (0..5, as a float), omega (rad/s),
#: then ``gain_k = A omega^k`` (4 columns) and ``shift_k = phase + k pi / 2`` (4 columns),
#: so that ``D^(k) = sum_j gain_jk sin(omega_j t + shift_jk)``.
SINE_AXIS = 0
SINE_OMEGA = 1
SINE_GAIN = 2
SINE_SHIFT = 6
SINE_COLS = 10
#: Entries of a trajectory's parameter array: the ramp duration (s), then X_n (6,).
TRAJ_RAMP = 0
TRAJ_NEUTRAL = 1
TRAJ_PRM = 7


@njit
def smoothstep7(t, T):
    """Septic smoothstep ``w = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`` of ``s = t / T`` and its
    first three time derivatives.

    Parameters
    ----------
    t : float
        Time (s).
    T : float
        Ramp duration (s); ``T <= 0`` means no ramp (``w = 1``).

    Returns
    -------
    (w, w', w'', w''') : tuple of float
        Dimensionless, 1/s, 1/s^2, 1/s^3; 0 for ``t <= 0``, ``(1, 0, 0, 0)`` for ``t >= T``.
    """
    if T <= 0.0 or t >= T:
        return 1.0, 0.0, 0.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    s = t / T
    s2 = s * s
    s3 = s2 * s
    w = s2 * s2 * (35.0 - 84.0 * s + 70.0 * s2 - 20.0 * s3)
    # d/ds: 140 s^3 (1 - s)^3; then the chain rule with ds/dt = 1/T
    om = 1.0 - s
    w1 = 140.0 * s3 * om**3
    w2 = 420.0 * s2 * om**2 * (1.0 - 2.0 * s)
    w3 = 840.0 * s * om * (1.0 - 5.0 * s + 5.0 * s2)
    return w, w1 / T, w2 / T**2, w3 / T**3


@njit
def sine_offset(S, t, D):
    """Sum-of-sines offset and its first three derivatives at ``t``.

    Parameters
    ----------
    S : ndarray, shape (m, SINE_COLS)
        Component table (columns ``SINE_*``); m = 0 gives D = 0.
    t : float
        Time (s).
    D : ndarray, shape (4, 6)
        Filled with ``D^(k)(t)`` (m or rad per s^k); components on one axis add up.
    """
    for k in range(4):
        for i in range(6):
            D[k, i] = 0.0
    for j in range(S.shape[0]):
        a = int(S[j, SINE_AXIS])
        wt = S[j, SINE_OMEGA] * t
        # d^k/dt^k sin(w t + p) = w^k sin(w t + p + k pi/2): one sin per order
        for k in range(4):
            D[k, a] += S[j, SINE_GAIN + k] * math.sin(wt + S[j, SINE_SHIFT + k])


@njit
def ramp_offset(prm, t, XD):
    """``X = X_n + w D`` and its derivatives by the Leibniz rule, in place.

    Parameters
    ----------
    prm : ndarray, shape (TRAJ_PRM,)
        Ramp duration (s) and X_n (m, rad) (entries ``TRAJ_*``).
    t : float
        Time (s).
    XD : ndarray, shape (4, 6)
        On entry ``D^(k)(t)``; on return ``X^(k)(t)`` (m or rad per s^k).
    """
    w0, w1, w2, w3 = smoothstep7(t, prm[TRAJ_RAMP])
    if w0 == 1.0 and w1 == 0.0:
        for i in range(6):
            XD[0, i] += prm[TRAJ_NEUTRAL + i]
        return
    for i in range(6):
        # (w D)^(n) = sum_k C(n, k) w^(n-k) D^(k); row n needs rows <= n, so descend
        d0, d1, d2, d3 = XD[0, i], XD[1, i], XD[2, i], XD[3, i]
        XD[3, i] = w3 * d0 + 3.0 * w2 * d1 + 3.0 * w1 * d2 + w0 * d3
        XD[2, i] = w2 * d0 + 2.0 * w1 * d1 + w0 * d2
        XD[1, i] = w1 * d0 + w0 * d1
        XD[0, i] = prm[TRAJ_NEUTRAL + i] + w0 * d0


@njit
def trajectory_point(S, prm, t, X):
    """A sum-of-sines reference at ``t``: fills ``X`` (4, 6) with ``X^(k)(t)``, k = 0..3
    (m or rad per s^k); ``S`` (m, SINE_COLS) the components, ``prm`` (TRAJ_PRM,) the
    ramp and neutral pose."""
    sine_offset(S, t, X)
    ramp_offset(prm, t, X)


@njit
def trajectory_points(S, prm, ts, X):
    """:func:`trajectory_point` at each of ``ts`` (n,) s into ``X`` (n, 4, 6), the same
    arithmetic as n single calls."""
    for k in range(ts.shape[0]):
        trajectory_point(S, prm, ts[k], X[k])


# ---------------------------------------------------------------- leg references
#: Status codes of :func:`leg_reference`.
REF_OK = 0
REF_NONFINITE = 1        # a setpoint entry is NaN or inf (nothing computed)
REF_UNREACHABLE = 2      # some stroke outside [lo, hi] (or not finite)
REF_TOO_FAST = 3         # some |x'|, |x''| or |x'''| above its limit
#: Entries of :func:`leg_reference`'s limits array: q0 (m), the stroke window (m), and
#: the largest |x'| (m/s), |x''| (m/s^2), |x'''| (m/s^3) of a leg.
REF_Q0 = 0
REF_LO = 1
REF_HI = 2
REF_VMAX = 3
REF_AMAX = 4
REF_JMAX = 5
REF_LIMITS = 6


@njit
def leg_reference(A, B, lim, X, Xd, Xdd, Xddd, out):
    """Stroke reference and its derivatives for one setpoint, with its checks.

    Parameters
    ----------
    A, B : ndarray, shape (6, 3)
        Base and platform joints (m).
    lim : ndarray, shape (REF_LIMITS,)
        ``[q0, lo, hi, vmax, amax, jmax]``: the leg length at zero stroke and the allowed
        stroke window (m), the largest leg velocity, acceleration and jerk (m/s^k).
    X, Xd, Xdd, Xddd : ndarray, shape (6,)
        Pose setpoint (m, rad) and its derivatives (per s, s^2, s^3).
    out : ndarray, shape (5, 6)
        Filled with rows ``q``, ``x = q - q0`` (m), ``x'``, ``x''``, ``x'''`` (m/s^k);
        untouched when the setpoint is not finite.

    Returns
    -------
    int
        ``REF_OK``, ``REF_NONFINITE``, ``REF_UNREACHABLE`` or ``REF_TOO_FAST``.
    """
    for i in range(6):
        if not (math.isfinite(X[i]) and math.isfinite(Xd[i]) and math.isfinite(Xdd[i])
                and math.isfinite(Xddd[i])):
            return REF_NONFINITE
    leg_derivatives(A, B, X, Xd, Xdd, Xddd, out[0], out[2], out[3], out[4])
    q0, lo, hi = lim[REF_Q0], lim[REF_LO], lim[REF_HI]
    st = REF_OK
    for i in range(6):
        x = out[0, i] - q0
        out[1, i] = x
        if not (lo <= x <= hi):   # NaN fails too
            st = REF_UNREACHABLE
    if st == REF_OK:
        for i in range(6):
            if not (abs(out[2, i]) <= lim[REF_VMAX] and abs(out[3, i]) <= lim[REF_AMAX]
                    and abs(out[4, i]) <= lim[REF_JMAX]):
                st = REF_TOO_FAST
    return st


@njit
def leg_references(A, B, lim, X, held, out, status):
    """:func:`leg_reference` along a stream of setpoints with hold-last-valid.

    Parameters
    ----------
    A, B, lim : as :func:`leg_reference`.
    X : ndarray, shape (n, 4, 6)
        Setpoints, rows X, X', X'', X''' per step.
    held : ndarray, shape (2, 6)
        ``q`` and ``x`` of the last valid reference (m); updated.
    out : ndarray, shape (n, 5, 6)
        Rows as :func:`leg_reference`'s ``out``; a refused step gets the held ``q``,
        ``x`` and zero derivatives.
    status : ndarray, shape (n,)
        Filled with each step's status code (as a float).
    """
    for k in range(X.shape[0]):
        o = out[k]
        st = leg_reference(A, B, lim, X[k, 0], X[k, 1], X[k, 2], X[k, 3], o)
        status[k] = st
        if st == REF_OK:
            for i in range(6):
                held[0, i] = o[0, i]
                held[1, i] = o[1, i]
        else:
            for i in range(6):
                o[0, i] = held[0, i]
                o[1, i] = held[1, i]
                o[2, i] = 0.0
                o[3, i] = 0.0
                o[4, i] = 0.0
