#!/usr/bin/env bash
# The main job: set up if needed, then run what the paper's claims need through the ROS 2
# node graph in lockstep, each run recorded to a rosbag2 bag, and write the report from
# the bags alone, opening with the claims table and the figures in the paper's layout:
#   paper_sim_nominal (Section 4: reference eq. 42, load eq. 43 from 60 s) with NCFS, NCFO, PID;
#   paper_sim (the paper's adaptation test from 40 s, as printed) with NCFS;
#   paper_sim_adaptive with NCFS, when config/scenarios/paper_sim_adaptive.yaml exists;
#   the rig (Section 5): paper_circle with NCFS, NCFO, PID; paper_rot and guo_rot with NCFS, PID.
#
#   scripts/demo.sh [--duration S] [--scenario NAME] [--out DIR] [--quiet]
#
# --duration S: each run at most S simulated seconds (a quicker look; the claims that need
# the load after 60 s then read "not run"). --scenario NAME: only NAME, with NCFS, NCFO
# and PID. Each run shows its progress (simulated time, real-time factor, time left);
# --quiet: none.
#
# Results in DIR (default results/demo): DIR/<scenario>-<controller>/bag (rosbag2, MCAP),
# metrics.json and figures; DIR/claims.md, DIR/figures/ (the paper-layout figures),
# DIR/report.md; DIR/animation/platform.gif (the first run's bag); DIR/demo_timing.txt
# (simulated s per wall s, bags, report and animation included).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
DURATION=""
SCENARIO=""
OUT="$ROOT/results/demo"
QUIET=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --duration) DURATION="${2:?}"; shift 2 ;;
    --scenario) SCENARIO="${2:?}"; shift 2 ;;
    --out) OUT="${2:?}"; shift 2 ;;
    --quiet) QUIET=(--quiet); shift ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [[ -n "$SCENARIO" ]]; then
  RUNS=("$SCENARIO:ncfs" "$SCENARIO:ncfo" "$SCENARIO:pid")
else
  RUNS=(paper_sim_nominal:ncfs paper_sim_nominal:ncfo paper_sim_nominal:pid paper_sim:ncfs)
  if [[ -f config/scenarios/paper_sim_adaptive.yaml ]]; then RUNS+=(paper_sim_adaptive:ncfs); fi
  RUNS+=(paper_circle:ncfs paper_circle:ncfo paper_circle:pid paper_rot:ncfs paper_rot:pid
         guo_rot:ncfs guo_rot:pid)
fi
scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
rm -rf "$OUT"
mkdir -p "$OUT"
BAGS=()
SIMULATED=0
demo_start=$(date +%s.%N)
for run in "${RUNS[@]}"; do
  scenario="${run%%:*}"
  controller="${run##*:}"
  # the scenario's duration, or --duration when shorter
  duration="$(python -c "import sys, yaml; d = float(yaml.safe_load(open(sys.argv[1]))['duration_s']); print(f'{min(d, float(sys.argv[2])) if sys.argv[2] else d:g}')" "config/scenarios/$scenario.yaml" "$DURATION")"
  dir="$OUT/$scenario-$controller"
  echo "[demo] $scenario with $controller: ${duration} s simulated, lockstep graph, bag $dir/bag" >&2
  start=$(date +%s)
  scripts/graph.sh --mode lockstep --scenario "$scenario" --controller "$controller" \
    --duration "$duration" --bag "$dir/bag" --log-dir "$dir/logs" "${QUIET[@]}"
  echo "[demo] $scenario with $controller done in $(( $(date +%s) - start )) s" >&2
  BAGS+=("$dir/bag")
  SIMULATED="$(python -c "import sys; print(float(sys.argv[1]) + float(sys.argv[2]))" "$SIMULATED" "$duration")"
done
"$ROOT/install/hexapod_tools/lib/hexapod_tools/report" "${BAGS[@]}" --out "$OUT" "${QUIET[@]}"
# the platform moving, from the first run's bag: platform.gif and platform.png (the frame of
# the largest leg error)
"$ROOT/install/hexapod_tools/lib/hexapod_tools/report" "${BAGS[0]}" --out "$OUT/animation" --animation "${QUIET[@]}"
wall=$(python -c "import sys, time; print(f'{time.time() - float(sys.argv[1]):.1f}')" "$demo_start")
python -c "import sys; s, w, n = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]); print(f'[demo] {s:g} s simulated ({n} runs, bags, report and animation included) in {w:.1f} s wall: {s / w:.2f} simulated s per wall s')" "$SIMULATED" "$wall" "${#RUNS[@]}" | tee "$OUT/demo_timing.txt" >&2
echo
sed -n '/^| # |/,/^$/p' "$OUT/claims.md"
echo
echo "[demo] claims:  $OUT/claims.md   (figures in the paper's layout: $OUT/figures/)"
echo "[demo] report:  $OUT/report.md"
echo "[demo] the platform moving: $OUT/animation/platform.gif (from ${BAGS[0]})"
echo "[demo] bags:    $OUT/<scenario>-<controller>/bag   (ros2 bag info / play, Foxglove, PlotJuggler)"
