"""Tests of the hydraulic plant (seeds fixed; each test can fail)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hexapod_kinematics as hk
from hexapod_plant import (DisturbanceSpec, HexapodPlant, PlantParams, SensorParams, kernels,
                           load_disturbance_spec, load_profile, make_disturbance)

DT = 0.002
# Accuracy references (12 bit of the realistic ranges: 122 um, 1.22 kPa): integration errors
# must stay far below the resolution of any DAQ a rig would use.
POS_LSB = 0.5 / 2 ** 12
P_LSB = 5e6 / 2 ** 12


def make(geom, inertia, profile="paper", dist=None, seed=0, **kw):
    p = load_profile(profile)
    if kw:
        p = p.replace(**kw)
    return HexapodPlant(geom, inertia, p, dist, seed=seed)


def sine_u(t, amp=0.8, f=2.0):
    return amp * np.sin(2 * np.pi * f * t + np.arange(6))


# ---------------------------------------------------------------- right-hand side
def _random_states(pl, geom, rng, n):
    """States beyond both end stops, pressures at and beyond the limits and inside the orifice
    regularization band, spool positions of both signs."""
    for trial in range(n):
        y = pl.state
        y[:6] = geom.neutral_pose + rng.uniform(-1, 1, 6) * [0.1, 0.1, 0.25, 0.1, 0.1, 0.1]
        if trial % 3 == 0:
            y[2] += rng.choice([-1.0, 1.0]) * 0.27        # legs past an end stop
        y[6:12] = rng.uniform(-1, 1, 6) * 0.5
        y[12:24] = np.clip(rng.uniform(-0.2e6, 3.2e6, 12), 0.0, 3e6)
        if trial % 4 == 0:
            y[12:24] = rng.choice([0.0, 3e6, 2e6, 2e6 + 5e3, 2e6 - 3e3, 4e3], 12)
        if pl.n_state > 24:
            y[24:36] = rng.uniform(-1, 1, 12) * np.r_[np.full(6, 3e-3), np.full(6, 0.3)]
        u = np.clip(rng.uniform(-12, 12, 6), -10, 10)
        u[trial % 6] = 0.0
        yield trial, y, pl.applied_input(u), (61.3 if trial % 2 else 10.0)


@pytest.mark.parametrize("profile", ["paper", "realistic"])
@pytest.mark.parametrize("dist", [None, "paper", "random", "payload_step"])
def test_platform_acceleration_solves_equations_of_motion(geom, inertia, profile, dist):
    """X'' of the right-hand side satisfies M X'' + V X' + G + J^T d = J^T F_d with M, V (the
    Christoffel form) and J from hexapod_kinematics, F_d = F_h - m q'' the load-cell force and
    q'' = J X'' + J'X', on states beyond the end stops and with every disturbance kind."""
    rng = np.random.default_rng(11)
    pl = HexapodPlant(geom, inertia, load_profile(profile), load_disturbance_spec(dist) if dist else None)
    pl.reset()
    mp = pl.params.piston_mass_kg
    for trial, y, u, t in _random_states(pl, geom, rng, 30):
        X, Xd = y[:6], y[6:12]
        dg = pl.diagnostics(y, u, t)
        J = hk.leg_jacobian(geom, X)
        np.testing.assert_allclose(dg["J"], J, atol=1e-12)
        np.testing.assert_allclose(dg["q"], hk.inverse_kinematics(geom, X), atol=1e-12)
        np.testing.assert_allclose(dg["qd"], J @ Xd, atol=1e-12)
        Xdd = dg["Xdd"]
        lhs = inertia.mass_matrix(X) @ Xdd + inertia.coriolis_matrix(X, Xd) @ Xd + inertia.gravity_vector(X)
        lhs += J.T @ dg["d"]
        np.testing.assert_allclose(lhs, J.T @ dg["Fd"], rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(dg["Fd"], dg["Fh"] - mp * dg["qdd"], rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(dg["qdd"], J @ Xdd + dg["qdd_bias"], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(pl.plant_rhs(t, y, u)[6:12], Xdd)


@pytest.mark.parametrize("profile", ["paper", "realistic"])
def test_pressure_diagonal_is_the_derivative_of_the_rates(geom, inertia, profile):
    """The integrating factor's L = d P'/d P (own orifice slope + leakage) equals central finite
    differences of the right-hand side, away from an active pressure limit."""
    rng = np.random.default_rng(5)
    pl = HexapodPlant(geom, inertia, load_profile(profile).replace(leakage_m3_s_pa=2e-13), None)
    pl.reset()
    checked = 0
    for trial, y, u, t in _random_states(pl, geom, rng, 40):
        L = pl.diagnostics(y, u, t)["dPd_dP"]
        for j in range(12):
            P = y[12 + j]
            h = 1.0
            if not 2 * h < P < 3e6 - 2 * h:
                continue
            yp, ym = y.copy(), y.copy()
            yp[12 + j] += h
            ym[12 + j] -= h
            fd = (pl.plant_rhs(t, yp, u)[12 + j] - pl.plant_rhs(t, ym, u)[12 + j]) / (2 * h)
            if fd == 0.0 and L[j] != 0.0:
                continue   # the rate is held at zero at a limit (the valve absorbs the flow)
            assert fd == pytest.approx(L[j], rel=1e-4, abs=1e-6), (trial, j, P)
            checked += 1
    assert checked > 300


@pytest.mark.parametrize("profile", ["paper", "realistic"])
def test_step_cache_is_the_state_it_ends_at(geom, inertia, profile):
    """The valve-independent part the integrator keeps from the end of a period (reused as the
    next period's first stage and by truth/measure) is the right-hand side at that state: a run
    through an end stop and the pressure limits stepped with the cache equals the same run with
    the cache dropped before every period, and truth() equals a fresh evaluation."""
    a = make(geom, inertia, profile, dist=DisturbanceSpec(kind="paper", onset_s=0.5))
    b = make(geom, inertia, profile, dist=DisturbanceSpec(kind="paper", onset_s=0.5))
    a.reset()
    b.reset()
    hit_stop = hit_limit = False
    for k in range(1250):
        if k < 250:
            u = 2.0 * np.sin(2 * np.pi * 2 * k * DT + np.arange(6))
        else:
            u = 10.0 * np.sign(np.sin(2 * np.pi * 0.4 * k * DT + np.arange(6)))
        a.step(u, DT)
        b.set_state(b.state)       # drops the cache
        b.step(u, DT)
        ya = a.state
        hit_limit |= bool(np.any(ya[12:24] <= 0.0) or np.any(ya[12:24] >= 3e6))
        ta = a.truth()
        hit_stop |= bool(np.any(ta.stroke_m < 0) or np.any(ta.stroke_m > 0.5))
        if k % 50 == 0:
            dg = a.diagnostics()
            np.testing.assert_allclose(ta.stroke_m, dg["q"] - geom.q0_m, rtol=0, atol=1e-15)
            np.testing.assert_allclose(ta.load_force_n, dg["Fd"], rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(ta.stroke_velocity_m_s, dg["qd"], rtol=0, atol=1e-15)
    assert hit_stop and hit_limit, (hit_stop, hit_limit)
    np.testing.assert_allclose(a.state, b.state, rtol=1e-12, atol=1e-9)


def test_interpreted_kernels_match_compiled(geom, inertia):
    """The same 40 periods with NUMBA_DISABLE_JIT=1 (the kernels as plain Python, in a
    subprocess) and compiled agree to round-off."""
    import os
    import subprocess
    import sys
    code = (
        "import numpy as np, hexapod_kinematics as hk\n"
        "from hexapod_plant import HexapodPlant, load_profile\n"
        "pl = HexapodPlant(hk.Geometry(), hk.PlatformInertia(), load_profile('realistic'), 'random')\n"
        "pl.reset(t0=0.0)\n"
        "for k in range(40):\n"
        "    pl.step(3.0 * np.sin(0.3 * k + np.arange(6)), 0.002)\n"
        "print(repr(np.r_[pl.state, pl.truth().load_force_n].tolist()))\n")
    out = {}
    for jit in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=jit)
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        out[jit] = np.array(eval(r.stdout.strip().splitlines()[-1]))
    scale = np.r_[np.full(12, 1.0), np.full(12, 1e6), np.full(12, 1e-3), np.full(6, 1e4)]
    np.testing.assert_array_less(np.abs(out["0"] - out["1"]), 1e-12 * scale)


# ---------------------------------------------------------------- equilibrium
@pytest.mark.parametrize("profile", ["paper", "realistic"])
@pytest.mark.parametrize("offset", [np.zeros(6), np.array([0.03, -0.02, 0.05, 0.02, -0.03, 0.04])])
def test_equilibrium_pressures_hold_platform(geom, inertia, profile, offset):
    X0 = geom.neutral_pose + offset
    pl = make(geom, inertia, profile, leakage_m3_s_pa=0.0)
    pl.reset(X0)
    tr = pl.truth()
    J = hk.force_jacobian(geom, X0)
    F_static = np.linalg.solve(J.T, inertia.gravity_vector(X0))
    p = pl.params
    F_h = p.cap_area_m2 * tr.cap_pressure_pa - p.rod_area_m2 * tr.rod_pressure_pa
    np.testing.assert_allclose(F_h, F_static, rtol=1e-3)
    np.testing.assert_allclose(tr.load_force_n, F_static, rtol=1e-3)
    for _ in range(500):  # 1 s, u = 0, C_t = 0
        pl.step(np.zeros(6), DT)
    tr = pl.truth()
    assert np.max(np.abs(tr.pose - X0)) < 1e-9
    assert np.max(np.abs(tr.twist)) < 1e-9


# ---------------------------------------------------------------- oil continuity
@pytest.mark.parametrize("leak", [0.0, 2e-13])
def test_oil_continuity(geom, inertia, leak):
    """int Q1 - int leak = dV1 + int V1/beta dP1 (and the rod-side analogue), per leg."""
    p = load_profile("paper").replace(leakage_m3_s_pa=leak)
    pl = HexapodPlant(geom, inertia, p, None, track_flows=True)
    pl.reset()
    beta = p.bulk_modulus_pa
    d0 = pl.diagnostics()
    V1p, V2p = d0["V1"], d0["V2"]
    P1p, P2p = pl.state[12:18], pl.state[18:24]
    comp1 = np.zeros(6)
    comp2 = np.zeros(6)
    V10, V20 = V1p.copy(), V2p.copy()
    for k in range(500):
        pl.step(sine_u(k * DT, 1.5, 1.5), DT)
        d = pl.diagnostics()
        y = pl.state
        P1, P2 = y[12:18], y[18:24]
        # trapezoid of V dP / beta along the sampled trajectory
        comp1 += 0.5 * (V1p + d["V1"]) * (P1 - P1p) / beta
        comp2 += 0.5 * (V2p + d["V2"]) * (P2 - P2p) / beta
        V1p, V2p, P1p, P2p = d["V1"], d["V2"], P1.copy(), P2.copy()
    q1, q2, lk = pl.flow_integrals
    lhs1 = q1 - lk
    rhs1 = (V1p - V10) + comp1
    lhs2 = -q2 + lk            # net flow into the rod chamber
    rhs2 = (V2p - V20) + comp2
    scale = np.max(np.abs(q1)) + 1e-12
    assert scale > 1e-5  # oil did move (about 10 cm^3 or more)
    np.testing.assert_allclose(lhs1, rhs1, atol=2e-5 * scale)
    np.testing.assert_allclose(lhs2, rhs2, atol=2e-5 * scale)
    if leak > 0:
        assert np.max(np.abs(lk)) > 1e-3 * scale


# ---------------------------------------------------------------- natural frequency
def test_heave_natural_frequency(geom, inertia):
    """Small symmetric pressure step, u = 0, b = 0: heave frequency vs
    sqrt(beta (A1^2/V1 + A2^2/V2) / m_eff), m_eff = (M + m J^T J)_zz / sum_i J_iz^2
    (the mass seen by one leg in the heave mode; the heave mode decouples by symmetry)."""
    pl = make(geom, inertia)
    pl.reset()
    p = pl.params
    y = pl.state
    y[12:18] += 2e4  # +20 kPa cap side on every leg
    pl.set_state(y)
    d = pl.diagnostics()
    J = d["J"]
    xl = d["q"] - geom.q0_m
    V1 = p.cap_dead_volume_m3 + p.cap_area_m2 * xl[0]
    V2 = p.rod_dead_volume_m3 + p.rod_area_m2 * (p.stroke_m - xl[0])
    k_leg = p.bulk_modulus_pa * (p.cap_area_m2 ** 2 / V1 + p.rod_area_m2 ** 2 / V2)   # oil-column stiffness
    Mt = inertia.mass_matrix(geom.neutral_pose) + p.piston_mass_kg * J.T @ J
    s = np.sum(J[:, 2] ** 2)
    m_eff = Mt[2, 2] / s
    f_pred = math.sqrt(k_leg / m_eff) / (2 * math.pi)
    z = []
    for _ in range(400):
        pl.step(np.zeros(6), DT)
        z.append(pl.truth().pose[2])
    z = np.array(z) - np.mean(z)
    t = DT * np.arange(1, len(z) + 1)
    sgn = np.signbit(z)
    idx = np.nonzero(sgn[1:] != sgn[:-1])[0]
    # linear interpolation of the zero crossings
    tc = t[idx] - z[idx] * DT / (z[idx + 1] - z[idx])
    f_meas = (len(tc) - 1) / (2 * (tc[-1] - tc[0]))
    assert 20 < f_pred < 200
    assert abs(f_meas / f_pred - 1) < 0.10, (f_meas, f_pred)
    # rotation stays (numerically) zero: heave decoupled
    assert np.max(np.abs(pl.truth().pose[3:])) < 1e-9


# ---------------------------------------------------------------- end stops
@pytest.mark.parametrize("profile", ["paper", "realistic"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_end_stops_hold_full_opening(geom, inertia, profile, sign):
    pl = make(geom, inertia, profile)
    pl.reset()
    p = pl.params
    prev = pl.truth().stroke_m
    vmax = 0.0
    for k in range(1500):  # 3 s of full opening
        pl.step(sign * p.u_max * np.ones(6), DT)
        tr = pl.truth()
        y = pl.state
        assert np.all(np.isfinite(y))
        assert np.all(y[12:24] >= p.min_pressure_pa) and np.all(y[12:24] <= p.relief_pressure_pa)
        jump = np.max(np.abs(tr.stroke_m - prev))
        vmax = max(vmax, jump / DT)
        prev = tr.stroke_m
    # full flow 1e-3 m^3/s over A2 is < 0.5 m/s: nothing teleports
    assert vmax < 0.6
    xl = pl.truth().stroke_m
    if sign > 0:
        assert np.all(np.abs(xl - p.stroke_m) < 5e-4)   # held at the top stop (80 um penetration)
    else:
        assert np.all(np.abs(xl) < 5e-4)
    # the stop carries the hydraulic thrust: pressures saturate to the supply on the driven side
    tr = pl.truth()
    driven = tr.cap_pressure_pa if sign > 0 else tr.rod_pressure_pa
    drained = tr.rod_pressure_pa if sign > 0 else tr.cap_pressure_pa
    assert np.all(driven > 0.95 * p.supply_pressure_pa)
    # true steady state at the stop (no spurious RK fixed point): drained side at tank, at rest
    assert np.all(drained < 1e3)
    assert np.max(np.abs(tr.stroke_velocity_m_s)) < 1e-6


def test_end_stop_held_two_substeps_no_chatter(geom, inertia):
    """Regression: with the orifice integrating factor kept at an active pressure limit, a stop
    held with the valve fully open settles to the true rest state even at 2 sub-steps (before:
    ~1 mm/s numerical chatter, the drained chamber pumped up to ~1.4 kPa)."""
    for sign in (1.0, -1.0):
        pl = make(geom, inertia, "paper", substeps=2)
        pl.reset()
        vmax = 0.0
        for k in range(1500):
            pl.step(sign * pl.params.u_max * np.ones(6), DT)
            if k >= 1400:
                vmax = max(vmax, np.max(np.abs(pl.truth().stroke_velocity_m_s)))
        tr = pl.truth()
        drained = tr.rod_pressure_pa if sign > 0 else tr.cap_pressure_pa
        assert vmax < 1e-6 and np.all(drained < 1e3), (sign, vmax, drained)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pressures_stay_physical_random_inputs(geom, inertia, seed):
    """Random bang-bang-ish commands plus the paper disturbance (early onset): P in [0, P_relief]."""
    rng = np.random.default_rng(seed)
    dist = DisturbanceSpec(kind="paper", onset_s=0.0, amplitude_n=4000.0)
    pl = make(geom, inertia, "paper", dist=dist)
    pl.reset()
    p = pl.params
    u = np.zeros(6)
    lo, hi = np.inf, -np.inf
    for k in range(1000):
        if k % 25 == 0:
            u = rng.uniform(-10, 10, 6)
        pl.step(u, DT)
        P = pl.state[12:24]
        assert np.all(np.isfinite(pl.state))
        lo, hi = min(lo, P.min()), max(hi, P.max())
    assert lo >= p.min_pressure_pa and hi <= p.relief_pressure_pa


# ---------------------------------------------------------------- convergence
def _run_n(geom, inertia, n, T=0.3):
    pl = make(geom, inertia, "paper", substeps=n)
    pl.reset()
    for k in range(int(round(T / DT))):
        pl.step(sine_u(k * DT), DT)
    return pl.truth()


def test_rk4_convergence_order_and_chosen_substeps(geom, inertia):
    ref = _run_n(geom, inertia, 64)
    err_x, err_p = {}, {}
    for n in (2, 4, 8, 16):
        tr = _run_n(geom, inertia, n)
        err_x[n] = np.max(np.abs(tr.stroke_m - ref.stroke_m))
        err_p[n] = max(np.max(np.abs(tr.cap_pressure_pa - ref.cap_pressure_pa)),
                       np.max(np.abs(tr.rod_pressure_pa - ref.rod_pressure_pa)))
    order_x = math.log2(err_x[8] / err_x[16])
    order_p = math.log2(err_p[8] / err_p[16])
    assert 3.4 < order_x < 4.6, err_x
    assert 3.4 < order_p < 4.6, err_p
    n = load_profile("paper").substeps
    assert n == 4
    assert err_x[n] < 1e-3 * POS_LSB and err_p[n] < 2e-2 * P_LSB, (err_x, err_p)


# ---------------------------------------------------------------- valve / orifice
@pytest.mark.parametrize("xv", [1e-3, -1e-3])
@pytest.mark.parametrize("p1,p2", [(0.5e6, 1.0e6), (1.5e6, 0.3e6)])
def test_valve_flow_direction(xv, p1, p2):
    p = PlantParams()
    q1, q2, _, _ = kernels.valve_flows(p.flow_gain * xv, p1, p2, p.supply_pressure_pa, 0.0, p.dp_reg_pa)
    q1, q2 = [q1], [q2]
    k = p.flow_gain * abs(xv)
    if xv > 0:  # supply -> cap, rod -> tank
        assert q1[0] == pytest.approx(k * math.sqrt(p.supply_pressure_pa - p1))
        assert q2[0] == pytest.approx(k * math.sqrt(p2))
    else:       # cap -> tank, supply -> rod  (both negative)
        assert q1[0] == pytest.approx(-k * math.sqrt(p1))
        assert q2[0] == pytest.approx(-k * math.sqrt(p.supply_pressure_pa - p2))


@pytest.mark.parametrize("xv", [1e-3, -1e-3])
def test_reverse_flow_remark2(xv):
    """Chamber pressure above supply (x_v > 0, cap) or rod pressure above supply (x_v < 0): flow reverses."""
    p = PlantParams()
    ps = p.supply_pressure_pa
    P_hi = 2.5e6
    q1, q2, _, _ = kernels.valve_flows(p.flow_gain * xv, P_hi, P_hi, ps, 0.0, p.dp_reg_pa)
    q1, q2 = [q1], [q2]
    k = p.flow_gain * abs(xv)
    if xv > 0:
        assert q1[0] == pytest.approx(-k * math.sqrt(P_hi - ps))   # back into the supply line
    else:
        assert q2[0] == pytest.approx(k * math.sqrt(P_hi - ps))    # Q2 > 0 with x_v < 0: out of the rod side


def test_orifice_regularization_is_c1_and_finite():
    reg = 1e4

    def f(x):
        return np.array([kernels.signed_sqrt_reg(float(v), reg)[0] for v in x])
    e = 1e-3
    assert f([reg])[0] == pytest.approx(math.sqrt(reg), rel=1e-12)
    slope_in = (f([reg])[0] - f([reg - e])[0]) / e
    slope_out = (f([reg + e])[0] - f([reg])[0]) / e
    assert slope_in == pytest.approx(0.5 / math.sqrt(reg), rel=1e-4)
    assert slope_out == pytest.approx(0.5 / math.sqrt(reg), rel=1e-4)
    assert f([0.0])[0] == 0.0
    assert (f([e])[0] - f([-e])[0]) / (2 * e) == pytest.approx(1.25 / math.sqrt(reg), rel=1e-6)
    x = np.linspace(-3 * reg, 3 * reg, 2001)
    assert np.all(np.diff(f(x)) > 0)  # monotone
    np.testing.assert_allclose(f(-x), -f(x))
    # the returned slope (the integrating factor's orifice term) is the derivative
    for v in (-5 * reg, -reg, -0.3 * reg, 0.0, 0.7 * reg, reg, 4 * reg):
        h = 1e-3
        fd = (f([v + h])[0] - f([v - h])[0]) / (2 * h)
        assert kernels.signed_sqrt_reg(v, reg)[1] == pytest.approx(fd, rel=1e-6)


def test_regularization_effect_negligible(geom, inertia):
    """dp_reg = 1e4 Pa vs 1e3 Pa on a 1 s sinusoidal run: difference far below the sensor LSB."""
    out = []
    for reg in (1e4, 1e3):
        pl = make(geom, inertia, "paper", dp_reg_pa=reg, substeps=8)
        pl.reset()
        for k in range(500):
            pl.step(sine_u(k * DT, 3.0, 1.0), DT)
        out.append(pl.truth())
    assert np.max(np.abs(out[0].stroke_m - out[1].stroke_m)) < 0.01 * POS_LSB
    assert np.max(np.abs(out[0].cap_pressure_pa - out[1].cap_pressure_pa)) < 0.1 * P_LSB


# ---------------------------------------------------------------- disturbance / load cell
def test_paper_disturbance_profile():
    d = make_disturbance("paper")
    assert np.all(d(59.99) == 0.0)
    np.testing.assert_allclose(d(60.25), 2500 * math.sin(math.pi * 60.25))
    np.testing.assert_allclose(d(61.5), np.full(6, 2500 * math.sin(math.pi * 61.5)))


@pytest.mark.parametrize("scenario", ["paper", "payload_step", "random"])
def test_load_cell_sees_disturbance_in_full(geom, inertia, scenario):
    """F_d (load cell) - J^-T (M X'' + V X' + G) = d: the observer (3) misses exactly d."""
    spec = load_disturbance_spec(scenario)
    t0 = 61.3
    pl = make(geom, inertia, "paper", dist=spec)
    pl.reset(t0=t0)
    for k in range(100):
        pl.step(sine_u(t0 + k * DT), DT)
    X, Xd = pl.truth().pose, pl.truth().twist
    dg = pl.diagnostics()
    J = hk.force_jacobian(geom, X)
    gen = inertia.mass_matrix(X) @ dg["Xdd"] + inertia.coriolis_matrix(X, Xd) @ Xd + inertia.gravity_vector(X)
    F_obs = np.linalg.solve(J.T, gen)
    tr = pl.truth()
    assert np.max(np.abs(tr.disturbance_n)) > 10.0
    np.testing.assert_allclose(tr.load_force_n - F_obs, tr.disturbance_n, atol=1e-6 * 1e4)
    np.testing.assert_allclose(pl.measure().load_force_n, tr.load_force_n)
    if scenario == "payload_step":
        np.testing.assert_allclose(J.T @ tr.disturbance_n, [0, 0, spec.mass_kg * 9.80665, 0, 0, 0], atol=1e-8)


def test_assigning_disturbance_takes_effect(geom, inertia):
    """Assigning plant.disturbance replaces the load the kernels are given from the next period on."""
    pl = make(geom, inertia, "paper")
    pl.reset(t0=61.3)
    pl.disturbance = DisturbanceSpec(kind="paper", onset_s=0.0, amplitude_n=2500.0)
    pl.step(np.zeros(6), DT)
    np.testing.assert_allclose(pl.truth().disturbance_n, 2500 * math.sin(math.pi * (61.3 + DT)))
    pl.disturbance = None
    pl.step(np.zeros(6), DT)
    assert np.all(pl.truth().disturbance_n == 0.0)


def test_random_disturbance_seeded():
    a = make_disturbance(DisturbanceSpec(kind="random", std_n=300.0, seed=3))
    b = make_disturbance(DisturbanceSpec(kind="random", std_n=300.0, seed=3))
    c = make_disturbance(DisturbanceSpec(kind="random", std_n=300.0, seed=4))
    t = np.linspace(0, 200, 20001)
    xa = np.array([a(ti) for ti in t])
    np.testing.assert_array_equal(xa, np.array([b(ti) for ti in t]))
    assert not np.allclose(xa, np.array([c(ti) for ti in t]))
    assert 200 < xa.std() < 400


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize("field,value", [
    ("cap_area_m2", 0.0), ("rod_area_m2", -1e-3), ("bulk_modulus_pa", float("nan")),
    ("supply_pressure_pa", float("inf")), ("piston_mass_kg", 0.0), ("cap_dead_volume_m3", -1.0),
    ("discharge_coefficient", 1.5), ("relief_pressure_pa", 1e6), ("leakage_m3_s_pa", -1e-12),
    ("substeps", 0), ("valve_dynamics", "third_order"), ("dp_reg_pa", 0.0), ("stroke_m", float("nan")),
    ("dac_bits", -1), ("dac_bits", 2.5), ("dac_bits", True),
])
def test_params_validation_names_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        PlantParams(**{field: value})


@pytest.mark.parametrize("field,value", [("adc_bits", -1), ("lpf_cutoff_hz", -5.0),
                                         ("pressure_range_pa", 0.0), ("force_noise_std_n", float("nan"))])
def test_sensor_validation_names_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        SensorParams(**{field: value})


def test_disturbance_validation_names_parameter():
    with pytest.raises(ValueError, match="kind"):
        DisturbanceSpec(kind="earthquake")
    with pytest.raises(ValueError, match="amplitude_n"):
        DisturbanceSpec(kind="paper", amplitude_n=float("nan"))


def test_step_rejects_bad_input(geom, inertia):
    pl = make(geom, inertia)
    with pytest.raises(ValueError):
        pl.step(np.full(6, np.nan), DT)
    with pytest.raises(ValueError):
        pl.step(np.zeros(6), 0.0)


# ---------------------------------------------------------------- commands within a period
@pytest.mark.parametrize("profile", ["paper", "realistic"])
def test_schedule_pieces_chain_exactly(geom, inertia, profile):
    """One command split into pieces on sub-step boundaries is the same integration as step()."""
    a, b = make(geom, inertia, profile, dist="paper"), make(geom, inertia, profile, dist="paper")
    a.reset(t0=60.0)
    b.reset(t0=60.0)
    for k in range(50):
        u = sine_u(k * DT, 1.5, 3.0)
        a.step(u, DT)
        b.step_schedule([(0.0, u), (0.0005, u), (0.0015, u)], DT)
    np.testing.assert_allclose(b.state, a.state, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(b.truth().load_force_n, a.truth().load_force_n, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("switch_s", [0.00037, 0.001, 0.0019])
def test_schedule_switches_at_the_offset(geom, inertia, switch_s):
    """A command arriving switch_s into the period: converges to a fine integration of the
    same piecewise input (64 sub-steps), and differs from holding either command throughout
    by the share of the period each was held (first order in the hold time)."""
    u0, u1 = np.full(6, -1.0), np.full(6, 2.0)
    runs = {}
    for name, n, sched in [("coarse", 4, [(0.0, u0), (switch_s, u1)]), ("fine", 64, [(0.0, u0), (switch_s, u1)]),
                           ("u0", 64, [(0.0, u0)]), ("u1", 64, [(0.0, u1)])]:
        pl = make(geom, inertia, substeps=n)
        pl.reset()
        P0 = pl.state[12:24].copy()
        pl.step_schedule(sched, DT)
        runs[name] = pl.state[12:24] - P0
    scale = np.abs(runs["u1"] - runs["u0"]).max()
    assert np.abs(runs["coarse"] - runs["fine"]).max() < 1e-5 * scale   # 4 sub-steps: ~1e-6
    w = switch_s / DT           # share of the period u0 was held
    blend = w * runs["u0"] + (1 - w) * runs["u1"]
    assert np.abs(runs["fine"] - blend).max() < 0.05 * scale, (runs["fine"], blend)


def test_schedule_rejects_bad_offsets(geom, inertia):
    pl = make(geom, inertia)
    pl.reset()
    y0 = pl.state.copy()
    for sched in ([], [(0.001, np.zeros(6))], [(0.0, np.zeros(6)), (0.002, np.zeros(6))],
                  [(0.0, np.zeros(6)), (0.001, np.zeros(6)), (0.0005, np.zeros(6))],
                  [(0.0, np.zeros(6)), (float("nan"), np.zeros(6))]):
        with pytest.raises(ValueError, match="offsets"):
            pl.step_schedule(sched, DT)
    with pytest.raises(ValueError, match="finite"):
        pl.step_schedule([(0.0, np.zeros(6)), (0.001, np.full(6, np.inf))], DT)
    np.testing.assert_array_equal(pl.state, y0)   # nothing integrated


# ---------------------------------------------------------------- determinism / sensors
def _meas_run(geom, inertia, seed, n=200):
    pl = make(geom, inertia, "realistic", dist="random", seed=seed)
    pl.reset()
    out = []
    for k in range(n):
        pl.step(sine_u(k * DT), DT)
        m = pl.measure()
        out.append(np.concatenate([m.leg_length_m, m.cap_pressure_pa, m.rod_pressure_pa, m.load_force_n]))
    return np.array(out), pl


@pytest.mark.parametrize("bits", [0, 12])
def test_valve_commands_pass_the_dac(geom, inertia, bits):
    # The D/A converter: saturate at u_max, then round to 2 u_max / 2**bits; the step applies
    # exactly what applied_input says (the same state as stepping the quantized command).
    pl = make(geom, inertia, dac_bits=bits)
    lsb = 2 * pl.params.u_max / 2 ** bits if bits else 0.0
    u = np.array([0.00123, -0.0025, 3.3333333, -7.77777, 12.0, -1e6])
    ua = pl.applied_input(u)
    clipped = np.clip(u, -pl.params.u_max, pl.params.u_max)
    if bits:
        np.testing.assert_allclose(ua, np.round(clipped / lsb) * lsb, rtol=0, atol=1e-15)
        assert np.all(np.abs(ua - clipped) <= lsb / 2 + 1e-15)
        assert ua[0] == 0.0 and ua[1] == -lsb   # below half an LSB: the valve sees nothing
    else:
        np.testing.assert_array_equal(ua, clipped)
    other = make(geom, inertia, dac_bits=0)
    pl.step(u, DT)
    other.step(ua, DT)
    np.testing.assert_array_equal(pl.state, other.state)
    with pytest.raises(ValueError, match="finite"):
        pl.applied_input([np.nan] * 6)


def test_determinism_with_seed(geom, inertia):
    a, _ = _meas_run(geom, inertia, 7)
    b, _ = _meas_run(geom, inertia, 7)
    c, _ = _meas_run(geom, inertia, 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_realistic_measurements_quantized_and_close(geom, inertia):
    a, pl = _meas_run(geom, inertia, 1)
    tr = pl.truth()
    m = pl.measure()
    s = pl.params.sensors
    pos_lsb, p_lsb = s.position_range_m / 2 ** s.adc_bits, s.pressure_range_pa / 2 ** s.adc_bits
    xl = m.leg_length_m - geom.q0_m
    np.testing.assert_allclose(np.round(xl / pos_lsb) * pos_lsb, xl, atol=1e-12)
    np.testing.assert_allclose(np.round(m.cap_pressure_pa / p_lsb) * p_lsb, m.cap_pressure_pa, atol=1e-6)
    # filtered + quantized measurement within a few LSB / noise of the truth (LPF lag at 2 Hz is small)
    assert np.max(np.abs(m.leg_length_m - tr.leg_length_m)) < 3 * pos_lsb + 4 * s.position_noise_std_m
    assert np.max(np.abs(m.cap_pressure_pa - tr.cap_pressure_pa)) < 0.1e6
    assert abs(m.supply_pressure_pa - 2e6) < 20e3


def test_paper_profile_is_the_equations_as_written():
    p = load_profile("paper")
    r = load_profile("realistic")
    assert p.viscous_n_s_m == 0 and p.leakage_m3_s_pa == 0 and p.valve_dynamics == "none"
    assert p.sensors == SensorParams()
    th = p.theta
    assert th[0] == pytest.approx(3.45e7) and th[1] == 0.0 and th[3] == pytest.approx(2.45, rel=1e-4)
    assert r.valve_dynamics == "second_order" and 100 <= r.valve_bandwidth_hz <= 150
    # the paper's DAQ cards (Sec. 5): 16-bit inputs (PCI-1716L), 12-bit valve outputs (PCL-726)
    assert r.sensors.adc_bits == 16 and r.dac_bits == 12 and p.dac_bits == 0


# ---------------------------------------------------------------- solve_ivp consistency
def test_plant_rhs_matches_step_with_solve_ivp(geom, inertia):
    pl = make(geom, inertia, "realistic")
    pl.reset()
    y0 = pl.state
    u = 0.7 * np.sin(np.arange(6))
    T = 0.1
    for _ in range(int(round(T / DT))):
        pl.step(u, DT)
    sol = solve_ivp(pl.plant_rhs, (0.0, T), y0, method="DOP853", rtol=1e-11, atol=1e-12, args=(u,))
    yT = sol.y[:, -1]
    # realistic profile (tanh friction with a 1 mm/s scale, valve dynamics): RK4 error at h = 0.5 ms
    np.testing.assert_allclose(pl.state[:6], yT[:6], atol=1e-8)
    np.testing.assert_allclose(pl.state[6:12], yT[6:12], atol=1e-6)
    np.testing.assert_allclose(pl.state[12:24], yT[12:24], atol=0.05 * P_LSB)


# ---------------------------------------------------------------- realistic valve / bench
def test_realistic_spool_second_order_step(geom, inertia):
    """Spool step response: zeta = 0.7 gives ~4.6 % overshoot, settles at k_a u."""
    pl = make(geom, inertia, "realistic")
    pl.reset()
    u = 1.0
    xs = []
    for _ in range(15):  # 30 ms
        pl.step(np.full(6, u), DT)
        xs.append(pl.truth().spool_position_m[0])
    xs = np.array(xs)
    target = pl.params.spool_gain * u
    zeta = pl.params.valve_damping
    os_pred = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert xs.max() / target - 1 == pytest.approx(os_pred, abs=0.01)
    assert xs[-1] == pytest.approx(target, rel=0.01)


def test_bench_prints_one_json_line(capsys):
    import json
    from hexapod_plant import bench
    bench.main(["--duration", "0.1", "--ivp-span", "0.02"])
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(lines) == 1
    d = json.loads(lines[0])
    for k in ("rtf_plant", "rtf_ivp", "speedup_vs_ivp", "plant_pose_err", "ivp_rtol", "target_rtf"):
        assert k in d
    assert d["rtf_plant"] > 0


@pytest.mark.parametrize("profile", ["paper", "realistic"])
def test_measure_into_and_truth_into_copy_measure_and_truth(geom, inertia, profile):
    # the recorder's copies into caller-owned rows: the same values as the tuples
    p = make(geom, inertia, profile, dist="paper", seed=3)
    for k in range(5):
        p.step(np.full(6, 0.4 * (-1) ** k), 0.002)
        rows, pose, stroke, dist = np.full((4, 6), np.nan), np.empty(6), np.empty(6), np.empty(6)
        ps = p.measure_into(rows)
        p.truth_into(pose, stroke, dist)
        m, tr = p.measure(), p.truth()
        for row, v in zip(rows, (m.leg_length_m, m.cap_pressure_pa, m.rod_pressure_pa, m.load_force_n)):
            np.testing.assert_array_equal(row, v)
        assert ps == m.supply_pressure_pa
        for got, want in ((pose, tr.pose), (stroke, tr.stroke_m), (dist, tr.disturbance_n)):
            np.testing.assert_array_equal(got, want)
