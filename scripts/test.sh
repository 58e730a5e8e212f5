#!/usr/bin/env bash
# Run every test: set up (idempotent), then pytest over the packages' unit tests
# (src/*/test: pure math, no ROS) and the system tests (tests/: real DDS, real processes).
#   scripts/test.sh                  all of them (the realtime ones last, alone)
#   scripts/test.sh [pytest args...] one pytest run with these arguments
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
# Tests pick their own ROS_DOMAIN_ID per process and keep DDS on this machine
# (tests/conftest.py: hexapod_ros.dds.localhost_env); never inherit the user's graph.
unset ROS_DOMAIN_ID
export MPLBACKEND=Agg
set +e
if [[ $# -gt 0 ]]; then
  python -m pytest "$@"
  rc=$?
else
  # Two phases: everything but the realtime tests on both cores (pytest-xdist), then
  # the realtime tests alone, so that no other test takes the CPU their timing needs;
  # the two-namespace split among them (as root; it skips with its reason elsewhere).
  # --durations: the slowest tests of each phase, where the suite's time goes
  python -m pytest -n 2 -m "not realtime" --durations=15
  rc=$?
  python -m pytest -m realtime --durations=10
  rc2=$?
  [[ $rc == 0 ]] && rc=$rc2
fi
set -e
if [[ $rc == 5 ]]; then
  echo "[test] pytest collected no tests: that is a failure here" >&2
  exit 1
fi
exit $rc
