#!/usr/bin/env python3
"""The in-training evaluations of a run, one line per evaluation, from its scalars.jsonl.

    tools/eval-scalars.py runs/NAME [TERRAIN ...] [--from IT] [--mean]

For each evaluated terrain (default: every `Eval/<terrain>/...` in the log) it prints survival,
mean vx and, on stairs, mean steps climbed; then the training robots' mean stairs row
(`Episode/terrain_level/stairs`) at that iteration. `--mean` prints one line of means over the
evaluations from `--from` on instead. Standard library only.
"""
import json
import sys


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    opts = {a.split("=")[0]: (a.split("=", 1)[1] if "=" in a else True) for a in argv if a.startswith("--")}
    if not args:
        sys.exit(__doc__)
    run, wanted = args[0], args[1:]
    start = int(opts.get("--from", 0))
    rows = []
    with open(f"{run}/scalars.jsonl") as f:
        for line in f:
            r = json.loads(line)
            if r.get("iteration", 0) >= start and any(k.startswith("Eval/") and k != "Eval/seconds" for k in r):
                rows.append(r)
    if not rows:
        sys.exit(f"{run}: no in-training evaluations from iteration {start} on")
    terrains = wanted or sorted({k.split("/")[1] for r in rows for k in r if k.startswith("Eval/") and k != "Eval/seconds"})
    cols = []
    for t in terrains:
        cols.append((f"{t} surv", f"Eval/{t}/survival_rate"))
        cols.append((f"{t} vx", f"Eval/{t}/mean_vx_mps"))
        if any(f"Eval/{t}/mean_steps_climbed" in r for r in rows):
            cols.append((f"{t} steps", f"Eval/{t}/mean_steps_climbed"))
    cols.append(("stairs row", "Episode/terrain_level/stairs"))
    fmt = lambda v: "     -" if v is None else f"{v:6.2f}"
    if opts.get("--mean"):
        print(f"{len(rows)} evaluations, iterations {rows[0]['iteration']}-{rows[-1]['iteration']}")
        for name, key in cols:
            vals = [r[key] for r in rows if key in r]
            print(f"  {name:28s} {fmt(sum(vals) / len(vals) if vals else None)}")
        return
    w = [max(6, len(name)) for name, _ in cols]
    print("iter  " + " ".join(f"{name:>{n}s}" for (name, _), n in zip(cols, w)))
    for r in rows:
        print(f"{r['iteration']:5d} " + " ".join(f"{fmt(r.get(key)):>{n}s}" for (_, key), n in zip(cols, w)))


if __name__ == "__main__":
    main(sys.argv[1:])
