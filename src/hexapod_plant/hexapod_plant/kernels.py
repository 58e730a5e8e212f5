"""Compiled model of the hydraulic hexapod (numba): right-hand side and one period's integrator.

The single implementation of the plant's dynamics (:mod:`hexapod_plant.plant` describes
the model); :class:`~hexapod_plant.plant.HexapodPlant` packs its parameters into the
arrays below once and calls these kernels.

State ``y`` (float64): ``X`` (0:6), ``X'`` (6:12), ``P1`` (12:18), ``P2`` (18:24), with the
second-order valve the spool positions ``x_v`` (24:30) and rates (30:36), and with flow
tracking the integrals of ``Q1``, ``Q2`` and ``C_t (P1 - P2)`` after the state (18 more).

Valve input ``uin`` (6,): ``k_q k_a u`` (ideal valve: flow gain times spool opening) or
``k_a u`` (second-order valve: the spool reference, m); ``prm[I_VGAIN]`` is that gain.

Parameters ``prm`` (float64, indices ``I_*`` below; the disturbance's ``dprm`` from
``I_DIST``), geometry ``geo`` (6, 7): ``a_i``, ``b_i`` (m, frames {B}, {P}) and ``q0_i``,
and the random disturbance's angular frequencies and phases ``dist`` (2, 6, n).

Mechanics (valve independent) per evaluation: leg kinematics, the leg force
``F_h = A1 P1 - A2 P2 - b x_L' - F_c tanh(x_L'/v_c) + F_stop``, the external load ``d``,
``(M + m J^T J) X'' = J^T (F_h - m J'X' - d) - V X' - G`` (Cholesky) and the load-cell
force ``F_d = F_h - m q''``. Hydraulics: orifice flows (9)-(11) with the C1 cubic below
``dp_reg`` (Remark 2), chambers (5)-(8), ideal relief / anti-cavitation limits.
"""
from __future__ import annotations

import math

import numpy as np

from hexapod_kinematics import kernels as kk
from hexapod_kinematics.jit import njit

# prm indices: the plant's parameters, then (from I_DIST) the disturbance's dprm
I_A1, I_A2, I_L, I_MP, I_KQ, I_PS, I_PR, I_DPREG, I_BETA, I_V10, I_V2L, I_CT = range(12)
I_PMIN, I_PREL, I_VISC, I_COUL, I_IVC, I_KS, I_CS, I_WV, I_2ZETA = range(12, 21)
I_MASS, I_G, I_I1, I_I2, I_I3, I_VALVE2, I_FLOWS, I_NSTATE = range(21, 29)
I_UMAX, I_DAC_LSB, I_SUBSTEPS, I_VGAIN = range(29, 33)
I_DIST = 33
# disturbance kinds and dprm indices
D_NONE, D_PAPER, D_PAYLOAD, D_RANDOM = 0, 1, 2, 3
DP_KIND, DP_ONSET, DP_AMP, DP_OMEGA, DP_MASS, DP_T0, DP_RAMP, DP_G, DP_RAND_AMP = range(9)
N_DPRM = 9
N_PRM = I_DIST + N_DPRM
# geometry columns of ``geo`` (6, 7): base joint a_i, platform joint b_i, q0_i (m)
G_A, G_B, G_Q0 = 0, 3, 6
# step status
OK, BAD_INPUT, NOT_FINITE = 0, 1, 2
# rows of the per-leg output ``ext`` (rows, 6) of :func:`rhs`
E_Q, E_QD, E_FD, E_D, E_FH, E_Q1, E_Q2, E_V1, E_V2, E_QDD, E_QDDB, E_LEAK = range(12)
N_EXT = 12
# columns of the mechanics cache ``mech`` (N_MECH, 6): what the end of a period leaves for
# the next period's first stage and for measure/truth
# (rows M_Q..M_FD are the ideal DAQ's reading, in Measurement's order)
M_XDD, M_XL, M_QD, M_D, M_Q, M_P1, M_P2, M_FD = range(8)
N_MECH = 8


@njit
def signed_sqrt_reg(dp, dp_reg):
    """``sign(dp) sqrt(|dp|)`` with the C1 cubic ``sqrt(dp_reg) r (5 - r^2)/4`` (``r = dp/dp_reg``)
    for ``|dp| < dp_reg``; returns (value, d value / d dp)."""
    if dp >= dp_reg:
        z = math.sqrt(dp)
        return z, 0.5 / z
    if dp <= -dp_reg:
        z = math.sqrt(-dp)
        return -z, 0.5 / z
    sq = math.sqrt(dp_reg)
    r = dp / dp_reg
    return 0.25 * sq * r * (5.0 - r * r), 0.25 / sq * (5.0 - 3.0 * r * r)


@njit
def valve_flows(kx, P1, P2, Ps, Pr, dp_reg):
    """Orifice flows (9)-(10) of one leg: (Q1 into the cap, Q2 out of the rod, dQ1/d dP1, dQ2/d dP2).

    ``kx = k_q x_v`` (m^2/s/sqrt(Pa)). ``x_v >= 0``: supply -> cap, rod -> tank; ``x_v < 0``: cap ->
    tank, supply -> rod (both flows negative). A negative pressure drop reverses the flow.
    """
    if kx >= 0.0:
        dA = Ps - P1
        dB = P2 - Pr
    else:
        dA = P1 - Pr
        dB = Ps - P2
    zA, gA = signed_sqrt_reg(dA, dp_reg)
    zB, gB = signed_sqrt_reg(dB, dp_reg)
    return kx * zA, kx * zB, gA, gB


@njit
def disturbance_force(t, J, dprm, dist, d):
    """Fill ``d`` (6,) with the per-leg external load (N) at time ``t`` (s); ``J`` (6, 6) the leg
    Jacobian (the payload's weight ``tau = [0, 0, m g frac, 0, 0, 0]`` maps to ``d = J^-T tau``);
    ``dprm`` (N_DPRM,) the kind and its parameters, ``dist`` (2, 6, n) the random kind's
    angular frequencies (rad/s) and phases (rad)."""
    for i in range(6):
        d[i] = 0.0
    dkind = int(dprm[DP_KIND])
    if dkind == D_PAPER:
        if t >= dprm[DP_ONSET]:
            v = dprm[DP_AMP] * math.sin(dprm[DP_OMEGA] * t)
            for i in range(6):
                d[i] = v
    elif dkind == D_PAYLOAD:
        if t >= dprm[DP_T0] and dprm[DP_MASS] != 0.0:
            ramp = dprm[DP_RAMP]
            frac = 1.0 if ramp <= 0.0 else min(1.0, (t - dprm[DP_T0]) / ramp)
            tau = np.zeros(6)
            tau[2] = frac * dprm[DP_MASS] * dprm[DP_G]
            JT = J.T.copy()
            piv = np.empty(6)
            kk.lu_factor(JT, piv)
            kk.lu_solve(JT, piv, tau, d)
    elif dkind == D_RANDOM:
        a = dprm[DP_RAND_AMP]
        for i in range(6):
            s = 0.0
            for k in range(dist.shape[2]):
                s += math.sin(dist[0, i, k] * t + dist[1, i, k])
            d[i] = a * s


@njit
def _mechanics(t, s, geo, prm, dist, dy, mech, J, qb, Fh, M, hb):
    """Valve-independent part at (t, s): fills ``dy[0:12]`` (X', X''), ``mech`` (N_MECH, 6),
    ``J``, ``qb`` (J'X'), ``Fh`` (the leg forces F_h); uses ``M``, ``hb`` as work. Returns False if the mass matrix is
    not positive definite."""
    X = s[0:6]
    Xd = s[6:12]
    q = mech[M_Q]
    qd = mech[M_QD]
    kk.platform_terms(geo[:, G_A:G_A + 3], geo[:, G_B:G_B + 3], prm[I_MASS], prm[I_G], prm[I_I1:I_I3 + 1], X, Xd, q, qd, J, qb, M, hb)
    A1, A2, L, mp = prm[I_A1], prm[I_A2], prm[I_L], prm[I_MP]
    visc, coul, ivc, ks, cs = prm[I_VISC], prm[I_COUL], prm[I_IVC], prm[I_KS], prm[I_CS]
    d = mech[M_D]
    disturbance_force(t, J, prm[I_DIST:], dist, d)
    for i in range(6):
        xl = q[i] - geo[i, G_Q0]
        mech[M_XL, i] = xl
        mech[M_P1, i] = s[12 + i]
        mech[M_P2, i] = s[18 + i]
        F = A1 * s[12 + i] - A2 * s[18 + i]
        if visc > 0.0:
            F -= visc * qd[i]
        if coul > 0.0:
            F -= coul * math.tanh(qd[i] * ivc)
        if xl < 0.0:
            fs = -ks * xl - cs * qd[i]
            if fs > 0.0:
                F += fs
        elif xl > L:
            fs = ks * (xl - L) + cs * qd[i]
            if fs > 0.0:
                F -= fs
        Fh[i] = F
    # the platform with the pistons on it; the load cell reads F_d = F_h - m q''
    Fd = mech[M_FD]
    for i in range(6):
        Fd[i] = Fh[i] - d[i]
    Xdd = mech[M_XDD]
    ok = kk.piston_coupled_acceleration(J, qb, Fd, mp, M, hb, Xdd, Fd)
    for k in range(6):
        dy[k] = s[6 + k]
        dy[6 + k] = Xdd[k]
    for i in range(6):
        Fd[i] = Fh[i] - mp * Fd[i]
    return ok


@njit
def _hydraulics(s, uin, prm, mech, dy, Lout, want_L, ext):
    """Valve and chamber part at state ``s``: fills ``dy`` from index 12 (pressures, spool, flow
    integrals), ``Lout`` (12,) the diagonal of dP'/dP when ``want_L``, and, when ``ext`` has rows
    (N_EXT, 6), the flows, volumes and leakage."""
    A1, A2, kq, Ps, Pr, dpreg = prm[I_A1], prm[I_A2], prm[I_KQ], prm[I_PS], prm[I_PR], prm[I_DPREG]
    beta, V10, V2L, Ct, Pmin, Prel = prm[I_BETA], prm[I_V10], prm[I_V2L], prm[I_CT], prm[I_PMIN], prm[I_PREL]
    valve2 = prm[I_VALVE2] != 0.0
    flows = prm[I_FLOWS] != 0.0
    ns = int(prm[I_NSTATE])
    full = ext.shape[0] == N_EXT
    for i in range(6):
        P1 = s[12 + i]
        P2 = s[18 + i]
        xl = mech[M_XL, i]
        qd = mech[M_QD, i]
        kx = kq * s[24 + i] if valve2 else uin[i]
        Q1, Q2, gA, gB = valve_flows(kx, P1, P2, Ps, Pr, dpreg)
        V1 = V10 + A1 * xl
        V2 = V2L - A2 * xl
        b1 = beta / V1
        b2 = beta / V2
        lk = Ct * (P1 - P2)
        d1 = (Q1 - A1 * qd - lk) * b1
        d2 = (A2 * qd - Q2 + lk) * b2
        if want_L:
            ak = abs(kx)
            Lout[i] = -(ak * gA + Ct) * b1
            Lout[6 + i] = -(ak * gB + Ct) * b2
        # ideal relief / anti-cavitation valves; L is kept (see the plant module docstring)
        if (P1 <= Pmin and d1 < 0.0) or (P1 >= Prel and d1 > 0.0):
            d1 = 0.0
        if (P2 <= Pmin and d2 < 0.0) or (P2 >= Prel and d2 > 0.0):
            d2 = 0.0
        dy[12 + i] = d1
        dy[18 + i] = d2
        if valve2:
            wv = prm[I_WV]
            dy[24 + i] = s[30 + i]
            dy[30 + i] = wv * (wv * (uin[i] - s[24 + i]) - prm[I_2ZETA] * s[30 + i])
        if flows:
            dy[ns + i] = Q1
            dy[ns + 6 + i] = Q2
            dy[ns + 12 + i] = lk
        if full:
            ext[E_Q1, i] = Q1
            ext[E_Q2, i] = Q2
            ext[E_V1, i] = V1
            ext[E_V2, i] = V2
            ext[E_LEAK, i] = lk


@njit
def rhs(t, y, uin, geo, prm, dist, dy, Lout, ext, J):
    """State derivative ``dy`` at (t, y) with valve input ``uin``; ``Lout`` (12,) the pressure
    diagonals of dP'/dP; ``ext`` (N_EXT, 6) per-leg quantities (rows ``E_*``); ``J`` (6, 6).
    Returns False if the mass matrix was not positive definite."""
    mech = np.empty((N_MECH, 6))
    qb = np.empty(6)
    M = np.empty((6, 6))
    hb = np.empty(6)
    Fh = np.empty(6)
    ok = _mechanics(t, y, geo, prm, dist, dy, mech, J, qb, Fh, M, hb)
    _hydraulics(y, uin, prm, mech, dy, Lout, True, ext)
    for i in range(6):
        ext[E_Q, i] = mech[M_Q, i]
        ext[E_QD, i] = mech[M_QD, i]
        ext[E_FD, i] = mech[M_FD, i]
        ext[E_D, i] = mech[M_D, i]
        ext[E_FH, i] = Fh[i]
        ext[E_QDDB, i] = qb[i]
        a = qb[i]
        for k in range(6):
            a += J[i, k] * dy[6 + k]
        ext[E_QDD, i] = a
    return ok


@njit
def period(y, mech, uin, t, h, n, te, cached, geo, prm, dist):
    """Advance ``y`` in place by ``n`` integrating-factor (Lawson) RK4 sub-steps of ``h`` (s).

    The chamber pressures' diagonal ``L`` of dP'/dP (orifice slope + leakage) is frozen at the
    start of each sub-step and integrated exactly (``exp(L h)``), the rest by classical RK4;
    pressures are clamped to [P_min, P_relief] after each sub-step. ``mech`` (N_MECH, 6) holds
    the valve-independent part at (t, y) when ``cached`` (first-same-as-last) and is refilled
    at (te, y_end) on return. Returns False if the state became non-finite or the mass matrix
    lost positive definiteness.
    """
    N = y.shape[0]
    # the work arrays are views of one allocation (a dozen small ones cost ~0.5 us a period)
    w = np.empty(5 * N + 3 * 12 + 2 * 36 + 3 * 6)
    k1, k2, k3, dy, s = w[0:N], w[N:2 * N], w[2 * N:3 * N], w[3 * N:4 * N], w[4 * N:5 * N]
    o = 5 * N
    L, E, Lz = w[o:o + 12], w[o + 12:o + 24], w[o + 24:o + 36]
    o += 36
    J, M = w[o:o + 36].reshape(6, 6), w[o + 36:o + 72].reshape(6, 6)
    o += 72
    qb, hb, Fh = w[o:o + 6], w[o + 6:o + 12], w[o + 12:o + 18]
    noext = np.empty((0, 6))
    pmin, prel = prm[I_PMIN], prm[I_PREL]
    h2 = 0.5 * h
    h6 = h / 6.0
    ok = True
    for it in range(n):
        ti = t + it * h
        for j in range(N):
            s[j] = y[j]
        # stage 1 (and L)
        if it == 0 and cached:
            for k in range(6):
                dy[k] = y[6 + k]
                dy[6 + k] = mech[M_XDD, k]
        else:
            ok &= _mechanics(ti, s, geo, prm, dist, dy, mech, J, qb, Fh, M, hb)
        _hydraulics(s, uin, prm, mech, dy, L, True, noext)
        for j in range(N):
            k1[j] = dy[j]
            if 12 <= j < 24:
                m = j - 12
                E[m] = math.exp(h2 * L[m])
                z = h2 * dy[j] * E[m]
                s[j] = y[j] + z
                Lz[m] = L[m] * z
            else:
                s[j] = y[j] + h2 * dy[j]
        # stages 2 and 3 (both at the mid-point; stage 3 leads to the end, hence exp(L h/2) there)
        for st in range(2):
            ok &= _mechanics(ti + h2, s, geo, prm, dist, dy, mech, J, qb, Fh, M, hb)
            _hydraulics(s, uin, prm, mech, dy, L, False, noext)
            kst = k2 if st == 0 else k3
            c = h2 if st == 0 else h
            for j in range(N):
                if 12 <= j < 24:
                    m = j - 12
                    nv = dy[j] - Lz[m]
                    kst[j] = nv
                    z = c * nv * (1.0 if st == 0 else E[m])
                    s[j] = y[j] + z
                    Lz[m] = L[m] * z
                else:
                    kst[j] = dy[j]
                    s[j] = y[j] + c * dy[j]
        # stage 4 and update
        ok &= _mechanics(ti + h, s, geo, prm, dist, dy, mech, J, qb, Fh, M, hb)
        _hydraulics(s, uin, prm, mech, dy, L, False, noext)
        for j in range(N):
            if 12 <= j < 24:
                m = j - 12
                e = E[m]
                v = y[j] + h6 * (e * e * k1[j] + 2.0 * e * (k2[j] + k3[j]) + dy[j] - Lz[m])
                y[j] = pmin if v < pmin else (prel if v > prel else v)
            else:
                y[j] += h6 * (k1[j] + 2.0 * (k2[j] + k3[j]) + dy[j])
    ok &= _mechanics(te, y, geo, prm, dist, dy, mech, J, qb, Fh, M, hb)
    for j in range(N):
        if not math.isfinite(y[j]):
            return False
    return ok


@njit
def applied_input(u, prm, ua):
    """The D/A stage: fill ``ua`` (6,) with ``u`` (V) saturated at +-u_max and, with a D/A
    converter (LSB > 0), rounded to its LSB. Returns False (``ua`` untouched) if ``u`` is not finite."""
    for i in range(6):
        if not math.isfinite(u[i]):
            return False
    um, lsb = prm[I_UMAX], prm[I_DAC_LSB]
    for i in range(6):
        v = min(um, max(-um, u[i]))
        if lsb > 0.0:
            v = min(um, max(-um, np.round(v / lsb) * lsb))
        ua[i] = v
    return True


@njit
def step(y, mech, u, ua, t, dt, cached, geo, prm, dist):
    """One control period of ``dt`` (s) from time ``t`` with the command ``u`` (6,) V held: the D/A
    stage (``ua`` receives the applied input), then ``prm[I_SUBSTEPS]`` sub-steps of :func:`period`.
    Returns OK, BAD_INPUT (u not finite: nothing integrated) or NOT_FINITE."""
    if not applied_input(u, prm, ua):
        return BAD_INPUT
    uin = np.empty(6)
    g = prm[I_VGAIN]
    for i in range(6):
        uin[i] = g * ua[i]
    n = int(prm[I_SUBSTEPS])
    if period(y, mech, uin, t, dt / n, n, t + dt, cached, geo, prm, dist):
        return OK
    return NOT_FINITE
