#!/usr/bin/env bash
# After the continuation stopped: commit-ready files for its last checkpoint, and its evaluation.
set -euo pipefail
cd /work/main
R=runs/boxes-clear-afrl-1
N=$(ls $R/checkpoints | sed -n 's/^model_\([0-9]*\)\.safetensors$/\1/p' | sort -n | tail -1)
D=docs/results/boxes-clear-afrl-1-s26
mkdir -p $D
gzip -c $R/checkpoints/model_$N.safetensors > $D/model_$N.safetensors.gz
gzip -c $R/scalars.jsonl > $D/scalars.jsonl.gz
gzip -c runs/boxes-clear-afrl-1-s26.log > $D/train-s26.log.gz
cp $R/config.toml $D/config.toml
target/release/afrl export --policy $R/checkpoints/model_$N.safetensors --out $D/policy-it$N.safetensors
runs/eval-s26.sh $D/policy-it$N.safetensors $D/eval-s26-it$N.jsonl
cp runs/eval-s26.sh runs/stop-s26.sh runs/finalize-s26.sh $D/
echo "last checkpoint $N"
