#!/usr/bin/env bash
# Benchmarks (not tests): each prints ONE JSON line with its figures beside the
# baseline it is compared to, measured in the same run.
#   scripts/bench.sh kinematics|plant|controller|closed_loop|graph|recorder|startup|flood|study|all
#   scripts/bench.sh graph --realtime-controller pid    (extra arguments go to bench_graph.py)
#   scripts/bench.sh --save NAME... [ARGS]   also writes each line, with its provenance
#       (commit, time, CPUs, load, command), to docs/bench/NAME.json; ARGS (from the first
#       argument starting with '-') go to the benchmark and need a single NAME.
#       Then `python -m hexapod_tools.bench_page` renders docs/BENCHMARKS.md.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
ALL=(kinematics plant controller closed_loop graph recorder startup flood study)
USAGE="usage: scripts/bench.sh [--save] kinematics|plant|controller|closed_loop|graph|recorder|startup|flood|study|all"
COMMAND="scripts/bench.sh $*"
SAVE=0
if [[ "${1:-}" == --save ]]; then
  SAVE=1; shift
fi
if [[ $# -eq 0 ]]; then
  echo "$USAGE" >&2
  exit 2
fi
# --save: the names up to the first option; the options go to that one benchmark (the
# names are checked here, before the set-up).
NAMES=()
if [[ $SAVE == 1 ]]; then
  while [[ $# -gt 0 && "$1" != -* ]]; do
    if [[ "$1" == all ]]; then NAMES+=("${ALL[@]}"); else NAMES+=("$1"); fi
    shift
  done
  if [[ $# -gt 0 && ${#NAMES[@]} -ne 1 ]]; then
    echo "scripts/bench.sh --save: benchmark arguments ($*) need exactly one benchmark name" >&2
    exit 2
  fi
  for b in "${NAMES[@]}"; do
    if [[ " ${ALL[*]} " != *" $b "* ]]; then
      echo "unknown benchmark '$b': kinematics, plant, controller, closed_loop, graph, recorder, startup, flood, study or all" >&2
      exit 2
    fi
  done
fi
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
    flood) python "$ROOT/scripts/bench_flood.py" "$@" ;;   # e.g. --topic /hexapod/leg_state
    study) python -m hexapod_tools.bench_study "$@" ;;   # e.g. --runs 16 --duration 2
    *) echo "unknown benchmark '$name': kinematics, plant, controller, closed_loop, graph, recorder, startup, flood, study or all" >&2; return 2 ;;
  esac
}
if [[ $SAVE == 0 ]]; then
  if [[ "$1" == all ]]; then
    for b in "${ALL[@]}"; do run_one "$b"; done
  else
    run_one "$@"
  fi
  exit 0
fi

# The commit, once for the whole command: "-dirty" when tracked files differ from it
# (the benchmarks' own outputs, docs/bench/ and the page, left out of that test).
COMMIT="$(git rev-parse --short HEAD)"
git diff --quiet HEAD -- . ':(exclude)docs/bench' ':(exclude)docs/BENCHMARKS.md' || COMMIT="$COMMIT-dirty"
mkdir -p docs/bench
for b in "${NAMES[@]}"; do
  load0="$(cut -d' ' -f1 /proc/loadavg)"
  t0="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
  out="$(run_one "$b" "$@")"
  printf '%s\n' "$out"
  printf '%s\n' "$out" | python -m hexapod_tools.bench_page --record "$b" --commit "$COMMIT" \
    --started-utc "$t0" --loadavg-start "$load0" --command "$COMMAND" --bench-dir docs/bench
done
