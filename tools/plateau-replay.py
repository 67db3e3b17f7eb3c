#!/usr/bin/env python3
"""Replays `method.supervisor.start_on_plateau` on runs' logs: at which evaluation would the rule
have found a plateau, and did the run meet the walking criterion before that?

    tools/plateau-replay.py docs/results/ttw-s22/scalars-ttw-default-s*.jsonl.gz [--window 150] [--gain 0.05] [--survival 0.95]

The rule is afrl's (crates/afrl-method/src/plateau.rs), written again here so that the logs of
runs without it can be read: from the first evaluation with survival >= SURVIVAL, a speed above the
best so far by more than GAIN is progress, and WINDOW iterations without progress are a plateau.
A run whose criterion came first is, under the rule, the same run (the supervisor never started).
"""
import argparse
import gzip
import json

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("scalars", nargs="+", help="scalars.jsonl of runs (.gz too)")
ap.add_argument("--window", type=int, default=150)
ap.add_argument("--gain", type=float, default=0.05)
ap.add_argument("--survival", type=float, default=0.95)
ap.add_argument("--terrain", default="plane")
a = ap.parse_args()

for path in a.scalars:
    f = gzip.open(path, "rt") if path.endswith(".gz") else open(path)
    evals = []
    for line in f:
        try:
            r = json.loads(line)
        except ValueError:  # a line torn by a kill
            continue
        if f"Eval/{a.terrain}/survival_rate" in r:
            evals.append((r["iteration"], r[f"Eval/{a.terrain}/survival_rate"], r[f"Eval/{a.terrain}/mean_vx_mps"]))
    standing = found = None
    best = last = 0
    for it, survival, speed in evals:
        if standing is None:
            if survival >= a.survival:
                standing, best, last = it, speed, it
            continue
        if speed > best + a.gain:
            best, last = speed, it
        if it - last >= a.window:
            found = it
            break
    # The study's criterion on the 20 evaluation robots (the 100-robot check may move it later).
    met = next((it for it, s, v in evals if s >= 0.95 and v >= 0.4), None)
    print(json.dumps({"scalars": path, "standing_from": standing, "plateau_at": found, "criterion_in_evaluation_at": met,
                      "last_evaluation": evals[-1][0] if evals else None,
                      "rule_changes_the_run": found is not None and (met is None or found < met)}))
