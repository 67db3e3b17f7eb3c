#!/usr/bin/env bash
# Usage: runs/eval-s26.sh POLICY OUT.jsonl
# The report's protocol for one policy of the slab line: afrl eval (30 robots x 2 seeded trials,
# 20 s, nominal) on 0.10/0.15/0.20 m box stairs with the run's config, then afrl sim2sim in
# Unitree's 12-DoF MJCF under Unitree's deploy loop (10 starts) on the same heights.
set -euo pipefail
P=$1; OUT=$2; A=${BIN:-target/release/afrl}
C=docs/results/boxes-clear-afrl-1/config.toml
U=../shared/reference/g1/unitree_g1_12dof.xml
: > "$OUT"
for h in 0.1 0.15 0.2; do
  $A eval --policy "$P" --terrain stairs:$h --stairs boxes --robots 30 --trials 2 --seconds 20 --conditions nominal --config $C --json \
    | python3 -c 'import json,sys; d=json.loads(sys.stdin.read()); d["kind"]="afrl-eval-boxes"; d["policy_file"]=sys.argv[1]; print(json.dumps(d))' "$P" >> "$OUT"
done
for t in stairs:0.1 stairs:0.15 stairs:0.2 stairs-down:0.15; do
  $A sim2sim --deploy-yaml configs/deploy/g1-afrl-mjcf.yaml --xml $U --strip-meshes --policy "$P" --terrain $t --stair-steps 10 --cmd 0.5,0,0 --seconds 20 --trials 10 --json 2>/dev/null \
    | python3 -c 'import json,sys; d=json.loads(sys.stdin.read()); d["kind"]="sim2sim-unitree"; print(json.dumps(d))' >> "$OUT"
done
python3 - "$OUT" <<'PY'
import json, sys
for l in open(sys.argv[1]):
    d = json.loads(l)
    if d["kind"] == "afrl-eval-boxes":
        print(d["kind"], d.get("terrain"), "success", round(d["success_rate_mean"], 3), "traversal", round(d["traversal_rate_mean"], 3))
    else:
        per = d["per_trial"]
        print(d["kind"], d["terrain"], f'{sum(not t["fell"] for t in per)}/{len(per)} up, {abs(d["mean_steps_climbed"]):.1f} steps, {sum(abs(t["steps_climbed"]) >= 10 for t in per)}/{len(per)} all')
PY
