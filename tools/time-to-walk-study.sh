#!/usr/bin/env bash
# Issue 10's time-to-walk study: flat runs of the default config, one after another on an
# otherwise idle machine, each stopped (SIGINT, checkpoint kept) once its in-training
# evaluation meets the walking criterion, which is then confirmed with `afrl play` on 100 robots.
#
#   tools/time-to-walk-study.sh VARIANT SEED [MAX_ITERATIONS]
#
# VARIANT: default (since session 16 the G1 task's default: 512 robots, `ppo.symmetry = "augment"`,
# 16 buckets sharing one model each on the plane), or features joined by "+": plain
# (`ppo.symmetry = "none"`), symmetry (the mirrored twins of `ppo.symmetry = "augment"`),
# mirror-loss (`ppo.symmetry = "mirror-loss"`), bucketsN (`env.domain_rand.buckets = N`; buckets0:
# every robot its own draw and model), robotsN (`train.num_robots = N` instead of the default),
# bf16 or f32 (`ppo.backward_precision`), actor-twins (`ppo.mirror_critic = false`: the critic
# learns on the collected transitions only), table2fromN or relaxfromN (the fuzzy supervisor on
# from iteration N, `method.supervisor.variant` "table2" or "relax-stagnant"; before N the run is
# the same run as without it), table2onplateau (the supervisor, Table 2, from the first plateau of
# the in-training evaluation, `method.supervisor.start_on_plateau`; before it the same run).
# The default of session 15 is robots512+buckets0 (= buckets0), that before session 15
# plain+robots1024+buckets0. Runs go to
# runs/ttw-VARIANT-sSEED ("+" written as "_"); rerunning after a kill resumes from the last
# checkpoint. A rerun's MAX_ITERATIONS replaces the run's limit, so rerunning with a larger one
# extends a run that missed the criterion (its wall time goes on from the run's last logged row).
# One JSON line per run is appended to runs/time-to-walk-study.jsonl (the rows of
# docs/results/training-speed.json). A run that uses up MAX_ITERATIONS without meeting the
# criterion gets one too, with null times and `not_met` (how far it got, and its fastest
# evaluation with the robots standing), and the script exits 1.
#
# The criterion: survival >= 0.95 and mean forward speed >= 0.4 m/s at command 0.5 m/s, 20 s,
# nominal robots. In training it is evaluated every 25 iterations on 20 robots (about 4 % of the
# run's time); the checkpoint of the first evaluation that meets it is then played with 100.
# If those 100 miss it, the run goes on to the next evaluation that meets it.
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURE_NAMES="plain, symmetry, mirror-loss, bucketsN, robotsN, bf16, f32, actor-twins, table2fromN, relaxfromN, table2onplateau"
VARIANT=${1:?variant: default, or $FEATURE_NAMES joined by +}
SEED=${2:?seed}
MAX=${3:-1500}
BIN=${BIN:-target/release/afrl}
RUN=ttw-${VARIANT//+/_}-s$SEED
DIR=runs/$RUN
# The walking criterion, used both on the in-training evaluation and on the 100-robot check.
SURVIVAL=0.95
MIN_VX=0.4
EXTRA=()
if [ "$VARIANT" != default ]; then
  IFS=+ read -r -a FEATURES <<< "$VARIANT"
  for f in "${FEATURES[@]}"; do
    case $f in
      plain) EXTRA+=(--set ppo.symmetry=none) ;;
      symmetry) EXTRA+=(--set ppo.symmetry=augment) ;;
      mirror-loss) EXTRA+=(--set ppo.symmetry=mirror-loss) ;;
      buckets[0-9]*) EXTRA+=(--set env.domain_rand.buckets=${f#buckets}) ;;
      robots[0-9]*) EXTRA+=(--set train.num_robots=${f#robots}) ;;
      bf16|f32) EXTRA+=(--set ppo.backward_precision=$f) ;;
      actor-twins) EXTRA+=(--set ppo.mirror_critic=false) ;;
      table2from[0-9]*) EXTRA+=(--set method.supervisor.enabled=true --set method.supervisor.variant=table2 --set method.supervisor.start_iteration=${f#table2from}) ;;
      table2onplateau) EXTRA+=(--set method.supervisor.enabled=true --set method.supervisor.variant=table2 --set method.supervisor.start_on_plateau=true) ;;
      relaxfrom[0-9]*) EXTRA+=(--set method.supervisor.enabled=true --set method.supervisor.variant=relax-stagnant --set method.supervisor.start_iteration=${f#relaxfrom}) ;;
      *) echo "unknown feature '$f' in variant '$VARIANT' (default, or $FEATURE_NAMES joined by +)" >&2; exit 2 ;;
    esac
  done
fi
SETS=(--set train.seed=$SEED --set ppo.seed=$SEED --set train.iterations=$MAX --set train.save_interval=25
      --set train.eval.interval=25 --set train.eval.robots=20 "${EXTRA[@]}")
# Extra settings for a smoke test of this script (e.g. TTW_SETS="--set train.num_robots=16").
read -r -a SMOKE <<< "${TTW_SETS:-}"
SETS+=("${SMOKE[@]}")

# First evaluation at or after iteration $1 that meets the criterion, as "iteration" (or nothing).
first_met() {
  python3 - "$DIR/scalars.jsonl" "$1" "$SURVIVAL" "$MIN_VX" <<'PY'
import json, sys
after, survival, min_vx = int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
for line in open(sys.argv[1]):
    try:
        r = json.loads(line)
    except ValueError:  # a line torn by a kill
        continue
    if r.get("iteration", 0) >= after and r.get("Eval/plane/survival_rate", -1) >= survival and r.get("Eval/plane/mean_vx_mps", -1) >= min_vx:
        print(r["iteration"]); break
PY
}

# One JSON line for runs/time-to-walk-study.jsonl: $1 the iteration that met the criterion and $2
# its 100-robot play, or "-" and "null" for a run that used up its iterations without meeting it.
study_row() {
  python3 - "$DIR/scalars.jsonl" "$1" "$VARIANT" "$SEED" "$RUN" "$2" "$SURVIVAL" >> runs/time-to-walk-study.jsonl <<'PY'
import json, os, platform, sys, tomllib
path, variant, seed, run, play = sys.argv[1], sys.argv[3], int(sys.argv[4]), sys.argv[5], json.loads(sys.argv[6])
it = None if sys.argv[2] == "-" else int(sys.argv[2])
def parsed(lines):
    for l in lines:
        try:
            yield json.loads(l)
        except ValueError:  # a line torn by a kill
            pass
rows = list(parsed(open(path)))
row = next(r for r in rows if r.get("iteration") == it) if it is not None else None
# What the run used, from the config it wrote (the variant's name does not say what "default" was).
cfg = tomllib.load(open(os.path.join(os.path.dirname(path), "config.toml"), "rb"))
cpus = os.cpu_count()
not_met = {}
if it is None:
    # How far the run got, and its best evaluation, so a miss is a row too.
    last = rows[-1]
    standing = [r for r in rows if r.get("Eval/plane/survival_rate", -1) >= float(sys.argv[7])]
    best = max(standing, key=lambda r: r["Eval/plane/mean_vx_mps"], default=None)
    not_met = {"not_met": {"iterations": last["iteration"], "transitions": last["Train/transitions"], "minutes": round(last["Train/wall_time_s"] / 60.0, 2),
                           "best_standing_evaluation": best and {"iteration": best["iteration"], "survival_rate": best["Eval/plane/survival_rate"], "mean_vx_mps": best["Eval/plane/mean_vx_mps"]}}}
# VMs of one kind come with different CPUs (Intel with AVX-512, AMD with AVX2), which moves every time.
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor() or "unknown CPU")
sup = cfg.get("method", {}).get("supervisor", {})
supervisor = {"supervisor": {k: sup[k] for k in ("variant", "start_iteration", "start_on_plateau") if k in sup}} if sup.get("enabled") else {}
if sup.get("enabled") and sup.get("start_on_plateau"):
    # The first iteration the multipliers applied to (none: no plateau before the criterion).
    supervisor["supervisor"]["supervised_from"] = next((r["iteration"] for r in rows if r.get("Method/supervised") == 1.0), None)
print(json.dumps({"run": run, "seed": seed, "variant": variant, "symmetry": cfg["ppo"]["symmetry"],
                  "buckets": cfg["env"]["domain_rand"]["buckets"], "default_config": variant == "default",
                  "robots": cfg["train"]["num_robots"], "iteration_to_criterion": it,
                  "transitions_to_criterion": row and row["Train/transitions"],
                  "minutes_to_criterion": row and round(row["Train/wall_time_s"] / 60.0, 2),
                  "play_100": play and {k: play[k] for k in ("survival_rate", "mean_vx_mps")},
                  **supervisor, **not_met,
                  "machine": f"{cpu}, {cpus} logical CPUs, {platform.system()} {platform.machine()}, idle but for this run"}))
PY
}

after=0
while :; do
  latest=$(ls "$DIR"/checkpoints/model_*.safetensors 2>/dev/null | sed 's/.*model_\([0-9]*\)\.safetensors/\1/' | sort -n | tail -1 || true)
  if [ -n "$latest" ]; then
    "$BIN" train --resume "$DIR/checkpoints/model_$latest.safetensors" --set train.iterations=$MAX --quiet >> "$DIR.log" 2>&1 &
  else
    "$BIN" train --run-name "$RUN" "${SETS[@]}" --quiet >> "$DIR.log" 2>&1 &
  fi
  pid=$!
  met=""
  while kill -0 $pid 2>/dev/null; do
    sleep 10
    [ -f "$DIR/scalars.jsonl" ] && met=$(first_met $after)
    if [ -n "$met" ] && [ -f "$DIR/checkpoints/model_$met.safetensors" ]; then kill -INT $pid 2>/dev/null || true; break; fi
  done
  wait $pid || true
  [ -z "$met" ] && met=$(first_met $after)
  if [ -z "$met" ]; then
    study_row - null
    echo "$RUN: criterion not met in $MAX iterations" >&2; exit 1
  fi
  play=$("$BIN" play --policy "$DIR/checkpoints/model_$met.safetensors" --cmd 0.5,0,0 --seconds 20 --robots 100 --json)
  if python3 -c 'import json,sys; p=json.loads(sys.argv[1]); sys.exit(0 if p["survival_rate"]>=float(sys.argv[2]) and p["mean_vx_mps"]>=float(sys.argv[3]) else 1)' "$play" "$SURVIVAL" "$MIN_VX"; then
    study_row "$met" "$play"
    tail -1 runs/time-to-walk-study.jsonl
    exit 0
  fi
  echo "$RUN: iteration $met met the criterion on 20 robots but not on 100 ($play); going on" >&2
  after=$((met + 1))
done
