#!/usr/bin/env bash
# Evaluates every checkpoint of a run the way issue 5 asks (100 nominal robots, 20 s at
# vx = 0.5 m/s) and prints one JSON line per checkpoint with its iteration.
# Usage: tools/eval-checkpoints.sh runs/NAME [EVERY]   (EVERY: only iterations divisible by it)
set -euo pipefail
run=$1; every=${2:-1}
A="$(dirname "$0")/../target/release/afrl"
for f in $(ls "$run"/checkpoints/model_*.safetensors | sort -t_ -k2 -n); do
  it=$(basename "$f" .safetensors); it=${it#model_}
  (( it % every == 0 )) || continue
  echo "{\"iteration\":$it,\"play\":$("$A" play --policy "$f" --cmd 0.5,0,0 --seconds 20 --robots 100 --json)}"
done
