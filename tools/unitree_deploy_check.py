#!/usr/bin/env python3
"""Runs an afrl-exported G1 actor in an independent re-implementation of Unitree's MuJoCo
sim-to-sim deploy loop (Python MuJoCo, Unitree's own 12-DoF MJCF from ../shared, dt 0.002 with
decimation 10), to check end to end that afrl's conventions (observation layout and scales,
gait phase, PD law, action scale, default pose) are the public stack's.

Not part of the test suite: it needs `pip install mujoco==3.17.0 numpy` and ../shared.
Usage: python3 tools/unitree_deploy_check.py --policy runs/NAME/policy.safetensors [--seconds 20]
Prints one JSON line: survival (pelvis above 0.3 m over the ground under it and |roll|,|pitch|
< 0.5 rad throughout), dx and mean vx for the command vx = 0.5.

`--stairs H` adds a staircase of box geoms (vertical risers, unlike a MuJoCo heightfield's 5 cm
ramps) in front of the robot: `--steps` steps of rise H and tread 0.31 m starting 0.5 m ahead,
then a 3 m top platform, 4 m wide; the output then has the height gained and steps climbed.
"""
import argparse, json, re, struct, sys
from pathlib import Path

import numpy as np
import mujoco

KP = np.array([100, 100, 100, 150, 40, 40] * 2, dtype=np.float64)
KD = np.array([2, 2, 2, 4, 2, 2] * 2, dtype=np.float64)
Q0 = np.array([-0.1, 0.0, 0.0, 0.3, -0.2, 0.0] * 2, dtype=np.float64)
# The MJCF limits joint torque itself (actuatorfrcrange); clipping here too changes nothing.
EFFORT = np.array([88, 139, 88, 139, 50, 50] * 2, dtype=np.float64)


def read_safetensors(path):
    raw = Path(path).read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    out = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        a, b = t["data_offsets"]
        dtype = {"F32": np.float32, "F64": np.float64}[t["dtype"]]
        out[name] = np.frombuffer(raw[8 + n + a : 8 + n + b], dtype=dtype).reshape(t["shape"]).astype(np.float64)
    return out


class Actor:
    """PyTorch nn.LSTM (gates i, f, g, o) followed by Linear-ELU-...-Linear."""

    def __init__(self, w):
        self.w = w
        self.h = np.zeros(w["memory.weight_hh_l0"].shape[1])
        self.c = np.zeros_like(self.h)
        self.layers = []
        k = 0
        while f"actor.{k}.weight" in w:
            self.layers.append((w[f"actor.{k}.weight"], w[f"actor.{k}.bias"]))
            k += 2

    def __call__(self, x):
        w = self.w
        g = w["memory.weight_ih_l0"] @ x + w["memory.bias_ih_l0"] + w["memory.weight_hh_l0"] @ self.h + w["memory.bias_hh_l0"]
        i, f, gg, o = np.split(g, 4)
        sig = lambda z: 1.0 / (1.0 + np.exp(-z))
        self.c = sig(f) * self.c + sig(i) * np.tanh(gg)
        self.h = sig(o) * np.tanh(self.c)
        y = self.h
        for j, (W, b) in enumerate(self.layers):
            y = W @ y + b
            if j + 1 < len(self.layers):
                y = np.where(y > 0, y, np.expm1(np.minimum(y, 0)))
        return y


TREAD, STAIRS_X0 = 0.31, 0.5


def stairs_geoms(rise, steps):
    """Stacked boxes: step i (1-based) is a solid block from the floor to i * rise, running from
    its riser to the end of the top platform."""
    x_end = STAIRS_X0 + steps * TREAD + 3.0
    out = []
    for i in range(1, steps + 1):
        x0 = STAIRS_X0 + (i - 1) * TREAD
        hx, hz = (x_end - x0) / 2, i * rise / 2
        out.append(f'<geom name="step{i}" type="box" size="{hx} 2 {hz}" pos="{x0 + hx} 0 {hz}"/>')
    return "".join(out)


def ground_height(x, rise, steps):
    if rise <= 0 or x < STAIRS_X0:
        return 0.0
    return min(int((x - STAIRS_X0) // TREAD) + 1, steps) * rise


def unitree_model(xml_path, dt, rise=0.0, steps=0):
    xml = Path(xml_path).read_text()
    # The description's meshes are not shipped: drop mesh assets and mesh geoms, keep the
    # primitive geoms (the four foot spheres per foot) and add a floor.
    xml = re.sub(r"<mesh [^>]*/>", "", xml)
    xml = re.sub(r"<geom [^>]*mesh=\"[^\"]*\"[^>]*/>", "", xml)
    extra = stairs_geoms(rise, steps) if rise > 0 else ""
    xml = xml.replace("<worldbody>", '<worldbody><geom name="floor" type="plane" size="0 0 0.05"/>' + extra, 1)
    xml = xml.replace("<compiler ", f'<option timestep="{dt}"/><compiler ', 1)
    return mujoco.MjModel.from_xml_string(xml)


def gravity_in_body(q):
    w, x, y, z = q
    return np.array([2 * (-z * x + w * y), -2 * (z * y + w * x), 1 - 2 * (w * w + z * z)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--policy", required=True)
    ap.add_argument("--xml", default=str(Path(__file__).resolve().parents[2] / "shared/reference/g1/unitree_g1_12dof.xml"))
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--dt", type=float, default=0.002)
    ap.add_argument("--decimation", type=int, default=10)
    ap.add_argument("--vx", type=float, default=0.5)
    ap.add_argument("--stairs", type=float, default=0.0, help="rise of a box staircase ahead (m); 0: flat floor")
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()
    m = unitree_model(a.xml, a.dt, a.stairs, a.steps)
    d = mujoco.MjData(m)
    d.qpos[2] = 0.8
    d.qpos[7:] = Q0
    actor = Actor(read_safetensors(a.policy))
    cmd = np.array([a.vx, 0.0, 0.0])
    action = np.zeros(12)
    target = Q0.copy()
    steps = int(round(a.seconds / (a.dt * a.decimation)))
    x0, alive, t_alive = d.qpos[0], True, 0.0
    for k in range(steps * a.decimation):
        if k % a.decimation == 0:
            t = k * a.dt
            phase = (t % 0.8) / 0.8
            obs = np.concatenate([
                d.qvel[3:6] * 0.25,
                gravity_in_body(d.qpos[3:7]),
                cmd * np.array([2.0, 2.0, 0.25]),
                d.qpos[7:] - Q0,
                d.qvel[6:] * 0.05,
                action,
                [np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)],
            ])
            action = np.clip(actor(np.clip(obs, -100, 100)), -100, 100)
            target = Q0 + 0.25 * action
        d.ctrl[:] = np.clip(KP * (target - d.qpos[7:]) - KD * d.qvel[6:], -EFFORT, EFFORT)
        mujoco.mj_step(m, d)
        w, x, y, z = d.qpos[3:7]
        roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
        if d.qpos[2] - ground_height(d.qpos[0], a.stairs, a.steps) < 0.3 or abs(roll) > 0.5 or abs(pitch) > 0.5:
            alive = False
            break
        t_alive = (k + 1) * a.dt
    dx = d.qpos[0] - x0
    out = {"survived": alive, "seconds_upright": t_alive, "dx_m": dx, "mean_vx_mps": dx / max(t_alive, 1e-9), "dt": a.dt, "decimation": a.decimation}
    if a.stairs > 0:
        dz = ground_height(d.qpos[0], a.stairs, a.steps)
        out.update({"stairs_rise_m": a.stairs, "height_gained_m": dz, "steps_climbed": round(dz / a.stairs)})
    print(json.dumps(out))


if __name__ == "__main__":
    sys.exit(main())
