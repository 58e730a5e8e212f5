#!/usr/bin/env bash
# Run the hexapod node graph, like the paper's xPC host/target split
# (hexapod_bringup.graph; `ros2 run hexapod_bringup graph` is the same program).
#
#   scripts/graph.sh [--scenario NAME|FILE] [--controller ncfs|ncfo|pid]
#                    [--mode lockstep|realtime] [--duration S] [--bag DIR]
#                    [--role all|target|host] [--expect-recorder] [--log-dir DIR]
#                    [--rt-priority auto|off|N] [--peer ADDRESS] [--keep-going] [--quiet]
#
# target: plant_node, kinematics_node, controller_node; host: trajectory_node and, with
# --bag, recorder_node. With --duration the run ends when the plant has stepped that long
# (simulated, in lockstep: a progress line on the terminal); without it, on Ctrl-C. When a
# node dies early the graph names it, its exit status and its last log lines, then ends
# (with --keep-going the others keep running). Realtime: the target nodes run under
# SCHED_FIFO where permitted (--rt-priority). ROS_DOMAIN_ID defaults to 42; DDS stays on
# this machine (scripts/env.sh), or, with --peer, on the link to the other side (a host/
# target split). Relative paths are relative to the repository.
# `scripts/graph.sh --help` lists every option.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
if [[ ! -f install/setup.bash ]]; then scripts/setup.sh; fi
# shellcheck source=env.sh
source scripts/env.sh
export PYTHONUNBUFFERED=1
exec python -m hexapod_bringup.graph "$@"
