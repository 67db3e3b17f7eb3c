#!/usr/bin/env python3
"""Python reference stack for timing afrl end to end: rsl_rl 5.5.1 (torch, CPU) training a batched
MuJoCo-Python G1 env (12 leg joints), so that afrl's training iteration (collection + PPO update)
can be timed side by side with the stack a Python user would put together.

    runs/rsl-venv/bin/python tools/python_g1_stack.py --robots 1024 --steps 24 --iterations 40 \
        --threads 2 --seed 1 --json
    runs/rsl-venv/bin/python tools/python_g1_stack.py --selftest --robots 16 --threads 2

The model is afrl's own MJCF (`afrl model --out`, written to a temp file unless `--xml` is given), so
the physics is the same as afrl's: same bodies, geoms, joints, contact spheres, solver options
(Newton, 100 iterations, 50 line-search iterations, tolerance 1e-8, Euler, dt 0.005).

What is the same as afrl's env (crates/afrl-sim, default EnvConfig on the plane)
--------------------------------------------------------------------------------
* Control: dt 0.005, decimation 4 (50 Hz policy), PD torques recomputed at every physics step:
  tau = clip(Kp (q0 + 0.25 a - q) - Kd qdot, +-effort), actions clipped to +-100. Here the 12 motors
  of the loaded MjModel are turned into position servos (gain Kp, affine bias -Kp q - Kd qdot,
  force limited to the effort limit, ctrl unlimited) and ctrl = q0 + 0.25 a is held for the 4 steps
  of one `mujoco.rollout` call. With MuJoCo's Euler integrator the servo's velocity term is explicit
  (Euler's implicit damping covers joint damping only), so this is the same law as afrl's explicit
  PD on motors; `servo_equivalence()` checks it at start-up: 400 mj_steps of the motor model with
  explicit PD and of the servo model from the same perturbed state, targets changed every 4 steps,
  agree to 1.0e-11 in qpos/qvel with the effort limits hit (reported as
  `servo_equivalence_max_abs_diff`). `--selftest` also steps 4 randomized robots in a plain
  per-robot loop (motor model, explicit PD, mj_step, contact forces summed from d.contact with
  mj_contactForce as afrl does) beside the batch env: state 3e-13, contact forces 2e-11, foot
  positions 1e-15, foot velocities 2e-14, torques 2e-12 apart.
* Physics stepping: one `mujoco.rollout.Rollout(nthread=T)` (persistent pool) call per policy step,
  nstep = 4, from each robot's full physics state; one MjModel per robot (friction and base mass
  differ per robot), T MjData. `--buckets K` draws K models instead, each shared by a contiguous
  block of robots, as afrl's `env.domain_rand.buckets = K` (its default on the plane since
  session 16 is 16).
* Randomization (afrl defaults): robot friction U[0.1, 1.25] combined with the ground's 1.0 by the
  mean (afrl's `friction_combine = average`), written to the sliding friction of every robot geom
  (robot geoms have contact priority); pelvis mass + U[-1, 3] kg, then mj_setConst, as afrl does.
  Pushes: every 250 policy steps (5 s, counted on the env's global step) every robot's base
  horizontal velocity is set to U(-1.5, 1.5) m/s after the physics of that step.
* Observations: 47 actor (ang vel x0.25, projected gravity, command x(2, 2, 0.25), q - q0,
  qdot x0.05, previous action, sin/cos of the 0.8 s gait phase) with afrl's uniform noise (ang vel
  0.2x0.25, gravity 0.05, q 0.01, qdot 1.5x0.05), 50 critic (base lin vel x2 + the 47, noise-free),
  all clipped to +-100.
* Commands: vx, vy U[-1, 1], heading U[-pi, pi], |v_xy| <= 0.2 zeroed, yaw rate
  clip(0.5 wrap(heading_cmd - heading), +-1), resampled when the episode step is a multiple of 500
  (10 s) and at reset.
* Rewards: every term of afrl's rewards.rs with afrl's default scales (feet_air_time, collision and
  torques are computed with scale 0, as afrl's defaults), x dt 0.02, total clipped at 0. The inputs
  are taken as afrl takes them: base quantities from qpos/qvel after the 4 physics steps; contact
  forces (net world-frame force of the world on a body), foot positions (ankle_roll origin) and foot
  velocities (mj_objectVelocity of the body, i.e. of its centre of mass) and torques as of the last
  physics step's forward pass (afrl reads d.contact / xpos / cvel after mj_step; the rollout's
  sensordata are that same forward pass).
* Terminations: pelvis (incl. torso and head geoms) contact |F| > 1 N, |pitch| > 1.0, |roll| > 0.8;
  time-out at 1000 steps, passed as `extras["time_outs"]` (rsl_rl bootstraps them).
* Reset: base at (0, 0, 0.8) upright, q = q0 x U(0.5, 1.5) per joint, qdot = 0, the 6 base
  velocities U(-0.5, 0.5); actions, last velocities, air time and episode clock zeroed.
* A non-finite state, or a rollout that stopped early on a MuJoCo warning (its time did not advance
  by 4 dt), is a fault reset (done, reward 0), as afrl's fault reset.
* Learner: rsl_rl 5.5.1's own OnPolicyRunner / PPO / RNNModel / RolloutStorage with afrl's network
  and PPO settings (the same as tools/rsl_rl_update_bench.py): separate LSTM(64) actor and critic,
  ELU MLP [32], scalar std 0.8, 5 epochs x 4 mini-batches, Adam lr 1e-3 adaptive (desired KL 0.01),
  gamma 0.99, lambda 0.95, clip 0.2, value coef 1.0 clipped, entropy 0.01, max grad norm 1.0,
  whole-batch advantage normalisation, 24 steps per env.

What differs (honestly)
-----------------------
* Random numbers: numpy's PCG64 generator over the whole batch instead of afrl's per-robot PCG
  streams, so no trajectory is the same number for number; the distributions are the same.
* Solver warm start: `rollout` zeroes qacc_warmstart unless it is given and does not return it.
  It is passed here as (qvel_4 - qvel_3) / dt of the previous rollout (the last physics step's
  acceleration, exact up to Euler's joint-damping correction), zero after a reset;
  `--warmstart none` zeroes it at every policy step (no measurable difference in physics time at
  256 robots). afrl's MjData keeps its own warm start.
* MuJoCo computes every sensor at every physics step (4 per policy step); afrl sums contact
  forces once per policy step. The 11 contact sensors (2 feet, pelvis, 8 penalized hip/knee links)
  are the extra work of this stack's way of reading contacts.
* MuJoCo warnings: rollout stops a robot's trajectory at a warning; it is detected afterwards by its
  clock. afrl checks warning counters. Both fault-reset the robot; on MuJoCo's automatic reset of a
  diverged state (BADQACC) the clock jumps back, which is detected the same way.
* Not implemented here because they are off or do nothing on afrl's default plane: terrain,
  curricula, height scans, penalty multipliers (all 1), per-robot scales, episode records of the
  evaluation criterion (`fell`), snapshots.
* After a reset afrl calls mj_forward (its warm start then holds that qacc); here the first
  rollout of a new episode starts from a zero warm start.
* Timing: collection and update are rsl_rl's own `collect_time` and `learn_time` from
  OnPolicyRunner.learn (passed to its Logger.log, captured by a Logger subclass that keeps rsl_rl's
  reward bookkeeping but writes no files): collection = policy act + env.step + storage for 24
  steps; update = compute_returns + PPO update. iteration = their sum. Means skip iteration 1.
  total_seconds is the wall time of runner.learn (env and runner construction excluded; those are
  `build_seconds`). `env_physics_seconds_mean` (the rollout calls) and `env_numpy_seconds_mean`
  (the rest of env.step) split the env's part of the collection.
* Memory: one MjModel per robot; about 1.1 GB peak RSS at 1024 robots.
"""

import os
import sys
import argparse

# Thread counts must be fixed before numpy/torch load their thread pools.
_pre = argparse.ArgumentParser(add_help=False)
_pre.add_argument("--threads", type=int, default=2)
_T = _pre.parse_known_args()[0].threads
for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_v] = str(_T)

import copy
import json
import math
import subprocess
import tempfile
import time
from importlib.metadata import version

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout
import torch
from tensordict import TensorDict

from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

# ----------------------------------------------------------------------------- task constants
# (G1-FACTS.md and afrl-sim's model.rs / config.rs / rewards.rs defaults)
JOINTS = [
    f"{side}_{j}_joint"
    for side in ("left", "right")
    for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
]
Q0 = np.array([-0.1, 0.0, 0.0, 0.3, -0.2, 0.0] * 2)
KP = np.array([100.0, 100.0, 100.0, 150.0, 40.0, 40.0] * 2)
KD = np.array([2.0, 2.0, 2.0, 4.0, 2.0, 2.0] * 2)
EFFORT = np.array([88.0, 139.0, 88.0, 139.0, 50.0, 50.0] * 2)
FEET = ["left_ankle_roll_link", "right_ankle_roll_link"]
TRUNK = ["pelvis"]  # afrl TERMINATION_BODIES (torso/head geoms are on the pelvis body)
PENALIZED = [
    f"{s}_{b}_link" for s in ("left", "right") for b in ("hip_pitch", "hip_roll", "hip_yaw")
] + ["left_knee_link", "right_knee_link"]

DT, DECIMATION = 0.005, 4
POLICY_DT = DT * DECIMATION
ACTION_SCALE, CLIP_ACT, CLIP_OBS = 0.25, 100.0, 100.0
EPISODE_STEPS = int(round(20.0 / POLICY_DT))  # 1000
RESAMPLE_STEPS = int(round(10.0 / POLICY_DT))  # 500
PUSH_STEPS = int(round(5.0 / POLICY_DT))  # 250
MAX_PUSH = 1.5
SPAWN_Z = 0.8
FRICTION_RANGE, GROUND_FRICTION = (0.1, 1.25), 1.0
ADDED_MASS_RANGE = (-1.0, 3.0)
ANG_VEL_SCALE, DOF_VEL_SCALE, LIN_VEL_SCALE = 0.25, 0.05, 2.0
CMD_SCALE = np.array([2.0, 2.0, 0.25])
NOISE = dict(ang_vel=0.2, gravity=0.05, dof_pos=0.01, dof_vel=1.5)
GAIT_PERIOD, GAIT_OFFSET, STANCE = 0.8, 0.5, 0.55
SIGMA, BASE_TARGET, SWING_TARGET, SOFT_LIMIT = 0.25, 0.78, 0.08, 0.9
SCALES = dict(
    tracking_lin_vel=1.0, tracking_ang_vel=0.5, lin_vel_z=-2.0, ang_vel_xy=-0.05, orientation=-1.0,
    base_height=-10.0, dof_acc=-2.5e-7, dof_vel=-1e-3, action_rate=-0.01, dof_pos_limits=-5.0,
    alive=0.15, hip_pos=-1.0, contact_no_vel=-0.2, feet_swing_height=-20.0, contact=0.18,
    feet_air_time=0.0, collision=0.0, torques=0.0,
)
NUM_OBS, NUM_CRITIC_OBS, NUM_ACTIONS = 47, 50, 12


# ----------------------------------------------------------------------------- model
def afrl_xml(path=None):
    """afrl's G1 MJCF text: from `path`, or written by `afrl model` to a temp file."""
    if path:
        return open(path).read()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    exe = os.path.join(root, "target", "release", "afrl")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "g1.xml")
        subprocess.run([exe, "model", "--out", out, "--timestep", str(DT)], check=True, stdout=subprocess.DEVNULL)
        return open(out).read()


def with_sensors(xml):
    """afrl's MJCF plus the sensors the task reads (appended before compiling)."""
    s = ["<sensor>"]
    # Net contact force between the body and the world, world frame. MuJoCo reports the force on
    # body2 (the world); the force on the robot body is its negative.
    for b in FEET + TRUNK + PENALIZED:
        s.append(f'<contact name="cf_{b}" body1="{b}" body2="world" data="force" reduce="netforce" num="1"/>')
    for j in JOINTS:
        s.append(f'<actuatorfrc name="tau_{j}" actuator="{j}"/>')
    for b in FEET:
        s.append(f'<framepos name="pos_{b}" objtype="xbody" objname="{b}"/>')  # ankle_roll origin
        s.append(f'<framelinvel name="vel_{b}" objtype="body" objname="{b}"/>')  # = mj_objectVelocity(mjOBJ_BODY)
    s.append("</sensor>")
    assert "</mujoco>" in xml
    return xml.replace("</mujoco>", "\n".join(s) + "\n</mujoco>")


def to_position_servos(m, act_ids):
    """Turn the model's motors into PD position servos, in place:
    force = clip(Kp ctrl - Kp q - Kd qdot, +-effort)."""
    for i, a in enumerate(act_ids):
        m.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_gainprm[a, :] = 0.0
        m.actuator_gainprm[a, 0] = KP[i]
        m.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_biasprm[a, :] = 0.0
        m.actuator_biasprm[a, 1] = -KP[i]
        m.actuator_biasprm[a, 2] = -KD[i]
        m.actuator_ctrllimited[a] = 0
        m.actuator_forcelimited[a] = 1
        m.actuator_forcerange[a] = (-EFFORT[i], EFFORT[i])


def servo_equivalence(xml, steps=400, seed=0):
    """Max |difference| of qpos/qvel between afrl's law (motors + explicit PD every step) and the
    position-servo model, from the same perturbed state with targets changed every 4 steps."""
    motor = mujoco.MjModel.from_xml_string(xml)
    servo = mujoco.MjModel.from_xml_string(xml)
    acts = [servo.actuator(j).id for j in JOINTS]
    to_position_servos(servo, acts)
    qa = np.array([motor.joint(j).qposadr[0] for j in JOINTS])
    va = np.array([motor.joint(j).dofadr[0] for j in JOINTS])
    d1, d2 = mujoco.MjData(motor), mujoco.MjData(servo)
    rng = np.random.default_rng(seed)
    for d in (d1, d2):
        d.qpos[qa] = Q0 * 1.3
        d.qpos[2] = SPAWN_Z
        d.qvel[:6] = [0.3, -0.2, 0.1, 0.2, -0.3, 0.1]
    worst, hit_limit = 0.0, False
    for k in range(steps):
        if k % DECIMATION == 0:
            target = Q0 + ACTION_SCALE * rng.normal(0.0, 1.5, 12)
        tau = np.clip(KP * (target - d1.qpos[qa]) - KD * d1.qvel[va], -EFFORT, EFFORT)
        hit_limit |= bool(np.any(np.abs(tau) >= EFFORT))
        d1.ctrl[acts] = tau
        d2.ctrl[acts] = target
        mujoco.mj_step(motor, d1)
        mujoco.mj_step(servo, d2)
        worst = max(worst, np.abs(d1.qpos - d2.qpos).max(), np.abs(d1.qvel - d2.qvel).max())
    return worst, hit_limit


# ----------------------------------------------------------------------------- quaternion helpers
def rotate_inverse(q, v):
    """R(q)^T v for batches: q (N,4) w,x,y,z; v (N,3)."""
    w, u = q[:, :1], -q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def heading(q):
    w, x, y, z = q.T
    return np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))


def roll_pitch(q):
    w, x, y, z = q.T
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    return roll, pitch


def wrap_to_pi(a):
    return np.mod(a + np.pi, 2.0 * np.pi) - np.pi


# ----------------------------------------------------------------------------- env
class G1BatchEnv:
    """N G1 robots on afrl's plane, stepped by mujoco.rollout; everything else vectorized in numpy."""

    def __init__(self, n, threads, seed, xml, noise=True, randomize=True, pushes=True, warmstart="fd", buckets=0):
        self.n, self.noise, self.pushes, self.warmstart_mode = n, noise, pushes, warmstart
        self.rng = np.random.default_rng(seed)
        base = mujoco.MjModel.from_xml_string(with_sensors(xml))
        assert abs(base.opt.timestep - DT) < 1e-12
        self.act_ids = [base.actuator(j).id for j in JOINTS]
        to_position_servos(base, self.act_ids)
        self.qadr = np.array([base.joint(j).qposadr[0] for j in JOINTS])
        self.vadr = np.array([base.joint(j).dofadr[0] for j in JOINTS])
        assert base.nu == 12 and list(self.act_ids) == list(range(12))
        rng_lo, rng_hi = base.jnt_range[[base.joint(j).id for j in JOINTS]].T
        mid, half = (rng_lo + rng_hi) / 2, (rng_hi - rng_lo) / 2 * SOFT_LIMIT
        self.soft_lo, self.soft_hi = mid - half, mid + half
        pelvis = base.body("pelvis").id
        robot_geoms = np.nonzero(base.geom_bodyid != 0)[0]
        # Sensor slices.
        adr = lambda name: slice(base.sensor(name).adr[0], base.sensor(name).adr[0] + base.sensor(name).dim[0])
        self.s_feet_f = [adr(f"cf_{b}") for b in FEET]
        self.s_trunk_f = [adr(f"cf_{b}") for b in TRUNK]
        self.s_pen_f = [adr(f"cf_{b}") for b in PENALIZED]
        self.s_tau = slice(adr(f"tau_{JOINTS[0]}").start, adr(f"tau_{JOINTS[-1]}").stop)
        self.s_foot_pos = [adr(f"pos_{b}") for b in FEET]
        self.s_foot_vel = [adr(f"vel_{b}") for b in FEET]
        # State layout of mjSTATE_FULLPHYSICS: time, qpos, qvel (no act/history/plugins here).
        self.nstate = mujoco.mj_stateSize(base, mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
        nq, nv = base.nq, base.nv
        assert self.nstate == 1 + nq + nv, "unexpected state layout"
        self.QP, self.QV = slice(1, 1 + nq), slice(1 + nq, 1 + nq + nv)
        self.nq, self.nv, self.nsens = nq, nv, base.nsensordata

        # One model per robot, as a Python user randomizes per robot; or, with `buckets` = K > 0,
        # K models, each drawn once and shared by a contiguous block of robots (robot i in block
        # i K / n), as afrl's `env.domain_rand.buckets` does.
        scratch = mujoco.MjData(base)
        k = buckets if buckets > 0 else n
        self.friction = self.rng.uniform(*FRICTION_RANGE, k) if randomize else np.ones(k)
        self.added_mass = self.rng.uniform(*ADDED_MASS_RANGE, k) if randomize else np.zeros(k)
        nominal_mass = base.body_mass[pelvis]
        drawn = []
        for i in range(k):
            m = copy.deepcopy(base)
            m.geom_friction[robot_geoms, 0] = 0.5 * (self.friction[i] + GROUND_FRICTION) if randomize else 1.0
            # afrl's plane model meets the floor through explicit contact pairs, which carry
            # their own friction.
            m.pair_friction[:, :2] = m.geom_friction[robot_geoms[0], 0]
            m.body_mass[pelvis] = nominal_mass + self.added_mass[i]
            mujoco.mj_setConst(m, scratch)
            drawn.append(m)
        self.models = [drawn[i * k // n] for i in range(n)]
        self.friction, self.added_mass = self.friction[[i * k // n for i in range(n)]], self.added_mass[[i * k // n for i in range(n)]]
        self.base = base
        self.datas = [mujoco.MjData(base) for _ in range(max(1, threads))]
        self.pool = mj_rollout.Rollout(nthread=threads if threads > 1 else 0)
        self.qpos0 = base.qpos0.copy()

        # Buffers.
        self.state = np.zeros((n, self.nstate))
        self.warm = np.zeros((n, nv))
        self.ctrl = np.zeros((n, DECIMATION, base.nu))
        self.out_state = np.zeros((n, DECIMATION, self.nstate))
        self.out_sens = np.zeros((n, DECIMATION, self.nsens))
        self.actions = np.zeros((n, 12), np.float32)
        self.last_actions = np.zeros((n, 12), np.float32)
        self.last_dof_vel = np.zeros((n, 12))
        self.command = np.zeros((n, 4))  # vx, vy, yaw rate, heading target
        self.air_time = np.zeros((n, 2))
        self.last_contact = np.zeros((n, 2), bool)
        self.episode_step = np.zeros(n, np.int64)
        self.common_step = 0
        self.fault_resets = 0
        self.timers = dict(physics=0.0, python=0.0)
        self.reset(np.arange(n))
        self.obs, self.critic_obs = self.observations()

    # --- episodes
    def resample_commands(self, ids):
        k = len(ids)
        vx = self.rng.uniform(-1.0, 1.0, k)
        vy = self.rng.uniform(-1.0, 1.0, k)
        hd = self.rng.uniform(-np.pi, np.pi, k)
        keep = np.sqrt(vx * vx + vy * vy) > 0.2
        self.command[ids, 0] = vx * keep
        self.command[ids, 1] = vy * keep
        self.command[ids, 2] = 0.0
        self.command[ids, 3] = hd

    def reset(self, ids):
        k = len(ids)
        if k == 0:
            return
        qpos = np.tile(self.qpos0, (k, 1))
        qpos[:, 0:7] = [0.0, 0.0, SPAWN_Z, 1.0, 0.0, 0.0, 0.0]
        qpos[:, self.qadr] = Q0 * self.rng.uniform(0.5, 1.5, (k, 12))
        qvel = np.zeros((k, self.nv))
        qvel[:, :6] = self.rng.uniform(-0.5, 0.5, (k, 6))
        self.state[ids, 0] = 0.0
        self.state[ids, self.QP] = qpos
        self.state[ids, self.QV] = qvel
        self.warm[ids] = 0.0
        self.actions[ids] = 0.0
        self.last_actions[ids] = 0.0
        self.last_dof_vel[ids] = 0.0
        self.air_time[ids] = 0.0
        self.last_contact[ids] = False
        self.episode_step[ids] = 0
        self.resample_commands(ids)

    # --- observations
    def observations(self):
        n, s = self.n, self.state
        qpos, qvel = s[:, self.QP], s[:, self.QV]
        quat = qpos[:, 3:7]
        lin_vel = rotate_inverse(quat, qvel[:, 0:3])
        ang_vel = qvel[:, 3:6]  # free-joint angular velocity is in the body frame
        grav = rotate_inverse(quat, np.broadcast_to([0.0, 0.0, -1.0], (n, 3)))
        phase = np.mod(self.episode_step * POLICY_DT, GAIT_PERIOD) / GAIT_PERIOD
        clean = np.empty((n, NUM_OBS))
        clean[:, 0:3] = ang_vel * ANG_VEL_SCALE
        clean[:, 3:6] = grav
        clean[:, 6:9] = self.command[:, :3] * CMD_SCALE
        clean[:, 9:21] = qpos[:, self.qadr] - Q0
        clean[:, 21:33] = qvel[:, self.vadr] * DOF_VEL_SCALE
        clean[:, 33:45] = self.actions
        clean[:, 45] = np.sin(2 * np.pi * phase)
        clean[:, 46] = np.cos(2 * np.pi * phase)
        critic = np.empty((n, NUM_CRITIC_OBS), np.float32)
        critic[:, 0:3] = np.clip(lin_vel * LIN_VEL_SCALE, -CLIP_OBS, CLIP_OBS)
        critic[:, 3:] = np.clip(clean, -CLIP_OBS, CLIP_OBS)
        if self.noise:
            amp = np.zeros(NUM_OBS)
            amp[0:3] = NOISE["ang_vel"] * ANG_VEL_SCALE
            amp[3:6] = NOISE["gravity"]
            amp[9:21] = NOISE["dof_pos"]
            amp[21:33] = NOISE["dof_vel"] * DOF_VEL_SCALE
            clean = clean + amp * self.rng.uniform(-1.0, 1.0, (n, NUM_OBS))
        actor = np.clip(clean, -CLIP_OBS, CLIP_OBS).astype(np.float32)
        return actor, critic

    # --- one policy step
    def step(self, actions):
        t0 = time.perf_counter()
        n = self.n
        self.common_step += 1
        finite_action = np.all(np.isfinite(actions), axis=1)
        self.actions[:] = np.clip(np.nan_to_num(actions), -CLIP_ACT, CLIP_ACT)
        target = Q0 + ACTION_SCALE * self.actions.astype(np.float64)
        self.ctrl[:] = target[:, None, :]
        warm = self.warm if self.warmstart_mode == "fd" else None
        time0 = self.state[:, 0].copy()
        t1 = time.perf_counter()
        self.pool.rollout(
            self.models, self.datas, self.state, self.ctrl, skip_checks=True, nstep=DECIMATION,
            initial_warmstart=warm, state=self.out_state, sensordata=self.out_sens,
        )
        t2 = time.perf_counter()
        self.state[:] = self.out_state[:, -1]
        if self.warmstart_mode == "fd":
            self.warm[:] = (self.out_state[:, -1, self.QV] - self.out_state[:, -2, self.QV]) / DT
        sens = self.out_sens[:, -1]
        advanced = np.abs(self.state[:, 0] - (time0 + DECIMATION * DT)) < 1e-9
        fault = ~(finite_action & advanced & np.all(np.isfinite(self.state), axis=1) & np.all(np.isfinite(sens), axis=1))
        if fault.any():  # keep the numbers below finite; these robots are reset at the end
            self.state[fault] = np.nan_to_num(self.state[fault])
            sens = np.where(fault[:, None], 0.0, sens)
        self.episode_step += 1

        qpos, qvel = self.state[:, self.QP], self.state[:, self.QV]
        quat = qpos[:, 3:7]
        lin_vel = rotate_inverse(quat, qvel[:, 0:3])
        ang_vel = qvel[:, 3:6].copy()
        grav = rotate_inverse(quat, np.broadcast_to([0.0, 0.0, -1.0], (n, 3)))
        base_z = qpos[:, 2].copy()
        roll, pitch = roll_pitch(quat)

        # Commands (resample every 10 s, heading controller) and pushes, after the physics.
        resample = np.nonzero(self.episode_step % RESAMPLE_STEPS == 0)[0]
        if len(resample):
            self.resample_commands(resample)
        self.command[:, 2] = np.clip(0.5 * wrap_to_pi(self.command[:, 3] - heading(quat)), -1.0, 1.0)
        if self.pushes and self.common_step % PUSH_STEPS == 0:
            self.state[:, self.QV.start:self.QV.start + 2] = self.rng.uniform(-MAX_PUSH, MAX_PUSH, (n, 2))

        # Measurements (the last physics step's forward pass).
        foot_f = np.stack([-sens[:, s] for s in self.s_feet_f], 1)  # (n, 2, 3) force on the foot
        foot_v = np.stack([sens[:, s] for s in self.s_foot_vel], 1)
        foot_z = np.stack([sens[:, s][:, 2] for s in self.s_foot_pos], 1)
        trunk = np.stack([np.linalg.norm(sens[:, s], axis=1) for s in self.s_trunk_f], 1).max(1) > 1.0
        collisions = (np.stack([np.linalg.norm(sens[:, s], axis=1) for s in self.s_pen_f], 1) > 0.1).sum(1)
        tau = sens[:, self.s_tau]
        dof_pos, dof_vel = qpos[:, self.qadr], qvel[:, self.vadr]
        phase = np.mod(self.episode_step * POLICY_DT, GAIT_PERIOD) / GAIT_PERIOD
        stance = np.stack([phase, np.mod(phase + GAIT_OFFSET, 1.0)], 1) < STANCE
        contact_z = foot_f[:, :, 2] > 1.0
        contact_norm = np.linalg.norm(foot_f, axis=2) > 1.0
        cmd_norm = np.sqrt(self.command[:, 0] ** 2 + self.command[:, 1] ** 2)
        # legged_gym's air time (contact filtered with the previous step's).
        filt = contact_z | self.last_contact
        first = (self.air_time > 0.0) & filt
        self.air_time += POLICY_DT
        air_rew = np.sum((self.air_time - 0.5) * first, 1) * (cmd_norm > 0.1)
        self.air_time *= ~filt
        self.last_contact = contact_z

        act64, last64 = self.actions.astype(np.float64), self.last_actions.astype(np.float64)
        terms = dict(
            tracking_lin_vel=np.exp(-np.sum((self.command[:, :2] - lin_vel[:, :2]) ** 2, 1) / SIGMA),
            tracking_ang_vel=np.exp(-((self.command[:, 2] - ang_vel[:, 2]) ** 2) / SIGMA),
            lin_vel_z=lin_vel[:, 2] ** 2,
            ang_vel_xy=np.sum(ang_vel[:, :2] ** 2, 1),
            orientation=np.sum(grav[:, :2] ** 2, 1),
            base_height=(base_z - BASE_TARGET) ** 2,
            dof_acc=np.sum(((self.last_dof_vel - dof_vel) / POLICY_DT) ** 2, 1),
            dof_vel=np.sum(dof_vel**2, 1),
            action_rate=np.sum((last64 - act64) ** 2, 1),
            dof_pos_limits=np.sum(np.maximum(self.soft_lo - dof_pos, 0) + np.maximum(dof_pos - self.soft_hi, 0), 1),
            alive=np.ones(n),
            hip_pos=np.sum(dof_pos[:, [1, 2, 7, 8]] ** 2, 1),
            contact_no_vel=np.sum(np.sum(foot_v**2, 2) * contact_norm, 1),
            feet_swing_height=np.sum((foot_z - SWING_TARGET) ** 2 * ~contact_norm, 1),
            contact=np.sum(contact_z == stance, 1).astype(np.float64),
            feet_air_time=air_rew,
            collision=collisions.astype(np.float64),
            torques=np.sum(tau**2, 1),
        )
        reward = np.zeros(n)
        for k, v in terms.items():
            reward += SCALES[k] * POLICY_DT * v
        reward = np.maximum(reward, 0.0)
        self.last_terms = terms

        terminated = trunk | (np.abs(pitch) > 1.0) | (np.abs(roll) > 0.8)
        self.last_causes = (trunk, np.abs(pitch) > 1.0, np.abs(roll) > 0.8)
        time_out = ~terminated & (self.episode_step >= EPISODE_STEPS)
        self.last_actions[:] = self.actions
        self.last_dof_vel[:] = dof_vel
        terminated |= fault
        time_out &= ~fault
        reward[fault] = 0.0
        self.fault_resets += int(fault.sum())
        done = terminated | time_out
        self.reset(np.nonzero(done)[0])
        self.obs, self.critic_obs = self.observations()
        t3 = time.perf_counter()
        self.timers["physics"] += t2 - t1
        self.timers["python"] += (t1 - t0) + (t3 - t2)
        return reward.astype(np.float32), done, time_out, terminated


# ----------------------------------------------------------------------------- rsl_rl wrapper
class RslG1VecEnv(VecEnv):
    """rsl_rl 5.5.1 VecEnv over G1BatchEnv: TensorDict observations with groups "policy" (47) and
    "critic" (50); step returns (obs, rewards, dones, extras) with extras["time_outs"]."""

    def __init__(self, env: G1BatchEnv):
        self.env = env
        self.num_envs = env.n
        self.num_actions = NUM_ACTIONS
        self.max_episode_length = EPISODE_STEPS
        self.device = "cpu"
        self.cfg = {"task": "afrl G1 12-DoF plane (python reference)", "robots": env.n}

    @property
    def episode_length_buf(self):
        return torch.from_numpy(self.env.episode_step)

    @episode_length_buf.setter
    def episode_length_buf(self, value):
        self.env.episode_step[:] = value.cpu().numpy()

    def _obs(self):
        # Fresh arrays every step: rsl_rl keeps the previous TensorDict until it is stored.
        return TensorDict(
            {"policy": torch.from_numpy(self.env.obs), "critic": torch.from_numpy(self.env.critic_obs)},
            batch_size=[self.num_envs],
        )

    def get_observations(self):
        return self._obs()

    def step(self, actions):
        a = actions.detach().cpu().numpy()
        rew, done, time_out, _ = self.env.step(a)
        extras = {"time_outs": torch.from_numpy(time_out.astype(np.float32))}
        return self._obs(), torch.from_numpy(rew), torch.from_numpy(done.astype(np.int64)), extras


class TimingLogger(Logger):
    """rsl_rl's Logger with no writer: keeps its reward/length bookkeeping and records the
    collect_time / learn_time that OnPolicyRunner.learn passes to log()."""

    def __init__(self, *a, verbose=False, **kw):
        super().__init__(*a, **kw)
        self.verbose = verbose
        self.times = []  # (collect, learn) per iteration
        self.rewards, self.lengths = [], []

    def init_logging_writer(self):
        self.writer = None

    def process_env_step(self, rewards, dones, extras, intrinsic_rewards=None):
        # The same bookkeeping as rsl_rl's Logger.process_env_step does with a writer.
        self.cur_reward_sum += rewards
        self.cur_episode_length += 1
        new_ids = (dones > 0).nonzero(as_tuple=False)
        self.rewbuffer.extend(self.cur_reward_sum[new_ids][:, 0].cpu().numpy().tolist())
        self.lenbuffer.extend(self.cur_episode_length[new_ids][:, 0].cpu().numpy().tolist())
        self.cur_reward_sum[new_ids] = 0
        self.cur_episode_length[new_ids] = 0

    def log(self, it, start_it, total_it, collect_time, learn_time, loss_dict, learning_rate, action_std, rnd_weight, **kw):
        self.times.append((collect_time, learn_time))
        r = float(np.mean(self.rewbuffer)) if self.rewbuffer else float("nan")
        length = float(np.mean(self.lenbuffer)) if self.lenbuffer else float("nan")
        self.rewards.append(r)
        self.lengths.append(length)
        if self.verbose:
            print(
                f"it {it + 1}/{total_it}: collection {collect_time:.3f} s, update {learn_time:.3f} s, "
                f"mean reward {r:.3f}, mean episode length {length:.1f}, lr {learning_rate:.2e}, "
                f"std {action_std.mean().item():.3f}",
                file=sys.stderr,
            )


def train_cfg(steps):
    """OnPolicyRunner's train_cfg in rsl_rl 5.5.1, with the settings of tools/rsl_rl_update_bench.py."""
    rnn = dict(hidden_dims=[32], activation="elu", obs_normalization=False, rnn_type="lstm", rnn_hidden_dim=64, rnn_num_layers=1)
    return {
        "num_steps_per_env": steps,
        "save_interval": 10**9,
        "check_for_nan": True,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "actor": {
            "class_name": "RNNModel",
            # "scalar": the std itself is learned (not its log), like afrl and rsl_rl v1.0.2.
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.8, "std_type": "scalar"},
            **rnn,
        },
        "critic": {"class_name": "RNNModel", "distribution_cfg": None, **rnn},
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": 5,
            "num_mini_batches": 4,
            "clip_param": 0.2,
            "gamma": 0.99,
            "lam": 0.95,
            "value_loss_coef": 1.0,
            "entropy_coef": 0.01,
            "learning_rate": 1e-3,
            "max_grad_norm": 1.0,
            "optimizer": "adam",
            "use_clipped_value_loss": True,
            "schedule": "adaptive",
            "desired_kl": 0.01,
            "normalize_advantage_per_mini_batch": False,
        },
    }


# ----------------------------------------------------------------------------- self test
def selftest(a, xml):
    """Correctness checks of the env (no learning)."""
    out = {}
    worst, hit = servo_equivalence(xml)
    out["servo_equivalence_max_abs_diff"] = worst
    out["servo_equivalence_hit_effort_limit"] = hit

    # 1. Sensor-derived quantities vs a plain per-robot MuJoCo loop (motor model + explicit PD,
    #    contact forces summed from d.contact as afrl does) on the same randomized robots.
    n = a.robots
    env = G1BatchEnv(n, a.threads, a.seed, xml, noise=False, pushes=False)
    motor_base = mujoco.MjModel.from_xml_string(with_sensors(xml))
    pelvis = motor_base.body("pelvis").id
    rng = np.random.default_rng(a.seed + 1)
    worst_state = worst_force = worst_pos = worst_vel = worst_tau = 0.0
    for r in range(min(n, 4)):
        m = copy.deepcopy(motor_base)
        m.geom_friction[m.geom_bodyid != 0, 0] = env.models[r].geom_friction[m.geom_bodyid != 0, 0]
        m.pair_friction[:] = env.models[r].pair_friction
        m.body_mass[pelvis] = env.models[r].body_mass[pelvis]
        d = mujoco.MjData(m)
        mujoco.mj_setConst(m, d)
        mujoco.mj_setState(m, d, env.state[r], mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
        for k in range(30):
            act = rng.normal(0, 0.5, 12).astype(np.float32)
            acts = np.zeros((n, 12), np.float32)
            acts[r] = act
            env.episode_step[:] = 1  # keep robots alive for the comparison (no resampling/time-out)
            target = Q0 + ACTION_SCALE * act.astype(np.float64)
            for _ in range(DECIMATION):
                tau = np.clip(KP * (target - d.qpos[env.qadr]) - KD * d.qvel[env.vadr], -EFFORT, EFFORT)
                d.ctrl[:] = tau
                mujoco.mj_step(m, d)
            _, done, _, _ = env.step(acts)
            if done[r]:
                break
            fb = np.zeros((m.nbody, 3))
            for i in range(d.ncon):
                c = d.contact[i]
                b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
                f6 = np.zeros(6)
                mujoco.mj_contactForce(m, d, i, f6)
                fw = c.frame.reshape(3, 3).T @ f6[:3]
                if b1 == 0 and b2 != 0:
                    fb[b2] += fw
                elif b2 == 0 and b1 != 0:
                    fb[b1] -= fw
            sens = env.out_sens[r, -1]
            feet = [m.body(b).id for b in FEET]
            for j, b in enumerate(feet):
                worst_force = max(worst_force, np.abs(-sens[env.s_feet_f[j]] - fb[b]).max())
                worst_pos = max(worst_pos, np.abs(sens[env.s_foot_pos[j]] - d.xpos[b]).max())
                v6 = np.zeros(6)
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v6, 0)
                worst_vel = max(worst_vel, np.abs(sens[env.s_foot_vel[j]] - v6[3:]).max())
            worst_force = max(worst_force, np.abs(-sens[env.s_trunk_f[0]] - fb[pelvis]).max())
            worst_tau = max(worst_tau, np.abs(sens[env.s_tau] - tau).max())
            st = np.zeros(env.nstate)
            mujoco.mj_getState(m, d, st, mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
            worst_state = max(worst_state, np.abs(st - env.state[r]).max())
    out["vs_plain_mujoco_max_abs_diff"] = dict(state=worst_state, contact_force=worst_force, foot_pos=worst_pos, foot_vel=worst_vel, torque=worst_tau)

    # 2. Zero actions, no noise/pushes: the default pose stands for a while, then falls; falls end
    #    episodes; rewards stay finite.
    env = G1BatchEnv(n, a.threads, a.seed, xml, noise=False, pushes=False)
    zero = np.zeros((n, 12), np.float32)
    first_done = np.full(n, -1)
    heights, rewards = [], []
    causes = np.zeros(3, np.int64)
    for k in range(1, 301):
        rew, done, tout, term = env.step(zero)
        rewards.append(rew)
        newly = done & (first_done < 0)
        first_done[newly] = k
        causes += [int((c & newly).sum()) for c in env.last_causes]
        heights.append(env.state[:, 1 + 2].copy())
        if k <= 10:
            out.setdefault("zero_action_terms_step1", {k2: float(np.mean(v)) for k2, v in env.last_terms.items()})
    heights, rewards = np.array(heights), np.array(rewards)
    alive_h = [float(np.median(heights[i])) for i in (0, 9, 24, 49)]
    out["zero_action"] = dict(
        median_base_height_at_steps_1_10_25_50=alive_h,
        first_episode_end_step_min_median_max=[int(first_done.min()), int(np.median(first_done)), int(first_done.max())],
        robots_ended_within_300_steps=int((first_done > 0).sum()),
        first_end_by_trunk_contact_pitch_roll=causes.tolist(),
        reward_finite=bool(np.all(np.isfinite(rewards))),
        reward_mean_first_10=float(rewards[:10].mean()),
        reward_min_max=[float(rewards.min()), float(rewards.max())],
        fault_resets=env.fault_resets,
    )
    # 3. Random actions with noise, pushes: finite, observations shaped right.
    #    Episodes start at step 990, so that the ones standing at step 1000 time out.
    env = G1BatchEnv(n, a.threads, a.seed, xml)
    env.episode_step[:] = EPISODE_STEPS - 10
    ends = timeouts = 0
    timeout_steps_ok = True
    for k in range(260):
        before = env.episode_step.copy()
        rew, done, tout, term = env.step(np.random.default_rng(k).normal(0, 0.3, (n, 12)).astype(np.float32))
        assert np.all(np.isfinite(rew)) and np.all(np.isfinite(env.obs)) and np.all(np.isfinite(env.critic_obs))
        ends += int(done.sum())
        timeouts += int(tout.sum())
        timeout_steps_ok &= bool(np.all(before[tout] + 1 == EPISODE_STEPS) and np.all(env.episode_step[done] == 0))
    out["random_actions_260_steps"] = dict(
        episode_ends=ends, time_outs=timeouts, time_outs_exactly_at_step_1000_and_reset=timeout_steps_ok,
        fault_resets=env.fault_resets, obs_shape=list(env.obs.shape), critic_obs_shape=list(env.critic_obs.shape),
    )
    print(json.dumps(out, indent=1))


# ----------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--threads", type=int, default=2, help="rollout threads, torch.set_num_threads, OMP_NUM_THREADS")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--xml", help="afrl's G1 MJCF (default: written by target/release/afrl model)")
    ap.add_argument("--buckets", type=int, default=0, help="K > 0: K randomized models, each shared by a block of robots (afrl's env.domain_rand.buckets); 0: one per robot")
    ap.add_argument("--warmstart", choices=["fd", "none"], default="fd", help="solver warm start passed to rollout")
    ap.add_argument("--json", action="store_true", help="print one JSON line at the end")
    ap.add_argument("--verbose", action="store_true", help="one line per iteration on stderr")
    ap.add_argument("--selftest", action="store_true", help="env correctness checks instead of training")
    a = ap.parse_args()
    if a.robots % 4:
        ap.error("--robots must be a multiple of num_mini_batches (4)")
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    xml = afrl_xml(a.xml)
    if a.selftest:
        selftest(a, xml)
        return

    worst, _ = servo_equivalence(xml)
    t_build = time.perf_counter()
    env = RslG1VecEnv(G1BatchEnv(a.robots, a.threads, a.seed, xml, warmstart=a.warmstart, buckets=a.buckets))
    build_seconds = time.perf_counter() - t_build
    cfg = train_cfg(a.steps)
    import contextlib, io

    with contextlib.redirect_stdout(io.StringIO() if a.json else sys.stdout):
        runner = OnPolicyRunner(env, cfg, log_dir=None, device="cpu")
    lg = runner.logger
    runner.logger = TimingLogger(
        log_dir=None, cfg=lg.cfg, env_cfg=lg.env_cfg, num_envs=lg.num_envs, is_distributed=False,
        gpu_world_size=1, gpu_global_rank=0, device="cpu", verbose=a.verbose,
    )
    env.env.timers = dict(physics=0.0, python=0.0)
    per_it_env = []
    orig_log = runner.logger.log

    def log_with_env_times(*args, **kw):
        per_it_env.append(dict(env.env.timers))
        env.env.timers.update(physics=0.0, python=0.0)
        orig_log(*args, **kw)

    runner.logger.log = log_with_env_times
    t0 = time.perf_counter()
    runner.learn(a.iterations)
    total = time.perf_counter() - t0

    times = np.array(runner.logger.times)
    rest = times[1:] if len(times) > 1 else times
    phys = np.array([e["physics"] for e in per_it_env])
    pyt = np.array([e["python"] for e in per_it_env])
    sl = slice(1, None) if len(times) > 1 else slice(None)
    r = {
        "impl": f"python-rsl_rl-{version('rsl-rl-lib')}+mujoco-{mujoco.__version__}-rollout",
        "robots": a.robots,
        "steps": a.steps,
        "iterations": a.iterations,
        "threads": a.threads,
        "collection_seconds_mean": float(rest[:, 0].mean()),
        "update_seconds_mean": float(rest[:, 1].mean()),
        "iteration_seconds_mean": float(rest.sum(1).mean()),
        "total_seconds": total,
        "collection_seconds_total": float(times[:, 0].sum()),
        "update_seconds_total": float(times[:, 1].sum()),
        "first_iteration_seconds": float(times[0].sum()),
        "env_physics_seconds_mean": float(phys[sl].mean()),
        "env_numpy_seconds_mean": float(pyt[sl].mean()),
        "build_seconds": build_seconds,
        "mean_reward_last": runner.logger.rewards[-1],
        "mean_episode_length_last": runner.logger.lengths[-1],
        "fault_resets": env.env.fault_resets,
        "warmstart": a.warmstart,
        "buckets": a.buckets,
        "servo_equivalence_max_abs_diff": worst,
        "timing_source": "rsl_rl OnPolicyRunner.learn collect_time/learn_time (Logger.log); means over iterations 2..N",
        "torch": torch.__version__,
        "mujoco": mujoco.__version__,
        "rsl_rl": version("rsl-rl-lib"),
    }
    if a.json:
        print(json.dumps(r))
    else:
        print(
            f"{r['impl']}: {a.robots} robots x {a.steps} steps, {a.threads} threads, {a.iterations} iterations: "
            f"collection {r['collection_seconds_mean']:.3f} s (physics {r['env_physics_seconds_mean']:.3f} s, "
            f"env numpy {r['env_numpy_seconds_mean']:.3f} s), update {r['update_seconds_mean']:.3f} s, "
            f"iteration {r['iteration_seconds_mean']:.3f} s (means over 2..N); total {total:.1f} s; "
            f"mean reward {r['mean_reward_last']:.3f}, mean episode length {r['mean_episode_length_last']:.1f}"
        )


if __name__ == "__main__":
    main()
