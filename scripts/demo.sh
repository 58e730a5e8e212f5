#!/usr/bin/env bash
# The main job: set up if needed, then show the system working.
# Until the node graph lands, this runs the kinematics demo: leg lengths along the
# paper's reference trajectory (eq. 42), with the forward-kinematics round trip.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
exec "$ROOT/install/hexapod_kinematics/lib/hexapod_kinematics/kinematics_demo" "$@"
