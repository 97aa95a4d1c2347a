#!/usr/bin/env bash
# The main job: set up, then run the simulated step traversal.
# PLACEHOLDER BODY (the design owner replaces it when the sim graph exists): for now it does the
# set-up and reports, for real, what of the graph is installed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

"$ROOT/scripts/setup.sh"

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MUJOCO_GL=egl
unset ROS_LOCALHOST_ONLY

echo "[demo] interfaces installed in .venv:"
"$ROOT/.venv/bin/python" - <<'PY'
import geotruss_msgs.msg as m
import geotruss_msgs.srv as s
print("  msg:", ", ".join(sorted(n for n in dir(m) if n[0].isupper())))
print("  srv:", ", ".join(sorted(n for n in dir(s) if n[0].isupper() and "_" not in n)))
PY
echo "[demo] checking the 'sim' graph (executables, parameter files, parameter values):"
if "$ROOT/.venv/bin/geotruss-launch" sim --dry-run; then
  echo "[demo] the 'sim' graph is complete: start it with .venv/bin/geotruss-launch sim"
else
  echo "[demo] the 'sim' graph is not complete yet (see the problems above)."
fi
echo "[demo] The simulated step traversal is not implemented yet (coming): this script will run it."
