#!/usr/bin/env bash
# Forward speed against forward command for a run's checkpoints: how a policy's speed response
# grows during training. Each (checkpoint, command) pair is one `afrl play` of the nominal robot
# on the plane; one JSON line per pair goes to stdout.
#
#   tools/speed-response.sh RUN_DIR "ITERATIONS" ["COMMANDS"] [ROBOTS]
#   tools/speed-response.sh runs/ttw-default-s3 "300 400 500" "0.25 0.5 1.0" 50
#
# Session 23 used it to see why some time-to-walk runs miss the 0.4 m/s-at-0.5 m/s criterion for
# hundreds of iterations after they stand (docs/results/training-speed.md).
set -euo pipefail
cd "$(dirname "$0")/.."
DIR=${1:?run directory, e.g. runs/ttw-default-s3}
ITERS=${2:?checkpoint iterations, e.g. "300 400 500"}
CMDS=${3:-0.25 0.375 0.5 0.625 0.75 1.0}
ROBOTS=${4:-50}
BIN=${BIN:-target/release/afrl}
for it in $ITERS; do
  ckpt=$DIR/checkpoints/model_$it.safetensors
  [ -f "$ckpt" ] || { echo "no checkpoint $ckpt" >&2; exit 1; }
  for c in $CMDS; do
    "$BIN" play --policy "$ckpt" --cmd "$c,0,0" --seconds 20 --robots "$ROBOTS" --json |
      python3 -c 'import json, os, sys
d = json.load(sys.stdin)
print(json.dumps({"run": os.path.basename(sys.argv[1].rstrip("/")), "iteration": int(sys.argv[2]), "cmd_vx": float(sys.argv[3]),
                  "robots": d["robots"], "survival_rate": d["survival_rate"], "mean_vx_mps": round(d["mean_vx_mps"], 4),
                  "tracking_error_mps": round(d["tracking_error_mps"], 4)}))' "$DIR" "$it" "$c"
  done
done
