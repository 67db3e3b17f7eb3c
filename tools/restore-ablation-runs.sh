#!/usr/bin/env bash
# Rebuilds the run directories of an ablation's finished seeds from what was committed of them,
# so that `afrl ablate --report-only` on a fresh checkout (where `runs/` is empty) reports every
# seed, not only the ones trained on this machine:
#
#   tools/restore-ablation-runs.sh [--reuse-evals] docs/results/ablation-fork runs/ablation-fork [PHASE] [ITERATIONS]
#
# For each committed VARIANT/seedS (config.toml, policy.safetensors, scalars.jsonl.gz, eval.json)
# it writes RUN_ROOT/VARIANT/seedS/PHASE/{config.toml, scalars.jsonl,
# checkpoints/model_ITERATIONS.safetensors}. The committed policy is the exported actor, which is
# all that evaluation reads. Its file differs from the training checkpoint, so the evaluation
# cache does not match it and `--report-only` evaluates these seeds again: a check that the
# committed numbers reproduce. With --reuse-evals the committed evaluations are carried over
# instead, re-keyed to the restored files (the cache keys end in a hash of the policy and config
# files). Session 10 checked that the exported actor gives the checkpoint's evaluation bit for
# bit (fixed seed 1, stairs:0.1, 50 x 2 x 20 s). A seed directory that holds a gzipped
# checkpoint model_N.safetensors.gz instead of policy.safetensors is a run stopped part-way: it is
# restored with that checkpoint, and `afrl ablate` resumes it. Existing run directories are left
# alone.
set -euo pipefail
reuse=0
if [ "${1:-}" = "--reuse-evals" ]; then reuse=1; shift; fi
docs=${1:?usage: $0 [--reuse-evals] DOCS_DIR RUN_ROOT [PHASE] [ITERATIONS]}
root=${2:?usage: $0 [--reuse-evals] DOCS_DIR RUN_ROOT [PHASE] [ITERATIONS]}
phase=${3:-fork}
iterations=${4:-500}
restored=0
# The files every restored run has: config, scalars and log.
restore_common() {
  mkdir -p "$2/checkpoints"
  cp "$1/config.toml" "$2/config.toml"
  zcat "$1/scalars.jsonl.gz" > "$2/scalars.jsonl"
  if [ -f "$1/train.log.gz" ]; then zcat "$1/train.log.gz" > "$(dirname "$2")/train.log"; fi
}
for seed_dir in "$docs"/*/seed*; do
  variant=$(basename "$(dirname "$seed_dir")")
  seed=$(basename "$seed_dir")
  dest="$root/$variant/$seed/$phase"
  # An unfinished run committed at a session's end holds its last checkpoint (gzipped) instead
  # of the exported policy; `afrl ablate` resumes it from there.
  partial=$(ls "$seed_dir"/model_*.safetensors.gz 2>/dev/null | head -1 || true)
  [ -f "$seed_dir/policy.safetensors" ] || [ -n "$partial" ] || continue
  if [ -e "$dest" ]; then
    echo "$dest exists, left alone"
    continue
  fi
  restore_common "$seed_dir" "$dest"
  restored=$((restored + 1))
  if [ ! -f "$seed_dir/policy.safetensors" ]; then
    name=$(basename "$partial" .gz)
    gunzip -c "$partial" > "$dest/checkpoints/$name"
    echo "$dest: unfinished, resumes from $name"
    continue
  fi
  cp "$seed_dir/policy.safetensors" "$dest/checkpoints/model_$iterations.safetensors"
  cp "$seed_dir/policy.safetensors" "$dest/policy.safetensors"
  if [ $reuse = 1 ] && [ -f "$seed_dir/eval.json" ]; then
    # The same fingerprint as afrl's EvalCache: SHA-256 of the policy and the config file, each
    # followed by a zero byte, first 8 bytes in hex.
    python3 - "$seed_dir/eval.json" "$dest/checkpoints/model_$iterations.safetensors" "$dest/config.toml" "$root/$variant/$seed/eval.json" <<'PY'
import hashlib, json, sys
src, policy, config, out = sys.argv[1:]
h = hashlib.sha256()
for p in (policy, config):
    h.update(open(p, "rb").read())
    h.update(b"\0")
fp = h.digest()[:8].hex()
old = json.load(open(src))
# Keys are "POLICY|TERRAIN|SIZES|CONDITIONS|FINGERPRINT"; POLICY becomes the restored file.
tail = "/".join(policy.split("/")[-5:])
new = {}
for k, v in old.items():
    parts = k.split("|")
    if parts[0].endswith(tail):
        new["|".join([policy] + parts[1:-1] + [fp])] = v
json.dump(new, open(out, "w"), indent=1)
print(f"{out}: {len(new)} of {len(old)} evaluations carried over")
PY
  fi
done
echo "restored $restored seed run(s) under $root"
