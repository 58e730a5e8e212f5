#!/usr/bin/env python3
"""Tune the per-leg PID: run the tuning study config/studies/tune_pid.yaml.

    python scripts/tune_pid.py [STUDY] [--workers N | --address tcp://HOST:PORT] [--out DIR]
                               [--resume | --fresh] [--retries N] [--no-figures] [--quiet]

The same as ``python -m hexapod_tools.study_run tune_pid`` (STUDY defaults to tune_pid):
differential evolution over the pid section's gains on a set of uncertain plants
(hexapod_tools.tuning). The proposed gains are written to
results/studies/<name>/proposed_pid.yaml beside the comparison with the config's gains;
config/controllers.yaml is not written. Runs from source (no colcon build needed).
"""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("hexapod_tools", "hexapod_kinematics", "hexapod_plant", "hexapod_control"):
    sys.path.append(str(ROOT / "src" / pkg))  # after PYTHONPATH, so an installed/other copy can take precedence

from hexapod_tools.study_run import main as study_main  # noqa: E402


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-"):
        argv.insert(0, "tune_pid")
    return study_main(argv)


if __name__ == "__main__":
    sys.exit(main())
