# Source me (bash): `source scripts/env.sh`. Puts ROS 2 Jazzy, the project venv and the
# built workspace on this shell's paths. Works for both set-ups of scripts/setup.sh.
_hexapod_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

if [[ -f /opt/ros/jazzy/setup.bash ]]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
if [[ -x "$_hexapod_root/.venv/bin/python" ]]; then
  export VIRTUAL_ENV="$_hexapod_root/.venv"
  export PATH="$VIRTUAL_ENV/bin:$PATH"
  if [[ ! -f /opt/ros/jazzy/setup.bash ]]; then
    # The wheel venv is itself an ament prefix (share/, lib/, include/).
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export LD_LIBRARY_PATH="$VIRTUAL_ENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  fi
fi
if [[ -z "${HEXAPOD_SETUP_ONLY:-}" ]]; then
  if [[ -f "$_hexapod_root/install/setup.bash" ]]; then
    # colcon's setup scripts read unset variables; relax nounset around them.
    _hexapod_u=$-; set +u
    # shellcheck disable=SC1091
    source "$_hexapod_root/install/setup.bash"
    [[ $_hexapod_u == *u* ]] && set -u
    unset _hexapod_u
  else
    echo "[env] no install/ yet: run scripts/setup.sh" >&2
  fi
fi
# Keep DDS traffic on this machine unless the user chose a discovery range. With Fast-DDS
# (the default RMW) that is UDP on the loopback interface by config/fastdds_localhost.xml
# (ROS's LOCALHOST range keeps the shared-memory transport, whose health check can block a
# publish ~333 ms when a participant joins: see that file); the same rule as
# hexapod_ros.dds.localhost_env.
if [[ -z "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" ]]; then
  if [[ "${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}" == rmw_fastrtps_cpp && -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
    export FASTRTPS_DEFAULT_PROFILES_FILE="$_hexapod_root/config/fastdds_localhost.xml"
  else
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  fi
fi
export HEXAPOD_CONFIG_DIR="$_hexapod_root/config"   # hexapod_kinematics.config: the one config locator
unset _hexapod_root
