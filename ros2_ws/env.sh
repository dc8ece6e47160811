# Enter the project's ROS 2 environment in a bash shell:
#     source ros2_ws/env.sh
# (after `make setup`). On a regular ROS 2 Jazzy install, use instead:
#     source /opt/ros/jazzy/setup.bash && source ros2_ws/install/setup.bash
_sus_ws="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_sus_root="$(dirname "$_sus_ws")"
_sus_venv="${SUSPENSION_VENV:-$_sus_root/.venv}"
if [ ! -f "$_sus_venv/bin/activate" ] || [ ! -f "$_sus_ws/install/setup.bash" ]; then
  echo "ros2_ws/env.sh: the environment is not set up yet; run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_sus_venv/bin/activate"
export AMENT_PREFIX_PATH="$_sus_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$_sus_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
# The wheels' shared libraries. ros-wheels-bootstrapper would otherwise re-execute
# every Python process once to add them; setting them here saves that restart.
_sus_ld="$_sus_venv/lib"
for _d in "$_sus_venv"/lib/python3.11/site-packages/ros_*.libs; do
  [ -d "$_d" ] && _sus_ld="$_sus_ld:$_d"
done
export LD_LIBRARY_PATH="$_sus_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Closed by default (docs/install.md, "Network exposure"): unless you chose a Fast DDS profile,
# every process started from here binds its sockets to 127.0.0.1 and discovers peers on this
# machine only (config/dds/loopback.xml). With that profile the discovery range must be
# SYSTEM_DEFAULT: LOCALHOST (or ROS_LOCALHOST_ONLY=1) makes rmw_fastrtps add its own UDP
# transport, whose sockets are bound to every interface.
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ] && [ -z "${FASTDDS_DEFAULT_PROFILES_FILE:-}" ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_sus_root/config/dds/loopback.xml"
  export FASTDDS_DEFAULT_PROFILES_FILE="$FASTRTPS_DEFAULT_PROFILES_FILE"  # the name Fast DDS 3 reads
  case "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" in
    ""|LOCALHOST) export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT ;;
  esac
  if [ "${ROS_LOCALHOST_ONLY:-}" = 1 ]; then unset ROS_LOCALHOST_ONLY; fi
else
  # Your own profile: Fast DDS 2 reads the first name, Fast DDS 3 the second; either one set counts.
  export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$FASTDDS_DEFAULT_PROFILES_FILE}"
  export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-$FASTRTPS_DEFAULT_PROFILES_FILE}"
fi
# shellcheck disable=SC1091
source "$_sus_ws/install/setup.bash"
export SUSPENSION_ROOT="$_sus_root"
# `ros2 run` stand-in for this PyPI install (no ros2cli on PyPI). Appended to PATH, so a
# real ros2cli always comes first; the stand-in itself also defers to a real one.
if ! command -v ros2 >/dev/null 2>&1; then
  export PATH="$PATH:$_sus_root/tools/ros2cli"
fi
unset _sus_ws _sus_root _sus_venv _sus_ld _d
