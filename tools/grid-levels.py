#!/usr/bin/env python3
"""Mean terrain row per grid column, read from afrl checkpoints (their env snapshot).

Runs trained before `Episode/terrain_level/<kind>` was logged only have the mean over all
columns in their scalars; this reads each robot's (row, column) back from the checkpoints.

    tools/grid-levels.py runs/terrain-blind-1/checkpoints [EVERY]

Prints one line per checkpoint (every EVERY-th, default 1): iteration, then the mean row of
each column in the grid's order. Standard library only.
"""
import glob
import json
import re
import struct
import sys


def env_state(path):
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        begin, end = header["env.state"]["data_offsets"]
        f.seek(8 + n + begin)
        state = json.loads(f.read(end - begin))
    # A task checkpoint holds {env, supervisor}; a plain env snapshot is the env itself.
    return state.get("env", state)


def column_means(state):
    rows = {}
    for robot in state["robots"]:
        s = robot.get("state", robot)  # format 1 kept the robot's fields flat
        rows.setdefault(s["col"], []).append(s["level"])
    return [sum(v) / len(v) for _, v in sorted(rows.items())]


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    every = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    paths = glob.glob(sys.argv[1].rstrip("/") + "/model_*.safetensors")
    paths.sort(key=lambda p: int(re.findall(r"model_(\d+)", p)[-1]))
    for p in paths[::every]:
        it = re.findall(r"model_(\d+)", p)[-1]
        print(it, " ".join(f"{m:.2f}" for m in column_means(env_state(p))))


if __name__ == "__main__":
    main()
