#!/bin/bash
cd "$(dirname "$0")/.."
# Usage: tools/eval-stairs-policy.sh POLICY OUT.jsonl
# Issue 9's targets with `afrl play` (100 nominal robots, 0.5 m/s, 20 s), then box stairs with
# vertical risers in Unitree's 12-DoF MJCF with Unitree's deploy loop (`afrl sim2sim`, needs ../shared).
P=${1:?policy}
OUT=${2:?output .jsonl}
: > $OUT
for t in stairs:0.1 stairs:0.15 stairs:0.2 stairs-down:0.15 slope:0.3 flat plane; do
  target/release/afrl play --policy $P --terrain $t --cmd 0.5,0,0 --seconds 20 --robots 100 --json >> $OUT
done
U=../shared/reference/g1/unitree_g1_12dof.xml
if [ -f $U ]; then
  for t in stairs:0.05 stairs:0.1 stairs:0.15 stairs-down:0.1; do
    target/release/afrl sim2sim --deploy-yaml configs/deploy/g1-afrl-mjcf.yaml --xml $U --strip-meshes --policy $P --terrain $t --seconds 20 --json 2>/dev/null
  done > ${OUT%.jsonl}-unitree-box-stairs.jsonl
fi
