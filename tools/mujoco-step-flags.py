#!/usr/bin/env python3
"""Time MuJoCo's step of afrl's G1 model with some of its option flags changed.

    runs/rsl-venv/bin/python tools/mujoco-step-flags.py --xml g1.xml [--steps 20000] [--reps 3]

The model (from `afrl model --out g1.xml`) is stepped on one thread under a PD law toward the
default pose plus Gaussian targets that change every 4 steps, reset when the pelvis drops below
0.4 m, so that it lands, stumbles and falls again and again. Variants, alternating in each
repetition:
  as-is         the model as written;
  islands-on    island discovery enabled again (the model disables it);
  eulerdamp-off joint damping integrated explicitly instead of implicitly.
Only the `mj_step` calls are timed. Prints one JSON line per run: microseconds per step and the
final base position (equal positions: the same trajectory).
"""
import argparse, json, time
import mujoco
import numpy as np

KP = np.array([100, 100, 100, 150, 40, 40] * 2, dtype=float)
KD = np.array([2, 2, 2, 4, 2, 2] * 2, dtype=float)
EFFORT = np.array([88, 139, 88, 139, 50, 50] * 2, dtype=float)
Q0 = np.array([-0.1, 0, 0, 0.3, -0.2, 0] * 2)


def run(m, steps, seed=0):
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    d.qpos[7:] = Q0
    mujoco.mj_forward(m, d)
    spent, target = 0.0, Q0.copy()
    for i in range(steps):
        if i % 4 == 0:
            target = Q0 + 0.09 * rng.standard_normal(12)
        d.ctrl[:] = np.clip(KP * (target - d.qpos[7:]) - KD * d.qvel[6:], -EFFORT, EFFORT)
        t = time.perf_counter()
        mujoco.mj_step(m, d)
        spent += time.perf_counter() - t
        if d.qpos[2] < 0.4:
            d.qpos[:] = m.qpos0
            d.qpos[7:] = Q0
            d.qvel[:] = 0
            mujoco.mj_forward(m, d)
    return spent / steps * 1e6, d.qpos[:3].tolist()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--xml", required=True)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    m = mujoco.MjModel.from_xml_path(a.xml)
    flags = m.opt.disableflags
    island, eulerdamp = int(mujoco.mjtDisableBit.mjDSBL_ISLAND), int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    variants = [("as-is", flags), ("islands-on", flags & ~island), ("eulerdamp-off", flags | eulerdamp)]
    for rep in range(1, a.reps + 1):
        for name, f in variants:
            m.opt.disableflags = f
            us, base = run(m, a.steps)
            print(json.dumps({"variant": name, "rep": rep, "us_per_step": round(us, 3), "final_base_pos": base, "npair": m.npair}))


if __name__ == "__main__":
    main()
