#!/usr/bin/env bash
# Run every test: set up (idempotent), then pytest over the packages' unit tests
# (src/*/test: pure math, no ROS) and the system tests (tests/: real DDS, real processes).
#   scripts/test.sh [pytest args...]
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
python -m pytest "$@"
rc=$?
set -e
if [[ $rc == 5 ]]; then
  echo "[test] pytest collected no tests: that is a failure here" >&2
  exit 1
fi
exit $rc
