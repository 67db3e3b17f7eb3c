#!/usr/bin/env bash
# Continue a stalled time-to-walk run from one of its checkpoints under a changed setting, to see
# what holds a standing G1 below the walking criterion's speed (0.4 m/s at a 0.5 m/s command).
# Each arm is `afrl train --continue-from CKPT` (weights, optimizer, robots and RNG carried over,
# counted from iteration 0) for ITERATIONS iterations, with the in-training evaluation every 25;
# the control arm changes nothing, so it is the stalled run itself, continued.
#
#   tools/plateau-study.sh CHECKPOINT ARM [ITERATIONS]
#   tools/plateau-study.sh runs/ttw-default-s3/checkpoints/model_1000.safetensors fixed-0.55 200
#
# ARM: control; table2 or relax-stagnant (the fuzzy supervisor on, `method.supervisor.variant`);
# fixed-M, e.g. fixed-0.55 or fixed-2 (the supervisor's machinery with an FLL that gives every robot
# the same multiplier M on the multiplied penalties: reward scales cannot change in a
# continued run, multipliers can).
# Runs go to runs/plateau-SOURCE-itN-ARM; its evaluations are printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
CKPT=${1:?checkpoint, e.g. runs/ttw-default-s3/checkpoints/model_1000.safetensors}
ARM=${2:?arm: control, table2, relax-stagnant, fixed-M (e.g. fixed-0.55)}
ITERS=${3:-200}
BIN=${BIN:-target/release/afrl}
[ -f "$CKPT" ] || { echo "no checkpoint $CKPT" >&2; exit 2; }
SRC=$(basename "$(dirname "$(dirname "$CKPT")")")
IT=$(basename "$CKPT" .safetensors); IT=${IT#model_}
RUN=plateau-$SRC-it$IT-$ARM
# An FLL with the supervisor's inputs and one narrow output term, the triangle $1 (three corners):
# whatever the inputs, the multiplier is its centre (Low or High is true to some degree for
# every stability index).
fixed_fll() {
  cat <<FLL
Engine: fixed_multiplier
description: the same penalty multiplier for every robot (tools/plateau-study.sh)
InputVariable: velocity_error
  enabled: true
  range: -1.000 1.000
  lock-range: true
  term: ANY Triangle -2.000 0.000 2.000
InputVariable: stability_index
  enabled: true
  range: 0.000 1.000
  lock-range: true
  term: Low Trapezoid 0.000 0.000 0.300 0.700
  term: High Trapezoid 0.300 0.700 1.000 1.000
OutputVariable: penalty_multiplier
  enabled: true
  range: 0.500 4.000
  lock-range: true
  aggregation: Maximum
  defuzzifier: Centroid 1000
  default: 1.000
  lock-previous: false
  term: Fixed Triangle $1
RuleBlock: fixed
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
  rule: if stability_index is Low or stability_index is High then penalty_multiplier is Fixed
FLL
}
[ -e "runs/$RUN" ] && { echo "runs/$RUN exists; remove it to run this arm again" >&2; exit 2; }
case $ARM in
  control) EXTRA=() ;;
  table2|relax-stagnant) EXTRA=(--set method.supervisor.enabled=true --set method.supervisor.variant=$ARM) ;;
  fixed-*) M=${ARM#fixed-}
           # The term's triangle (M ± 0.05) must lie inside the output's range [0.5, 4].
           TRIANGLE=$(python3 -c "import sys; m = float(sys.argv[1]); assert 0.55 <= m <= 3.95; print(f'{m - 0.05:.3f} {m:.3f} {m + 0.05:.3f}')" "$M" 2>/dev/null) ||
             { echo "fixed-M needs a number M in [0.55, 3.95], not '$M'" >&2; exit 2; }
           mkdir -p runs; fixed_fll "$TRIANGLE" > "runs/$RUN.fll"
           EXTRA=(--set method.supervisor.enabled=true --set method.supervisor.fll=runs/$RUN.fll) ;;
  *) echo "unknown arm '$ARM' (control, table2, relax-stagnant, fixed-M)" >&2; exit 2 ;;
esac
"$BIN" train --continue-from "$CKPT" --run-name "$RUN" --set train.iterations=$ITERS "${EXTRA[@]}" --quiet > "runs/$RUN.log" 2>&1
python3 - "runs/$RUN/scalars.jsonl" "$RUN" <<'PY'
import json, sys
for line in open(sys.argv[1]):
    r = json.loads(line)
    if "Eval/plane/mean_vx_mps" in r:
        print(json.dumps({"run": sys.argv[2], "iteration": r["iteration"], "survival_rate": r["Eval/plane/survival_rate"],
                          "mean_vx_mps": round(r["Eval/plane/mean_vx_mps"], 4), "wall_time_s": round(r["Train/wall_time_s"], 1)}))
PY
