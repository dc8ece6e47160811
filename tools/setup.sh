#!/usr/bin/env bash
# make setup: the virtualenv, the pinned dependencies, the fixes the ROS 2 PyPI wheels
# need, and the colcon build of the workspace. Idempotent: each step records a stamp
# (a hash of its inputs) and is skipped when nothing changed. A failed step says which
# step failed and how to retry; rerunning `make setup` resumes from that step.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${SUSPENSION_VENV:-$ROOT/.venv}"
STAMPS="$ROOT/.setup-stamps"
PYTHON_WANTED="3.11"
mkdir -p "$STAMPS"

step() { printf '\033[1m[setup] %s\033[0m\n' "$*"; }
fail() {
  printf '\n[setup] FAILED at step "%s": %s\n' "$CURRENT_STEP" "$1" >&2
  printf '[setup] Fix the cause above, then rerun `make setup` (it resumes here).\n' >&2
  exit 1
}
CURRENT_STEP=""
trap 'rc=$?; if [ $rc -ne 0 ] && [ -n "$CURRENT_STEP" ]; then printf "\n[setup] FAILED at step \"%s\" (exit %s). Rerun \`make setup\` to retry; see docs/install.md.\n" "$CURRENT_STEP" "$rc" >&2; fi' EXIT

# pip, quiet unless it fails (then its last lines, without the index-location noise).
run_pip() {
  local rc=0
  "$VENV/bin/python" -m pip --disable-pip-version-check -q "$@" >"$STAMPS/pip.log" 2>&1 || rc=$?
  if [ $rc -ne 0 ]; then grep -v '^WARNING: Location' "$STAMPS/pip.log" | tail -30 >&2; fi
  return $rc
}
hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }
stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { echo "$2" > "$STAMPS/$1"; }

# ---------------------------------------------------------------- 1. prerequisites
CURRENT_STEP="check prerequisites"
find_python() {
  for cand in "${PYTHON:-}" python3.11 python3; do
    [ -n "$cand" ] || continue
    if command -v "$cand" >/dev/null 2>&1; then
      v=$("$cand" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)
      if [ "$v" = "$PYTHON_WANTED" ]; then command -v "$cand"; return 0; fi
    fi
  done
  return 1
}
if [ ! -x "$VENV/bin/python" ]; then
  PY=$(find_python) || fail "Python $PYTHON_WANTED is required (the ROS 2 Jazzy wheels on PyPI are built for CPython 3.11 only); found: $(python3 --version 2>&1 || echo none). Install it (e.g. 'apt-get install python3.11 python3.11-venv', or pyenv) or point PYTHON=/path/to/python3.11."
fi
missing=()
for tool in cmake gcc g++ make; do command -v "$tool" >/dev/null 2>&1 || missing+=("$tool"); done
if [ ${#missing[@]} -gt 0 ]; then
  fail "missing build tools: ${missing[*]} (colcon builds suspension_msgs with CMake and a C/C++ compiler). On Debian/Ubuntu: apt-get install cmake build-essential"
fi
cmake_v=$(cmake --version | head -1 | awk '{print $3}')
if [ "$(printf '%s\n3.8\n' "$cmake_v" | sort -V | head -1)" != "3.8" ]; then
  fail "cmake $cmake_v is too old: 3.8 or newer is needed"
fi

# ---------------------------------------------------------------- 2. virtualenv
CURRENT_STEP="create virtualenv"
if [ ! -x "$VENV/bin/python" ]; then
  step "creating virtualenv $VENV with $PY"
  "$PY" -m venv "$VENV" || fail "python -m venv failed (on Debian: apt-get install python3.11-venv)"
fi
v=$("$VENV/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
[ "$v" = "$PYTHON_WANTED" ] || fail "$VENV uses Python $v, not $PYTHON_WANTED: remove it (rm -rf $VENV) and rerun"

# ---------------------------------------------------------------- 3. dependencies
CURRENT_STEP="install pinned dependencies"
req_hash=$(hash_of "$ROOT/requirements/"*.txt)
if ! stamp_ok deps "$req_hash"; then
  step "installing pinned dependencies (requirements/*.txt; about a minute on a fresh machine)"
  rm -f "$STAMPS/cmake-fix" "$STAMPS/build"
  run_pip install 'pip==26.3' || fail "pip could not upgrade itself to the pinned pip==26.3"
  run_pip install -r "$ROOT/requirements/ros-jazzy.txt" -r "$ROOT/requirements/python.txt" \
    || fail "pip could not install the pinned requirements (network, or a package index that lacks a pinned version)"
  stamp_set deps "$req_hash"
else
  step "dependencies up to date"
fi

# ---------------------------------------------------------------- 4. wheel fixes
CURRENT_STEP="fix ROS wheel CMake exports"
fix_id="$req_hash-$("$VENV/bin/python" -c 'import sys; print(sys.base_prefix)')"
if ! stamp_ok cmake-fix "$fix_id"; then
  step "rewriting the wheels' build-machine interpreter paths in share/**/*.cmake"
  "$VENV/bin/python" "$ROOT/tools/fix_ros_wheels.py" "$VENV" || fail "tools/fix_ros_wheels.py failed"
  stamp_set cmake-fix "$fix_id"
else
  step "ROS wheel fixes already applied"
fi

# ---------------------------------------------------------------- 5. colcon build
CURRENT_STEP="colcon build"
src_hash=$( (cd "$ROOT" && find src -type f \( -name package.xml -o -name CMakeLists.txt -o -name setup.py -o -name setup.cfg -o -name '*.msg' -o -path '*/resource/*' \) -print0 | sort -z | xargs -0 sha256sum; echo "$fix_id") | sha256sum | cut -c1-16)
if ! stamp_ok build "$src_hash" || [ ! -f "$ROOT/ros2_ws/install/setup.bash" ]; then
  step "colcon build (ros2_ws, about 20 s)"
  (
    # shellcheck disable=SC1091
    source "$VENV/bin/activate"
    export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    cd "$ROOT/ros2_ws"
    # One build at a time (several shells or agents may call make at once).
    exec 9>"$STAMPS/build.lock"; flock 9
    colcon --log-level error build --symlink-install --event-handlers console_cohesion- summary+ \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF
  ) || fail "colcon build failed: read the package's output above (ros2_ws/log/latest_build/)"
  stamp_set build "$src_hash"
else
  step "workspace build up to date"
fi
CURRENT_STEP=""
step "ready: source ros2_ws/env.sh to enter the environment"
