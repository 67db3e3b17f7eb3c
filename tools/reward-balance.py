#!/usr/bin/env python3
"""How much of a run's reward is left after the per-step clip at zero (rewards.only_positive).

    tools/reward-balance.py [--last N] [--episode-s 20] NAME=SCALARS.jsonl[.gz] ...

From the `Episode/rew_<term>` scalars (episode sums per second of the maximum episode length,
the penalty multiplier already applied) it prints, averaged over the last N iterations:
the positive terms and the penalties per episode, the clipped return the learner saw
(`Train/mean_reward`), the stairs column's mean row and the mean penalty multiplier.
When the penalties are several times the positive terms, most steps' totals are below zero and
clipped, and the return is made of the few steps where a robot is penalised little: standing
still with both feet down is such a step.
"""
import argparse
import gzip
import json
import statistics


def rows_of(path):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        return [json.loads(line) for line in f if line.strip()]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--last", type=int, default=50)
    ap.add_argument("--episode-s", type=float, default=20.0)
    ap.add_argument("runs", nargs="+", help="NAME=SCALARS.jsonl[.gz]")
    a = ap.parse_args()
    print("| run | positive terms / episode | penalties / episode | clipped return | stairs row | penalty multiplier |")
    print("|---|---|---|---|---|---|")
    for spec in a.runs:
        name, _, path = spec.partition("=")
        if not path:
            raise SystemExit(f"expected NAME=PATH, got {spec!r}")
        rows = rows_of(path)[-a.last:]
        if not rows:
            raise SystemExit(f"{path}: no rows")

        def mean(key):
            vals = [r[key] for r in rows if key in r]
            return statistics.mean(vals) if vals else None

        terms = sorted({k for r in rows for k in r if k.startswith("Episode/rew_")})
        if not terms:
            raise SystemExit(f"{path}: no Episode/rew_* scalars")
        values = [mean(k) for k in terms]
        positive = sum(v for v in values if v > 0) * a.episode_s
        penalties = sum(v for v in values if v < 0) * a.episode_s
        row = mean("Episode/terrain_level/stairs")
        mult = mean("Method/penalty_multiplier")
        fmt = lambda v, p: "–" if v is None else f"{v:.{p}f}"
        print(f"| {name} | {positive:.1f} | {penalties:.1f} | {fmt(mean('Train/mean_reward'), 2)} | {fmt(row, 2)} | {fmt(mult, 2) if mult is not None else '1 (off)'} |")


if __name__ == "__main__":
    main()
