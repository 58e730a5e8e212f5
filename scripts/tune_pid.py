#!/usr/bin/env python3
"""Tune the per-leg PID in closed loop and write the gains into config/controllers.yaml.

    python scripts/tune_pid.py [--scenario paper_sim] [--window 8] [--max-evals 60] [--dry-run]

Method: hexapod_tools.tuning (Nelder-Mead over log10 kp, ki, kd, tau and k_ff; cost =
max leg error over [0, window] of the scenario times (1 + 10 * saturation fraction)).
Runs from source (no colcon build needed).
"""
import argparse
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("hexapod_kinematics", "hexapod_plant", "hexapod_control"):
    sys.path.append(str(ROOT / "src" / pkg))  # after PYTHONPATH, so an installed/other copy can take precedence

from hexapod_tools.simulate import load_scenario  # noqa: E402
from hexapod_tools.tuning import now_utc, tune_pid, write_pid_section  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="paper_sim")
    ap.add_argument("--window", type=float, default=8.0, help="tuning window [0, W] s (undisturbed)")
    ap.add_argument("--max-evals", type=int, default=60)
    ap.add_argument("--config", default=str(ROOT / "config" / "controllers.yaml"))
    ap.add_argument("--dry-run", action="store_true", help="print, do not write the config")
    args = ap.parse_args(argv)
    sc = load_scenario(args.scenario)
    res = tune_pid(sc, window_s=args.window, max_evals=args.max_evals)
    print(json.dumps(res, indent=2))
    if not args.dry_run:
        cmd = (f"python scripts/tune_pid.py --scenario {args.scenario} --window {args.window:g} "
               f"--max-evals {args.max_evals}")
        info = res["info"]
        write_pid_section(args.config, res["gains"], [
            f"tuned by `{cmd}` on {now_utc()}",
            f"Nelder-Mead, {res['evaluations']} evaluations, window [0, {args.window:g}] s of {args.scenario} (undisturbed)",
            f"cost {res['cost'] * 1e3:.4f} mm = max leg error x (1 + 10 x saturation fraction); "
            f"max leg error {info.get('max_leg_error_m', float('nan')) * 1e3:.4f} mm, "
            f"rms {info.get('rms_leg_error_m', float('nan')) * 1e3:.4f} mm, saturation {info.get('saturation_fraction', 0):.3f}",
        ])
        print(f"wrote {args.config}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
