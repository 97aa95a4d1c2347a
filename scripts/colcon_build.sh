#!/usr/bin/env bash
# Build ros2_ws with colcon (from the venv, against the pip ROS 2 wheels), as a robot user would,
# then start a node from the install space and check that it comes up.
#
#   scripts/colcon_build.sh            # build + node check (scripts/test.sh runs this)
#   scripts/colcon_build.sh --no-check # build only
#
# Output: ros2_ws/build, ros2_ws/install, ros2_ws/log (ignored by git). The editable dev install
# in .venv is untouched: colcon installs into ros2_ws/install, and a copying build (no
# --symlink-install) writes nothing into the source folders. No --symlink-install because that is
# what a robot runs: the install space is self-contained, so editing the checkout does not change
# the deployed robot until it is rebuilt (the Docker image builds the same way); a developer who
# edits and reruns uses the editable .venv install instead.
# Exits non-zero when the build or the node check fails.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="$ROOT/ros2_ws"
CHECK=1
for arg in "$@"; do
  case "$arg" in
    --no-check) CHECK=0 ;;
    *) echo "colcon_build.sh: unknown option '$arg' (valid: --no-check)" >&2; exit 2 ;;
  esac
done
[[ -x "$VENV/bin/colcon" ]] || { echo "[colcon] $VENV/bin/colcon missing: run scripts/setup.sh" >&2; exit 1; }

T0=$(date +%s)
# The ROS 2 underlay is the venv (the pip wheels' share/ and CMake configs).
export PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
unset PYTHONPATH COLCON_PREFIX_PATH
echo "[colcon] building ros2_ws (log: ros2_ws/log/latest_build)"
cd "$WS"
if ! colcon --log-base log build --base-paths src --build-base build --install-base install \
    --event-handlers console_cohesion- summary+ status- \
    --cmake-args -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
      -DPython3_EXECUTABLE="$VENV/bin/python" -DPython3_FIND_VIRTUALENV=ONLY; then
  echo "[colcon] FAILED: colcon build (see ros2_ws/log/latest_build)" >&2
  exit 1
fi
echo "[colcon] build took $(( $(date +%s) - T0 )) s"
(( CHECK )) || exit 0

T1=$(date +%s)
# A robot user's shell: source the install space, then run the node's script from it.
set +u
# shellcheck disable=SC1091
source "$WS/install/setup.bash"
set -u
"$VENV/bin/python" "$ROOT/scripts/check_install_space.py" --install "$WS/install"
echo "[colcon] node check took $(( $(date +%s) - T1 )) s"
