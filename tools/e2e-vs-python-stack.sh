#!/usr/bin/env bash
# Usage: tools/e2e-vs-python-stack.sh [ROBOTS=1024] [ITERATIONS=40] [REPS=1]
# End-to-end training iteration (collection + update) of afrl against the Python stack a user
# would put together (rsl_rl 5.5.1 on torch CPU training tools/python_g1_stack.py, a MuJoCo-Python
# batch env of the same G1 task on afrl's own MJCF), side by side on this machine, 2 threads each,
# ROBOTS robots x 24 steps, the in-training evaluation off (the Python stack has none).
# Per repetition, alternating:
#   afrl default      its default config: the mirrored twins, 16 buckets of shared models;
#   afrl plain        the same with ppo.symmetry = "none" (the PPO the Python stack runs);
#   afrl plain-own    plain with env.domain_rand.buckets = 0 (a model per robot, as in session 15);
#   python own        a model per robot;
#   python buckets16  16 shared models, as afrl's default.
# Ratios: default / python own (the issue's measure), plain-own / python own and plain / python
# buckets16 (the same work on both sides). Means skip iteration 1 everywhere.
# AFRL_SETS adds settings to every afrl run (e.g. AFRL_SETS="--set env.threads=2").
# Prints one JSON line per run, then the ratios. Run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
ROBOTS=${1:-1024}
ITERS=${2:-40}
REPS=${3:-1}
VENV=runs/rsl-venv
A=${BIN:-target/release/afrl}
[ -x "$A" ] || { echo "missing $A: run 'cargo build --release' first" >&2; exit 1; }
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import mujoco, rsl_rl" 2>/dev/null; then
    [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
    "$VENV/bin/pip" install torch==2.15.0 rsl-rl-lib==5.5.1 mujoco==3.17.0
fi
read -r -a AFRL_EXTRA <<< "${AFRL_SETS:-}"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

# One afrl run: mean collection / update / iteration seconds over iterations 2..N from its scalars.
afrl_run() {
    local label=$1; shift
    local name="e2e-$label-$$-$RANDOM"
    # Two threads, as the Python stack gets (env.threads = 0 would take every logical CPU).
    RAYON_NUM_THREADS=2 "$A" train --run-name "$name" --set train.runs_dir="\"$TMP\"" --set train.num_robots="$ROBOTS" \
        --set train.iterations="$ITERS" --set train.eval.interval=0 --set train.save_interval=100000 --set env.threads=2 \
        --quiet "${AFRL_EXTRA[@]}" "$@" > "$TMP/$name.log" 2>&1 || { echo "afrl $label failed:" >&2; tail -n 20 "$TMP/$name.log" >&2; exit 1; }
    python3 - "$TMP/$name/scalars.jsonl" "$label" "$ROBOTS" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])][1:]
c = sum(r["Perf/collection_time"] for r in rows) / len(rows)
u = sum(r["Perf/learning_time"] for r in rows) / len(rows)
# Binaries before session 17 do not log the physics time.
phys = [r["Perf/physics_time"] for r in rows if "Perf/physics_time" in r]
print(json.dumps({"impl": "afrl", "variant": sys.argv[2], "robots": int(sys.argv[3]), "iterations": len(rows) + 1,
                  "collection_seconds_mean": c, "update_seconds_mean": u, "iteration_seconds_mean": c + u,
                  "env_physics_seconds_mean": sum(phys) / len(phys) if phys else None,
                  "mean_episode_length_last": rows[-1].get("Train/mean_episode_length")}))
PY
}

"$A" model --out "$TMP/g1.xml" > /dev/null
lines=()
py_run() {
    local label=$1; shift
    "$VENV/bin/python" tools/python_g1_stack.py --robots "$ROBOTS" --steps 24 --iterations "$ITERS" --threads 2 --seed "$i" --xml "$TMP/g1.xml" --json "$@" 2>"$TMP/python-$label.err" \
        | grep '^{' | tail -n 1 | python3 -c 'import json, sys; d = json.loads(sys.stdin.read()); d["variant"] = sys.argv[1]; print(json.dumps(d))' "$label"
}
for ((i = 1; i <= REPS; i++)); do
    lines+=("$(afrl_run default)"); echo "${lines[-1]}"
    lines+=("$(afrl_run plain --set ppo.symmetry='"none"')"); echo "${lines[-1]}"
    lines+=("$(afrl_run plain-own --set ppo.symmetry='"none"' --set env.domain_rand.buckets=0)"); echo "${lines[-1]}"
    lines+=("$(py_run own)"); echo "${lines[-1]}"
    lines+=("$(py_run buckets16 --buckets 16)"); echo "${lines[-1]}"
done
# The update's matrix products and this machine's f32 GEMM rate (afrl bench learner), for the
# floor below: the default's twins and plain PPO at these sizes.
for sym in augment none; do
    v=$([ $sym = augment ] && echo default || echo plain)
    lines+=("$(RAYON_NUM_THREADS=2 "$A" bench learner --robots "$ROBOTS" --steps 24 --threads 2 --symmetry $sym --json \
        | python3 -c 'import json, sys; d = json.loads(sys.stdin.read()); d["impl"] = "bench"; d["variant"] = sys.argv[1]; print(json.dumps(d))' "$v")")
    echo "${lines[-1]}"
done
printf '%s\n' "${lines[@]}" | python3 -c '
import json, sys
rows = [json.loads(l) for l in sys.stdin if l.strip()]
by = lambda impl, v: [r for r in rows if r["impl"].split("-")[0] == impl and r["variant"] == v]
for a, p in (("default", "own"), ("plain-own", "own"), ("plain", "buckets16")):
    for k in ("collection_seconds_mean", "update_seconds_mean", "iteration_seconds_mean", "env_physics_seconds_mean", "rest"):
        pairs = list(zip(by("afrl", a), by("python", p)))
        # "rest": the iteration without the physics (policy, env code, update), when both log it.
        val = lambda r: r["iteration_seconds_mean"] - r["env_physics_seconds_mean"] if k == "rest" else r[k]
        if any(r.get("env_physics_seconds_mean") is None for pr in pairs for r in pr) and k in ("env_physics_seconds_mean", "rest"):
            continue
        q = [val(x) / val(y) for x, y in pairs]
        print(f"afrl {a} / python {p}, {k}: " + " ".join(f"{v:.3f}" for v in q) + f"  mean {sum(q) / len(q):.3f}")
# The goal (afrl default <= 0.5 x python own) against the Python stack physics alone.
for y in by("python", "own"):
    ph, it = y.get("env_physics_seconds_mean"), y["iteration_seconds_mean"]
    if ph is not None:
        print(f"python own: physics {ph:.3f} s = {ph / it:.3f} x its iteration; 0.5 x its iteration = {0.5 * it:.3f} s")
# A floor for afrl: its own MuJoCo time plus the update'"'"'s matrix products at the large-GEMM rate,
# with everything else (gates, loss, Adam, policy, env code) free.
mean = lambda xs: sum(xs) / len(xs)
for v, pv in (("default", "own"), ("plain", "buckets16")):
    runs, bench, py = by("afrl", v), by("bench", v), by("python", pv)
    if runs and bench and py and all(r.get("env_physics_seconds_mean") is not None for r in runs):
        ph, b = mean([r["env_physics_seconds_mean"] for r in runs]), bench[0]
        floor = ph + b["update_seconds_at_gemm_peak"]
        print(f"afrl {v} floor: physics {ph:.3f} s + {b['"'"'update_gflop'"'"']:.1f} GFLOP of update products at {b['"'"'gemm_peak_gflops'"'"']:.0f} GFLOP/s "
              f"({b['"'"'update_seconds_at_gemm_peak'"'"']:.3f} s) = {floor:.3f} s = {floor / mean([y['"'"'iteration_seconds_mean'"'"'] for y in py]):.3f} x python {pv} "
              f"(its update ran at {b['"'"'update_gflops'"'"']:.0f} GFLOP/s in the bench)")
'
