#!/usr/bin/env bash
# The main job: set up if needed, then run the paper's simulation (paper_sim: reference
# eq. 42, load disturbance eq. 43 from 60 s, adaptation from 40 s) through the ROS 2
# node graph in lockstep, once per controller (NCFS, NCFO, PID), each recorded to a
# rosbag2 bag, and write the comparison report from the bags alone.
#
#   scripts/demo.sh [--duration S] [--scenario NAME] [--out DIR] [--quiet]
#
# Each run shows its progress (simulated time, real-time factor, time left); --quiet: none.
#
# Results: DIR/<controller>/bag (rosbag2, MCAP), DIR/<controller>/metrics.json and
# figures, DIR/report.md (the comparison table). DIR defaults to results/demo.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
DURATION=""
SCENARIO=paper_sim
OUT="$ROOT/results/demo"
QUIET=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --duration) DURATION="${2:?}"; shift 2 ;;
    --scenario) SCENARIO="${2:?}"; shift 2 ;;
    --out) OUT="${2:?}"; shift 2 ;;
    --quiet) QUIET=(--quiet); shift ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
if [[ -z "$DURATION" ]]; then
  DURATION="$(python -c "import yaml,sys; print(yaml.safe_load(open(sys.argv[1]))['duration_s'])" "config/scenarios/$SCENARIO.yaml")"
fi
rm -rf "$OUT"
mkdir -p "$OUT"
BAGS=()
demo_start=$(date +%s.%N)
for controller in ncfs ncfo pid; do
  echo "[demo] $SCENARIO with $controller: ${DURATION} s simulated, lockstep graph, bag $OUT/$controller/bag" >&2
  start=$(date +%s)
  scripts/graph.sh --mode lockstep --scenario "$SCENARIO" --controller "$controller" \
    --duration "$DURATION" --bag "$OUT/$controller/bag" --log-dir "$OUT/$controller/logs" "${QUIET[@]}"
  echo "[demo] $controller done in $(( $(date +%s) - start )) s" >&2
  BAGS+=("$OUT/$controller/bag")
done
"$ROOT/install/hexapod_tools/lib/hexapod_tools/report" "${BAGS[@]}" --out "$OUT"
wall=$(python -c "import sys, time; print(f'{time.time() - float(sys.argv[1]):.1f}')" "$demo_start")
python -c "import sys; s, w = 3 * float(sys.argv[1]), float(sys.argv[2]); print(f'[demo] {s:g} s simulated (3 controllers, bags and report included) in {w:.1f} s wall: {s / w:.2f} simulated s per wall s')" "$DURATION" "$wall" | tee "$OUT/demo_timing.txt" >&2
echo
cat "$OUT/report.md" | sed -n '1,40p'
echo
echo "[demo] bags:    $OUT/<controller>/bag   (ros2 bag info / play, Foxglove, PlotJuggler)"
echo "[demo] figures: $OUT/<controller>/*.png"
echo "[demo] report:  $OUT/report.md"
