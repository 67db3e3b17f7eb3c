#!/usr/bin/env bash
# Rebuilds the run directories of an ablation's finished seeds from what was committed of them,
# so that `afrl ablate --report-only` on a fresh checkout (where `runs/` is empty) reports every
# seed, not only the ones trained on this machine:
#
#   tools/restore-ablation-runs.sh docs/results/ablation-fork runs/ablation-fork [PHASE] [ITERATIONS]
#
# For each committed VARIANT/seedS (config.toml, policy.safetensors, scalars.jsonl.gz, eval.json)
# it writes RUN_ROOT/VARIANT/seedS/PHASE/{config.toml, scalars.jsonl,
# checkpoints/model_ITERATIONS.safetensors}. The committed policy is the exported actor, which is
# all that evaluation reads; its file differs from the training checkpoint, so the evaluation cache
# does not match and `--report-only` evaluates these seeds again (a check that the committed
# numbers reproduce). Existing run directories are left alone.
set -euo pipefail
docs=${1:?usage: $0 DOCS_DIR RUN_ROOT [PHASE] [ITERATIONS]}
root=${2:?usage: $0 DOCS_DIR RUN_ROOT [PHASE] [ITERATIONS]}
phase=${3:-fork}
iterations=${4:-500}
restored=0
for seed_dir in "$docs"/*/seed*; do
  [ -f "$seed_dir/policy.safetensors" ] || continue
  variant=$(basename "$(dirname "$seed_dir")")
  seed=$(basename "$seed_dir")
  dest="$root/$variant/$seed/$phase"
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
  restored=$((restored + 1))
done
echo "restored $restored seed run(s) under $root"
