"""Compiled kernels of the leg controllers (numba): every law and estimator exists once, here.

The Python classes (:mod:`.estimators`, :mod:`.sliding_mode`, :mod:`.pid`,
:mod:`.force_observer`, :mod:`.hydraulics`) validate at the edge, pack their parameters
into float64 vectors once and hold their state in float64 arrays that these kernels
update in place; one kernel call is one control step.  All kernels are compiled by
:func:`hexapod_kinematics.jit.njit` (disk cache, fastmath off) and run unchanged as
Python under ``NUMBA_DISABLE_JIT=1``.

Layouts (all arrays float64, legs along the last axis of length 6):

* Hydraulics ``hp`` (8,): ``[A1, A2, V10, V20, L, P_s nominal, P_r, m]`` (SI), see
  :meth:`hexapod_control.hydraulics.HydraulicConstants.vector`.
* Estimator blocks (rows of 6), parameters in their meta rows, written once:

  - tracker (:class:`~hexapod_control.estimators.VelocityEstimator`, kind 0, and
    :class:`~hexapod_control.estimators.BiasedAccelerationTracker`, kind 1), shape (6, 6):
    position, velocity, bias, last acceleration, ``[initialised, kind, w, zeta, 0, 0]``,
    ``[dt of the cached gains, g0, g1, g2, 0, 0]``;
  - low-pass, shape (2, 6): value, ``[initialised, w, ...]``;
  - filtered derivative, shape (3, 6): previous sample, derivative, ``[initialised, w, ...]``
    (``w = inf``: raw backward difference).

* Sliding-mode parameters ``P_*`` indices into ``p`` (:data:`SM_SIZE`,) and the state
  rows ``S_*`` of ``st`` (:data:`SM_ROWS`, 6); PID: ``Q_*`` and ``PID_ROWS``.
* Law output rows ``L_*`` of :func:`law_legs` (:data:`LAW_ROWS`, 6).
* Observer ``obs`` (:data:`OBS_ROWS`, 6): parameters, joints, the last good pose and the
  forward-kinematics workspace (rows ``O_*``).

Every input is clipped to +-:data:`INPUT_CLIP` and every estimator state to
+-:data:`STATE_CLIP` (NaN -> 0) so that absurd but finite samples keep all arithmetic
finite.
"""
from __future__ import annotations

import cmath
import math

import numpy as np
from hexapod_kinematics import kernels as kk
from hexapod_kinematics.jit import njit

#: Clip of every sensor/reference input (= ``_validation.INPUT_CLIP``; a test holds them equal).
INPUT_CLIP = 1e9
#: Clip of every estimator state (= ``_validation.STATE_CLIP``).
STATE_CLIP = 1e12

# --- sliding-mode parameter vector p ---------------------------------------------------
P_HYD = 0            # 8 hydraulic constants
P_GAINS = 8          # 9 law gains: the vector g of law_legs
G_LAMBDA, G_PHI, G_K, G_UMAX, G_FLOOR, G_LEAD, G_LEAD_MEASURED, G_KAPPA, G_CLAMP = range(9)
P_AD_ENABLED = 17
P_AD_START = 18
P_AD_HAS_BEFORE = 19
P_RATE_GAIN = 20     # 4: Gamma^-1
P_THETA_MIN = 24     # 4
P_THETA_MAX = 28     # 4
P_THETA_HAT0 = 32    # 4
P_VEL_USES_ACC = 36
P_SEPARATE_BIAS = 37
P_IS_NCFO = 38
P_COMMAND_DELAY = 39
P_THETA_BEFORE = 40  # 4: theta_before_start (if P_AD_HAS_BEFORE)
SM_SIZE = 44

# --- sliding-mode state rows st --------------------------------------------------------
S_VEL = 0            # tracker block, 6 rows
S_BIAS = 6           # separate bias tracker block, 6 rows (unused without one)
S_ACC = 12           # low-pass block of x_L'', 2 rows
S_FR = 14            # filtered-derivative block of F_d, 3 rows
S_LAST_U = 17
S_LAST_F = 18        # NCFO: last observed force (its fallback)
S_LAST_RAW = 19      # NCFO: last raw observer acceleration (the next velocity estimate's)
S_MISC = 20          # [adaptation switched on, ...]
# scratch rows of one step (no allocation per step): the clipped sample, the accelerations,
# the cancelled velocity, an override, then the law's output rows L_*
S_T_X, S_T_P1, S_T_P2, S_T_F, S_T_VACC, S_T_RAW, S_T_XDD, S_T_X2C, S_T_OV = range(21, 30)
S_LAW = 30
SM_ROWS = S_LAW + 17

# --- law output rows -------------------------------------------------------------------
(L_U, L_U_UNSAT, L_E, L_ED, L_EDD, L_S, L_U_HAT, L_V, L_F_HAT, L_G_HAT, L_PHI1, L_PHI2, L_PHI4, L_DIR,
 L_DP1, L_DP2, L_SAT) = range(17)
LAW_ROWS = 17

# --- ideal-sensor override flags of sliding_mode_step ----------------------------------
HAS_VELOCITY = 1
HAS_ACCELERATION = 2
HAS_FORCE_RATE = 4
# return bits of sliding_mode_step / inputs_finite
ACTIVE = 1
SATURATED = 2
REJECTED_SENSORS = 4      # a non-finite sensor value (nothing was updated)
REJECTED_REFERENCE = 8    # a non-finite reference value (nothing was updated)
REJECTED = REJECTED_SENSORS | REJECTED_REFERENCE

# --- one sample: the rows of LegSensors' block sens (IN_ROWS, 6) and LegReference's ref (4, 6)
IN_X, IN_P1, IN_P2, IN_F = range(4)   # stroke (m), cap and rod pressure (Pa), load cell (N)
IN_V, IN_A, IN_FR = 4, 5, 6           # ideal overrides of x_L', x_L'', F_d' (0 where absent)
IN_MISC = 7                           # [supply pressure (Pa), HAS_* bits of the overrides given, 0...]
IN_ROWS = 8
REF_X, REF_V, REF_A, REF_J = range(4)  # x_Ld (m), x_Ld' (m/s), x_Ld'' (m/s^2), x_Ld''' (m/s^3)

# --- PID -------------------------------------------------------------------------------
Q_KP, Q_KI, Q_KD, Q_ON_MEASUREMENT, Q_BACK_CALCULATION, Q_KB, Q_UMAX, Q_FF, Q_KV = range(9)
PID_SIZE = 9
R_DER = 0            # filtered-derivative block, 3 rows
R_INTEGRAL = 3
R_LAST_U = 4
PID_ROWS = 5


@njit
def first_out_of_bounds(block, bounds):
    """Index ``r * cols + i`` of the first ``block[r, i]`` outside ``[bounds[r, 0],
    bounds[r, 1]]`` (NaN is outside), or -1 when all lie inside; ``block`` (rows, cols),
    ``bounds`` (rows, 2). One call for a whole LegReference's check."""
    rows, cols = block.shape
    for r in range(rows):
        lo, hi = bounds[r, 0], bounds[r, 1]
        for i in range(cols):
            v = block[r, i]
            if not (lo <= v <= hi):
                return r * cols + i
    return -1


@njit
def clip(x, lim):
    """``x`` clipped to ``[-lim, lim]``, NaN -> 0 (the scalar ``_validation.bounded``)."""
    if x > lim:
        return lim
    if x < -lim:
        return -lim
    if x != x:
        return 0.0
    return x


@njit
def sat(x):
    """Unit saturation (31)."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


# ======================================================================================
# estimators
# ======================================================================================
@njit
def tracker_gains(blk, dt):
    """Cache in ``blk[5]`` the correction gains of the tracker ``blk`` for step ``dt`` (s).

    Kind 0 (alpha-beta): the two poles of ``s^2 + 2 zeta w s + w^2`` mapped by
    ``exp(s dt)``; the characteristic polynomial ``z^2 - (2 - a - b) z + (1 - a)`` gives
    ``g0 = a``, ``g1 = b / dt``.

    Kind 1 (state ``[x, v, b]``, ``Phi = [[1, dt, -dt^2/2], [0, 1, -dt], [0, 0, 1]]``,
    measured ``x`` after the prediction): Ackermann's formula ``L = p(Phi) O^-1 e3`` for
    the triple pole ``z = exp(-w dt)`` of ``(I - L e1^T) Phi``, in closed form.  Row k of
    ``O`` is ``e1^T Phi^(k+1) = [1, (k+1) dt, -(k+1)^2 dt^2/2]``, so
    ``O^-1 e3 = [1, -1.5/dt, -1/dt^2]``; with ``c = 1 - z`` and ``N = Phi - I``
    (``N^3 = 0``), ``p(Phi) = (c I + N)^3`` gives
    ``L = [1 - z^3, c^2 (3 - 1.5 c)/dt, -c^3/dt^2]``.
    """
    if blk[5, 0] == dt:
        return
    w = blk[4, 2]
    if blk[4, 1] == 0.0:
        z = blk[4, 3]
        root = cmath.sqrt(complex(z * z - 1.0, 0.0))
        z1 = cmath.exp(w * (-z + root) * dt)
        z2 = cmath.exp(w * (-z - root) * dt)
        alpha = 1.0 - (z1 * z2).real
        beta = 2.0 - alpha - (z1 + z2).real
        blk[5, 1] = alpha
        blk[5, 2] = beta / dt
        blk[5, 3] = 0.0
    else:
        c = -math.expm1(-w * dt)
        blk[5, 1] = -math.expm1(-3.0 * w * dt)
        blk[5, 2] = c * c * (3.0 - 1.5 * c) / dt
        blk[5, 3] = -c * c * c / (dt * dt)
    blk[5, 0] = dt


@njit
def tracker_reset(blk, x0, v0, has_v0):
    """Tracker at position ``x0`` (m, (6,)), velocity ``v0`` (m/s) or 0, bias and last
    acceleration 0; initialised."""
    for i in range(6):
        blk[0, i] = clip(x0[i], STATE_CLIP)
        blk[1, i] = clip(v0[i], STATE_CLIP) if has_v0 else 0.0
        blk[2, i] = 0.0
        blk[3, i] = 0.0
    blk[4, 0] = 1.0


@njit
def tracker_update(blk, x, dt, acc, has_acc):
    """One position sample ``x`` (m, (6,)) ``dt`` (s) after the last; the velocity estimate
    is ``blk[1]`` afterwards.

    ``acc`` (m/s^2, (6,)) with ``has_acc``: the measured acceleration at this sample,
    integrated with the previous one over the step (trapezoid on the velocity) in the
    prediction; kind 1 also subtracts its bias state.  The first update of an
    uninitialised tracker resets it at ``x``.
    """
    if blk[4, 0] == 0.0:
        for i in range(6):
            blk[0, i] = clip(clip(x[i], INPUT_CLIP), STATE_CLIP)
            blk[1, i] = 0.0
            blk[2, i] = 0.0
            blk[3, i] = 0.0
        blk[4, 0] = 1.0
        return
    tracker_gains(blk, dt)
    g0, g1, g2 = blk[5, 1], blk[5, 2], blk[5, 3]
    biased = blk[4, 1] != 0.0
    for i in range(6):
        xi = clip(x[i], INPUT_CLIP)
        pos, vel = blk[0, i], blk[1, i]
        if biased:
            a1 = clip(acc[i], STATE_CLIP) if has_acc else 0.0
            a0, b = blk[3, i], blk[2, i]
            pred = pos + dt * vel + dt * dt * ((2.0 * a0 + a1) / 6.0 - 0.5 * b)
            pred_v = vel + dt * (0.5 * (a0 + a1) - b)
            r = xi - pred
            blk[0, i] = clip(pred + g0 * r, STATE_CLIP)
            blk[1, i] = clip(pred_v + g1 * r, STATE_CLIP)
            blk[2, i] = clip(b + g2 * r, STATE_CLIP)   # L is for the state [x, v, b] of Phi (g2 < 0)
            blk[3, i] = a1
        elif has_acc:
            a1 = clip(acc[i], STATE_CLIP)
            a0 = blk[3, i]
            pred = pos + dt * vel + dt * dt * (2.0 * a0 + a1) / 6.0
            pred_v = vel + 0.5 * dt * (a0 + a1)
            r = xi - pred
            blk[0, i] = clip(pred + g0 * r, STATE_CLIP)
            blk[1, i] = clip(pred_v + g1 * r, STATE_CLIP)
            blk[3, i] = a1
        else:
            r = xi - (pos + dt * vel)
            blk[0, i] = clip(pos + dt * vel + g0 * r, STATE_CLIP)
            blk[1, i] = clip(vel + g1 * r, STATE_CLIP)
            blk[3, i] = 0.0


@njit
def lowpass_reset(blk, x0):
    """Low-pass output at ``x0`` ((6,)); initialised."""
    for i in range(6):
        blk[0, i] = clip(x0[i], STATE_CLIP)
    blk[1, 0] = 1.0


@njit
def lowpass_update(blk, x, dt):
    """``y += (1 - exp(-w dt)) (x - y)``, the exact discretisation of ``y' = w (x - y)``;
    the first update of an uninitialised filter resets it at ``x``."""
    if blk[1, 0] == 0.0:
        lowpass_reset(blk, x)
        return
    c = -math.expm1(-blk[1, 1] * dt)
    for i in range(6):
        xi = clip(x[i], STATE_CLIP)
        blk[0, i] = clip(blk[0, i] + c * (xi - blk[0, i]), STATE_CLIP)


@njit
def derivative_reset(blk, x0, d0, has_d0):
    """Filtered derivative with previous sample ``x0`` and rate ``d0`` (or 0); initialised."""
    for i in range(6):
        blk[0, i] = clip(x0[i], INPUT_CLIP)
        blk[1, i] = clip(d0[i], STATE_CLIP) if has_d0 else 0.0
    blk[2, 0] = 1.0


@njit
def derivative_update(blk, x, dt):
    """``d = a d + (1 - a)(x - x_prev)/dt``, ``a = exp(-w dt)`` (``s / (s/w + 1)``); the
    first update of an uninitialised filter resets it at ``x`` (rate 0)."""
    if blk[2, 0] == 0.0:
        derivative_reset(blk, x, x, False)
        return
    a = math.exp(-blk[2, 1] * dt)
    for i in range(6):
        xi = clip(x[i], INPUT_CLIP)
        blk[1, i] = clip(a * blk[1, i] + (1.0 - a) * ((xi - blk[0, i]) / dt), STATE_CLIP)
        blk[0, i] = xi


# ======================================================================================
# the cylinder model of the controller: volumes, force balance, regressors (14)-(18)
# ======================================================================================
@njit
def chamber_volumes(hp, x):
    """``(V1, V2)`` (m^3) of (7)-(8) at stroke ``x`` clipped into ``[0, L]``."""
    xc = min(max(x, 0.0), hp[4])
    return hp[2] + hp[0] * xc, hp[3] + hp[1] * (hp[4] - xc)


@njit
def raw_acceleration(hp, P1, P2, F):
    """Force balance (2) with b = 0: ``(A1 P1 - A2 P2 - F_d) / m`` (m/s^2)."""
    return (hp[0] * P1 - hp[1] * P2 - F) / hp[7]


@njit
def chamber_volumes6(hp, x, V1, V2):
    """:func:`chamber_volumes` for six legs into ``V1``, ``V2`` (6,)."""
    for i in range(6):
        V1[i], V2[i] = chamber_volumes(hp, x[i])


@njit
def raw_acceleration6(hp, P1, P2, F, out):
    """:func:`raw_acceleration` for six legs into ``out`` (6,)."""
    for i in range(6):
        out[i] = raw_acceleration(hp, P1[i], P2[i], F[i])


@njit
def regressor(hp, x, P1, P2, up, floor, ps, clamp, use_clamp):
    """``(phi1, phi2, phi4, dp1, dp2)`` of one leg, branch ``up`` (``u >= 0``).

    ``use_clamp``: a chamber at or below ``clamp`` (Pa) drops out (anti-cavitation
    valve holding it at tank); the pressure drops are floored at ``floor`` (Pa).
    """
    V1, V2 = chamber_volumes(hp, x)
    a1v1 = hp[0] / V1
    a2v2 = hp[1] / V2
    if use_clamp:
        if P1 <= clamp:
            a1v1 = 0.0
        if P2 <= clamp:
            a2v2 = 0.0
    pr = hp[6]
    dp1 = max(ps - P1 if up else P1 - pr, floor)
    dp2 = max(P2 - pr if up else ps - P2, floor)
    return (hp[0] * a1v1 + hp[1] * a2v2, a1v1 + a2v2, a1v1 * math.sqrt(dp1) + a2v2 * math.sqrt(dp2),
            dp1, dp2)


@njit
def regressors6(hp, x, P1, P2, direction, floor, ps, clamp, use_clamp, out):
    """:func:`regressor` for six legs; fills ``out`` (6, 6) with rows phi1, phi2, phi4,
    direction (+-1), dp1, dp2; ``ps`` (6,)."""
    for i in range(6):
        up = direction[i] >= 0.0
        r = regressor(hp, x[i], P1[i], P2[i], up, floor, ps[i], clamp, use_clamp)
        out[0, i], out[1, i], out[2, i] = r[0], r[1], r[2]
        out[3, i] = 1.0 if up else -1.0
        out[4, i], out[5, i] = r[3], r[4]


# ======================================================================================
# the sliding-mode law (23)-(31) and the adaptation (34)-(38)
# ======================================================================================
@njit
def _finite(x):
    """``x`` with NaN -> 0 and +-inf -> +-max float (what a ControlOutput can carry)."""
    return clip(x, 1.7976931348623157e308)


@njit
def law_legs(hp, g, theta, x, xd, xdd, P1, P2, Fr, ps, rx, rv, ra, rj, x2c, out):
    """The law (23)-(31) for six legs; fills ``out`` (:data:`LAW_ROWS`, 6) (rows ``L_*``).

    Parameters
    ----------
    hp : (8,) hydraulics.  g : (9,) gains ``G_*``.  theta : (6, 4) estimates.
    x, xd, xdd : (6,) stroke (m), velocity (m/s), acceleration (m/s^2).
    P1, P2 : (6,) Pa.  Fr : (6,) load-force rate in ``f_hat`` (N/s).  ps : float, Pa.
    rx, rv, ra, rj : (6,) reference and its derivatives up to the jerk.
    x2c : (6,) the velocity of the cancelled ``theta_hat1 phi1 x2`` (m/s).

    Notes
    -----
    The branch of the square roots is the sign of the numerator ``u_hat + v`` (exact:
    ``g_hat > 0``).  With the cavitation clamp a leg with both chambers clamped falls
    back to the unclamped model in ``g_hat`` and the regressors returned (``f_hat``
    keeps the clamped ``phi1, phi2``).
    """
    lam, phi_b, k, umax, floor = g[G_LAMBDA], g[G_PHI], g[G_K], g[G_UMAX], g[G_FLOOR]
    clamp = g[G_CLAMP]
    use_clamp = clamp > 0.0
    for i in range(6):
        e = x[i] - rx[i]
        ed = xd[i] - rv[i]
        edd = xdd[i] - ra[i]
        s = edd + 2.0 * lam * ed + lam * lam * e
        dP = P1[i] - P2[i]
        phi1, phi2, _, _, _ = regressor(hp, x[i], P1[i], P2[i], True, floor, ps, clamp, use_clamp)
        f_hat = -theta[i, 0] * phi1 * x2c[i] - theta[i, 1] * phi2 * dP - theta[i, 2] * Fr[i]
        u_hat = -f_hat + rj[i] - 2.0 * lam * edd - lam * lam * ed
        v = -k * sat(s / phi_b)
        num = u_hat + v
        up = num >= 0.0
        r = regressor(hp, x[i], P1[i], P2[i], up, floor, ps, clamp, use_clamp)
        if use_clamp and r[2] <= 0.0:
            r = regressor(hp, x[i], P1[i], P2[i], up, floor, ps, clamp, False)
        g_hat = theta[i, 3] * r[2]
        uu = num / g_hat
        if uu != uu:
            uu = 0.0
        u = min(max(uu, -umax), umax)
        out[L_U, i] = u
        out[L_U_UNSAT, i] = _finite(uu)
        out[L_E, i] = _finite(e)
        out[L_ED, i] = _finite(ed)
        out[L_EDD, i] = _finite(edd)
        out[L_S, i] = _finite(s)
        out[L_U_HAT, i] = _finite(u_hat)
        out[L_V, i] = v
        out[L_F_HAT, i] = _finite(f_hat)
        out[L_G_HAT, i] = g_hat
        out[L_PHI1, i], out[L_PHI2, i], out[L_PHI4, i] = r[0], r[1], r[2]
        out[L_DIR, i] = 1.0 if up else -1.0
        out[L_DP1, i], out[L_DP2, i] = r[3], r[4]
        out[L_SAT, i] = 1.0 if abs(uu) > umax else 0.0


@njit
def adaptation_regressor(phi1, phi2, phi4, xd, dP, Fr, u, s):
    """``Y`` of (34)-(37) for one leg: ``(-phi1 x2 s, -phi2 dP s, -F_d' s, phi4 u s)``."""
    return -phi1 * xd * s, -phi2 * dP * s, -Fr * s, phi4 * u * s


@njit
def project(th, rate, lo, hi):
    """Projection (38) of one rate: 0 where ``th`` is on a bound and ``rate`` points out."""
    if (th >= hi and rate > 0.0) or (th <= lo and rate < 0.0):
        return 0.0
    return rate


@njit
def project_rows(th, rate, lo, hi, out):
    """:func:`project` over ``(n, 4)`` rows with bounds ``lo``, ``hi`` (4,)."""
    for r in range(th.shape[0]):
        for j in range(4):
            out[r, j] = project(th[r, j], rate[r, j], lo[j], hi[j])


@njit
def adapt_row(theta, i, Y0, Y1, Y2, Y3, gain, lo, hi, dt):
    """Explicit-Euler step of ``theta[i]`` by ``Proj(gain * Y)``, then clipped into the
    bounds; non-finite rates or results leave that entry unchanged."""
    for j in range(4):
        y = Y0 if j == 0 else (Y1 if j == 1 else (Y2 if j == 2 else Y3))
        rate = gain[j] * y
        if not math.isfinite(rate):
            rate = 0.0
        th = theta[i, j]
        rate = project(th, rate, lo[j], hi[j])
        nv = th + dt * rate
        if not math.isfinite(nv):
            nv = th
        theta[i, j] = min(max(nv, lo[j]), hi[j])


@njit
def adapt_legs(theta, Y, gain, lo, hi, dt):
    """:func:`adapt_row` for the six legs; ``Y`` (6, 4)."""
    for i in range(6):
        adapt_row(theta, i, Y[i, 0], Y[i, 1], Y[i, 2], Y[i, 3], gain, lo, hi, dt)


# ======================================================================================
# force observer (3)
# ======================================================================================
# --- observer state obs (OBS_ROWS, 6) --------------------------------------------------
O_PRM = 0            # [platform mass (kg), g (m/s^2), I1, I2, I3 (kg m^2), q0 (m)]
O_A = 1              # rows 1-3: base joints A (6, 3), C order (m)
O_B = 4              # rows 4-6: platform joints B (6, 3), C order (m)
O_POSE = 7           # last good pose: the FK warm start and the pose the observer uses
O_X = 8              # scratch: the FK iterate
O_Q = 9              # scratch: the leg lengths q0 + x_L
O_FK = 10            # [last FK converged (1/0), its status FK_*, iterations, residual (m), 0, 0]
O_FKW = 11           # the FK workspace of hexapod_kinematics.kernels.fk_solve (FK_WORK_ROWS rows)
# scratch of observer_from_pressures (no allocation per step): J, its LU, M + m J^T J, vectors
O_J = O_FKW + kk.FK_WORK_ROWS
O_LU = O_J + 6
O_H = O_LU + 6
O_PIV, O_XD, O_JDXD, O_BIAS, O_R, O_XDD, O_TQ, O_TMP, O_ZERO = range(O_H + 6, O_H + 15)   # O_ZERO stays 0
OBS_ROWS = O_ZERO + 1


@njit
def observer_pose(obs, x):
    """Pose of the strokes ``x`` (m, (6,)) by :func:`hexapod_kinematics.kernels.fk_solve`
    warm-started at ``obs[O_POSE]`` (its stored factorization kept between calls).

    On success ``obs[O_POSE]`` becomes the solution; on failure it keeps the last good
    pose (and the workspace drops its factorization).  ``obs[O_FK]`` records the
    outcome.  Returns the FK status (``hexapod_kinematics.kernels.FK_*``).
    """
    q = obs[O_Q]
    q0 = obs[O_PRM, 5]
    for i in range(6):
        q[i] = q0 + x[i]
    status, it, res = kk.fk_solve(q, obs[O_POSE], obs[O_X], obs[O_FKW:O_FKW + kk.FK_WORK_ROWS])
    ok = status == kk.FK_CONVERGED
    obs[O_FK, 0] = 1.0 if ok else 0.0
    obs[O_FK, 1] = status
    obs[O_FK, 2] = it
    obs[O_FK, 3] = res
    if ok:
        for j in range(6):
            obs[O_POSE, j] = obs[O_X, j]
    return status


@njit
def _joints(obs):
    """The observer's joint positions ``A`` (base) and ``B`` (platform), (6, 3) m views."""
    return obs[O_A:O_A + 3].reshape((6, 3)), obs[O_B:O_B + 3].reshape((6, 3))


@njit
def _lu_of(J, transpose, LU, piv):
    """``LU``, ``piv`` := :func:`hexapod_kinematics.kernels.lu_factor` of ``J`` (or
    ``J^T``) (6, 6); False if ``J`` is singular (a zero or NaN pivot ratio)."""
    for i in range(6):
        for j in range(6):
            LU[i, j] = J[j, i] if transpose else J[i, j]
    return kk.lu_factor(LU, piv) > 0.0


@njit
def _observer_twist(obs, X, qd, J, LU, piv, Xd):
    """``J`` at ``X`` and its factorization ``LU``, ``piv``, and ``X' = J^-1 q'``; False if
    ``J`` is singular."""
    A, B = _joints(obs)
    tmp = obs[O_TMP]
    kk.leg_kinematics(A, B, X, obs[O_ZERO], obs[O_TQ], tmp, J, tmp)
    if not _lu_of(J, False, LU, piv):
        return False
    kk.lu_solve(LU, piv, qd, Xd)
    return True


@njit
def observer_estimate(obs, X, Xd, Xdd, F):
    """Eq. (3): fill ``F`` (6,) N with ``J^-T (M X'' + V X' + G)`` at pose ``X``; False
    if ``J`` is singular."""
    A, B = _joints(obs)
    I = obs[O_PRM, 2:5]
    J = np.empty((6, 6))
    q = np.empty(6)
    tmp = np.empty(6)
    kk.leg_kinematics(A, B, X, Xd, q, tmp, J, tmp)
    M = np.empty((6, 6))
    kk.mass_matrix(obs[O_PRM, 0], I, X, M)
    rhs = np.empty(6)
    kk.bias_force(obs[O_PRM, 0], obs[O_PRM, 1], I, X, Xd, rhs)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += M[i, j] * Xdd[j]
        rhs[i] += s
    LU = np.empty((6, 6))
    piv = np.empty(6)
    if not _lu_of(J, True, LU, piv):
        return False
    kk.lu_solve(LU, piv, rhs, F)
    return True


@njit
def observer_from_legs(obs, X, qd, qdd, F):
    """Eq. (3) with ``X' = J^-1 q'``, ``X'' = J^-1 (q'' - J' X')``; False if singular."""
    J = np.empty((6, 6))
    LU = np.empty((6, 6))
    piv = np.empty(6)
    Xd = np.empty(6)
    jdxd = np.empty(6)
    if not _observer_twist(obs, X, qd, J, LU, piv, Xd):
        return False
    A, B = _joints(obs)
    kk.leg_kinematics(A, B, X, Xd, obs[O_TQ], obs[O_TMP], J, jdxd)
    r = np.empty(6)
    for i in range(6):
        r[i] = qdd[i] - jdxd[i]
    Xdd = np.empty(6)
    kk.lu_solve(LU, piv, r, Xdd)
    return observer_estimate(obs, X, Xd, Xdd, F)


@njit
def observer_from_pressures(obs, hp, X, qd, P1, P2, F, acc):
    """``F_d_hat`` (N) and the consistent leg acceleration ``acc`` (m/s^2) from pressures.

    With ``q'' = a_p - F/m`` (2), ``a_p = (A1 P1 - A2 P2)/m``, and ``q'' = J X'' + J'X'``,
    eq. (3) ``J^T F = M X'' + V X' + G`` becomes the symmetric positive definite system
    ``(M + m J^T J) X'' = m J^T (a_p - J'X') - (V X' + G)``
    (:func:`hexapod_kinematics.kernels.piston_coupled_acceleration`, the plant's own); then
    ``F = m (a_p - J'X' - J X'')``.  No one-step delay between ``F`` and ``q''``.
    False if ``J`` is singular (``F``, ``acc`` untouched).
    """
    J = obs[O_J:O_J + 6]
    LU = obs[O_LU:O_LU + 6]
    piv = obs[O_PIV]
    Xd = obs[O_XD]
    jdxd = obs[O_JDXD]
    if not _observer_twist(obs, X, qd, J, LU, piv, Xd):
        return False
    m = hp[7]
    H = obs[O_H:O_H + 6]
    b = obs[O_BIAS]
    # J' X', M (into H) and V X' + G at (X, X') in one call (the trigonometry shared)
    A, B = _joints(obs)
    kk.platform_terms(A, B, obs[O_PRM, 0], obs[O_PRM, 1], obs[O_PRM, 2:5], X, Xd, obs[O_TQ], obs[O_TMP], J,
                      jdxd, H, b)
    f = obs[O_R]
    for i in range(6):
        f[i] = hp[0] * P1[i] - hp[1] * P2[i]     # m a_p: the hydraulic force on the piston
    Xdd = obs[O_XDD]
    if not kk.piston_coupled_acceleration(J, jdxd, f, m, H, b, Xdd, acc):
        return False
    for i in range(6):
        F[i] = f[i] - m * acc[i]
    return True


# ======================================================================================
# one control step
# ======================================================================================
@njit
def _all_finite(a):
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@njit
def inputs_finite(sens, ref):
    """0 if every value of the sample block ``sens`` (:data:`IN_ROWS`, 6) (absent
    overrides are zeros, so the whole block) is finite and every value of ``ref`` (4, 6),
    else ``REJECTED_SENSORS`` or (sensors finite) ``REJECTED_REFERENCE``: the order of
    ``interface.check_inputs``."""
    for r in range(IN_ROWS):
        for i in range(6):
            if not math.isfinite(sens[r, i]):
                return REJECTED_SENSORS
    for r in range(4):
        for i in range(6):
            if not math.isfinite(ref[r, i]):
                return REJECTED_REFERENCE
    return 0


@njit
def sliding_mode_step(p, st, theta, obs, sens, ref, t, dt, check, out, theta_out, saturated, at_bound):
    """One step of NCFS (``p[P_IS_NCFO] == 0``) or NCFO.

    Parameters
    ----------
    p : (SM_SIZE,) parameters.  st : (SM_ROWS, 6) state, updated.  theta : (6, 4), updated.
    obs : (OBS_ROWS, 6) observer state (NCFO: its pose and FK workspace updated;
        NCFS: unused).
    sens : (IN_ROWS, 6) the sample (rows ``IN_*``): stroke (m), pressures (Pa), load
        cells (N), the ideal overrides of x_L', x_L'', F_d' (used where the bits
        HAS_VELOCITY, HAS_ACCELERATION, HAS_FORCE_RATE of ``sens[IN_MISC, 1]`` are set)
        and the supply pressure ``sens[IN_MISC, 0]`` (Pa).
    ref : (4, 6) x_Ld, x_Ld', x_Ld'', x_Ld''' (m, m/s, m/s^2, m/s^3).  t, dt : s.
    check : bool
        Refuse non-finite inputs first (:func:`inputs_finite`; state untouched).
    out : (4, 6) filled with u (V), e (m), s (m/s^2), F_d used (N).
    theta_out : (6, 4) the estimates after the step.  saturated : bool (6,).
    at_bound : bool (6, 4) estimates on a projection bound.

    Returns
    -------
    int
        Bits ``ACTIVE`` (adaptation ran) and ``SATURATED`` (any leg), or
        ``REJECTED_SENSORS`` / ``REJECTED_REFERENCE`` alone (nothing done).

    Notes
    -----
    Order: (NCFO: forward kinematics of the strokes, :func:`observer_pose`, skipped for
    a non-finite stroke) -> velocity estimate -> ``F_d``, ``F_d'``, ``x_L''`` ->
    switch-on of the adaptation test -> law with the previous ``theta_hat`` ->
    adaptation with the applied ``u`` (so the output of step k uses the estimate of
    step k-1).
    """
    if check:
        why = inputs_finite(sens, ref)
        if why:
            return why
    x_in, P1_in, P2_in, F_in = sens[IN_X], sens[IN_P1], sens[IN_P2], sens[IN_F]
    ov_v, ov_a, ov_fr = sens[IN_V], sens[IN_A], sens[IN_FR]
    ps_in = sens[IN_MISC, 0]
    overrides = int(sens[IN_MISC, 1])
    rx, rv, ra, rj = ref[REF_X], ref[REF_V], ref[REF_A], ref[REF_J]
    hp = p[P_HYD:P_HYD + 8]
    g = p[P_GAINS:P_GAINS + 9]
    ncfo = p[P_IS_NCFO] != 0.0
    x = st[S_T_X]
    P1 = st[S_T_P1]
    P2 = st[S_T_P2]
    F = st[S_T_F]
    vacc = st[S_T_VACC]
    for i in range(6):
        x[i] = clip(x_in[i], INPUT_CLIP)
        P1[i] = clip(P1_in[i], INPUT_CLIP)
        P2[i] = clip(P2_in[i], INPUT_CLIP)
        F[i] = clip(F_in[i], INPUT_CLIP)
        # the acceleration that drives the velocity estimate: NCFS the force balance with
        # the load cells now, NCFO the observer's of the previous step
        vacc[i] = st[S_LAST_RAW, i] if ncfo else clip(raw_acceleration(hp, P1[i], P2[i], F[i]), STATE_CLIP)
    if ncfo and _all_finite(x_in):         # else the last good pose (only with check off)
        observer_pose(obs, x)
    ps = min(max(ps_in, 0.0), INPUT_CLIP)
    if not ps > hp[6]:                     # failed supply sensor: the nominal
        ps = hp[5]
    vel = st[S_VEL:S_VEL + 6]
    separate = p[P_SEPARATE_BIAS] != 0.0
    bias_blk = st[S_BIAS:S_BIAS + 6] if separate else vel
    has_bias = separate or vel[4, 1] != 0.0
    if overrides & HAS_VELOCITY:
        v0 = st[S_T_OV]
        for i in range(6):
            v0[i] = clip(ov_v[i], INPUT_CLIP)
        tracker_reset(vel, x, v0, True)
    else:
        tracker_update(vel, x, dt, vacc, p[P_VEL_USES_ACC] != 0.0)
        if separate:
            tracker_update(bias_blk, x, dt, vacc, True)
    xd = vel[1]                            # not written again in this step
    fr = st[S_FR:S_FR + 3]
    acc_blk = st[S_ACC:S_ACC + 2]
    raw = st[S_T_RAW]
    if ncfo:
        if not observer_from_pressures(obs, hp, obs[O_POSE], xd, P1, P2, F, raw):
            for i in range(6):             # singular Jacobian: keep the last estimate
                F[i] = st[S_LAST_F, i]
                raw[i] = acc_blk[0, i]
        for i in range(6):
            F[i] = clip(F[i], INPUT_CLIP)
            raw[i] = clip(raw[i], STATE_CLIP)
            st[S_LAST_F, i] = F[i]
            st[S_LAST_RAW, i] = raw[i]
        derivative_update(fr, F, dt)
    else:
        if overrides & HAS_FORCE_RATE:
            d0 = st[S_T_OV]
            for i in range(6):
                d0[i] = clip(ov_fr[i], INPUT_CLIP)
            derivative_reset(fr, F, d0, True)
        else:
            derivative_update(fr, F, dt)
        for i in range(6):
            raw[i] = raw_acceleration(hp, P1[i], P2[i], F[i])
    for i in range(6):
        raw[i] -= bias_blk[2, i] if has_bias else 0.0
    lowpass_update(acc_blk, raw, dt)
    Fr = fr[1]                             # not written again in this step
    xdd = st[S_T_XDD]                      # the estimate, or the override (the filter kept)
    for i in range(6):
        xdd[i] = acc_blk[0, i]
    if overrides & HAS_ACCELERATION:
        for i in range(6):
            xdd[i] = clip(ov_a[i], INPUT_CLIP)

    active = p[P_AD_ENABLED] != 0.0 and t >= p[P_AD_START]
    if active and st[S_MISC, 0] == 0.0:
        st[S_MISC, 0] = 1.0
        if p[P_AD_HAS_BEFORE] != 0.0:      # the adaptation test starts from theta_hat0
            for i in range(6):
                for j in range(4):
                    theta[i, j] = p[P_THETA_HAT0 + j]

    lead = g[G_LEAD] + p[P_COMMAND_DELAY]
    kappa = g[G_KAPPA]
    lead_measured = g[G_LEAD_MEASURED] != 0.0
    x2c = st[S_T_X2C]
    for i in range(6):
        xv = xd[i] if kappa == 1.0 else kappa * xd[i] + (1.0 - kappa) * rv[i]
        x2c[i] = xv + lead * (xdd[i] if lead_measured else ra[i]) if lead > 0.0 else xv
    L = st[S_LAW:S_LAW + LAW_ROWS]
    law_legs(hp, g, theta, x, xd, xdd, P1, P2, Fr, ps, rx, rv, ra, rj, x2c, L)

    gain = p[P_RATE_GAIN:P_RATE_GAIN + 4]
    lo = p[P_THETA_MIN:P_THETA_MIN + 4]
    hi = p[P_THETA_MAX:P_THETA_MAX + 4]
    any_sat = False
    for i in range(6):
        u, s = L[L_U, i], L[L_S, i]
        if active:
            Y = adaptation_regressor(L[L_PHI1, i], L[L_PHI2, i], L[L_PHI4, i], xd[i], P1[i] - P2[i], Fr[i], u, s)
            adapt_row(theta, i, Y[0], Y[1], Y[2], Y[3], gain, lo, hi, dt)
        out[0, i] = u
        out[1, i] = L[L_E, i]
        out[2, i] = s
        out[3, i] = F[i]
        st[S_LAST_U, i] = u
        saturated[i] = L[L_SAT, i] != 0.0
        any_sat = any_sat or saturated[i]
        for j in range(4):
            theta_out[i, j] = theta[i, j]
            at_bound[i, j] = theta[i, j] <= lo[j] or theta[i, j] >= hi[j]
    return (ACTIVE if active else 0) | (SATURATED if any_sat else 0)


@njit
def sliding_mode_reset(p, st, theta, x0, v0, has_v0, u_prev, handover):
    """Estimators at ``x0`` (m) with velocity ``v0`` (m/s) or 0, the filters to initialise
    on their next sample, NCFO's last raw acceleration 0.

    ``handover`` False (reset): ``theta`` to its initial value (``theta_before_start`` if
    given, else ``theta_hat0``), adaptation not switched on, last u 0.  True (hand-over):
    ``theta`` kept, last u = ``u_prev`` clipped to ``u_max`` (NaN -> 0).
    """
    tracker_reset(st[S_VEL:S_VEL + 6], x0, v0, has_v0)
    if p[P_SEPARATE_BIAS] != 0.0:
        tracker_reset(st[S_BIAS:S_BIAS + 6], x0, v0, has_v0)
    st[S_ACC + 1, 0] = 0.0
    st[S_FR + 2, 0] = 0.0
    th0 = P_THETA_BEFORE if p[P_AD_HAS_BEFORE] != 0.0 else P_THETA_HAT0
    for i in range(6):
        st[S_LAST_RAW, i] = 0.0
        if not handover:
            st[S_LAST_U, i] = 0.0
            for j in range(4):
                theta[i, j] = p[th0 + j]
    if handover:
        take_last_u(p, st, u_prev)
    else:
        st[S_MISC, 0] = 0.0


@njit
def take_last_u(p, st, u_prev):
    """The last applied input of a hand-over: ``u_prev`` (V, (6,)) clipped to ``u_max``
    (NaN -> 0), the estimators untouched."""
    umax = p[P_GAINS + G_UMAX]
    for i in range(6):
        st[S_LAST_U, i] = min(max(_finite(u_prev[i]), -umax), umax)


@njit
def pid_step(p, st, sens, ref, dt, check, out, saturated):
    """One PID step on ``e = x_Ld - x_L`` (see :mod:`hexapod_control.pid`).

    ``sens``, ``ref`` as in :func:`sliding_mode_step`
    (the PID uses the strokes, load cells and reference stroke and velocity; ``check``
    refuses a non-finite value of any of them first, state untouched).  Fills ``out``
    (4, 6) with u (V), ``x_L - x_Ld`` (m), 0 (no s), the load cells (N) and ``saturated``
    (bool (6,)); returns ``SATURATED`` if any leg saturated, or ``REJECTED_SENSORS`` /
    ``REJECTED_REFERENCE`` alone.  The integrator is advanced after the output.
    """
    if check:
        why = inputs_finite(sens, ref)
        if why:
            return why
    x_in, F_in = sens[IN_X], sens[IN_F]
    rx_in, rv_in = ref[REF_X], ref[REF_V]
    on_meas = p[Q_ON_MEASUREMENT] != 0.0
    umax = p[Q_UMAX]
    x = np.empty(6)
    e = np.empty(6)
    sig = np.empty(6)
    for i in range(6):
        x[i] = clip(x_in[i], INPUT_CLIP)
        e[i] = clip(rx_in[i], INPUT_CLIP) - x[i]
        sig[i] = -x[i] if on_meas else e[i]
    der = st[R_DER:R_DER + 3]
    derivative_update(der, sig, dt)
    any_sat = False
    for i in range(6):
        ff = p[Q_FF] * clip(rv_in[i], INPUT_CLIP) / p[Q_KV]
        uu = clip(p[Q_KP] * e[i] + st[R_INTEGRAL, i] + p[Q_KD] * der[1, i] + ff, STATE_CLIP)
        u = min(max(uu, -umax), umax)
        if p[Q_BACK_CALCULATION] != 0.0:
            st[R_INTEGRAL, i] = clip(st[R_INTEGRAL, i] + (p[Q_KI] * e[i] + p[Q_KB] * (u - uu)) * dt, STATE_CLIP)
        else:   # conditional: no integration while saturated and pushing further
            pushing = (uu > umax and e[i] > 0.0) or (uu < -umax and e[i] < 0.0)
            st[R_INTEGRAL, i] = clip(st[R_INTEGRAL, i] + (0.0 if pushing else p[Q_KI] * e[i] * dt), STATE_CLIP)
        st[R_LAST_U, i] = u
        out[0, i] = u
        out[1, i] = -e[i]
        out[2, i] = 0.0
        out[3, i] = clip(F_in[i], INPUT_CLIP)
        saturated[i] = abs(uu) > umax
        any_sat = any_sat or saturated[i]
    return SATURATED if any_sat else 0


@njit
def pid_reset(p, st, x0):
    """Integrator 0; derivative filter at rest at ``-x0`` (on measurement) or to
    initialise on the next sample (on error)."""
    sig = np.empty(6)
    on_meas = p[Q_ON_MEASUREMENT] != 0.0
    for i in range(6):
        sig[i] = -x0[i] if on_meas else 0.0
        st[R_INTEGRAL, i] = 0.0
        st[R_LAST_U, i] = 0.0
    derivative_reset(st[R_DER:R_DER + 3], sig, sig, False)
    st[R_DER + 2, 0] = 1.0 if on_meas else 0.0


@njit
def pid_initialize(p, st, u_prev, x_in, rx_in, rv_in):
    """Bumpless hand-over: derivative at rest at this sample, ``I = u0 - kp e - u_ff``
    with ``u0 = u_prev`` clipped to ``u_max`` (NaN -> 0)."""
    on_meas = p[Q_ON_MEASUREMENT] != 0.0
    umax = p[Q_UMAX]
    sig = np.empty(6)
    for i in range(6):
        x = clip(x_in[i], INPUT_CLIP)
        e = clip(rx_in[i], INPUT_CLIP) - x
        sig[i] = -x if on_meas else e
        u0 = min(max(_finite(u_prev[i]), -umax), umax)
        ff = p[Q_FF] * clip(rv_in[i], INPUT_CLIP) / p[Q_KV]
        st[R_INTEGRAL, i] = clip(u0 - p[Q_KP] * e - ff, STATE_CLIP)
        st[R_LAST_U, i] = u0
    derivative_reset(st[R_DER:R_DER + 3], sig, sig, False)
