#!/usr/bin/env bash
# Issue 10's walking criterion on every checkpoint of a flat run: `afrl play` with 100 nominal
# robots, command 0.5 m/s, 20 s; met when survival >= 0.95 and mean vx >= 0.4 m/s. Prints one
# JSON line per checkpoint (iteration, transitions, wall time from the run's log, the report).
# Usage: tools/time-to-walk.sh RUN_DIR [FIRST_ITERATION]
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=${1:?run directory}
FIRST=${2:-0}
BIN=${BIN:-target/release/afrl}
for ck in $(ls "$RUN"/checkpoints/model_*.safetensors | sed 's/.*model_\([0-9]*\)\.safetensors/\1/' | sort -n); do
  [ "$ck" -ge "$FIRST" ] || continue
  play=$("$BIN" play --policy "$RUN/checkpoints/model_$ck.safetensors" --cmd 0.5,0,0 --seconds 20 --robots 100 --json)
  python3 - "$RUN" "$ck" "$play" <<'PY'
import json, sys
run, it, play = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
row = next((json.loads(l) for l in open(f"{run}/scalars.jsonl") if json.loads(l).get("iteration") == it), {})
met = play["survival_rate"] >= 0.95 and play["mean_vx_mps"] >= 0.4
print(json.dumps({"iteration": it, "transitions": row.get("Train/transitions"), "wall_time_s": row.get("Train/wall_time_s"),
                  "survival_rate": play["survival_rate"], "mean_vx_mps": play["mean_vx_mps"], "criterion_met": met}))
PY
done
