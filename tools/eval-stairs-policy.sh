#!/bin/bash
cd "$(dirname "$0")/.."
# Usage: tools/eval-stairs-policy.sh POLICY OUT.jsonl [AFRL]
# 1. Issue 9's targets with `afrl play` (100 nominal robots, 0.5 m/s, 20 s) -> OUT.jsonl.
# 2. `afrl eval` (50 robots x 2 seeded trials; play's nominal robots start alike and can follow
#    nearly one trajectory), nominal and randomized -> OUT-eval.jsonl.
# 3. Box stairs with vertical risers in Unitree's 12-DoF MJCF with Unitree's deploy loop
#    (`afrl sim2sim`, 10 seeded starts each; needs ../shared) -> OUT-unitree-box-stairs.jsonl.
# STAIRS=boxes runs steps 1 and 2 on stairs as solid slabs with vertical risers (`--stairs boxes`).
P=${1:?policy}
OUT=${2:?output .jsonl}
AFRL=${3:-target/release/afrl}
S=${STAIRS:+--stairs $STAIRS}
: > $OUT
for t in stairs:0.1 stairs:0.15 stairs:0.2 stairs-down:0.15 slope:0.3 flat plane; do
  $AFRL play --policy $P $S --terrain $t --cmd 0.5,0,0 --seconds 20 --robots 100 --json >> $OUT
done
E=${OUT%.jsonl}-eval.jsonl
: > $E
for t in stairs:0.1 stairs:0.15 plane; do
  for c in nominal randomized; do
    $AFRL eval --policy $P $S --terrain $t --robots 50 --trials 2 --conditions $c --json >> $E
  done
done
U=../shared/reference/g1/unitree_g1_12dof.xml
if [ -f $U ]; then
  for t in stairs:0.05 stairs:0.1 stairs:0.15 stairs-down:0.1; do
    $AFRL sim2sim --deploy-yaml configs/deploy/g1-afrl-mjcf.yaml --xml $U --strip-meshes --policy $P --terrain $t --seconds 20 --trials 10 --json 2>/dev/null
  done > ${OUT%.jsonl}-unitree-box-stairs.jsonl
fi
