#!/usr/bin/env bash
# The counterfactual of a run that switched the supervisor on mid-run: the same run from the
# checkpoint before its start, with the supervisor off, in a new run directory.
#
#   tools/without-supervisor-from.sh RUN_DIR ITERATION NEW_RUN_DIR
#
# Copies RUN_DIR's config (with method.supervisor.enabled = false), its checkpoint ITERATION and
# its log up to ITERATION into NEW_RUN_DIR, so that `afrl train --resume
# NEW_RUN_DIR/checkpoints/model_ITERATION.safetensors` (or tools/time-to-walk-study.sh, which
# resumes a run directory's last checkpoint) continues it as a fixed-weight run. With
# start_on_plateau, ITERATION is the plateau's evaluation: the multipliers first applied to the
# iteration after it, so up to it the two runs are one.
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=${1:?run directory}; IT=${2:?iteration}; DST=${3:?new run directory}
[ -f "$SRC/checkpoints/model_$IT.safetensors" ] || { echo "no checkpoint $SRC/checkpoints/model_$IT.safetensors" >&2; exit 1; }
[ -e "$DST" ] && { echo "$DST exists; pick another directory" >&2; exit 1; }
mkdir -p "$DST/checkpoints"
cp "$SRC/checkpoints/model_$IT.safetensors" "$DST/checkpoints/"
python3 - "$SRC" "$DST" "$IT" <<'PY'
import json, sys, tomllib
src, dst, it = sys.argv[1], sys.argv[2], int(sys.argv[3])
with open(f"{dst}/scalars.jsonl", "w") as out:
    for line in open(f"{src}/scalars.jsonl"):
        try:
            row = json.loads(line)
        except ValueError:  # a line torn by a kill
            continue
        if row["iteration"] <= it:
            out.write(line)
# The config as the run wrote it, with the one key flipped (afrl reads it back with the schema).
text = open(f"{src}/config.toml").read()
cfg = tomllib.loads(text)
assert cfg["method"]["supervisor"]["enabled"] is True, "the source run has no supervisor"
lines, section = [], None
for line in text.splitlines():
    s = line.strip()
    if s.startswith("["):
        section = s.strip("[]")
    if section == "method.supervisor" and s.replace(" ", "") == "enabled=true":
        line = "enabled = false"
    lines.append(line)
open(f"{dst}/config.toml", "w").write("\n".join(lines) + "\n")
assert tomllib.loads(open(f"{dst}/config.toml").read())["method"]["supervisor"]["enabled"] is False
PY
echo "$DST: resume with --resume $DST/checkpoints/model_$IT.safetensors"
