"""Per-cylinder hydraulics of Pi & Wang (2011), eqs. (2), (5)-(11), vectorized over legs.

All functions take numpy arrays of shape (6,) (or any common broadcast shape).

Orifice law with Remark 2 (reverse flow): ``Q = k x_v sign(dP) sqrt(|dP|)``, and for
``|dP| < dp_reg`` the C1 odd cubic ``k x_v sqrt(dp_reg) r (5 - r^2) / 4``,
``r = dP / dp_reg`` (value and slope match the square root at ``|r| = 1``; slope at 0
is ``1.25 k x_v / sqrt(dp_reg)``, finite).
"""
from __future__ import annotations

import numpy as np


def signed_sqrt_reg(dp, dp_reg):
    """sign(dp) sqrt(|dp|), replaced by a C1 cubic for |dp| < dp_reg."""
    dp = np.asarray(dp, dtype=float)
    a = np.abs(dp)
    r = dp / dp_reg
    lam = np.sqrt(dp_reg) * r * (5.0 - r * r) * 0.25
    return np.where(a < dp_reg, lam, np.sign(dp) * np.sqrt(a))


def valve_flows(xv, p1, p2, k_q, p_s, p_r, dp_reg):
    """Flows (Q1 into the cap chamber, Q2 out of the rod chamber), eqs. (9)-(10).

    x_v >= 0: supply -> cap (dP1 = P_s - P1), rod -> tank (dP2 = P2 - P_r).
    x_v <  0: cap -> tank (dP1 = P1 - P_r), supply -> rod (dP2 = P_s - P2).
    With x_v < 0 both flows are negative (Q1 leaves the cap chamber, -Q2 enters the rod
    chamber).  A negative dP (e.g. P1 > P_s while x_v > 0) reverses the flow.
    """
    pos = np.asarray(xv) >= 0.0
    dp1 = np.where(pos, p_s - p1, p1 - p_r)
    dp2 = np.where(pos, p2 - p_r, p_s - p2)
    kx = k_q * np.asarray(xv, dtype=float)
    return kx * signed_sqrt_reg(dp1, dp_reg), kx * signed_sqrt_reg(dp2, dp_reg)


def chamber_volumes(x_l, v10, v20, a1, a2, stroke):
    """V1 = V10 + A1 x_L, V2 = V20 + A2 (L - x_L), eqs. (7)-(8)."""
    return v10 + a1 * x_l, v20 + a2 * (stroke - x_l)


def pressure_rates(x_l, x_ld, p1, p2, q1, q2, beta, c_t, v10, v20, a1, a2, stroke):
    """(P1', P2') from eqs. (5)-(6) (no pressure limiting)."""
    v1, v2 = chamber_volumes(x_l, v10, v20, a1, a2, stroke)
    leak = c_t * (p1 - p2)
    return beta / v1 * (-a1 * x_ld + q1 - leak), beta / v2 * (a2 * x_ld - q2 + leak)


def hydraulic_stiffness(x_l, beta, v10, v20, a1, a2, stroke):
    """Oil-column stiffness beta (A1^2/V1 + A2^2/V2) in N/m (the phi1 of eq. (15) times beta)."""
    v1, v2 = chamber_volumes(x_l, v10, v20, a1, a2, stroke)
    return beta * (a1 * a1 / v1 + a2 * a2 / v2)


def end_stop_force(x_l, x_ld, stroke, k, c):
    """Leg-axial contact force of the two end stops (push positive), never pulling."""
    lo = np.maximum(k * (-x_l) - c * x_ld, 0.0) * (x_l < 0.0)
    hi = np.maximum(k * (x_l - stroke) + c * x_ld, 0.0) * (x_l > stroke)
    return lo - hi
