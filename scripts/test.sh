#!/usr/bin/env bash
# The test command: set-up (idempotent), then `ruff check`, `ruff format --check`, mypy, the
# colcon build of ros2_ws with a node started from its install space (scripts/colcon_build.sh),
# and the whole pytest suite.   scripts/test.sh [PYTEST_ARGS...]   e.g. scripts/test.sh tests/bringup -x
# GEOTRUSS_SKIP_COLCON=1 leaves the colcon step out (it is reported as skipped).
# Fails if any of them fails, and also when pytest collected no test (its exit 5).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

"$ROOT/scripts/setup.sh"

# The DDS network rule: discovery never leaves this machine. Tests that start graphs also take a
# distinct ROS_DOMAIN_ID each (geotruss_core.ros_environment.reserve_domain_id).
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_LOCALHOST_ONLY
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MUJOCO_GL=egl

echo "[test] ruff check, ruff format --check, mypy"
ruff_rc=0
"$ROOT/.venv/bin/ruff" check "$ROOT" || ruff_rc=$?
"$ROOT/.venv/bin/ruff" format --check "$ROOT" || ruff_rc=$?
mypy_rc=0
"$ROOT/.venv/bin/mypy" || mypy_rc=$?

colcon_rc=0
if [[ "${GEOTRUSS_SKIP_COLCON:-0}" == 1 ]]; then
  echo "[test] colcon build: SKIPPED (GEOTRUSS_SKIP_COLCON=1)"
else
  echo "[test] colcon build of ros2_ws, then a node from its install space"
  "$ROOT/scripts/colcon_build.sh" || colcon_rc=$?
fi

echo "[test] pytest $*"
pytest_rc=0
"$ROOT/.venv/bin/python" -m pytest "$@" || pytest_rc=$?

if (( pytest_rc == 5 )); then
  echo "[test] FAILED: pytest collected no test (exit 5)" >&2
elif (( pytest_rc != 0 )); then
  echo "[test] FAILED: pytest exit code $pytest_rc" >&2
fi
if (( ruff_rc != 0 )); then
  echo "[test] FAILED: ruff (check or format) exit code $ruff_rc" >&2
fi
if (( mypy_rc != 0 )); then
  echo "[test] FAILED: mypy exit code $mypy_rc" >&2
fi
if (( colcon_rc != 0 )); then
  echo "[test] FAILED: colcon build or the install-space node check, exit code $colcon_rc" >&2
fi
if (( pytest_rc != 0 || ruff_rc != 0 || mypy_rc != 0 || colcon_rc != 0 )); then
  exit 1
fi
echo "[test] all checks passed"
