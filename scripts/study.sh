#!/usr/bin/env bash
# A robustness study: set up if needed, then run config/studies/NAME.yaml (or a path) on
# Dask distributed, each (sample, controller) one offline-simulator run, each run stored
# in SQLite as it finishes, and write the study's outputs.
#
#   scripts/study.sh STUDY [--workers N | --address tcp://HOST:PORT] [--out DIR]
#                    [--resume | --fresh] [--retries N] [--no-figures] [--quiet]
#
# --workers N: an embedded local cluster of N single-threaded worker processes (default 2).
# --address: the scheduler of a running cluster instead (`dask scheduler`, `dask worker`;
# docs/DESIGN.md). --resume: run only what is missing for this study's hash; --fresh:
# delete its stored runs first. Ctrl-C stops it keeping what finished.
#
# Results in DIR (default results/studies/<name>): runs.sqlite, runs.csv, summary.json,
# report.md, figures/. The same as `python -m hexapod_tools.study_run` or, on a Jazzy
# install, `ros2 run hexapod_tools study`.
# A study with a tune: section (tune_pid, tune_ncfs) is a tuning study, with the same
# options: it also writes candidates.csv, evaluations.csv and proposed_<variant>.yaml.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
if [[ $# -eq 0 || "$1" == -h || "$1" == --help ]]; then
  sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'
  [[ $# -eq 0 ]] && exit 2 || exit 0
fi
scripts/setup.sh >&2
# shellcheck source=env.sh
source scripts/env.sh
exec python -m hexapod_tools.study_run "$@"
