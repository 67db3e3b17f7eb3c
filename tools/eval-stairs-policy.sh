#!/bin/bash
cd "$(dirname "$0")/.."
# Usage: tools/eval-stairs-policy.sh POLICY OUT.jsonl  (issue 9 targets, then box stairs in Unitree's MJCF)
P=${1:?policy}
OUT=${2:?output .jsonl}
: > $OUT
for t in stairs:0.1 stairs:0.15 stairs:0.2 stairs-down:0.15 slope:0.3 flat plane; do
  target/release/afrl play --policy $P --terrain $t --cmd 0.5,0,0 --seconds 20 --robots 100 --json >> $OUT
done
for h in 0.1 0.15; do python3 tools/unitree_deploy_check.py --policy $P --stairs $h; done > ${OUT%.jsonl}-unitree-box-stairs.jsonl
