"""Offline closed-loop simulator: plant + kinematics + leg controller in one process.

``simulate SCENARIO.yaml|NAME [--controller NAME[,NAME...]|all] [--duration S] [--seed N] [--out DIR]
[--no-figures]``.  No rclpy import: runs without ROS sourced.

Per-step order (step ``k``, ``t_k = k * control_period_s``), the same the lockstep ROS
graph executes, so that it can reproduce a run bit for bit:

1. ``meas_k = plant.measure()``  (the DAQ sample at ``t_k``; the controller sees only this)
2. ``X_k.. = trajectory.evaluate(t_k)``; ``ref_k = LegReferenceGenerator.update(X_k..)``
   (exact leg derivatives to jerk by ``leg_derivatives``; kinematics_node does the same;
   here computed for a chunk of steps at once by ``evaluate_many``/``update_many``, which
   give the per-step values bit for bit)
3. ``out_k = controller.step(t_k, dt, sensors(meas_k), ref_k)``
4. record row ``k`` (desired/true pose and strokes at ``t_k``, ``u_k``, ``s_k``, ...)
5. ``plant.step(out_k.u, dt)``  (zero-order hold of ``u_k`` over ``[t_k, t_k + dt)``)

Before step 0: ``plant.reset(X_0)`` (at rest at the reference pose of ``t = 0``) and
``controller.reset(x_L measured at t = 0)``.

Scenario files (``config/scenarios/NAME.yaml``): :mod:`hexapod_kinematics.scenario`. The
whole scenario is checked before a run starts (:func:`load_scenario`).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import sys
import time
from typing import Callable, Mapping

import numpy as np

from hexapod_kinematics.config import config_dir
from hexapod_kinematics.scenario import Scenario, ScenarioError, parse_scenario

__all__ = ["run_scenario", "load_scenario", "validate_scenario", "build_controller", "adaptation_summary",
           "config_dir", "ScenarioError", "main"]


def validate_scenario(data: Mapping | Scenario, path=None) -> Scenario:
    """The :class:`Scenario` of a scenario mapping (or a parsed one), every section checked
    by the package that owns it: ScenarioError names the file and the key."""
    from hexapod_control.scenario import controller_configs
    from hexapod_plant.scenario import check_plant

    sc = data if isinstance(data, Scenario) else parse_scenario(data, path)
    check_plant(sc)
    controller_configs(sc)
    return sc


def load_scenario(name_or_path: str | os.PathLike) -> Scenario:
    """Read a scenario (a path, or a name in ``config/scenarios/``) and check all of it."""
    from hexapod_kinematics.scenario import load_scenario as parse_file
    return validate_scenario(parse_file(name_or_path))


# --------------------------------------------------------------------------- parts
def _geometry():
    import hexapod_kinematics as hk
    from hexapod_kinematics.config import read_yaml
    p = config_dir() / "geometry.yaml"
    params = None
    if p.exists():
        data = read_yaml(p) or {}
        params = data.get("/**", {}).get("ros__parameters", {}).get("geometry")
    return hk.Geometry.from_params(params)


def build_controller(law: str, cfg, geometry=None):
    """A LegController for ``law`` from a ControllerConfig, on the workspace's geometry."""
    from hexapod_control.mode_switch import build_controller as build
    return build(law, cfg, geometry if geometry is not None else _geometry())


# Steps whose references and sensor blocks are prepared at once (bounded memory).
_CHUNK = 2048


def _steps_on_blocks(ctl) -> bool:
    """True if ``ctl.step`` is the step beside the ``step_block`` of its class (not replaced on
    the instance or overridden in a subclass), so that the block loop runs what step would."""
    cls = type(ctl)
    owner = next((c for c in cls.__mro__ if "step_block" in vars(c)), None)
    return owner is not None and "step" not in vars(ctl) and getattr(cls, "step", None) is vars(owner).get("step")


def run_scenario(scenario: Mapping, controller: str, duration_s: float | None = None, seed: int | None = None,
                 progress: bool = False, *, hook: Callable | None = None, timing: dict | None = None,
                 sensors_fn: Callable | None = None, controller_obj=None, command_delay_s: float = 0.0,
                 compensate_delay: bool = False):
    """Run one closed loop; returns ``(RunRecord, wall_time_s)``.

    Parameters
    ----------
    scenario : Scenario or mapping
        A :class:`Scenario` (:func:`load_scenario`) or a scenario mapping; every section is
        checked before the first step.
    controller : str
        A variant of the scenario's ``controllers`` (``ncfs``, ``ncfo``, ``pid``, ...).
    duration_s, seed : optional overrides of the scenario's.
    progress : bool
        Progress on stderr (:class:`.progress.Progress`: a live bar on a terminal, else a
        line per 10 %).
    sensors_fn : callable, optional
        ``sensors_fn(sensors, plant) -> LegSensors``: replaces what the controller sees
        (diagnostics only, e.g. ideal velocity from ``plant.truth()``).
    controller_obj : LegController, optional
        Use this controller object instead of building the variant's (tuning, tests).
    command_delay_s : float
        Sample-to-command delay in ``[0, control_period_s)`` (s): ``u_k`` holds from
        ``t_k + command_delay_s``, ``u_{k-1}`` until then (what the realtime graph does:
        transport plus compute time; 0, the default, is the lockstep graph's ZOH).
    compensate_delay : bool
        Tell the controller the delay (``set_command_delay``, the sliding-mode laws: the
        realtime controller node's ``realtime.delay_compensation`` with a perfect
        estimate); the PID has nothing to compensate and ignores it.
    hook : callable, optional
        ``hook(k, t_k, meas, sensors, ref, out, plant)`` after the controller step
        (before ``plant.step``); for diagnostics and tests.
    timing : dict, optional
        Filled with cumulative wall times (s) and ``steps``: ``plant_s`` (measure and
        step), ``controller_s`` (the sensor sample and the controller's step:
        ``step_block`` on the loop's blocks, ``LegController.step`` with a hook or
        sensors_fn), ``kinematics_s`` (each chunk's references, and each step's
        LegReference on the object loop), ``record_s`` (truth, the rows, and each chunk's
        copies from its blocks).
    """
    import hexapod_kinematics as hk
    from hexapod_kinematics.reference import LegReferenceGenerator
    from hexapod_plant.disturbance import onset_s
    from hexapod_plant.scenario import plant_from_scenario

    from hexapod_control.interface import LegReference, LegSensors
    from hexapod_control.kernels import IN_F, IN_MISC, IN_ROWS, IN_X
    from .progress import Progress
    from .results import RunRecord

    from hexapod_control.scenario import controller_configs

    # Each section is checked where it is built, before the first step: the controllers
    # here, the plant by plant_from_scenario (validate_scenario would build both twice).
    sc = scenario if isinstance(scenario, Scenario) else parse_scenario(scenario)
    sc.variant(controller)
    law, cfg = controller_configs(sc)[controller]
    dt = sc.control_period_s
    T = float(sc.duration_s if duration_s is None else duration_s)
    if not T > 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s!r}")
    seed = int(sc.seed if seed is None else seed)
    n = int(round(T / dt))
    delay = float(command_delay_s)
    if not 0.0 <= delay < dt:
        raise ValueError(f"command_delay_s must be in [0, control_period_s = {dt}), got {command_delay_s!r}")
    geom = _geometry()
    inertia = hk.PlatformInertia()
    # The plant node builds its plant with the same function: a lockstep graph run
    # starts from this very plant (same profile, disturbance, seed and initial pose).
    plant = plant_from_scenario(dataclasses.replace(sc, seed=seed), geometry=geom, inertia=inertia)
    traj = sc.trajectory.build()
    refgen = LegReferenceGenerator(geom, stroke_margin_m=0.0)
    ctl = build_controller(law, cfg, geom) if controller_obj is None else controller_obj
    if compensate_delay and hasattr(ctl, "set_command_delay"):
        ctl.set_command_delay(delay)
    q0 = geom.q0_m

    meas0 = plant.measure()
    ctl.reset(np.asarray(meas0.leg_length_m) - q0)

    rec = {k: np.zeros((n, 6)) for k in ("pose_desired", "pose_true", "stroke_desired_m", "stroke_true_m",
                                          "stroke_measured_m", "valve_input", "sliding_variable",
                                          "load_force_n", "disturbance_n")}
    # t_k = k * dt as the lockstep graph's clock computes it (an int times a float)
    t_rec = np.arange(n, dtype=np.float64) * dt
    th_rec = np.zeros((n, 6, 4))
    pose_true, stroke_true, dist = rec["pose_true"], rec["stroke_true_m"], rec["disturbance_n"]
    u_rec, s_rec, xm_rec = rec["valve_input"], rec["sliding_variable"], rec["stroke_measured_m"]
    tp = tc = tk = tr = 0.0
    pc = time.perf_counter
    bar = Progress(n * dt, f"{sc.name}/{controller}", quiet=not progress)
    every = max(n // 100, 1)               # progress checked each 1 %, not each step
    u_prev = np.zeros(6)
    # without per-step callers the controller steps on the loop's blocks (step_block), else
    # on the objects a hook, sensors_fn or a replaced step sees (LegSensors/LegReference views
    # of the same blocks, no copies)
    fast = hook is None and sensors_fn is None and _steps_on_blocks(ctl)
    wall0 = pc()
    for k0 in range(0, n, _CHUNK):
        k1 = min(n, k0 + _CHUNK)
        a = pc()
        # 2. the chunk's references at once: the kernels evaluate() and update() call per
        # step, same arithmetic, same values (the lockstep graph computes them per step)
        X_c = traj.evaluate_many(t_rec[k0:k1])
        R_c, _ = refgen.update_many(X_c)
        R_c.setflags(write=False)
        rec["pose_desired"][k0:k1] = X_c[:, 0]
        rec["stroke_desired_m"][k0:k1] = R_c[:, 1]
        # the chunk's sensor blocks (a new array per chunk: a LegSensors is never rewritten)
        S_c = np.zeros((k1 - k0, IN_ROWS, 6))
        tk += pc() - a
        S_ro = S_c.view()
        S_ro.setflags(write=False)               # the kernels' read-only sample, as a LegSensors' block
        O_c = np.empty((k1 - k0, 4, 6))          # u, e, s, F_d of each step
        for k in range(k0, k1):
            j = k - k0
            t = k * dt
            blk = S_c[j]
            a = pc()
            blk[IN_MISC, 0] = plant.measure_into(blk[IN_X:IN_F + 1])   # 1. measure
            np.subtract(blk[IN_X], q0, out=blk[IN_X])                  #    lengths -> strokes
            c = pc()
            if fast:                                                    # 2.-3. reference k (R_c row j) -> u_k
                ctl.step_block(t, dt, S_ro[j], R_c[j, 1:], O_c[j], th_rec[k])
            else:   # the per-step objects, for the hook, sensors_fn or a replaced step
                ref = LegReference.from_block(R_c[j, 1:])
                sens = LegSensors.from_block(S_c[j])
                if sensors_fn is not None:
                    sens = sensors_fn(sens, plant)
                    xm_rec[k] = sens.stroke_m
                out = ctl.step(t, dt, sens, ref)
                if hook is not None:
                    hook(k, t, plant.measure(), sens, ref, out, plant)
                O_c[j] = (out.u, out.e, out.s, out.load_force_used_n)
                th_rec[k] = out.theta_hat
            d = pc()
            plant.truth_into(pose_true[k], stroke_true[k], dist[k])    # 4. record row k
            e = pc()
            if delay > 0.0:                                             # 5. plant.step(u_k), ZOH
                plant.step_schedule([(0.0, u_prev), (delay, O_c[j, 0])], dt)
                u_prev = O_c[j, 0]
            else:
                plant.step(O_c[j, 0], dt)
            f = pc()
            tp += (c - a) + (f - e)
            tc += d - c
            tr += e - d
            if (k + 1) % every == 0 or k + 1 == n:
                bar.update((k + 1) * dt)
        a = pc()
        u_rec[k0:k1] = O_c[:, 0]
        s_rec[k0:k1] = O_c[:, 2]
        tr += pc() - a
        a = pc()
        if sensors_fn is None:
            xm_rec[k0:k1] = S_c[:, IN_X]
        rec["load_force_n"][k0:k1] = S_c[:, IN_F]    # meas.load_force_n, copied into the block
        tr += pc() - a
    wall = pc() - wall0
    bar.close()
    if timing is not None:
        timing.update(plant_s=tp, controller_s=tc, kinematics_s=tk, record_s=tr, steps=n)
    sm = cfg.ncfo if law == "ncfo" else cfg.ncfs
    record = RunRecord(t_s=t_rec, theta_hat=th_rec, scenario=sc.name, controller=controller,
                       control_period_s=dt, disturbance_onset_s=onset_s(plant.disturbance.spec),
                       theta_min=sm.adaptation.theta_min, theta_max=sm.adaptation.theta_max, **rec)
    return record, wall


# --------------------------------------------------------------------------- CLI
def _table(metrics_list) -> str:
    from .results import POSE_AXES
    cols = []
    for key, _, _ in POSE_AXES:
        unit = "mm" if key.endswith("_m") else "deg"
        cols.append((key, 1e3 if unit == "mm" else 1.0, key[:-2] if unit == "mm" else key[:-4]))
    head = f"{'controller':<18}" + "".join(f"{c[2] + ' b/a':>18}" for c in cols) + f"{'leg max mm':>12}{'RTF':>7}"
    lines = ["max |error| before / after onset (positions mm, angles deg)", head]
    for m in metrics_list:
        cells = []
        for key, sc, _ in cols:
            ent = m["pose_error"][key]
            b = f'{ent["before"]["max_abs"] * sc:.4g}' if ent["before"] else "-"
            a = f'{ent["after"]["max_abs"] * sc:.4g}' if ent["after"] else "-"
            cells.append(f"{b:>9}/{a:<8}")
        lines.append(f"{m['controller']:<18}" + "".join(f"{c:>18}" for c in cells)
                     + f"{m['leg_error_max_m'] * 1e3:12.4g}{m['real_time_factor']:7.2f}")
    return "\n".join(lines)


def adaptation_summary(sc: Scenario, name: str, record) -> dict | None:
    """``metrics.json``'s ``adaptation`` entry of a sliding-mode variant
    (:func:`hexapod_tools.results.adaptation_metrics`, against the plant's true theta);
    None for the PID."""
    from hexapod_control.scenario import controller_configs
    from hexapod_plant.scenario import plant_params

    from .results import adaptation_metrics
    law, cfg = controller_configs(sc)[name]
    if law not in ("ncfs", "ncfo"):
        return None
    ad = getattr(cfg, law).adaptation
    theta_true = plant_params(sc.plant, sc.where()).theta
    return adaptation_metrics(record, start_s=ad.start_time_s, theta_hat0=ad.theta_hat0,
                              theta_true=theta_true, enabled=ad.enabled)


def _run_one(sc, name, args, out_dir: pathlib.Path):
    from .figures import write_figures, write_ratio_figure
    from .results import compute_metrics, save_npz
    rec, wall = run_scenario(sc, name, args.duration, args.seed, progress=not args.quiet,
                             command_delay_s=1e-3 * args.command_delay_ms,
                             compensate_delay=args.compensate_delay)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = compute_metrics(rec, wall)
    adaptation = adaptation_summary(sc, name, rec)
    if adaptation is not None:
        metrics["adaptation"] = adaptation
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    save_npz(rec, out_dir / "run.npz")
    figs = [] if args.no_figures else [str(p) for p in write_figures(rec, out_dir)]
    if adaptation is not None and adaptation["enabled"] and not args.no_figures:
        figs.append(str(write_ratio_figure(rec, adaptation["theta_true"], out_dir, adaptation["start_s"])))
    return metrics, figs, rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="simulate", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario YAML path or name in config/scenarios/")
    ap.add_argument("--controller", default="all",
                    help="a controller variant of the scenario (ncfs, ncfo, pid, ...), a comma-separated list "
                         "of them, or 'all' (default); several are compared in DIR/report.md and comparison.png")
    ap.add_argument("--duration", type=float, default=None, help="override duration_s (s)")
    ap.add_argument("--seed", type=int, default=None, help="override the seed")
    ap.add_argument("--out", default=None, help="output directory (default results/<scenario>)")
    ap.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ap.add_argument("--quiet", action="store_true", help="no progress (a bar on a terminal, else a line per 10 %%)")
    ap.add_argument("--command-delay-ms", type=float, default=0.0,
                    help="sample-to-command delay, as in the realtime graph (ms, below the period)")
    ap.add_argument("--compensate-delay", action="store_true",
                    help="the sliding-mode laws predict over that delay (the realtime controller node's "
                         "realtime.delay_compensation)")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"simulate: invalid scenario: {exc}", file=sys.stderr)
        return 2
    if args.duration is not None and not args.duration > 0:
        print("simulate: --duration must be > 0", file=sys.stderr)
        return 2
    period_ms = 1e3 * sc.control_period_s
    if not 0.0 <= args.command_delay_ms < period_ms:
        print(f"simulate: --command-delay-ms must be in [0, {period_ms:g})", file=sys.stderr)
        return 2
    names = list(sc.controllers) if args.controller == "all" else args.controller.split(",")
    for nm in names:
        if nm not in sc.controllers:
            print(f"simulate: controller {nm!r} not in scenario (have {sorted(sc.controllers)})",
                  file=sys.stderr)
            return 2
    out = pathlib.Path(args.out) if args.out else pathlib.Path("results") / sc.name
    if len(names) == 1 and args.controller != "all":   # one variant: written to DIR itself
        metrics, _, _ = _run_one(sc, names[0], args, out)
        print(_table([metrics]))
        print(f"wrote {out}")
        return 0
    ms, figs, recs = [], {}, []
    for nm in names:
        m, f, rec = _run_one(sc, nm, args, out / nm)
        ms.append(m)
        figs[nm] = f
        recs.append(rec)
    from .figures import COMPARISON_NAME, write_comparison_figure, write_comparison_markdown
    write_comparison_markdown(ms, figs, out / "report.md")
    if not args.no_figures:
        write_comparison_figure(recs, out / COMPARISON_NAME)
    print(_table(ms))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
