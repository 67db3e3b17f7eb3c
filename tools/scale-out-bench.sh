#!/usr/bin/env bash
# Issue 14's measurement: the default flat task at the same total robots, once as one process
# with T threads and once as K MPI processes with T/K threads each. Writes
# docs/results/scale-out.json (or $1). Needs `cargo build --release --features afrl-cli/mpi` and
# Open MPI's mpirun; run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-docs/results/scale-out.json}
ROBOTS=${ROBOTS:-1024}
ITERS=${ITERS:-8}
K=${K:-2}
THREADS=${THREADS:-2}
BIN=${BIN:-target/release/afrl}
DIR=$(mktemp -d)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
common=(--set "train.runs_dir=$DIR" --set "train.num_robots=$ROBOTS" --set "train.iterations=$ITERS" --set train.save_interval=1000 --quiet)
RAYON_NUM_THREADS=$THREADS "$BIN" train --run-name single --set "env.threads=$THREADS" "${common[@]}" > "$DIR/single.log"
per=$((THREADS / K)); [ "$per" -ge 1 ] || per=1
mpirun -n "$K" --oversubscribe -x RAYON_NUM_THREADS=$per "$BIN" train --run-name mpi --set "env.threads=$per" "${common[@]}" > "$DIR/mpi.log"
python3 - "$DIR" "$OUT" "$ROBOTS" "$K" "$THREADS" "$per" "$ITERS" <<'PY'
import json, sys, platform, os
d, out, robots, k, threads, per, iters = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6]), int(sys.argv[7])
def rows(name):
    rs = [json.loads(l) for l in open(f"{d}/{name}/scalars.jsonl")]
    return rs[1:]  # the first iteration warms caches and threads
def mean(rs, key):
    v = [r[key] for r in rs if key in r]
    return sum(v) / len(v) if v else None
s, m = rows("single"), rows("mpi")
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "")
res = {
    "single": {"processes": 1, "threads": threads, "robots": robots, "transitions_per_s": mean(s, "Perf/total_fps"),
               "update_s": mean(s, "Perf/learning_time"), "collection_s": mean(s, "Perf/collection_time")},
    "mpi": {"processes": k, "threads": per, "robots": robots, "transitions_per_s": mean(m, "Perf/total_fps"),
            "update_s": mean(m, "Perf/learning_time"), "collection_s": mean(m, "Perf/collection_time"),
            "allreduce_s_per_iteration": mean(m, "Perf/collective_time")},
    "iterations_averaged": len(s),
    "command": f"ROBOTS={robots} ITERS={iters} K={k} THREADS={threads} tools/scale-out-bench.sh",
    "machine": f"{os.cpu_count()} logical CPUs ({cpu}), {platform.system()} {platform.machine()}, Open MPI (mpirun), no GPU",
}
res["mpi_over_single_throughput"] = res["mpi"]["transitions_per_s"] / res["single"]["transitions_per_s"]
json.dump(res, open(out, "w"), indent=2)
print(json.dumps(res, indent=2))
PY
rm -rf "$DIR"
