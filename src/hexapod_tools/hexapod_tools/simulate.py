"""Offline closed-loop simulator: plant + kinematics + leg controller in one process.

``simulate SCENARIO.yaml|NAME [--controller NAME|all] [--duration S] [--seed N] [--out DIR]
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

Scenario files (``config/scenarios/NAME.yaml``)::

    name: paper_sim                  # optional, default the file stem
    description: free text           # optional
    duration_s: 100.0                # > 0
    seed: 0                          # int, plant sensor noise
    control_period_s: 0.002          # optional, default 0.002
    plant: {profile: paper}          # config/plant.yaml profile
    disturbance: paper               # name in config/plant.yaml, or a mapping {kind: ..., ...}
    trajectory: {type: paper_sim}    # hexapod_kinematics.make_trajectory spec
    controllers_config: controllers.yaml   # optional, relative to the config dir; a list
                                           # merges its files in order (later ones override)
    controllers:                     # variant name -> {law, section overrides}
      ncfs: {law: ncfs}
      ncfs_paper_gains: {law: ncfs, ncfs: {switching_gain_m_s3: 1.2}}
      pid: {law: pid}

A variant's keys other than ``law`` name sections of ``controllers.yaml``
(``hydraulics``, ``estimators``, ``ncfs``, ``ncfo``, ``pid``) whose entries they
override (nested mappings merged).  ``law`` is ``ncfs | ncfo | pid``.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import pathlib
import sys
import time
from typing import Any, Callable, Mapping

import numpy as np

__all__ = ["run_scenario", "load_scenario", "validate_scenario", "build_controller", "config_dir",
           "ScenarioError", "main"]

LAWS = ("ncfs", "ncfo", "pid")
_SECTIONS = ("hydraulics", "estimators", "ncfs", "ncfo", "pid")
_TOP_KEYS = {"name", "description", "duration_s", "seed", "control_period_s", "plant", "disturbance",
             "trajectory", "controllers_config", "controllers"}


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the field."""


# --------------------------------------------------------------------------- config
def config_dir() -> pathlib.Path:
    """The repository's ``config/`` (or ``$HEXAPOD_CONFIG_DIR``, or the installed share)."""
    env = os.environ.get("HEXAPOD_CONFIG_DIR")
    if env:
        return pathlib.Path(env)
    here = pathlib.Path(__file__).resolve().parent
    for up in (here.parents[2] / "config" if len(here.parents) > 2 else None, here.parent / "config"):
        if up is not None and (up / "controllers.yaml").exists():
            return up
    try:  # pragma: no cover - installed layout
        from ament_index_python.packages import get_package_share_directory
        return pathlib.Path(get_package_share_directory("hexapod_control")) / "config"
    except Exception:  # pragma: no cover
        return pathlib.Path.cwd() / "config"


def _yaml_load(path: pathlib.Path) -> Any:
    import yaml
    with open(path, "r", encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def load_scenario(arg: str | os.PathLike) -> dict:
    """Read a scenario from a path or a name in ``config/scenarios/``; validated."""
    p = pathlib.Path(arg)
    if not p.exists() and not str(arg).endswith((".yaml", ".yml")):
        p = config_dir() / "scenarios" / f"{arg}.yaml"
    if not p.exists():
        raise ScenarioError(f"scenario {str(arg)!r}: no such file ({p})")
    try:
        data = _yaml_load(p)
    except Exception as exc:
        raise ScenarioError(f"scenario {p}: not valid YAML ({exc})") from None
    if not isinstance(data, Mapping):
        raise ScenarioError(f"scenario {p}: top level must be a mapping")
    data = dict(data)
    data.setdefault("name", p.stem)
    data["_path"] = str(p)
    return validate_scenario(data)


def _num(sc, key, *, positive=False, default=None):
    if key not in sc:
        if default is None:
            raise ScenarioError(f"{key}: missing required field")
        return default
    v = sc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ScenarioError(f"{key}: must be a finite number, got {v!r}")
    if positive and not float(v) > 0.0:
        raise ScenarioError(f"{key}: must be > 0, got {v!r}")
    return float(v)


def _merge(base: Mapping, over: Mapping) -> dict:
    out = copy.deepcopy(dict(base))
    for k, v in dict(over).items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def validate_scenario(sc: Mapping) -> dict:
    """Check every field (ScenarioError naming it) and build the parts once to be sure.

    Returns the scenario dict with ``_controller_configs`` (variant -> (law,
    ControllerConfig)) added.
    """
    import hexapod_kinematics as hk
    from hexapod_plant import load_profile, make_disturbance

    from hexapod_control.params import ControllerConfig

    sc = dict(sc)
    unknown = sorted(k for k in sc if k not in _TOP_KEYS and not k.startswith("_"))
    if unknown:
        raise ScenarioError(f"{unknown[0]}: unknown scenario field (known: {sorted(_TOP_KEYS)})")
    if not isinstance(sc.get("name", ""), str):
        raise ScenarioError("name: must be a string")
    _num(sc, "duration_s", positive=True)
    _num(sc, "control_period_s", positive=True, default=0.002)
    seed = sc.get("seed", None)
    if seed is None:
        raise ScenarioError("seed: missing required field")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"seed: must be an integer >= 0, got {seed!r}")
    plant = sc.get("plant")
    if not isinstance(plant, Mapping) or "profile" not in plant:
        raise ScenarioError("plant: must be a mapping with 'profile'")
    if set(plant) - {"profile"}:
        raise ScenarioError(f"plant.{sorted(set(plant) - {'profile'})[0]}: unknown field")
    try:
        load_profile(str(plant["profile"]))
    except (ValueError, KeyError) as exc:
        raise ScenarioError(f"plant.profile: {exc}") from None
    dist = sc.get("disturbance", "none")
    try:
        make_disturbance(dict(dist) if isinstance(dist, Mapping) else str(dist))
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"disturbance: {exc}") from None
    traj = sc.get("trajectory")
    if not isinstance(traj, Mapping):
        raise ScenarioError("trajectory: missing or not a mapping")
    try:
        hk.make_trajectory(dict(traj))
    except (ValueError, TypeError, KeyError) as exc:
        raise ScenarioError(f"trajectory: {exc}") from None
    cfg_names = sc.get("controllers_config", "controllers.yaml")
    if isinstance(cfg_names, str):
        cfg_names = [cfg_names]
    if not isinstance(cfg_names, (list, tuple)) or not cfg_names or not all(isinstance(n, str) for n in cfg_names):
        raise ScenarioError(f"controllers_config: must be a file name or a non-empty list of them, got {cfg_names!r}")
    raw_cfg: dict = {}
    for cfg_name in cfg_names:   # later files override earlier ones, section by section
        cfg_path = pathlib.Path(cfg_name)
        if not cfg_path.is_absolute():
            cfg_path = config_dir() / cfg_path
        if not cfg_path.exists():
            raise ScenarioError(f"controllers_config: no such file {cfg_path}")
        layer = _yaml_load(cfg_path) or {}
        if not isinstance(layer, Mapping):
            raise ScenarioError(f"controllers_config: {cfg_path} must hold a mapping of sections")
        raw_cfg = _merge(raw_cfg, layer)
    ctls = sc.get("controllers")
    if not isinstance(ctls, Mapping) or not ctls:
        raise ScenarioError("controllers: must be a non-empty mapping of variant name -> {law, overrides}")
    built = {}
    for name, var in ctls.items():
        where = f"controllers.{name}"
        if not isinstance(var, Mapping):
            raise ScenarioError(f"{where}: must be a mapping")
        law = var.get("law", name if name in LAWS else None)
        if law not in LAWS:
            raise ScenarioError(f"{where}.law: must be one of {LAWS}, got {law!r}")
        merged = dict(raw_cfg)
        for key, over in var.items():
            if key == "law":
                continue
            if key not in _SECTIONS:
                raise ScenarioError(f"{where}.{key}: unknown field (law or a controllers.yaml section {_SECTIONS})")
            if not isinstance(over, Mapping):
                raise ScenarioError(f"{where}.{key}: must be a mapping of overrides")
            merged[key] = _merge(raw_cfg.get(key, {}) or {}, over)
        try:
            cfg = ControllerConfig.from_params(merged)
        except ValueError as exc:
            raise ScenarioError(f"{where}.{exc}") from None
        built[str(name)] = (law, cfg)
    sc["_controller_configs"] = built
    return sc


# --------------------------------------------------------------------------- parts
def _geometry():
    import hexapod_kinematics as hk
    p = config_dir() / "geometry.yaml"
    params = None
    if p.exists():
        data = _yaml_load(p) or {}
        params = data.get("/**", {}).get("ros__parameters", {}).get("geometry")
    return hk.Geometry.from_params(params)


def build_controller(law: str, cfg, geometry=None):
    """A LegController for ``law`` from a ControllerConfig."""
    from hexapod_control.force_observer import ForceObserver
    from hexapod_control.pid import PIDController
    from hexapod_control.sliding_mode import NCFOController, NCFSController
    if law == "ncfs":
        return NCFSController(cfg.ncfs, cfg.hydraulics, cfg.estimators)
    if law == "ncfo":
        import hexapod_kinematics as hk
        geometry = geometry or _geometry()
        return NCFOController(cfg.ncfo, cfg.hydraulics, cfg.estimators,
                              ForceObserver(geometry, hk.PlatformInertia(), cfg.hydraulics))
    if law == "pid":
        return PIDController(cfg.pid)
    raise ValueError(f"law must be one of {LAWS}, got {law!r}")


# Steps whose references and sensor blocks are prepared at once (bounded memory).
_CHUNK = 2048


def _sample_builders():
    """``(reference(block), sensors(buf, meas, q0))``: the LegReference whose rows are
    ``block`` (4, 6), and the LegSensors of a plant measurement written into ``buf``
    (``kernels.IN_ROWS``, 6), the step kernels' layout: what ``LegReference(*block)`` and
    ``LegSensors(meas.leg_length_m - q0, meas.cap_pressure_pa, meas.rod_pressure_pa,
    meas.load_force_n, meas.supply_pressure_pa)`` build, without their second copy, on
    blocks the loop owns and never writes again."""
    from hexapod_control.interface import LegReference, LegSensors
    from hexapod_control.kernels import IN_F, IN_MISC, IN_P1, IN_P2, IN_X

    def sensors(buf, meas, q0):
        np.subtract(meas.leg_length_m, q0, out=buf[IN_X])
        buf[IN_P1] = meas.cap_pressure_pa
        buf[IN_P2] = meas.rod_pressure_pa
        buf[IN_F] = meas.load_force_n
        buf[IN_MISC, 0] = meas.supply_pressure_pa
        return LegSensors.from_block(buf)

    return LegReference.from_block, sensors


def run_scenario(scenario: Mapping, controller: str, duration_s: float | None = None, seed: int | None = None,
                 progress: bool = False, *, hook: Callable | None = None, timing: dict | None = None,
                 sensors_fn: Callable | None = None, controller_obj=None, command_delay_s: float = 0.0,
                 compensate_delay: bool = False):
    """Run one closed loop; returns ``(RunRecord, wall_time_s)``.

    Parameters
    ----------
    scenario : mapping
        A scenario dict (:func:`load_scenario`; it is validated here if needed).
    controller : str
        A variant name of ``scenario['controllers']`` (``ncfs``, ``ncfo``, ``pid``, ...).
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
        step), ``controller_s`` (the sensor sample and ``LegController.step``),
        ``kinematics_s`` (each chunk's references and each step's LegReference),
        ``record_s`` (truth, the rows, and each chunk's copies from its blocks).
    """
    import hexapod_kinematics as hk
    from hexapod_kinematics.reference import LegReferenceGenerator
    from hexapod_plant.disturbance import onset_s
    from hexapod_plant.scenario import plant_from_scenario

    from hexapod_control.kernels import IN_F, IN_ROWS, IN_X
    from .progress import Progress
    from .results import RunRecord

    sc = scenario if "_controller_configs" in scenario else validate_scenario(scenario)
    if controller not in sc["_controller_configs"]:
        raise ScenarioError(f"controller {controller!r} not in the scenario's controllers "
                            f"{sorted(sc['_controller_configs'])}")
    law, cfg = sc["_controller_configs"][controller]
    dt = float(sc.get("control_period_s", 0.002))
    T = float(sc["duration_s"] if duration_s is None else duration_s)
    if not T > 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s!r}")
    seed = int(sc["seed"] if seed is None else seed)
    n = int(round(T / dt))
    delay = float(command_delay_s)
    if not 0.0 <= delay < dt:
        raise ValueError(f"command_delay_s must be in [0, control_period_s = {dt}), got {command_delay_s!r}")
    geom = _geometry()
    inertia = hk.PlatformInertia()
    # The plant node builds its plant with the same function: a lockstep graph run
    # starts from this very plant (same profile, disturbance, seed and initial pose).
    plant = plant_from_scenario({**sc, "seed": seed}, geometry=geom, inertia=inertia)
    traj = hk.make_trajectory(dict(sc["trajectory"]))
    refgen = LegReferenceGenerator(geom, stroke_margin_m=0.0)
    ctl = build_controller(law, cfg, geom) if controller_obj is None else controller_obj
    if compensate_delay and hasattr(ctl, "set_command_delay"):
        ctl.set_command_delay(delay)
    q0 = geom.q0_m

    _reference, _sensors = _sample_builders()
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
    bar = Progress(n * dt, f"{sc.get('name', '?')}/{controller}", quiet=not progress)
    every = max(n // 100, 1)               # progress checked each 1 %, not each step
    u_prev = np.zeros(6)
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
        for k in range(k0, k1):
            t = k * dt
            a = pc()
            meas = plant.measure()                                  # 1. measure
            b = pc()
            ref = _reference(R_c[k - k0, 1:])                       # 2. reference k
            c = pc()
            sens = _sensors(S_c[k - k0], meas, q0)
            if sensors_fn is not None:
                sens = sensors_fn(sens, plant)
                xm_rec[k] = sens.stroke_m
            out = ctl.step(t, dt, sens, ref)                        # 3. controller step -> u_k
            d = pc()
            if hook is not None:
                hook(k, t, meas, sens, ref, out, plant)
            tru = plant.truth()                                     # 4. record row k
            pose_true[k] = tru.pose
            stroke_true[k] = tru.stroke_m
            dist[k] = tru.disturbance_n
            u_rec[k] = out.u
            s_rec[k] = out.s
            th_rec[k] = out.theta_hat
            e = pc()
            if delay > 0.0:                                         # 5. plant.step(u_k), ZOH
                plant.step_schedule([(0.0, u_prev), (delay, out.u)], dt)
                u_prev = out.u
            else:
                plant.step(out.u, dt)
            f = pc()
            tp += (b - a) + (f - e)
            tk += c - b
            tc += d - c
            tr += e - d
            if (k + 1) % every == 0 or k + 1 == n:
                bar.update((k + 1) * dt)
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
    record = RunRecord(t_s=t_rec, theta_hat=th_rec, scenario=str(sc.get("name", "")), controller=controller,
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


def _run_one(sc, name, args, out_dir: pathlib.Path):
    from .figures import write_figures
    from .results import compute_metrics, save_npz
    rec, wall = run_scenario(sc, name, args.duration, args.seed, progress=not args.quiet,
                             command_delay_s=1e-3 * args.command_delay_ms,
                             compensate_delay=args.compensate_delay)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = compute_metrics(rec, wall)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    save_npz(rec, out_dir / "run.npz")
    figs = [] if args.no_figures else [str(p) for p in write_figures(rec, out_dir)]
    return metrics, figs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="simulate", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario YAML path or name in config/scenarios/")
    ap.add_argument("--controller", default="all",
                    help="a controller variant of the scenario (ncfs, ncfo, pid, ...) or 'all' (default)")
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
    period_ms = 1e3 * float(sc.get("control_period_s", 0.002))
    if not 0.0 <= args.command_delay_ms < period_ms:
        print(f"simulate: --command-delay-ms must be in [0, {period_ms:g})", file=sys.stderr)
        return 2
    names = list(sc["_controller_configs"]) if args.controller == "all" else [args.controller]
    for nm in names:
        if nm not in sc["_controller_configs"]:
            print(f"simulate: controller {nm!r} not in scenario (have {sorted(sc['_controller_configs'])})",
                  file=sys.stderr)
            return 2
    out = pathlib.Path(args.out) if args.out else pathlib.Path("results") / sc["name"]
    if len(names) == 1 and args.controller != "all":
        metrics, _ = _run_one(sc, names[0], args, out)
        print(_table([metrics]))
        print(f"wrote {out}")
        return 0
    ms, figs = [], {}
    for nm in names:
        m, f = _run_one(sc, nm, args, out / nm)
        ms.append(m)
        figs[nm] = f
    from .figures import write_comparison_markdown
    write_comparison_markdown(ms, figs, out / "report.md")
    print(_table(ms))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
