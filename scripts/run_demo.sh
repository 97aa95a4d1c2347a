#!/usr/bin/env bash
# The main job: set up, then plan the 0.10 m source step, climb it in MuJoCo through the ROS graph
# (planner, controller, sim bridge, recorder as separate processes; geotruss-sim-run requests the
# plan, then sends the controller's execute_step goal, follows its feedback and reads its result:
# a stored plan alone never moves the robot), record it to MCAP, judge it, analyse the recording
# and render an animation.  Extra arguments go to geotruss-sim-run
# (e.g. --height 0.075 --scenario perturbed --controller rf; --live serves the run to Foxglove
# on ws://127.0.0.1:8765 while it runs, see the README).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

"$ROOT/scripts/setup.sh"

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MUJOCO_GL=egl
unset ROS_LOCALHOST_ONLY

OUT="${GEOTRUSS_DEMO_OUT:-$ROOT/runs/demo_$(date +%Y%m%d_%H%M%S)}"
mkdir -p "$OUT"
echo "[demo] step traversal in MuJoCo through the ROS graph; run directory $OUT"
rc=0
"$ROOT/.venv/bin/geotruss-sim-run" --height 0.10 --out "$OUT" --json "$OUT/result.json" \
  --render "$OUT/climb.gif" "$@" || rc=$?
mcap="$(ls "$OUT"/*.mcap 2>/dev/null | head -n 1 || true)"
if [[ -n "$mcap" ]]; then
  "$ROOT/.venv/bin/geotruss-analyze" "$mcap" --out "$OUT/analysis" || true
fi
echo "[demo] verdict:    $(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(("PASS" if d["passed"] else "FAIL") + ": " + d["reason"])' "$OUT/result.json" 2>/dev/null || echo "no result (exit $rc)")"
echo "[demo] controller: $(python3 -c 'import json,sys; e=json.load(open(sys.argv[1])).get("execute_step", {}); print("ExecuteStep " + (e.get("outcome") or "no result") + ": " + (e.get("message") or ""))' "$OUT/result.json" 2>/dev/null || echo "no result")"
echo "[demo] result:     $OUT/result.json"
echo "[demo] recording:  ${mcap:-none}"
echo "[demo] analysis:   $OUT/analysis"
echo "[demo] animation:  $OUT/climb.gif"
exit "$rc"
