"""Plant benchmark: prints ONE JSON line.

* Fixed-step plant (``HexapodPlant.step``, RK4, profile sub-steps) over ``--duration``
  (120 s) of simulated time, closed loop with a representative controller: a P law with
  velocity feed-forward on the leg lengths tracking the eq. (42) leg references,
  ``u = Kp (q_ref - q_meas) + q_ref' / Kv`` (Kp = 400 V/m, Kv = 0.0176 m/s/V the
  valve velocity gain at a 1 MPa drop), with the paper disturbance (eq. 43).  Timed:
  ``step`` + ``measure`` (what a control loop calls); the reference and the control
  law are outside the timed region.  RTF = simulated time / wall time (``rtf_plant``); the
  machine may be shared, so the JSON also gives the RTF on process CPU time
  (``rtf_plant_cpu``) and on the fastest 1 s chunk of the run (``rtf_plant_best_1s``, a
  best-of-120 estimate of the idle-machine figure).
* Accuracy, on the first ``--ivp-span`` seconds (1 s) with the *recorded* input
  sequence (u held over each 2 ms period): error of the fixed-step plant and of
  ``scipy.integrate.solve_ivp`` (``--ivp-method``, DOP853 default, integrating period by
  period, as a control loop must) against a fine fixed-step reference (64 sub-steps).
  The solve_ivp tolerance is the loosest of rtol = 1e-5 ... 1e-11 (atol scaled per
  state) whose stroke and pressure errors are <= the plant's; its RTF is measured on
  the same span in the same run (wall and CPU time; not scaled).  Speedup =
  RTF_plant / RTF_solve_ivp on that span.  solve_ivp calls ``plant_rhs``, i.e. the same
  compiled right-hand side as ``step`` (:func:`hexapod_plant.kernels.rhs`), so the speedup
  measures the integrators: evaluations per period and per-call overhead.  Targets:
  RTF >= 200, speedup >= 10.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

DT = 0.002
TARGET_RTF = 200.0
TARGET_SPEEDUP = 10.0
CHUNK_S = 1.0  # best-of-chunks RTF: the fastest 1 s of simulated time (the machine may be shared)


def _setup(profile, disturbance, substeps=None):
    import hexapod_kinematics as hk
    from .params import load_profile
    from .plant import HexapodPlant
    geom = hk.Geometry()
    inertia = hk.PlatformInertia()
    p = load_profile(profile)
    if substeps is not None:
        p = p.replace(substeps=substeps)
    return geom, HexapodPlant(geom, inertia, p, disturbance, seed=0)


def _references(geom, duration):
    import hexapod_kinematics as hk
    traj = hk.make_trajectory({"type": "paper_sim"})
    n = int(round(duration / DT))
    qr = np.empty((n, 6))
    qdr = np.empty((n, 6))
    for k in range(n):
        X, Xd, Xdd, Xddd = traj.evaluate((k + 1) * DT)
        q, qd, _, _ = hk.leg_derivatives(geom, X, Xd, Xdd, Xddd)
        qr[k], qdr[k] = q, qd
    return qr, qdr


def run_closed_loop(profile="paper", disturbance="paper", duration=120.0, kp=400.0, kv=0.0176):
    geom, pl = _setup(profile, disturbance)
    qr, qdr = _references(geom, duration)
    pl.reset()
    n = qr.shape[0]
    U = np.empty((n, 6))
    m = pl.measure()
    wall = 0.0
    cpu = 0.0
    err = 0.0
    chunk = int(round(CHUNK_S / DT))
    best = np.inf
    wc = 0.0
    for k in range(n):
        u = kp * (qr[k] - m.leg_length_m) + qdr[k] / kv
        U[k] = u
        c0 = time.process_time()
        t0 = time.perf_counter()
        pl.step(u, DT)
        m = pl.measure()
        dtw = time.perf_counter() - t0
        cpu += time.process_time() - c0
        wall += dtw
        wc += dtw
        if (k + 1) % chunk == 0:
            best = min(best, wc)
            wc = 0.0
        if k * DT > 2.0:
            err = max(err, float(np.max(np.abs(m.leg_length_m - qr[k]))))
    best_chunk = best if np.isfinite(best) else wall
    return dict(wall=wall, cpu=cpu, sim=n * DT, U=U, track_err=err, pl=pl,
                best_chunk_rtf=(min(chunk, n) * DT) / best_chunk)


def _fixed_run(profile, disturbance, U, substeps):
    """Final state, wall and CPU time of the stepping (construction and reset not timed)."""
    _, pl = _setup(profile, disturbance, substeps)
    pl.reset()
    t0 = time.perf_counter()
    c0 = time.process_time()
    for u in U:
        pl.step(u, DT)
    return pl.state[:24], time.perf_counter() - t0, time.process_time() - c0


def _ivp_run(profile, disturbance, U, method, rtol):
    from scipy.integrate import solve_ivp
    _, pl = _setup(profile, disturbance)
    pl.reset()
    y = pl.state
    # atol per state: 1e-3 of a typical magnitude (m, rad, m/s, Pa) times rtol
    scale = np.concatenate([np.full(6, 1.0), np.full(6, 0.1), np.full(12, 1e6), np.full(y.size - 24, 1e-3)])
    atol = rtol * scale
    t = 0.0
    t0 = time.perf_counter()
    c0 = time.process_time()
    nfev = 0
    for u in U:
        u = np.clip(u, -pl.params.u_max, pl.params.u_max)
        sol = solve_ivp(pl.plant_rhs, (t, t + DT), y, method=method, rtol=rtol, atol=atol, args=(u,))
        y = sol.y[:, -1]
        nfev += sol.nfev
        t += DT
    wall = time.perf_counter() - t0
    return y[:24], wall, nfev, time.process_time() - c0


def _errs(y, ref, pl_q):
    return float(np.max(np.abs(y[:6] - ref[:6]))), float(np.max(np.abs(y[12:24] - ref[12:24])))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--disturbance", default="paper")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--ivp-span", type=float, default=1.0)
    ap.add_argument("--ivp-method", default="DOP853")
    a = ap.parse_args(argv)

    cl = run_closed_loop(a.profile, a.disturbance, a.duration)
    rtf = cl["sim"] / cl["wall"]
    nspan = int(round(a.ivp_span / DT))
    U = cl["U"][:nspan]
    pl = cl["pl"]
    n_plant = pl.params.substeps
    # accuracy on the short span
    y_plant, wall_plant_span, cpu_plant_span = _fixed_run(a.profile, a.disturbance, U, n_plant)
    y_ref = _fixed_run(a.profile, a.disturbance, U, 64)[0]
    ex_p, ep_p = _errs(y_plant, y_ref, None)
    chosen = None
    tried = []
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        y_ivp, wall_ivp, nfev, cpu_ivp = _ivp_run(a.profile, a.disturbance, U, a.ivp_method, rtol)
        ex, ep = _errs(y_ivp, y_ref, None)
        tried.append(dict(rtol=rtol, pose_err=ex, p_err_pa=ep, rtf=a.ivp_span / wall_ivp, nfev=nfev,
                          rtf_cpu=a.ivp_span / max(cpu_ivp, 1e-9)))
        if ex <= max(ex_p, 1e-15) and ep <= max(ep_p, 1e-9):
            chosen = tried[-1]
            break
    if chosen is None:
        chosen = tried[-1]
    out = {
        "bench": "hexapod_plant",
        "profile": a.profile,
        "disturbance": a.disturbance,
        "substeps": n_plant,
        "dt_s": DT,
        "sim_s": round(cl["sim"], 3),
        "wall_s": round(cl["wall"], 3),
        "rtf_plant": round(rtf, 3),
        "rtf_plant_cpu": round(cl["sim"] / max(cl["cpu"], 1e-9), 3),
        "rtf_plant_best_1s": round(cl["best_chunk_rtf"], 3),
        "us_per_period": round(1e6 * cl["wall"] / (cl["sim"] / DT), 1),
        "us_per_period_cpu": round(1e6 * cl["cpu"] / (cl["sim"] / DT), 1),
        "us_per_period_best_1s": round(1e6 * DT / cl["best_chunk_rtf"], 1),
        "closed_loop_max_leg_err_m": cl["track_err"],
        "span_s": a.ivp_span,
        "rtf_plant_span": round(a.ivp_span / wall_plant_span, 3),
        "plant_pose_err": ex_p,
        "plant_pressure_err_pa": ep_p,
        "ivp_method": a.ivp_method,
        "ivp_rtol": chosen["rtol"],
        "ivp_pose_err": chosen["pose_err"],
        "ivp_pressure_err_pa": chosen["p_err_pa"],
        "ivp_nfev": chosen["nfev"],
        "ivp_rhs_evals_per_period": round(chosen["nfev"] / max(nspan, 1), 2),
        "plant_rhs_evals_per_period": 4 * n_plant,
        "rtf_ivp": round(chosen["rtf"], 4),
        "rtf_ivp_cpu": round(chosen["rtf_cpu"], 4),
        "speedup_vs_ivp": round((a.ivp_span / wall_plant_span) / chosen["rtf"], 2),
        "speedup_vs_ivp_cpu": round((a.ivp_span / max(cpu_plant_span, 1e-9)) / chosen["rtf_cpu"], 2),
        "target_rtf": TARGET_RTF,
        "target_speedup": TARGET_SPEEDUP,
        "meets_rtf": bool(rtf >= TARGET_RTF),
        "meets_speedup": bool((a.ivp_span / wall_plant_span) / chosen["rtf"] >= TARGET_SPEEDUP),
        "reference": "fixed-step RK4, 64 sub-steps per 2 ms",
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
