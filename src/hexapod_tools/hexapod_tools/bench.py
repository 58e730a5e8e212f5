"""Closed-loop benchmark: ``python -m hexapod_tools.bench [--scenario paper_sim]
[--controller ncfs] [--duration S]``.

Prints ONE JSON line: wall time and real-time factor (simulated / wall seconds) of the
scenario with the controller through :func:`hexapod_tools.simulate.run_scenario`,
plus the per-step time split (plant = ``measure_into`` + ``step``; kinematics = trajectory
and leg references; controller = the sample's strokes and ``step_block``, the
controller's step on the loop's blocks; record = ``truth_into`` and the chunks' copies),
in microseconds per step and as fractions.  Target: RTF >= 50 for paper_sim + NCFS (100 s).
"""
from __future__ import annotations

import argparse
import json
import platform
import sys


def run(scenario: str = "paper_sim", controller: str = "ncfs", duration_s: float | None = None) -> dict:
    from .simulate import load_scenario, run_scenario
    sc = load_scenario(scenario)
    timing: dict = {}
    rec, wall = run_scenario(sc, controller, duration_s=duration_s, timing=timing)
    n = timing["steps"]
    sim = n * rec.control_period_s
    parts = {k[:-2]: timing[k] for k in ("plant_s", "controller_s", "kinematics_s", "record_s")}
    total = sum(parts.values())
    return {
        "benchmark": "closed_loop",
        "scenario": scenario,
        "controller": controller,
        "simulated_s": sim,
        "steps": n,
        "wall_time_s": round(wall, 3),
        "real_time_factor": round(sim / wall, 3),
        "target_real_time_factor": 50.0,
        "per_step_us": {k: round(1e6 * v / n, 1) for k, v in parts.items()},
        "fraction": {k: round(v / total, 3) for k, v in parts.items()},
        "python": platform.python_version(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hexapod_tools.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="paper_sim")
    ap.add_argument("--controller", default="ncfs")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.scenario, args.controller, args.duration)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
