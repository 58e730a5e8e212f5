#!/usr/bin/env bash
# Benchmarks (not tests): each prints ONE JSON line with its figures beside the
# baseline it is compared to, measured in the same run.
#   scripts/bench.sh kinematics|plant|controller|closed_loop|graph|recorder|startup|all
#   scripts/bench.sh graph --realtime-controller pid    (extra arguments go to bench_graph.py)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
scripts/setup.sh >&2
# shellcheck source=env.sh
source scripts/env.sh
run_one() {
  local name="$1"; shift
  case "$name" in
    kinematics) python -m hexapod_kinematics.bench ;;
    plant) python -m hexapod_plant.bench ;;
    controller) python -m hexapod_tools.bench_controller "$@" ;;
    closed_loop) python -m hexapod_tools.bench ;;
    graph) python "$ROOT/scripts/bench_graph.py" "$@" ;;   # e.g. --realtime-controller pid
    recorder) python "$ROOT/scripts/bench_recorder.py" "$@" ;;   # e.g. --seconds 20
    startup) python "$ROOT/scripts/bench_startup.py" ;;
    *) echo "unknown benchmark '$name': kinematics, plant, controller, closed_loop, graph, recorder, startup or all" >&2; return 2 ;;
  esac
}
if [[ $# -eq 0 ]]; then
  echo "usage: scripts/bench.sh kinematics|plant|controller|closed_loop|graph|recorder|startup|all" >&2
  exit 2
fi
if [[ "$1" == all ]]; then
  for b in kinematics plant controller closed_loop graph recorder startup; do run_one "$b"; done
else
  run_one "$@"
fi
