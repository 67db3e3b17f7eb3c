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
for seed_dir in "$docs"/*/seed*; do
  variant=$(basename "$(dirname "$seed_dir")")
  seed=$(basename "$seed_dir")
  dest="$root/$variant/$seed/$phase"
  # An unfinished run committed at a session's end: its last checkpoint (gzipped), config,
  # scalars and log; `afrl ablate` resumes it from there.
  partial=$(ls "$seed_dir"/model_*.safetensors.gz 2>/dev/null | head -1 || true)
  if [ ! -f "$seed_dir/policy.safetensors" ] && [ -n "$partial" ]; then
    if [ -e "$dest" ]; then
      echo "$dest exists, left alone"
      continue
    fi
    mkdir -p "$dest/checkpoints"
    cp "$seed_dir/config.toml" "$dest/config.toml"
    zcat "$seed_dir/scalars.jsonl.gz" > "$dest/scalars.jsonl"
    name=$(basename "$partial" .gz)
    gunzip -c "$partial" > "$dest/checkpoints/$name"
    [ -f "$seed_dir/train.log.gz" ] && zcat "$seed_dir/train.log.gz" > "$root/$variant/$seed/train.log"
    echo "$dest: unfinished, resumes from $name"
    restored=$((restored + 1))
    continue
  fi
  [ -f "$seed_dir/policy.safetensors" ] || continue
  if [ -e "$dest" ]; then
    echo "$dest exists, left alone"
    continue
  fi
  mkdir -p "$dest/checkpoints"
  cp "$seed_dir/config.toml" "$dest/config.toml"
  zcat "$seed_dir/scalars.jsonl.gz" > "$dest/scalars.jsonl"
  cp "$seed_dir/policy.safetensors" "$dest/checkpoints/model_$iterations.safetensors"
  cp "$seed_dir/policy.safetensors" "$dest/policy.safetensors"
  [ -f "$seed_dir/train.log.gz" ] && zcat "$seed_dir/train.log.gz" > "$root/$variant/$seed/train.log"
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
new = {k.rsplit("|", 1)[0] + "|" + fp: v for k, v in old.items() if k.startswith(policy + "|")}
json.dump(new, open(out, "w"), indent=1)
print(f"{out}: {len(new)} of {len(old)} evaluations carried over")
PY
  fi
  restored=$((restored + 1))
done
echo "restored $restored seed run(s) under $root"
