"""Scalar hot path of the sliding-mode controllers (NCFS, NCFO): one control step in
plain Python floats, leg by leg.

Why: a numpy call on a 6-vector costs ~1 us here and the numpy formulation of a step
(:meth:`hexapod_control.sliding_mode._SlidingModeController.step` with
:func:`~hexapod_control.sliding_mode.sliding_mode_law`,
:func:`~hexapod_control.sliding_mode.adaptation_step` and the estimators) makes a few
hundred of them; the same arithmetic on floats is several times faster, which is
the controller node's sample-to-command latency and CPU share of a 2-core machine.

The numpy code stays the reference (readable, vectorised, used by the tests of the
law and the projection); this module repeats its operations in the same order, so
the two agree to round-off (``test_scalar_path_matches_numpy_reference``).  It covers
the configurations the controllers run in; :func:`applicable` says when, and the
controller falls back to the numpy path otherwise (first sample after a reset, ideal
sensor overrides).  Inputs are finite here (checked before).
"""
from __future__ import annotations

import math

import numpy as np

from . import _validation as _v
from .estimators import BiasedAccelerationTracker, VelocityEstimator

_CI = _v.INPUT_CLIP
_CS = _v.STATE_CLIP


def _c(x: float, lim: float) -> float:
    return lim if x > lim else (-lim if x < -lim else x)


def applicable(ctl, sensors) -> bool:
    """True if :func:`step` reproduces the numpy path for this controller and sample."""
    trackers = (ctl.velocity,) if ctl.bias_tracker is None else (ctl.velocity, ctl.bias_tracker)
    return (sensors.stroke_velocity_m_s is None and sensors.stroke_acceleration_m_s2 is None
            and sensors.load_force_rate_n_s is None
            and all(type(t) in (VelocityEstimator, BiasedAccelerationTracker) and t._initialised
                    for t in trackers)
            and ctl.acceleration._initialised and ctl.force_rate._initialised)


def _track(est, x, dt, acc):
    """VelocityEstimator / BiasedAccelerationTracker.update on lists; returns velocity."""
    pos, vel = est.position.tolist(), est.velocity.tolist()
    a0 = est._last_acceleration.tolist()
    npos, nvel = [0.0] * 6, [0.0] * 6
    if type(est) is BiasedAccelerationTracker:
        l1, l2, l3 = (float(v) for v in est._gains(dt))
        acc = [0.0] * 6 if acc is None else [_c(a, _CS) for a in acc]
        b = est.bias.tolist()
        nb = [0.0] * 6
        for i in range(6):
            pred = pos[i] + dt * vel[i] + dt * dt * ((2.0 * a0[i] + acc[i]) / 6.0 - 0.5 * b[i])
            pred_v = vel[i] + dt * (0.5 * (a0[i] + acc[i]) - b[i])
            r = x[i] - pred
            npos[i] = _c(pred + l1 * r, _CS)
            nvel[i] = _c(pred_v + l2 * r, _CS)
            nb[i] = _c(b[i] + l3 * r, _CS)
        est.bias = np.array(nb)
    else:
        a, bb = est._coefficients(dt)
        k = bb / dt
        if acc is None:
            acc = [0.0] * 6
            for i in range(6):
                pred = pos[i] + dt * vel[i]
                r = x[i] - pred
                npos[i] = _c(pred + a * r, _CS)
                nvel[i] = _c(vel[i] + k * r, _CS)
        else:
            acc = [_c(v, _CS) for v in acc]
            for i in range(6):
                pred = pos[i] + dt * vel[i] + dt * dt * (2.0 * a0[i] + acc[i]) / 6.0
                pred_v = vel[i] + 0.5 * dt * (a0[i] + acc[i])
                r = x[i] - pred
                npos[i] = _c(pred + a * r, _CS)
                nvel[i] = _c(pred_v + k * r, _CS)
    est._last_acceleration = np.array(acc)
    est.position, est.velocity = np.array(npos), np.array(nvel)
    return nvel


def _filters(ctl, F, raw_acc, dt):
    """FilteredDerivative of F and LowPassFilter of raw_acc - bias; returns (F', x_L'')."""
    fr, lp = ctl.force_rate, ctl.acceleration
    a = math.exp(-fr._w * dt)
    prev, der = fr.previous.tolist(), fr.derivative.tolist()
    nder = [_c(a * der[i] + (1.0 - a) * ((F[i] - prev[i]) / dt), _CS) for i in range(6)]
    fr.previous, fr.derivative = np.array(F), np.array(nder)
    bias = ctl._acceleration_bias()
    bias = [0.0] * 6 if isinstance(bias, float) else bias.tolist()
    c = -math.expm1(-lp._w * dt)
    val = lp.value.tolist()
    nval = [0.0] * 6
    for i in range(6):
        xi = _c(raw_acc[i] - bias[i], _CS)
        nval[i] = _c(val[i] + c * (xi - val[i]), _CS)
    lp.value = np.array(nval)
    return nder, nval


def _area_ratios(hc, x, P1, P2, cl):
    """(A1/V1, A2/V2) of one leg, a chamber at or below ``cl`` dropped, as in
    :func:`hexapod_control.hydraulics.regressors`; ``cl`` None: no clamp."""
    xc = min(max(x, 0.0), hc.stroke_m)
    a1v1 = hc.cap_area_m2 / (hc.cap_dead_volume_m3 + hc.cap_area_m2 * xc)
    a2v2 = hc.rod_area_m2 / (hc.rod_dead_volume_m3 + hc.rod_area_m2 * (hc.stroke_m - xc))
    if cl is not None:
        if P1 <= cl:
            a1v1 = 0.0
        if P2 <= cl:
            a2v2 = 0.0
    return a1v1, a2v2


def _phi12(hc, a1v1, a2v2):
    return hc.cap_area_m2 * a1v1 + hc.rod_area_m2 * a2v2, a1v1 + a2v2


def _phi4(hc, a1v1, a2v2, P1, P2, up, floor, ps):
    pr = hc.return_pressure_pa
    dp1 = max(ps - P1 if up else P1 - pr, floor)
    dp2 = max(P2 - pr if up else ps - P2, floor)
    return a1v1 * math.sqrt(dp1) + a2v2 * math.sqrt(dp2)


def step(ctl, t_s: float, dt: float, sensors, ref):
    """One step of ``ctl`` (an NCFS/NCFO controller); see the module docstring.

    Returns the :class:`~hexapod_control.interface.ControlOutput` and updates the
    controller's state exactly as its numpy ``step`` would.
    """
    from .interface import ControlOutput

    hc, gains = ctl.hydraulics, ctl.params
    x = [_c(v, _CI) for v in sensors.stroke_m.tolist()]
    P1 = [_c(v, _CI) for v in sensors.cap_pressure_pa.tolist()]
    P2 = [_c(v, _CI) for v in sensors.rod_pressure_pa.tolist()]
    ps = min(max(float(sensors.supply_pressure_pa), 0.0), _CI)
    if not ps > hc.return_pressure_pa:
        ps = hc.supply_pressure_pa
    A1, A2, m = hc.cap_area_m2, hc.rod_area_m2, hc.piston_mass_kg
    ncfo = ctl.mode == "ncfo"
    if ncfo:       # the acceleration of _velocity_acceleration()
        vacc = ctl._last_raw_acceleration.tolist()
    else:
        Fm = [_c(v, _CI) for v in sensors.load_force_n.tolist()]
        vacc = [(A1 * P1[i] - A2 * P2[i] - Fm[i]) / m for i in range(6)]
    aided = ctl.estimator_params.velocity_uses_acceleration
    xd = _track(ctl.velocity, x, dt, vacc if aided else None)
    if ctl.bias_tracker is not None and ctl.bias_tracker is not ctl.velocity:
        _track(ctl.bias_tracker, x, dt, vacc)
    if ncfo:
        F, raw = ctl._observe(np.array(x), np.array(xd), np.array(P1), np.array(P2))
        F, raw = F.tolist(), raw.tolist()
    else:
        F = Fm
        raw = [(A1 * P1[i] - A2 * P2[i] - F[i]) / m for i in range(6)]
    Fr, xdd = _filters(ctl, F, raw, dt)

    ad = gains.adaptation
    active = bool(ad.enabled and float(t_s) >= ad.start_time_s)
    if active and not ctl._switched_on:
        ctl._switched_on = True
        if ad.theta_before_start is not None:
            ctl.theta_hat = np.tile(ad.theta_hat0, (6, 1))
    th = ctl.theta_hat.tolist()
    lam, k, phi_b, umax = gains.lambda_1_s, gains.switching_gain_m_s3, gains.boundary_layer_m_s2, gains.u_max_v
    lam2, lamsq = 2.0 * lam, lam * lam
    lead = gains.velocity_lead_s + ctl.command_delay_s
    lead_ref = gains.velocity_lead_source != "measured"
    kap = gains.measured_velocity_weight
    kap_r = 1.0 - kap
    cl = gains.cavitation_clamp_pa if gains.cavitation_clamp_pa > 0.0 else None
    floor = gains.dp_floor_pa
    rs, rv, ra, rj = (ref.stroke_m.tolist(), ref.velocity_m_s.tolist(), ref.acceleration_m_s2.tolist(),
                      ref.jerk_m_s3.tolist())
    if active:
        gain = ad.rate_gain.tolist()
        tmin, tmax = ad.theta_min.tolist(), ad.theta_max.tolist()
    u, e, s, sat = [0.0] * 6, [0.0] * 6, [0.0] * 6, [False] * 6
    new_th = th
    if active:
        new_th = [row[:] for row in th]
    for i in range(6):
        t0, t1, t2, t3 = th[i]
        ei = x[i] - rs[i]
        edi = xd[i] - rv[i]
        eddi = xdd[i] - ra[i]
        si = eddi + lam2 * edi + lamsq * ei
        dP = P1[i] - P2[i]
        a1v1, a2v2 = _area_ratios(hc, x[i], P1[i], P2[i], cl)
        phi1, phi2 = _phi12(hc, a1v1, a2v2)
        xv = xd[i] if kap == 1.0 else kap * xd[i] + kap_r * rv[i]
        x2c = xv + lead * (ra[i] if lead_ref else xdd[i]) if lead > 0.0 else xv
        f_hat = -t0 * phi1 * x2c - t1 * phi2 * dP - t2 * Fr[i]
        u_hat = -f_hat + rj[i] - lam2 * eddi - lamsq * edi
        v = -k * min(max(si / phi_b, -1.0), 1.0)
        num = u_hat + v
        up = num >= 0.0
        p1, p2 = phi1, phi2
        phi4 = _phi4(hc, a1v1, a2v2, P1[i], P2[i], up, floor, ps)
        if cl is not None and phi4 <= 0.0:   # both chambers clamped: the unclamped model
            a1v1, a2v2 = _area_ratios(hc, x[i], P1[i], P2[i], None)
            p1, p2 = _phi12(hc, a1v1, a2v2)
            phi4 = _phi4(hc, a1v1, a2v2, P1[i], P2[i], up, floor, ps)
        uu = num / (t3 * phi4)
        ui = min(max(uu, -umax), umax)
        u[i], e[i], s[i], sat[i] = ui, ei, si, abs(uu) > umax
        if active:
            Y = (-p1 * xd[i] * si, -p2 * dP * si, -Fr[i] * si, phi4 * ui * si)
            row = new_th[i]
            for j in range(4):
                rate = gain[j] * Y[j]
                if not math.isfinite(rate):
                    rate = 0.0
                if (row[j] >= tmax[j] and rate > 0.0) or (row[j] <= tmin[j] and rate < 0.0):
                    rate = 0.0
                nv = row[j] + dt * rate
                if not math.isfinite(nv):
                    nv = row[j]
                row[j] = min(max(nv, tmin[j]), tmax[j])
    if active:
        ctl.theta_hat = np.array(new_th)
    ctl.last_u = np.array(u)
    at_bound = (ctl.theta_hat <= ad.theta_min) | (ctl.theta_hat >= ad.theta_max)
    return ControlOutput.from_owned(u=np.array(u), e=np.array(e), s=np.array(s), theta_hat=ctl.theta_hat.copy(),
                                    load_force_used_n=np.array(F), saturated=np.array(sat),
                                    theta_at_bound=at_bound, adaptation_active=active, mode=ctl.mode,
                                    message="u saturated" if any(sat) else "")
