#!/usr/bin/env bash
# The counterfactual of a run that switched the supervisor on mid-run: the same run from the
# checkpoint before its start, with the supervisor off, in a new run directory.
#
#   tools/without-supervisor-from.sh RUN_DIR ITERATION NEW_RUN_DIR
#
# Copies RUN_DIR's config, log and checkpoint ITERATION into NEW_RUN_DIR, then lets afrl's own
# resume (`--set method.supervisor.enabled=false`, no iteration to run) rewrite the config and cut
# the log after ITERATION. `afrl train --resume NEW_RUN_DIR/checkpoints/model_ITERATION.safetensors`
# (or tools/time-to-walk-study.sh, which resumes a run directory's last checkpoint) then continues
# it as a fixed-weight run. With start_on_plateau, ITERATION is the plateau's evaluation: the
# multipliers first applied to the iteration after it, so up to it the two runs are one.
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=${1:?run directory}; IT=${2:?iteration}; DST=${3:?new run directory}
BIN=${BIN:-target/release/afrl}
CKPT=$DST/checkpoints/model_$IT.safetensors
[ -f "$SRC/checkpoints/model_$IT.safetensors" ] || { echo "no checkpoint $SRC/checkpoints/model_$IT.safetensors" >&2; exit 1; }
[ -e "$DST" ] && { echo "$DST exists; pick another directory" >&2; exit 1; }
mkdir -p "$DST/checkpoints"
cp "$SRC/checkpoints/model_$IT.safetensors" "$DST/checkpoints/"
cp "$SRC/config.toml" "$SRC/scalars.jsonl" "$DST/"
"$BIN" train --resume "$CKPT" --set method.supervisor.enabled=false --set train.iterations="$IT" --quiet > /dev/null
echo "$DST: resume with --resume $CKPT"
