#!/usr/bin/env bash
# Usage: tools/bench-learner-vs-rsl-rl.sh [ROBOTS=4096] [STEPS=24] [REPS=2]
# Times one PPO update of afrl (`afrl bench learner`) and of rsl_rl 5.5.1 on torch CPU
# (tools/rsl_rl_update_bench.py) at the same sizes, both on 2 threads, alternating so that drift in
# the machine's load hits both alike. Prints every JSON line, then afrl/rsl_rl update time per
# repetition and their mean (below 1: afrl is faster). Run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
ROBOTS=${1:-4096}
STEPS=${2:-24}
REPS=${3:-2}
THREADS=2
VENV=runs/rsl-venv
A=target/release/afrl

if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install torch==2.15.0 rsl-rl-lib==5.5.1
fi
# Not built here: a rebuild would compete with whatever else runs, and the binary should be the one meant.
[ -x "$A" ] || { echo "missing $A: run 'cargo build --release' first" >&2; exit 1; }

# One JSON line per implementation and repetition, kept for the ratio below.
afrl_lines=()
rsl_lines=()
for ((i = 1; i <= REPS; i++)); do
    line=$("$A" bench learner --robots "$ROBOTS" --steps "$STEPS" --threads "$THREADS" --json | grep '^{' | tail -n 1)
    echo "$line"
    afrl_lines+=("$line")
    # OMP_NUM_THREADS as well as set_num_threads: OpenMP sizes its pool when torch loads.
    line=$(OMP_NUM_THREADS=$THREADS "$VENV/bin/python" tools/rsl_rl_update_bench.py --robots "$ROBOTS" --steps "$STEPS" --threads "$THREADS" --json)
    echo "$line"
    rsl_lines+=("$line")
done

# Lines alternate afrl, rsl_rl, afrl, ... on stdin.
for ((i = 0; i < REPS; i++)); do
    printf '%s\n%s\n' "${afrl_lines[$i]}" "${rsl_lines[$i]}"
done | python3 -c '
import json, sys
rows = [json.loads(l) for l in sys.stdin if l.strip()]
ratios = [a["update_seconds"] / r["update_seconds"] for a, r in zip(rows[0::2], rows[1::2])]
for k, q in enumerate(ratios, 1):
    print(f"rep {k}: afrl/rsl_rl update time {q:.3f}")
print(f"mean: {sum(ratios) / len(ratios):.3f}")
'
