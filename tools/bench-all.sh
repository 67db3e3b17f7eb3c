#!/usr/bin/env bash
# Runs every `afrl bench` measurement reported in docs/results/, one JSON line each, on this
# machine. Run it on an otherwise idle machine: the numbers are wall-clock throughputs.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
A=target/release/afrl
run() { echo "\$ afrl $*" >&2; "$A" "$@"; }
run bench env --robots 1024 --steps 200 --batch-api --json
run bench env --robots 1024 --steps 200 --threads 1 --batch-api --json
run bench env --robots 4096 --steps 50 --json
run bench env --robots 1024 --steps 100 --sim-dt 0.002 --decimation 10 --json
run bench env --robots 1024 --steps 100 --terrain stairs:0.15 --json
run bench env --robots 1024 --steps 100 --terrain slope:0.3 --json
run bench env --robots 1024 --steps 100 --terrain grid --json
run bench learner --robots 4096 --steps 24 --json
run bench learner --robots 1024 --steps 24 --json
run bench learner --robots 512 --steps 24 --json
run bench fuzzy --json
