"""Controller benchmark: ``python -m hexapod_tools.bench_controller [--scenario paper_sim]
[--duration S]``.

Prints ONE JSON line: per law (NCFS, NCFO, PID) the median wall time of one control
step through the public ``LegController.step`` (input checks, estimators, law,
adaptation, NCFO's forward kinematics and observer, the ControlOutput) over a closed
loop of the scenario (:func:`hexapod_tools.simulate.run_scenario`), beside, measured
over a second run of the same loop (so that its timer is not inside the timed step),
the bare compiled kernel call inside the step and (NCFO) the forward
kinematics that kernel runs (:func:`hexapod_control.kernels.observer_pose`, timed from
Python on the loop's strokes after the run, dispatch included).
``--repeats N`` runs each loop N times and reports the run with the lowest median step
(robust to other load on the machine).  Target: each ``*_step_us`` <= 20.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np

TARGET_US = 20.0
LAWS = ("ncfs", "ncfo", "pid")


def _timed(fn, sink):
    """``fn`` wrapped to append its wall time (ns) to ``sink``."""
    clock = time.perf_counter_ns

    def wrapper(*args):
        a = clock()
        r = fn(*args)
        sink.append(clock() - a)
        return r
    return wrapper


def _median_us(ns) -> float:
    return round(float(np.median(np.asarray(ns, dtype=float))) / 1e3, 2)


def measure(law: str, scenario: str = "paper_sim", duration_s: float | None = None) -> dict:
    """Median step / kernel / FK times (us) of ``law`` over one closed loop of ``scenario``."""
    from hexapod_control import kernels
    from hexapod_control.scenario import controller_configs
    from . import simulate
    from hexapod_control.force_observer import ForceObserver

    sc = simulate.load_scenario(scenario)
    _, cfg = controller_configs(sc)[law]
    # run 1: the public step alone timed (no timer inside it)
    ctl = simulate.build_controller(law, cfg)          # compiled/loaded (warm-up) here, not in the loop
    steps, kern, strokes = [], [], []
    ctl.step = _timed(ctl.step, steps)                 # the instance's public step, as run_scenario calls it
    # a hook (here one that does nothing but for NCFO's strokes) runs run_scenario's object loop,
    # the one that calls LegController.step (without one it runs the controllers' step_block)
    hook = ((lambda k, t, meas, sens, ref, out, plant: strokes.append(sens.stroke_m)) if law == "ncfo"
            else (lambda *args: None))
    rec, wall = simulate.run_scenario(sc, law, duration_s=duration_s, controller_obj=ctl, hook=hook)
    # run 2, the same loop: the bare kernel call inside the step timed
    ctl = simulate.build_controller(law, cfg)
    name = "pid_step" if law == "pid" else "sliding_mode_step"
    real_kernel = getattr(kernels, name)
    setattr(kernels, name, _timed(real_kernel, kern))
    try:
        simulate.run_scenario(sc, law, duration_s=duration_s, controller_obj=ctl, hook=lambda *args: None)
    finally:
        setattr(kernels, name, real_kernel)
    n = len(rec.t_s)
    out = {"step_us": _median_us(steps), "kernel_us": _median_us(kern[-n:]),
           "step_p99_us": round(float(np.percentile(steps, 99)) / 1e3, 2), "steps": n}
    if law == "ncfo":
        obs = ForceObserver(ctl.observer.geometry, ctl.observer.inertia, ctl.observer.hydraulics,
                            ctl.observer.fk_tol_m, ctl.observer.fk_max_iter)
        obs.reset(strokes[0])
        out["fk_us"] = _median_us(_timed_calls(kernels.observer_pose, obs.kernel_state, strokes))
    return out


def _timed_calls(fn, state, samples) -> list:
    """Wall times (ns) of ``fn(state, x)`` for each ``x`` of ``samples`` in turn."""
    clock = time.perf_counter_ns
    ns = []
    for x in samples:
        a = clock()
        fn(state, x)
        ns.append(clock() - a)
    return ns


def run(scenario: str = "paper_sim", duration_s: float | None = None, repeats: int = 1) -> dict:
    """The JSON record; with ``repeats`` > 1 each law's loop runs that many times and every
    figure is the run with the lowest median step (other processes on a loaded machine
    only ever add time), the medians of all runs beside it."""
    runs = {law: [measure(law, scenario, duration_s) for _ in range(max(1, int(repeats)))] for law in LAWS}
    res = {law: min(r, key=lambda m: m["step_us"]) for law, r in runs.items()}
    return {
        "benchmark": "controller",
        "scenario": scenario,
        "steps": res["ncfs"]["steps"],
        "ncfs_step_us": res["ncfs"]["step_us"],
        "ncfo_step_us": res["ncfo"]["step_us"],
        "pid_step_us": res["pid"]["step_us"],
        "target_step_us": TARGET_US,
        "baseline_kernel_us": {law: res[law]["kernel_us"] for law in LAWS},
        "ncfo_forward_kinematics_us": res["ncfo"]["fk_us"],
        "step_p99_us": {law: res[law]["step_p99_us"] for law in LAWS},
        "repeats": max(1, int(repeats)),
        "step_us_of_each_run": {law: [m["step_us"] for m in runs[law]] for law in LAWS},
        "measures": {
            "*_step_us": "median wall time of LegController.step (checks, estimators, law, adaptation, "
                         "NCFO's FK and observer, ControlOutput) over the closed loop",
            "baseline_kernel_us": "median of the bare compiled step kernel call inside it (a second run of the same loop)",
            "ncfo_forward_kinematics_us": "median of the compiled forward kinematics NCFO's step kernel "
                                          "runs (kernels.observer_pose on the loop's strokes, called "
                                          "from Python after the run: dispatch included)",
            "step_p99_us": "99th percentile of *_step_us",
            "repeats": "closed loops per law; the figures are those of the run with the lowest median step",
        },
        "python": platform.python_version(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hexapod_tools.bench_controller",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="paper_sim")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    ap.add_argument("--repeats", type=int, default=1,
                    help="closed loops per law, the one with the lowest median step reported (default 1)")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.scenario, args.duration, args.repeats)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
