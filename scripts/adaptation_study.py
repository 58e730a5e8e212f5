#!/usr/bin/env python3
"""Measure what the adaptation test (34)-(38) meets on the paper plant, for docs/FINDINGS.md.

    python scripts/adaptation_study.py [--duration 100] [--json OUT.json]

Runs NCFS on paper_sim_nominal (nominal theta, no adaptation) and records, per step and
leg, the regressors the adaptation kernel uses (phi1 x2, phi2 (P1 - P2), F_d', phi4 u,
read from the law's own output rows), and prints:

* their maxima and rms after the adaptation's start (40 s), and the sampled loop's
  stability figure ``dt sum_i gamma_i psi_i^2`` of the paper's rates against ``k/phi``;
* the jerk mismatch that theta_hat(0) = [3e7, 0, 0.05, 3] causes: the cancelled term
  ``(theta_hat1 - theta1) phi1 x2`` and the mismatch the law meets,
  ``theta4 ((theta_hat1/theta_hat4 - theta1/theta4) phi1 x2 + (theta_hat3/theta_hat4 -
  theta3/theta4) F_d')`` (the law depends on the ratios), rms and max;
* the adaptive set-up's rates at a fraction of that limit and the switching gain for that
  mismatch (``config/scenarios/paper_sim_adaptive.yaml`` holds the values chosen);
* theta_hat2 of the literal test (paper_sim) one and two samples after the switch-on;
* the ratio invariance: NCFS with all four theta_hat = 1.22 theta (fixed) against nominal.

Runs from source (no colcon build needed).
"""
import argparse
import json
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("hexapod_kinematics", "hexapod_plant", "hexapod_control", "hexapod_tools"):
    sys.path.append(str(ROOT / "src" / pkg))  # after PYTHONPATH, so an installed/other copy can take precedence

from hexapod_control import kernels as K  # noqa: E402
from hexapod_control.scenario import controller_configs  # noqa: E402
from hexapod_kinematics.config import read_yaml  # noqa: E402
from hexapod_kinematics.scenario import find_scenario, parse_scenario  # noqa: E402
from hexapod_tools.simulate import build_controller, load_scenario, run_scenario  # noqa: E402

THETA_HAT0 = np.array([3.0e7, 0.0, 0.05, 3.0])     # the paper's adaptation test
PAPER_RATES = np.array([1.0e7, 1.0, 1000.0, 1000.0])


def _probe(scenario, variant, duration_s, theta_true=None):
    """Run ``variant`` and return (record, signals): the law's rows per step, (N, 6) each."""
    law, cfg = controller_configs(scenario)[variant]
    ctl = build_controller(law, cfg)
    n = int(round(duration_s / scenario.control_period_s))
    sig = {k: np.zeros((n, 6)) for k in ("phi1", "phi2", "phi4", "xd", "x2c", "dP", "Fr", "u", "s")}
    st = ctl._state                                   # the kernel's state: the law's rows of this step
    law_rows = st[K.S_LAW:K.S_LAW + K.LAW_ROWS]

    def hook(k, t, meas, sens, ref, out, plant):
        sig["phi1"][k] = law_rows[K.L_PHI1]
        sig["phi2"][k] = law_rows[K.L_PHI2]
        sig["phi4"][k] = law_rows[K.L_PHI4]
        sig["u"][k] = law_rows[K.L_U]
        sig["s"][k] = law_rows[K.L_S]
        sig["xd"][k] = st[K.S_VEL + 1]
        sig["x2c"][k] = st[K.S_T_X2C]
        sig["dP"][k] = st[K.S_T_P1] - st[K.S_T_P2]
        sig["Fr"][k] = st[K.S_FR + 1]

    rec, _ = run_scenario(scenario, variant, duration_s, controller_obj=ctl, hook=hook)
    return rec, sig, cfg


def _stats(a):
    return {"max": float(np.max(np.abs(a))), "rms": float(np.sqrt(np.mean(a * a)))}


def _scenario_with(name, variant, overrides):
    data = read_yaml(find_scenario(name))
    data["controllers"][variant] = overrides
    return parse_scenario(data, find_scenario(name))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--start", type=float, default=40.0, help="the adaptation's start (s)")
    ap.add_argument("--fraction", type=float, default=0.125,
                    help="each adapted rate's share of the sampled loop's limit at its regressor's maximum")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    out = {}

    # --- the nominal run and its regressors ---------------------------------------
    nominal = load_scenario("paper_sim_nominal")
    rec, sig, cfg = _probe(nominal, "ncfs", args.duration)
    from hexapod_plant.scenario import plant_from_scenario
    theta = np.array(plant_from_scenario(nominal).params.theta)
    sm = cfg.ncfs
    dt = nominal.control_period_s
    a = sm.switching_gain_m_s3 / sm.boundary_layer_m_s2
    after = rec.t_s >= args.start
    psi = {"psi1 = phi1 x2": sig["phi1"] * sig["xd"], "psi2 = phi2 dP": sig["phi2"] * sig["dP"],
           "psi3 = F_d'": sig["Fr"], "psi4 = phi4 u": sig["phi4"] * sig["u"]}
    out["theta_true"] = theta.tolist()
    out["k_over_phi_1_s"] = a
    out["regressors_after_start"] = {k: _stats(v[after]) for k, v in psi.items()}
    onset = rec.disturbance_onset_s
    if onset is not None:
        pre = after & (rec.t_s < onset)
        out["regressors_start_to_onset"] = {k: _stats(v[pre]) for k, v in psi.items()}
    out["s_after_start"] = _stats(sig["s"][after])
    terms = np.stack([PAPER_RATES[j] * v[after] ** 2 * dt for j, v in enumerate(psi.values())])  # (4, n, 6)
    out["paper_rates_gamma_psi2_dt"] = {
        "per_parameter_max": [float(np.max(x)) for x in terms],
        "per_parameter_median": [float(np.median(x)) for x in terms],
        "sum_max": float(np.max(terms.sum(axis=0))),
        "limit_k_over_phi": a,
    }
    # mismatch of theta_hat(0)
    th0 = THETA_HAT0
    direct = (th0[0] - theta[0]) * sig["phi1"] * sig["x2c"]
    eff = theta[3] * ((th0[0] / th0[3] - theta[0] / theta[3]) * sig["phi1"] * sig["x2c"]
                      + (th0[2] / th0[3] - theta[2] / theta[3]) * sig["Fr"])
    out["mismatch_theta_hat0_m_s3"] = {
        "direct (theta_hat1 - theta1) phi1 x2": _stats(direct[after]),
        "effective (ratios)": _stats(eff[after]),
        "effective before onset": _stats(eff[after & (rec.t_s < onset)]) if onset is not None else None,
        "effective, theta3 term only": _stats((theta[3] * (th0[2] / th0[3] - theta[2] / theta[3]) * sig["Fr"])[after]),
        "gain on v, theta4 / theta_hat4": float(theta[3] / th0[3]),
    }
    # design of the adaptive set-up: theta1 and theta4 adapted (theta3 of the first try)
    rho = args.fraction
    p1, p3, p4 = (out["regressors_after_start"][k]["max"] for k in ("psi1 = phi1 x2", "psi3 = F_d'", "psi4 = phi4 u"))
    f0 = out["mismatch_theta_hat0_m_s3"]["effective (ratios)"]["max"] * th0[3] / theta[3]
    out["design"] = {"fraction_each": rho,
                     "gamma1": rho * a / (dt * p1 ** 2), "gamma3": rho * a / (dt * p3 ** 2),
                     "gamma4": rho * a / (dt * p4 ** 2),
                     "k_needed_m_s3 (max mismatch / (theta4/theta_hat4))": float(f0)}
    print(json.dumps(out, indent=2))

    # --- the literal test: theta_hat2 after the switch-on ---------------------------
    lit = load_scenario("paper_sim")
    k0 = int(round(args.start / dt))
    rec_l, sig_l, _ = _probe(lit, "ncfs", args.start + 3 * dt)
    th2 = rec_l.theta_hat[k0:k0 + 3, :, 1]
    m, beta = 1.0 / theta[2], theta[0] / theta[2]
    ct = th2[0] * m / beta
    leak = {"theta_hat2 after samples 1, 2, 3 (per leg)": th2.tolist(),
            "s at the switch-on (m/s^2)": sig_l["s"][k0].tolist(),
            "phi2 dP at the switch-on": (sig_l["phi2"][k0] * sig_l["dP"][k0]).tolist(),
            "C_t = theta_hat2 m / beta_e after 1 sample (m^3/(s Pa))": ct.tolist(),
            "leakage C_t dP (L/min)": (ct * np.abs(sig_l["dP"][k0]) * 6e4).tolist(),
            "theta_hat2 phi2 dP added to f_hat, sample 2 (m/s^3)":
                (rec_l.theta_hat[k0, :, 1] * sig_l["phi2"][k0 + 1] * sig_l["dP"][k0 + 1]).tolist()}
    print(json.dumps(leak, indent=2))
    out["literal_theta2"] = leak

    # --- ratio invariance ----------------------------------------------------------
    scale = 1.22
    over = {"law": "ncfs", "ncfs": {"adaptation": {"enabled": False, "theta_hat0": (scale * theta).tolist(),
                                                   "theta_before_start": []}}}
    sc = _scenario_with("paper_sim_nominal", "ncfs_scaled", over)
    rec_s, _ = run_scenario(sc, "ncfs_scaled", args.duration)
    e_nom = np.abs(rec.stroke_true_m - rec.stroke_desired_m)
    e_sc = np.abs(rec_s.stroke_true_m - rec_s.stroke_desired_m)
    inv = {"scale": scale, "nominal max leg error (m)": float(e_nom.max()),
           "scaled max leg error (m)": float(e_sc.max()),
           "max |difference of the leg errors| (m)": float(np.max(np.abs(
               (rec.stroke_true_m - rec.stroke_desired_m) - (rec_s.stroke_true_m - rec_s.stroke_desired_m))))}
    print(json.dumps(inv, indent=2))
    out["ratio_invariance"] = inv
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
