#!/usr/bin/env bash
# Run the hexapod node graph, like the paper's xPC host/target split.
#
#   scripts/graph.sh [--scenario NAME|FILE] [--controller ncfs|ncfo|pid]
#                    [--mode lockstep|realtime] [--duration S] [--bag DIR]
#                    [--role all|target|host] [--expect-recorder] [--log-dir DIR]
#                    [--rt-priority auto|off|N]
#
# target: plant_node, kinematics_node, controller_node (the real-time side);
# host:   trajectory_node and, with --bag, recorder_node (reference source, recording,
#         parameter tuning with `ros2 param set`). Run `--role target` on one machine and
#         `--role host` on another of the same ROS domain to split them.
#
# Each node is started with `ros2 run PKG EXE --ros-args ...` when a ros2 CLI is on PATH
# (a real Jazzy install), else as the same installed executable install/PKG/lib/PKG/EXE
# with the same arguments. Every child is ended on exit or Ctrl-C. Unless already set,
# DDS discovery stays on this machine (scripts/env.sh: Fast-DDS over loopback UDP) and
# ROS_DOMAIN_ID=42 keeps the graph private.
#
# With --duration the plant stops after that much (simulated, in lockstep) time and the
# script ends the graph; without it, the graph runs until Ctrl-C.
#
# Realtime: the target nodes run under the SCHED_FIFO real-time policy (chrt; plant N,
# controller N-1, kinematics N-2; auto = 50 where permitted, e.g. as root or with
# CAP_SYS_NICE / an rtprio limit, else the normal policy), as the paper's target PC ran
# its loop under a real-time kernel; the host side keeps the normal policy, but for the
# trajectory node with --role all (N-3: it feeds the loop from the same machine).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

SCENARIO=paper_sim
CONTROLLER=ncfs
MODE=lockstep
DURATION=""
BAG=""
ROLE=all
LOGDIR=""
EXPECT_RECORDER=0
RT_PRIORITY=auto
usage() { sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "[graph] ERROR: $*" >&2; exit 2; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --scenario) SCENARIO="${2:?}"; shift 2 ;;
    --controller) CONTROLLER="${2:?}"; shift 2 ;;
    --mode) MODE="${2:?}"; shift 2 ;;
    --duration) DURATION="${2:?}"; shift 2 ;;
    --bag) BAG="${2:?}"; shift 2 ;;
    --role) ROLE="${2:?}"; shift 2 ;;
    --log-dir) LOGDIR="${2:?}"; shift 2 ;;
    --expect-recorder) EXPECT_RECORDER=1; shift ;;
    --rt-priority) RT_PRIORITY="${2:?}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; die "unknown option $1" ;;
  esac
done
case "$CONTROLLER" in ncfs|ncfo|pid) ;; *) die "--controller must be ncfs, ncfo or pid" ;; esac
case "$MODE" in lockstep|realtime) ;; *) die "--mode must be lockstep or realtime" ;; esac
case "$ROLE" in all|target|host) ;; *) die "--role must be all, target or host" ;; esac
case "$RT_PRIORITY" in auto|off) ;; *) [[ "$RT_PRIORITY" =~ ^[0-9]+$ && "$RT_PRIORITY" -ge 3 && "$RT_PRIORITY" -le 99 ]] \
  || die "--rt-priority must be auto, off or 3..99" ;; esac
RT=0
if [[ "$MODE" == realtime && "$RT_PRIORITY" != off ]] && command -v chrt >/dev/null 2>&1; then
  [[ "$RT_PRIORITY" == auto ]] && RT_PRIORITY=50
  if chrt -f "$RT_PRIORITY" true 2>/dev/null; then RT=1
  else echo "[graph] SCHED_FIFO not permitted here: the target nodes run with the normal policy" >&2; fi
fi
[[ "$RT" == 1 ]] || RT_PRIORITY=0
if [[ -f "$SCENARIO" ]]; then SCENARIO_FILE="$(cd "$(dirname "$SCENARIO")" && pwd)/$(basename "$SCENARIO")"
elif [[ -f "config/scenarios/$SCENARIO.yaml" ]]; then SCENARIO_FILE="$ROOT/config/scenarios/$SCENARIO.yaml"
else die "no scenario '$SCENARIO' (a file, or one of: $(ls config/scenarios | sed 's/\.yaml$//' | tr '\n' ' '))"; fi
if [[ -n "$DURATION" ]] && ! [[ "$DURATION" =~ ^[0-9]+([.][0-9]+)?$ ]]; then die "--duration must be a number of seconds"; fi
if [[ -n "$BAG" && -e "$BAG" ]]; then die "bag directory $BAG already exists"; fi
[[ -n "$BAG" && "$ROLE" == target ]] && die "--bag records on the host side: use --role host or all"

export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"   # env.sh keeps discovery on this machine unless the user chose
if [[ ! -f install/setup.bash ]]; then scripts/setup.sh; fi
# shellcheck source=env.sh
source scripts/env.sh
export PYTHONUNBUFFERED=1

PIDS=()
NAMES=()
cleanup() {
  trap - EXIT INT TERM
  local i
  # The recorder last, so it sees everything the others sent.
  for i in "${!PIDS[@]}"; do
    [[ "${NAMES[$i]}" == recorder_node ]] && continue
    kill -INT "${PIDS[$i]}" 2>/dev/null || true
  done
  for i in "${!PIDS[@]}"; do
    [[ "${NAMES[$i]}" == recorder_node ]] && continue
    wait_or_kill "${PIDS[$i]}" "${NAMES[$i]}"
  done
  for i in "${!PIDS[@]}"; do
    [[ "${NAMES[$i]}" == recorder_node ]] || continue
    kill -INT "${PIDS[$i]}" 2>/dev/null || true
    wait_or_kill "${PIDS[$i]}" recorder_node
  done
}
wait_or_kill() {
  local pid=$1 name=$2 n=0
  while kill -0 "$pid" 2>/dev/null; do
    sleep 0.1; n=$((n + 1))
    if [[ $n -gt 100 ]]; then echo "[graph] $name did not stop in 10 s: killing" >&2; kill -KILL "$pid" 2>/dev/null || true; fi
  done
  wait "$pid" 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 130' INT TERM

launch() {  # [PRIO=N] launch PKG EXE ARGS...: PRIO > 0 runs it under SCHED_FIFO N (when RT=1)
  local pkg=$1 exe=$2; shift 2
  local cmd prefix=()
  [[ "$RT" == 1 && "${PRIO:-0}" -gt 0 ]] && prefix=(chrt -f "$PRIO")
  if command -v ros2 >/dev/null 2>&1; then
    cmd=(ros2 run); [[ ${#prefix[@]} -gt 0 ]] && cmd+=(--prefix "${prefix[*]}"); cmd+=("$pkg" "$exe")
  else cmd=("${prefix[@]}" "$ROOT/install/$pkg/lib/$pkg/$exe")
    [[ -x "$ROOT/install/$pkg/lib/$pkg/$exe" ]] || die "$ROOT/install/$pkg/lib/$pkg/$exe not built: run scripts/setup.sh"; fi
  echo "[graph] ${cmd[*]} $*" >&2
  if [[ -n "$LOGDIR" ]]; then "${cmd[@]}" "$@" >"$LOGDIR/$exe.log" 2>&1 &
  else "${cmd[@]}" "$@" & fi
  PIDS+=($!)
  NAMES+=("$exe")
}
[[ -n "$LOGDIR" ]] && mkdir -p "$LOGDIR"

SIM=false; [[ "$MODE" == lockstep ]] && SIM=true
COMMON=(--params-file "$ROOT/config/geometry.yaml")
# Always a float literal: ROS types "3" as an integer and duration_s is a double.
DUR_ARGS=(); [[ -n "$DURATION" ]] && DUR_ARGS=(-p "duration_s:=$(printf '%.6f' "$DURATION")")
# Lockstep start gate: the plant publishes step 0 only when every consumer is there.
# --expect-recorder: on a target machine whose host records a bag, wait for it too.
extra=0; [[ -n "$BAG" || "$EXPECT_RECORDER" == 1 ]] && extra=1
# (quoted: in a YAML flow list an unquoted "a:3" would be a mapping)
REQ="['/hexapod/leg_state:$((2 + extra))','/hexapod/leg_reference:$((1 + extra))','/hexapod/setpoint:$((1 + extra))','/clock:$((3 + extra))']"
# Realtime: the clock starts once the controller and the kinematics node (and a recorder,
# so that a bag starts with the run) are matched to the plant's writers (DDS was seen to
# block the plant's publish ~330 ms while matching them).
RT_REQ="['/hexapod/leg_state:$((2 + extra))','/hexapod/plant/truth:$extra','/hexapod/leg_reference:$((1 + extra))']"
# Each node's writers and the subscribers DDS must have matched to them (hexapod_ros.gate).
# Lockstep: a node holds its publications until then, so a pair matched late loses
# nothing. Realtime: it announces on /hexapod/<node>/ready once those and its readers'
# publishers are matched, and the plant's clock waits for the announcements
# (realtime.wait_for_ready): the realtime writers are volatile and the two ends of a
# pair match on their own (a bag's ValveCommands began at period 1016 although the
# recorder had matched their writer). With --role target the loop so waits for the host.
EXP_PLANT="['/hexapod/leg_state:$((2 + extra))','/hexapod/plant/truth:$extra','/clock:$((3 + extra))']"
EXP_KIN="['/hexapod/leg_reference:$((1 + extra))','/hexapod/pose_estimate:$extra']"
EXP_CTRL="['/hexapod/valve_command:$((1 + extra))','/hexapod/controller/status:$extra']"
GATE_PLANT=(); GATE_TRAJ=()
if [[ "$MODE" == lockstep ]]; then
  E=lockstep.expected_subscribers
  GATE_PLANT=(-p "$E:=$EXP_PLANT")
  GATE_TRAJ=(-p "$E:=['/hexapod/setpoint:$((1 + extra))']")
  # Transient-local subscriptions (hexapod_ros.qos): history reaches a late match.
  REC_QOS=(-p "transient_local_topics:=['/hexapod/run_info','/hexapod/setpoint','/hexapod/leg_reference','/hexapod/leg_state','/hexapod/plant/truth','/hexapod/valve_command','/hexapod/controller/status','/hexapod/pose_estimate','/clock']")
else
  E=realtime.expected_subscribers
  READY="'/hexapod/controller/ready','/hexapod/kinematics/ready'"
  # Realtime: the reference's t = 0 waits for the kinematics node and a recorder to be
  # matched to the setpoint (a recorder matched 2.3 s late lost the first 1147 setpoints).
  GATE_TRAJ=(-p "wait_for_subscribers:=$((1 + extra))")
  # The realtime writers keep no history for late readers (a transient-local joiner such
  # as `ros2 topic echo` got 1000 samples and held the plant's publish ~100 ms): the
  # recorder subscribes volatile and announces once it has matched each writer (the
  # reader's side of each pair; the writers' gates above are the other side).
  REC_QOS=(-p "transient_local_topics:=['/hexapod/run_info']"
           -p "ready_publishers:=['/hexapod/setpoint:1','/hexapod/leg_reference:1','/hexapod/leg_state:1','/hexapod/plant/truth:1','/hexapod/valve_command:1','/hexapod/controller/status:1','/hexapod/pose_estimate:1']")
  [[ "$extra" == 1 ]] && READY+=",'/hexapod/recorder/ready'"
  GATE_PLANT=(-p "realtime.wait_for_ready:=[$READY]")
fi
GATE_KIN=(-p "$E:=$EXP_KIN"); GATE_CTRL=(-p "$E:=$EXP_CTRL")
if [[ "$MODE" == realtime ]]; then
  GATE_KIN+=(-p "realtime.expected_publishers:=['/hexapod/setpoint:1','/hexapod/leg_state:1']")
  GATE_CTRL+=(-p "realtime.expected_publishers:=['/hexapod/leg_state:1','/hexapod/leg_reference:1']")
fi

if [[ "$ROLE" != host ]]; then
  PRIO=$RT_PRIORITY launch hexapod_plant plant_node --ros-args "${COMMON[@]}" -p clock_mode:=$MODE \
    -p "scenario_file:=$SCENARIO_FILE" "${DUR_ARGS[@]}" -p "lockstep.required_subscribers:=$REQ" \
    -p "realtime.required_subscribers:=$RT_REQ" "${GATE_PLANT[@]}"
  PLANT_PID=${PIDS[-1]}
  PRIO=$((RT_PRIORITY - 2)) launch hexapod_kinematics kinematics_node --ros-args "${COMMON[@]}" -p use_sim_time:=$SIM "${GATE_KIN[@]}"
  CTRL_ARGS=(--ros-args "${COMMON[@]}")
  [[ -f "$ROOT/config/controller_node.yaml" ]] && CTRL_ARGS+=(--params-file "$ROOT/config/controller_node.yaml")
  PRIO=$((RT_PRIORITY - 1)) launch hexapod_control controller_node "${CTRL_ARGS[@]}" -p use_sim_time:=$SIM \
    -p clock_mode:=$MODE -p mode:=$CONTROLLER -p "scenario_file:=$SCENARIO_FILE" "${GATE_CTRL[@]}"
fi
if [[ "$ROLE" != target ]]; then
  # Realtime: the plant's clock ends the run; the reference keeps going until then
  # (each node's wall-clock timer starts at its own start-up).
  TRAJ_DUR=(); [[ "$MODE" == lockstep ]] && TRAJ_DUR=("${DUR_ARGS[@]}")
  # With --role all the reference source shares the machine with the loop it feeds: just
  # below the target nodes under SCHED_FIFO (N-3), so that a normal process starting up
  # (a user's `ros2 topic echo`) cannot starve it (seen: 26-74 ms gaps of its timer while
  # a participant joined, then reference watchdog trips; 1 of 8 joins tripped with it, 2
  # of 4 without, in a helper's runs).
  TRAJ_PRIO=0; [[ "$ROLE" == all ]] && TRAJ_PRIO=$((RT_PRIORITY - 3))
  PRIO=$TRAJ_PRIO launch hexapod_kinematics trajectory_node --ros-args -p use_sim_time:=$SIM -p clock_mode:=$MODE \
    -p "scenario_file:=$SCENARIO_FILE" "${TRAJ_DUR[@]}" "${GATE_TRAJ[@]}"
  if [[ -n "$BAG" ]]; then
    mkdir -p "$(dirname "$BAG")"
    # Bag time = wall-clock receive time, as `ros2 bag record` does by default, so the
    # report's real-time factor (simulated span / bag span) is meaningful in lockstep.
    launch hexapod_tools recorder_node --ros-args -p use_sim_time:=false -p "bag_path:=$BAG" "${REC_QOS[@]}"
  fi
fi

echo "[graph] scenario $(basename "$SCENARIO_FILE" .yaml), controller $CONTROLLER, $MODE, role $ROLE, ROS_DOMAIN_ID=$ROS_DOMAIN_ID" >&2
if [[ -n "$DURATION" && "$ROLE" != host ]]; then
  # The plant exits by itself after the last step (exit_at_end).
  while kill -0 "$PLANT_PID" 2>/dev/null; do
    for i in "${!PIDS[@]}"; do
      if ! kill -0 "${PIDS[$i]}" 2>/dev/null; then
        [[ "${PIDS[$i]}" == "$PLANT_PID" ]] && break
        wait "${PIDS[$i]}" && rc=0 || rc=$?
        echo "[graph] ERROR: ${NAMES[$i]} exited early (status $rc)" >&2
        exit 1
      fi
    done
    sleep 0.2
  done
  wait "$PLANT_PID" && rc=0 || rc=$?
  [[ $rc == 0 ]] || { echo "[graph] ERROR: plant_node exited with status $rc" >&2; exit 1; }
  echo "[graph] run finished" >&2
elif [[ -n "$DURATION" && "$MODE" == realtime ]]; then
  sleep "$DURATION"
else
  wait -n "${PIDS[@]}" || true
  echo "[graph] a node exited; stopping the graph" >&2
fi
