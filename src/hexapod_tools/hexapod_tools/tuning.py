"""Closed-loop tuning of the per-leg PID (the "well-tuned PID" of Pi & Wang 2011).

Method (documented, reproducible):

* Plant and loop: :func:`hexapod_tools.simulate.run_scenario` on a scenario
  (default ``paper_sim``), i.e. the same plant, sensors, references and 2 ms ZOH loop
  as every comparison run.
* Window: the undisturbed start of the run, ``[0, window_s]`` (default 8 s: half a
  period of the 16 s reference plus the 2 s start ramp; the disturbance of
  ``paper_sim`` starts at 60 s, so the window is disturbance-free).  A shorter window
  than the full undisturbed 0-40 s keeps each cost evaluation at a few seconds.
* Decision variables: ``kp`` (V/m), ``ki`` (V/(m s)), ``kd`` (V s/m), the derivative
  filter time constant ``tau`` (s) and the velocity feed-forward weight ``k_ff`` (-)
  (``u_ff = k_ff x_Ld' / K_v``, standard on industrial hydraulic axes: the valve input
  that would make the unloaded cylinder move at the reference speed, so that the
  feedback only corrects the residual).  Searched in log space for kp, ki, kd, tau
  (``log10``), linearly for ``k_ff`` in [0, 1.5].
* Cost: ``max_k max_leg |x_L - x_Ld|`` (m) over the window, times
  ``(1 + 10 * saturation fraction)`` (fraction of samples with any leg at
  ``u_max``), and 1.0 m for a run that fails (non-finite plant state).
* Optimizer: :func:`scipy.optimize.minimize` (Nelder-Mead, fixed start, deterministic;
  the simulation itself is deterministic for the scenario seed).

``scripts/tune_pid.py`` runs it and writes the result into ``config/controllers.yaml``
(section ``pid``) with a comment giving the command, date, cost and window.
"""
from __future__ import annotations

import copy
import datetime as _dt
import math
import pathlib
import re
from typing import Mapping, Sequence

import numpy as np

__all__ = ["pid_cost", "tune_pid", "write_pid_section", "PARAM_NAMES"]

PARAM_NAMES = ("kp_v_per_m", "ki_v_per_m_s", "kd_v_s_per_m", "derivative_tau_s", "velocity_ff_gain")


def _decode(z: Sequence[float]) -> dict:
    kp, ki, kd, tau = (10.0 ** float(v) for v in z[:4])
    kff = float(np.clip(z[4], 0.0, 1.5))
    return {"kp_v_per_m": kp, "ki_v_per_m_s": ki, "kd_v_s_per_m": kd, "derivative_tau_s": tau,
            "velocity_ff_gain": kff}


def _encode(g: Mapping[str, float]) -> np.ndarray:
    return np.array([math.log10(max(g["kp_v_per_m"], 1e-3)), math.log10(max(g["ki_v_per_m_s"], 1e-3)),
                     math.log10(max(g["kd_v_s_per_m"], 1e-4)), math.log10(max(g["derivative_tau_s"], 1e-4)),
                     float(g["velocity_ff_gain"])])


def pid_cost(gains: Mapping[str, float], scenario: Mapping, window_s: float = 8.0,
             saturation_weight: float = 10.0) -> tuple[float, dict]:
    """Cost of PID ``gains`` (a ``pid`` section override) on ``scenario`` over ``[0, window_s]``.

    Returns ``(cost, info)`` with info ``max_leg_error_m``, ``rms_leg_error_m``,
    ``saturation_fraction``.
    """
    from .simulate import run_scenario, validate_scenario
    raw = scenario.to_dict() if hasattr(scenario, "to_dict") else dict(scenario)
    base = dict(raw.get("controllers", {}).get("pid", {"law": "pid"}))
    base["law"] = "pid"
    base["pid"] = dict(base.get("pid", {}), **{k: float(v) for k, v in gains.items()})
    raw = copy.deepcopy(raw)
    raw["controllers"] = {"pid": base}
    try:
        sc = validate_scenario(raw)
        rec, _ = run_scenario(sc, "pid", duration_s=window_s)
    except (FloatingPointError, ValueError) as exc:
        return 1.0, {"error": str(exc)}
    e = np.abs(rec.stroke_true_m - rec.stroke_desired_m)
    sat = float(np.mean(np.any(np.abs(rec.valve_input) >= 0.999 * 10.0, axis=1)))
    emax = float(e.max())
    if not math.isfinite(emax):
        return 1.0, {"error": "non-finite"}
    cost = emax * (1.0 + saturation_weight * sat)
    return cost, {"max_leg_error_m": emax, "rms_leg_error_m": float(np.sqrt(np.mean(e * e))),
                  "saturation_fraction": sat}


def tune_pid(scenario: Mapping, start: Mapping[str, float] | None = None, window_s: float = 8.0,
             max_evals: int = 60, verbose: bool = True) -> dict:
    """Nelder-Mead over (log10 kp, log10 ki, log10 kd, log10 tau, k_ff); returns a dict with
    ``gains``, ``cost``, ``info``, ``evaluations``, ``start``, ``window_s``."""
    from scipy.optimize import minimize
    start = dict(start or {"kp_v_per_m": 400.0, "ki_v_per_m_s": 2000.0, "kd_v_s_per_m": 1.0,
                           "derivative_tau_s": 0.005, "velocity_ff_gain": 1.0})
    hist: list = []

    def f(z):
        g = _decode(z)
        c, info = pid_cost(g, scenario, window_s)
        hist.append((c, g, info))
        if verbose:
            print(f"[tune_pid] eval {len(hist):3d} cost {c * 1e3:9.4f} mm  "
                  + " ".join(f"{k}={v:.4g}" for k, v in g.items()), flush=True)
        return c

    z0 = _encode(start)
    simplex = [z0] + [z0 + d for d in np.diag([0.5, 0.7, 0.7, 0.4, 0.3])]
    res = minimize(f, z0, method="Nelder-Mead",
                   options={"maxfev": int(max_evals), "initial_simplex": np.array(simplex),
                            "xatol": 1e-2, "fatol": 1e-6})
    best = min(hist, key=lambda h: h[0])
    return {"gains": best[1], "cost": best[0], "info": best[2], "evaluations": len(hist),
            "start": start, "window_s": window_s, "optimizer_message": str(res.message)}


def write_pid_section(path: str | pathlib.Path, gains: Mapping[str, float], comment_lines: Sequence[str]) -> None:
    """Replace the tuned entries of the ``pid:`` section of ``controllers.yaml`` in place.

    Keeps the other keys and comments; the ``comment_lines`` are written just above
    ``pid:`` (replacing a previous ``# [tune_pid]`` block).
    """
    p = pathlib.Path(path)
    lines = p.read_text().splitlines()
    try:
        start = next(i for i, l in enumerate(lines) if l.rstrip() == "pid:")
    except StopIteration:
        raise ValueError(f"{p}: no top-level 'pid:' section") from None
    end = next((i for i in range(start + 1, len(lines)) if lines[i] and not lines[i].startswith((" ", "#"))),
               len(lines))
    body = lines[start + 1:end]
    for key, val in gains.items():
        pat = re.compile(rf"^(\s+){re.escape(key)}:\s*[^#\s]+(\s*#.*)?$")
        for j, l in enumerate(body):
            m = pat.match(l)
            if m:
                body[j] = f"{m.group(1)}{key}: {float(val):.6g}" + (f"  {m.group(2).strip()}" if m.group(2) else "")
                break
        else:
            body.append(f"  {key}: {float(val):.6g}")
    # comment block above 'pid:'
    head = lines[:start]
    while head and head[-1].startswith("# [tune_pid]"):
        head.pop()
    head += [f"# [tune_pid] {c}" for c in comment_lines]
    p.write_text("\n".join(head + ["pid:"] + body + lines[end:]) + "\n")


def now_utc() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
