//! One simulated G1: its MuJoCo model and data, and the per-robot state the task needs between
//! policy steps (commands, previous action, gait clock, air time, episode sums, RNG).

use crate::config::{CurriculumMode, EnvConfig, TerminationRule};
use crate::ground::{Ground, SlabSlots, Window, WindowBody};
use crate::math::{self, Quat};
use crate::mj::{self, Data, RobotModel};
use crate::model::{DEFAULT_POSE, NUM_DOF};
use crate::obs::{self, ANG_VEL_SCALE, COMMAND_SCALE, DOF_VEL_SCALE, LIN_VEL_SCALE};
use crate::rewards::{self, AirTime, RewardInputs, NUM_TERMS};
use mujoco_rs::prelude::MjModel;
use rand::Rng;
use rand_pcg::Pcg64;

pub use crate::obs::{NUM_CRITIC_OBS, NUM_OBS};
pub const NUM_ACTIONS: usize = NUM_DOF;

/// MuJoCo warnings that mean the state blew up.
const INSTABILITY_WARNINGS: [usize; 4] = {
    use mujoco_rs::mujoco_c::mjtWarning::*;
    [mjWARN_BADQPOS as usize, mjWARN_BADQVEL as usize, mjWARN_BADQACC as usize, mjWARN_BADCTRL as usize]
};

/// What a snapshot keeps of MuJoCo's state: everything the integrator reads.
const INTEGRATION_STATE: u32 = mujoco_rs::mujoco_c::mjtState::mjSTATE_INTEGRATION as u32;

/// The random streams a robot draws from.
pub(crate) enum Stream {
    /// Everything during its episodes: randomization, resets, commands, pushes, noise.
    Robot,
    /// Its terrain row at construction (a stream of its own, so the row does not shift the rest).
    InitialLevel,
    /// The randomization of a bucket of robots (`domain_rand.buckets`), by bucket index.
    Bucket,
    /// A robot's draws after its env was reseeded (`VecEnv::reseed`).
    Reseed,
}

/// One PCG stream per robot and purpose, from the env seed and the robot's global index: what
/// a robot draws does not depend on threads or on how the population is split over processes.
pub(crate) fn robot_stream(seed: u64, index: usize, stream: Stream) -> Pcg64 {
    let key: u128 = match stream {
        Stream::Robot => 0xcafe_f00d_d15e_a5e5,
        Stream::InitialLevel => 0x1e7e_1000_5eed_0001,
        Stream::Bucket => 0xb0c4_e7ed_4a2d_0001,
        Stream::Reseed => 0x5eed_f0e4_0000_0001,
    };
    Pcg64::new(key ^ ((seed as u128) << 64), index as u128)
}

/// Indices into the MuJoCo model, shared by all robots (their models differ only in parameters).
#[derive(Clone, Debug)]
pub struct Layout {
    pub qadr: [usize; NUM_DOF],
    pub vadr: [usize; NUM_DOF],
    pub pelvis: usize,
    pub feet: [usize; 2],
    pub termination_bodies: Vec<usize>,
    pub penalized_bodies: Vec<usize>,
    /// Body of each geom, with the ground's bodies (world, terrain window, slabs) written as 0.
    pub geom_body: Vec<usize>,
    pub nbody: usize,
    pub soft_limits: [[f64; 2]; NUM_DOF],
    /// The heightfield window, when the ground is a terrain.
    pub terrain_window: Option<WindowBody>,
    /// The box geoms that carry stair slabs (`terrain.stairs = "boxes"`).
    pub slab_slots: Option<SlabSlots>,
}

impl Layout {
    pub fn new(m: &MjModel, soft_fraction: f64) -> Result<Self, mj::MjError> {
        use crate::model::*;
        let mv = mj::ModelView(m);
        let window = WindowBody::find(m);
        let slab_slots = SlabSlots::find(m);
        let ground_body = |b: usize| Some(b) == window.map(|w| w.body) || slab_slots.as_ref().is_some_and(|s| s.body.contains(&b));
        let mut qadr = [0; NUM_DOF];
        let mut vadr = [0; NUM_DOF];
        let mut soft_limits = [[0.0; 2]; NUM_DOF];
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            let j = mj::name2id(m, mj::OBJ_JOINT, name)?;
            qadr[i] = mv.jnt_qposadr()[j] as usize;
            vadr[i] = mv.jnt_dofadr()[j] as usize;
            let (lo, hi) = (mv.jnt_range()[2 * j], mv.jnt_range()[2 * j + 1]);
            let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * soft_fraction);
            soft_limits[i] = [mid - half, mid + half];
        }
        let body = |n: &str| mj::name2id(m, mj::OBJ_BODY, n);
        let mut penalized = Vec::new();
        for n in PENALIZED_BODIES.iter().chain(PENALIZED_KNEES.iter()) {
            penalized.push(body(n)?);
        }
        Ok(Self {
            qadr,
            vadr,
            pelvis: body("pelvis")?,
            feet: [body(FOOT_BODIES[0])?, body(FOOT_BODIES[1])?],
            termination_bodies: TERMINATION_BODIES.iter().map(|n| body(n)).collect::<Result<_, _>>()?,
            penalized_bodies: penalized,
            geom_body: mv.geom_bodyid().iter().map(|&b| if ground_body(b as usize) { 0 } else { b as usize }).collect(),
            nbody: mv.body_mass().len(),
            soft_limits,
            terrain_window: window,
            slab_slots,
        })
    }
}

/// What every robot reads and no robot writes: owned by the env, shared by all robots.
pub struct Task {
    pub cfg: EnvConfig,
    pub layout: Layout,
    pub ground: Ground,
    /// Row every robot uses under the linear curriculum.
    pub linear_level: usize,
    /// Height-scan points in the base's yaw frame.
    pub scan_points: Vec<[f64; 2]>,
    /// Current reward scales (may be changed at run time, e.g. by the terrain controller).
    pub scales: [f64; NUM_TERMS],
    /// Terms that the penalty multiplier scales.
    pub multiplied: [bool; NUM_TERMS],
    /// Fixed command (vx, vy, wz) instead of sampled ones, e.g. for `afrl play`.
    pub fixed_command: Option<[f64; 3]>,
}

impl Task {
    pub fn context(&self, push_now: bool) -> StepContext<'_> {
        StepContext { task: self, push_now }
    }
}

/// What the environment passes to every robot for one step.
pub struct StepContext<'a> {
    pub task: &'a Task,
    pub push_now: bool,
}

impl std::ops::Deref for StepContext<'_> {
    type Target = Task;
    fn deref(&self) -> &Task {
        self.task
    }
}

/// A finished episode of one robot.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    pub robot: usize,
    pub length: u32,
    pub total_reward: f64,
    /// Sum over the episode of each term's contribution to the reward (scaled, multiplied).
    pub term_sums: [f64; NUM_TERMS],
    pub time_out: bool,
    /// The paper's fall criterion fired at some step of the episode.
    pub fell: bool,
    /// Steps whose total was below zero and clipped to zero (`rewards.only_positive`).
    pub clipped_steps: u32,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct StepOutcome {
    pub reward: f32,
    pub done: bool,
    pub time_out: bool,
    /// The paper's fall criterion holds at this step.
    pub fell: bool,
    /// The state became non-finite or MuJoCo flagged instability; the robot was reset.
    pub fault: bool,
}

/// A copy of `base` with one draw's randomization applied, to be shared by every robot with
/// that draw. Built as a robot's own model is (`apply_randomization` on fresh data), so sharing
/// it changes no number.
pub fn randomized_model(base: &MjModel, cfg: &EnvConfig, layout: &Layout, draw: (f64, f64)) -> MjModel {
    let nominal_pelvis_mass = mj::ModelView(base).body_mass()[layout.pelvis];
    let mut data = Data::new(base.clone().into());
    apply_randomization(&mut data, layout, cfg.contact_friction(draw.0), nominal_pelvis_mass + draw.1);
    let RobotModel::Own(m) = data.swap_model(base.clone().into()) else { unreachable!("built as an own model") };
    *m
}

/// Contact friction of every robot geom (robot geoms have contact priority, so on terrain this
/// is the friction of their contacts) and of every explicit contact pair (on the plane each
/// robot geom meets the floor through one, which carries its own friction), and the pelvis
/// mass, in the robot's own model.
fn apply_randomization(data: &mut Data, layout: &Layout, friction: f64, pelvis_mass: f64) {
    let model = unsafe { data.model_mut() };
    let fr = mj::geom_friction_mut(model);
    for (g, &b) in layout.geom_body.iter().enumerate() {
        if b != 0 {
            fr[3 * g] = friction;
        }
    }
    for pair in mj::pair_friction_mut(model).chunks_exact_mut(5) {
        pair[..2].fill(friction);
    }
    mj::body_mass_mut(model)[layout.pelvis] = pelvis_mass;
    unsafe {
        let m: *mut mujoco_rs::mujoco_c::mjModel = data.model_mut().ffi_mut();
        mujoco_rs::mujoco_c::mj_setConst(m, data.ffi_mut());
    }
}

/// What a robot carries from one policy step to the next besides its MuJoCo state. It is all
/// of the robot's bookkeeping, so a snapshot is this plus the MuJoCo state and nothing is
/// copied field by field.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    pub rng: Pcg64,
    /// vx, vy, yaw rate, heading target.
    pub command: [f64; 4],
    pub actions: [f32; NUM_ACTIONS],
    pub last_actions: [f32; NUM_ACTIONS],
    pub last_dof_vel: [f64; NUM_DOF],
    pub torques: [f64; NUM_DOF],
    pub air_time: AirTime,
    pub episode_step: u32,
    pub episode_sums: [f64; NUM_TERMS],
    pub episode_return: f64,
    pub episode_fell: bool,
    /// Steps of this episode whose total the clip at zero raised (absent in older snapshots).
    #[serde(default)]
    pub episode_clipped_steps: u32,
    pub penalty_multiplier: f32,
    pub friction: f64,
    pub added_mass: f64,
    warnings_seen: [i32; 4],
    /// Spawn point of the current episode (world; z is the ground height there).
    pub origin: [f64; 3],
    /// Terrain grid row (difficulty) and column (kind) of this robot.
    pub level: usize,
    pub col: usize,
    window: Window,
    /// The grid sample whose surrounding slabs the robot's box geoms carry (boxes stairs only;
    /// absent in snapshots written before they existed).
    #[serde(default)]
    pub(crate) slabs: Window,
    /// This robot's own reward scales (e.g. the terrain controller's, from the tile it is on);
    /// None: the task's scales. (Absent in snapshots written before they existed.)
    #[serde(default)]
    pub own_scales: Option<Box<[f64; NUM_TERMS]>>,
}

/// A robot as saved: its state and MuJoCo's integration state.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RobotSnapshot {
    pub(crate) state: RobotState,
    pub(crate) mujoco_state: Vec<f64>,
}

/// Session 4's snapshots held each robot's state fields and `mujoco_state` side by side in one
/// JSON object; `RobotState` reads that object (ignoring `mujoco_state`), and this reads the
/// MuJoCo state from it.
#[derive(serde::Deserialize)]
pub(crate) struct LegacyMujocoState {
    pub(crate) mujoco_state: Vec<f64>,
}

/// Base state in the quantities the observation and rewards use.
#[derive(Clone, Copy, Debug, Default)]
pub struct BaseState {
    pub pos: [f64; 3],
    pub quat: Quat,
    /// World-frame linear velocity.
    pub lin_vel_world: [f64; 3],
    pub lin_vel: [f64; 3],
    pub ang_vel: [f64; 3],
    pub gravity: [f64; 3],
}

/// The state a policy step's reward and termination read, measured once after the physics.
struct Measurements {
    dof_pos: [f64; NUM_DOF],
    dof_vel: [f64; NUM_DOF],
    foot_force: [[f64; 3]; 2],
    foot_vel: [[f64; 3]; 2],
    foot_height: [f64; 2],
    /// Base height over the ground under it (m).
    base_height: f64,
    stance: [bool; 2],
    air_time_reward: f64,
    collisions: usize,
    trunk_contact: bool,
}

pub struct Robot {
    pub index: usize,
    pub data: Data,
    pub state: RobotState,
    /// Net world-frame contact force on each foot at the last step.
    pub foot_force: [[f64; 3]; 2],
    pub outcome: StepOutcome,
    pub finished: Option<EpisodeRecord>,
    body_force: Vec<[f64; 3]>,
    /// Seconds this robot has spent in its physics steps (the PD law and `mj_step`, `decimation`
    /// times per policy step) since the env last took them (`VecEnv::take_physics_seconds`).
    pub(crate) physics_seconds: f64,
}

impl Robot {
    /// `rng` is the robot's stream, after `draw` (its friction and added mass) was taken from it
    /// or from its bucket's stream. An own model is randomized here; a shared one comes
    /// randomized (`randomized_model`).
    pub fn new(index: usize, model: RobotModel, ctx: &StepContext, rng: Pcg64, draw: (f64, f64), level: usize, col: usize) -> Self {
        let (cfg, layout) = (&ctx.cfg, &ctx.layout);
        let (friction, added_mass) = draw;
        let shared = model.is_shared();
        let mut data = Data::new(model);
        if !shared {
            let nominal_pelvis_mass = mj::ModelView(data.model()).body_mass()[layout.pelvis];
            apply_randomization(&mut data, layout, cfg.contact_friction(friction), nominal_pelvis_mass + added_mass);
        }
        let state = RobotState {
            rng,
            command: [0.0; 4],
            actions: [0.0; NUM_ACTIONS],
            last_actions: [0.0; NUM_ACTIONS],
            last_dof_vel: [0.0; NUM_DOF],
            torques: [0.0; NUM_DOF],
            air_time: AirTime::default(),
            episode_step: 0,
            episode_sums: [0.0; NUM_TERMS],
            episode_return: 0.0,
            episode_fell: false,
            episode_clipped_steps: 0,
            penalty_multiplier: 1.0,
            friction,
            added_mass,
            warnings_seen: [0; 4],
            origin: [0.0; 3],
            level,
            col,
            window: Window::default(),
            slabs: Window::default(),
            own_scales: None,
        };
        let mut r = Self {
            index,
            data,
            state,
            foot_force: [[0.0; 3]; 2],
            outcome: StepOutcome::default(),
            finished: None,
            body_force: vec![[0.0; 3]; layout.nbody],
            physics_seconds: 0.0,
        };
        r.reset(ctx);
        r
    }

    pub fn window(&self) -> Window {
        self.state.window
    }

    /// Everything needed to continue this robot exactly (see `VecEnv::state`).
    pub fn snapshot(&self) -> RobotSnapshot {
        RobotSnapshot { state: self.state.clone(), mujoco_state: self.data.state(INTEGRATION_STATE).into_vec() }
    }

    /// `pristine` is the compiled model the robot was built from: the robot's model is rebuilt
    /// from it in the same order as at construction (randomization, then mj_setConst, then the
    /// terrain window), because mj_setConst's result depends on the model's state when it runs.
    /// `shared`: the shared model of the snapshot's randomization, when the env shares models.
    pub fn restore(&mut self, s: &RobotSnapshot, cfg: &EnvConfig, layout: &Layout, ground: &Ground, pristine: &MjModel, shared: Option<std::sync::Arc<MjModel>>) -> Result<(), String> {
        if s.mujoco_state.len() != self.data.model().state_size(INTEGRATION_STATE) {
            return Err(format!("robot {}: snapshot sizes do not match this model", self.index));
        }
        match shared {
            Some(m) => {
                self.data.swap_model(RobotModel::Shared(m));
                mj::reset(&mut self.data);
            }
            None => {
                let nominal_pelvis_mass = mj::ModelView(pristine).body_mass()[layout.pelvis];
                self.data.swap_model(pristine.clone().into());
                mj::reset(&mut self.data);
                apply_randomization(&mut self.data, layout, cfg.contact_friction(s.state.friction), nominal_pelvis_mass + s.state.added_mass);
            }
        }
        if let Some(g) = &layout.terrain_window {
            ground.write_window(&mut self.data, g, s.state.window);
        }
        if let Some(slots) = &layout.slab_slots {
            ground.write_slabs(&mut self.data, slots, s.state.slabs);
        }
        mj::reset(&mut self.data);
        self.data.set_state(&s.mujoco_state, INTEGRATION_STATE).map_err(|e| format!("robot {}: {e}", self.index))?;
        mj::forward(&mut self.data);
        self.state = s.state.clone();
        Ok(())
    }

    /// legged_gym's terrain curriculum, applied when an episode ends.
    fn update_level(&mut self, ctx: &StepContext) {
        let Some(t) = &ctx.ground.terrain else { return };
        let rows = t.rows;
        match ctx.cfg.terrain.curriculum {
            CurriculumMode::None => {}
            CurriculumMode::Linear => self.state.level = ctx.linear_level.min(rows - 1),
            CurriculumMode::Game => {
                let b = self.base_state();
                let dist = ((b.pos[0] - self.state.origin[0]).powi(2) + (b.pos[1] - self.state.origin[1]).powi(2)).sqrt();
                let tile = ctx.cfg.terrain.generator.tile_size;
                let cmd = (self.state.command[0].powi(2) + self.state.command[1].powi(2)).sqrt();
                if dist > tile / 2.0 {
                    self.state.level += 1;
                } else if dist < cmd * ctx.cfg.episode_length_s * 0.5 {
                    self.state.level = self.state.level.saturating_sub(1);
                }
                if self.state.level >= rows {
                    self.state.level = self.state.rng.random_range(0..rows);
                }
            }
        }
    }

    /// New episode: randomized initial state and a new command.
    pub fn reset(&mut self, ctx: &StepContext) {
        let (cfg, layout, fixed_command) = (&ctx.cfg, &ctx.layout, ctx.fixed_command);
        self.state.origin = match &ctx.ground.terrain {
            None => [0.0; 3],
            Some(t) => {
                let tile = t.tile(self.state.level.min(t.rows - 1), self.state.col.min(t.cols - 1));
                let nz = cfg.terrain.spawn_xy_noise;
                let (dx, dy) = if nz > 0.0 { (self.state.rng.random_range(-nz..=nz), self.state.rng.random_range(-nz..=nz)) } else { (0.0, 0.0) };
                let (x, y) = (tile.spawn[0] + dx, tile.spawn[1] + dy);
                [x, y, t.spawn_ground(x, y)]
            }
        };
        if let Some(g) = &layout.terrain_window {
            self.state.window = ctx.ground.window_for(self.state.origin[0], self.state.origin[1]);
            ctx.ground.write_window(&mut self.data, g, self.state.window);
        }
        if let Some(slots) = &layout.slab_slots {
            self.state.slabs = ctx.ground.window_for(self.state.origin[0], self.state.origin[1]);
            ctx.ground.write_slabs(&mut self.data, slots, self.state.slabs);
        }
        mj::reset(&mut self.data);
        let init = &cfg.init;
        let mut q = [0.0; NUM_DOF];
        for (i, qi) in q.iter_mut().enumerate() {
            let s = if init.joint_scale[0] < init.joint_scale[1] { self.state.rng.random_range(init.joint_scale[0]..init.joint_scale[1]) } else { init.joint_scale[0] };
            *qi = DEFAULT_POSE[i] * s;
        }
        let mut v0 = [0.0; 6];
        if init.base_velocity > 0.0 {
            for v in v0.iter_mut() {
                *v = self.state.rng.random_range(-init.base_velocity..init.base_velocity);
            }
        }
        {
            let mut w = mj::view_mut(&mut self.data);
            let qpos = w.qpos();
            qpos[0..7].copy_from_slice(&[self.state.origin[0], self.state.origin[1], self.state.origin[2] + init.spawn_height, 1.0, 0.0, 0.0, 0.0]);
            for i in 0..NUM_DOF {
                qpos[layout.qadr[i]] = q[i];
            }
            let qvel = w.qvel();
            qvel.fill(0.0);
            qvel[0..6].copy_from_slice(&v0);
        }
        mj::forward(&mut self.data);
        self.state.actions = [0.0; NUM_ACTIONS];
        self.state.last_actions = [0.0; NUM_ACTIONS];
        self.state.last_dof_vel = [0.0; NUM_DOF];
        self.state.torques = [0.0; NUM_DOF];
        self.state.air_time = AirTime::default();
        self.state.episode_step = 0;
        self.state.episode_sums = [0.0; NUM_TERMS];
        self.state.episode_return = 0.0;
        self.state.episode_fell = false;
        self.state.episode_clipped_steps = 0;
        self.state.warnings_seen = self.warning_counts();
        self.resample_command(cfg, fixed_command);
    }

    fn warning_counts(&self) -> [i32; 4] {
        let v = mj::view(&self.data);
        INSTABILITY_WARNINGS.map(|w| v.warning_count(w))
    }

    fn resample_command(&mut self, cfg: &EnvConfig, fixed: Option<[f64; 3]>) {
        if let Some(c) = fixed {
            self.state.command = [c[0], c[1], c[2], 0.0];
            return;
        }
        let c = &cfg.commands;
        let mut u = |r: [f64; 2]| if r[0] < r[1] { self.state.rng.random_range(r[0]..r[1]) } else { r[0] };
        let vx = u(c.lin_vel_x);
        let vy = u(c.lin_vel_y);
        let (wz, heading) = if c.heading_command { (0.0, u(c.heading)) } else { (u(c.ang_vel_yaw), 0.0) };
        let keep = (vx * vx + vy * vy).sqrt() > c.zero_below;
        self.state.command = if keep { [vx, vy, wz, heading] } else { [0.0, 0.0, wz, heading] };
    }

    pub fn dof_pos(&self, layout: &Layout) -> [f64; NUM_DOF] {
        let v = mj::view(&self.data);
        layout.qadr.map(|a| v.qpos()[a])
    }

    pub fn dof_vel(&self, layout: &Layout) -> [f64; NUM_DOF] {
        let v = mj::view(&self.data);
        layout.vadr.map(|a| v.qvel()[a])
    }

    pub fn base_state(&self) -> BaseState {
        let v = mj::view(&self.data);
        let qp = v.qpos();
        let qv = v.qvel();
        let quat = [qp[3], qp[4], qp[5], qp[6]];
        let lin_vel_world = [qv[0], qv[1], qv[2]];
        BaseState {
            pos: [qp[0], qp[1], qp[2]],
            quat,
            lin_vel_world,
            lin_vel: math::rotate_inverse(quat, lin_vel_world),
            // MuJoCo's free-joint angular velocity is already in the body frame.
            ang_vel: [qv[3], qv[4], qv[5]],
            gravity: math::rotate_inverse(quat, [0.0, 0.0, -1.0]),
        }
    }

    /// Applies one policy action: PD torques at every physics step for `decimation` steps.
    fn apply_action(&mut self, cfg: &EnvConfig, layout: &Layout, action: &[f32]) {
        let clip = cfg.control.clip_actions as f32;
        for (a, &x) in self.state.actions.iter_mut().zip(action) {
            *a = x.clamp(-clip, clip);
        }
        let scale = cfg.control.action_scale;
        let target: [f64; NUM_DOF] = std::array::from_fn(|i| DEFAULT_POSE[i] + scale * self.state.actions[i] as f64);
        let (kp, kd) = (&cfg.control.kp, &cfg.control.kd);
        let t0 = std::time::Instant::now();
        for _ in 0..cfg.sim.decimation {
            let v = mj::view(&self.data);
            let (qp, qv) = (v.qpos(), v.qvel());
            for i in 0..NUM_DOF {
                self.state.torques[i] = crate::model::pd_torque(i, kp[i], kd[i], target[i], qp[layout.qadr[i]], qv[layout.vadr[i]]);
            }
            mj::view_mut(&mut self.data).ctrl().copy_from_slice(&self.state.torques);
            mj::step(&mut self.data);
        }
        self.physics_seconds += t0.elapsed().as_secs_f64();
    }

    fn state_is_bad(&self) -> bool {
        let v = mj::view(&self.data);
        self.warning_counts() != self.state.warnings_seen || !v.qpos().iter().all(|x| x.is_finite()) || !v.qvel().iter().all(|x| x.is_finite())
    }

    /// Net contact force on every body from contacts with the world (legged_gym's
    /// net_contact_forces), from the last physics step.
    fn accumulate_contact_forces(&mut self, layout: &Layout) {
        for f in self.body_force.iter_mut() {
            *f = [0.0; 3];
        }
        let contacts = mj::view(&self.data).contacts();
        for (i, c) in contacts.iter().enumerate() {
            let (b1, b2) = (layout.geom_body[c.geom1 as usize], layout.geom_body[c.geom2 as usize]);
            // The force acts on geom2 along the contact normal (which points from geom1 to geom2).
            let (body, sign) = match (b1, b2) {
                (0, 0) => continue,
                (0, b) => (b, 1.0),
                (b, 0) => (b, -1.0),
                _ => continue,
            };
            let f = mj::contact_force_world(&self.data, i);
            for k in 0..3 {
                self.body_force[body][k] += sign * f[k];
            }
        }
    }

    /// One policy step; writes the next observations into `obs` and `critic_obs`.
    /// One policy step, in stages: apply the action (PD over `decimation` physics steps),
    /// commands and pushes, measure, reward, terminate, then reset or move the terrain window,
    /// and write the observations. A non-finite action or state is a fault reset instead.
    pub fn step(&mut self, ctx: &StepContext, action: &[f32], obs: &mut [f32], critic_obs: &mut [f32]) {
        let (cfg, layout) = (&ctx.cfg, &ctx.layout);
        self.finished = None;
        if !action.iter().all(|a| a.is_finite()) {
            self.fault_reset(ctx, obs, critic_obs);
            return;
        }
        self.apply_action(cfg, layout, action);
        if self.state_is_bad() {
            self.fault_reset(ctx, obs, critic_obs);
            return;
        }
        self.state.episode_step += 1;
        let base = self.base_state();
        self.update_command_and_push(ctx, &base);
        let m = self.measure(ctx, &base);
        let reward = self.reward(ctx, &base, &m);
        self.terminate(ctx, &base, &m, reward);
        self.finish_step(ctx, &base, obs, critic_obs);
    }

    /// Resampled commands, the heading controller's yaw rate, and random pushes.
    fn update_command_and_push(&mut self, ctx: &StepContext, base: &BaseState) {
        let cfg = &ctx.cfg;
        let resample_steps = (cfg.commands.resampling_time_s / cfg.sim.policy_dt()).round().max(1.0) as u32;
        if self.state.episode_step % resample_steps == 0 {
            self.resample_command(cfg, ctx.fixed_command);
        }
        if cfg.commands.heading_command && ctx.fixed_command.is_none() {
            let err = math::wrap_to_pi(self.state.command[3] - math::heading(base.quat));
            self.state.command[2] = (cfg.commands.heading_stiffness * err).clamp(-1.0, 1.0);
        }
        if ctx.push_now {
            let p = cfg.domain_rand.max_push_vel_xy;
            let (vx, vy) = (self.state.rng.random_range(-p..=p), self.state.rng.random_range(-p..=p));
            let mut w = mj::view_mut(&mut self.data);
            w.qvel()[0] = vx;
            w.qvel()[1] = vy;
        }
    }

    /// What the reward and the termination need from the state after the physics steps.
    fn measure(&mut self, ctx: &StepContext, base: &BaseState) -> Measurements {
        let (cfg, layout) = (&ctx.cfg, &ctx.layout);
        self.accumulate_contact_forces(layout);
        let foot_force = layout.feet.map(|b| self.body_force[b]);
        self.foot_force = foot_force;
        let foot_vel = layout.feet.map(|b| mj::body_linear_velocity(&self.data, b));
        let xpos = mj::view(&self.data).xpos();
        let radius = cfg.rewards.feet_swing_clearance_radius;
        let foot_height = layout.feet.map(|b| xpos[3 * b + 2] - rewards::highest_ground_near(|x, y| ctx.ground.height(x, y), xpos[3 * b], xpos[3 * b + 1], radius));
        let ground_height = ctx.ground.height(base.pos[0], base.pos[1]);
        let stance = self.phase(cfg).map(|p| p < cfg.rewards.stance_fraction);
        let contact_z = foot_force.map(|f| f[2] > 1.0);
        let cmd_norm = (self.state.command[0].powi(2) + self.state.command[1].powi(2)).sqrt();
        let air_time_reward = self.state.air_time.update(contact_z, cfg.sim.policy_dt(), cmd_norm);
        let norm = |f: [f64; 3]| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        Measurements {
            dof_pos: self.dof_pos(layout),
            dof_vel: self.dof_vel(layout),
            foot_force,
            foot_vel,
            foot_height,
            base_height: base.pos[2] - ground_height,
            stance,
            air_time_reward,
            collisions: layout.penalized_bodies.iter().filter(|&&b| norm(self.body_force[b]) > 0.1).count(),
            trunk_contact: layout.termination_bodies.iter().any(|&b| norm(self.body_force[b]) > cfg.termination.contact_force),
        }
    }

    /// The stairs-up rise under the base when the swing target follows it, else 0.
    fn rise_to_climb(&self, ctx: &StepContext, base: &BaseState) -> f64 {
        if !ctx.cfg.rewards.feet_swing_height_adds_rise {
            return 0.0;
        }
        let terrain = ctx.ground.terrain.as_ref();
        terrain.and_then(|t| t.tile_at(base.pos[0], base.pos[1])).map_or(0.0, |t| t.kind.rise_to_climb())
    }

    /// Σ scale × dt × term × (penalty multiplier where it applies); adds to the episode sums.
    fn reward(&mut self, ctx: &StepContext, base: &BaseState, m: &Measurements) -> f64 {
        let (r, layout) = (&ctx.cfg.rewards, &ctx.layout);
        let policy_dt = ctx.cfg.sim.policy_dt();
        let raw = rewards::raw_terms(&RewardInputs {
            command: [self.state.command[0], self.state.command[1], self.state.command[2]],
            lin_vel: base.lin_vel,
            ang_vel: base.ang_vel,
            projected_gravity: base.gravity,
            base_height: m.base_height,
            dof_pos: &m.dof_pos,
            dof_vel: &m.dof_vel,
            last_dof_vel: &self.state.last_dof_vel,
            actions: &self.state.actions,
            last_actions: &self.state.last_actions,
            torques: &self.state.torques,
            soft_limits: &layout.soft_limits,
            policy_dt,
            foot_force: m.foot_force,
            foot_vel: m.foot_vel,
            foot_height: m.foot_height,
            stance: m.stance,
            air_time_reward: m.air_time_reward,
            collisions: m.collisions,
            tracking_sigma: r.tracking_sigma,
            base_height_target: r.base_height_target,
            swing_height_target: r.feet_swing_height_target + self.rise_to_climb(ctx, base),
        });
        let mut total = 0.0;
        let scales = self.state.own_scales.as_deref().unwrap_or(&ctx.scales);
        for k in 0..NUM_TERMS {
            let mult = if ctx.multiplied[k] { self.state.penalty_multiplier as f64 } else { 1.0 };
            let v = scales[k] * policy_dt * raw[k] * mult;
            self.state.episode_sums[k] += v;
            total += v;
        }
        if r.only_positive {
            // Counted because a return made of the few unclipped steps rewards whatever is
            // penalised least (standing still), not what the positive terms ask for.
            self.state.episode_clipped_steps += (total < 0.0) as u32;
            total = total.max(0.0);
        }
        self.state.episode_return += total;
        total
    }

    /// The paper's fall criterion (recorded), the training or evaluation termination, time-outs
    /// (including the terrain's edge); sets the step's outcome and, at the end, the episode record.
    fn terminate(&mut self, ctx: &StepContext, base: &BaseState, m: &Measurements, reward: f64) {
        let cfg = &ctx.cfg;
        let (roll, pitch) = math::roll_pitch(base.quat);
        let ev = &cfg.evaluation;
        let fell = m.base_height < ev.min_base_height || pitch.abs() > ev.max_tilt || roll.abs() > ev.max_tilt;
        self.state.episode_fell |= fell;
        let t = &cfg.termination;
        let terminated = match t.rule {
            TerminationRule::Training => m.trunk_contact || pitch.abs() > t.max_pitch || roll.abs() > t.max_roll,
            TerminationRule::Evaluation => fell,
        };
        let max_steps = (cfg.episode_length_s / cfg.sim.policy_dt()).round() as u32;
        // Walking off the terrain ends the episode like a time-out: not a failure, bootstrapped.
        let off_terrain = !ctx.ground.inside(base.pos[0], base.pos[1], 1.0);
        let time_out = !terminated && (self.state.episode_step >= max_steps || off_terrain);
        self.state.last_actions = self.state.actions;
        self.state.last_dof_vel = m.dof_vel;
        self.outcome = StepOutcome { reward: reward as f32, done: terminated || time_out, time_out, fell, fault: false };
        if self.outcome.done {
            self.finished = Some(EpisodeRecord {
                robot: self.index,
                length: self.state.episode_step,
                total_reward: self.state.episode_return,
                term_sums: self.state.episode_sums,
                time_out,
                fell: self.state.episode_fell,
                clipped_steps: self.state.episode_clipped_steps,
            });
        }
    }

    /// A finished episode resets (and moves the robot's terrain level); a running one moves its
    /// heightfield window when near the edge. Then the observations are written.
    fn finish_step(&mut self, ctx: &StepContext, base: &BaseState, obs: &mut [f32], critic_obs: &mut [f32]) {
        if self.outcome.done {
            self.update_level(ctx);
            self.reset(ctx);
            let base = self.base_state();
            self.write_obs(ctx, &base, obs, critic_obs);
        } else {
            if let Some(g) = &ctx.layout.terrain_window {
                if ctx.ground.needs_recentre(self.state.window, base.pos[0], base.pos[1], 3.0) {
                    self.state.window = ctx.ground.window_for(base.pos[0], base.pos[1]);
                    ctx.ground.write_window(&mut self.data, g, self.state.window);
                }
            }
            if let Some(slots) = &ctx.layout.slab_slots {
                if ctx.ground.needs_new_slabs(self.state.slabs, base.pos[0], base.pos[1]) {
                    self.state.slabs = ctx.ground.window_for(base.pos[0], base.pos[1]);
                    ctx.ground.write_slabs(&mut self.data, slots, self.state.slabs);
                }
            }
            self.write_obs(ctx, base, obs, critic_obs);
        }
        if !obs.iter().chain(critic_obs.iter()).all(|x| x.is_finite()) {
            self.fault_reset(ctx, obs, critic_obs);
        }
    }

    fn fault_reset(&mut self, ctx: &StepContext, obs: &mut [f32], critic_obs: &mut [f32]) {
        self.reset(ctx);
        let base = self.base_state();
        self.write_obs(ctx, &base, obs, critic_obs);
        self.outcome = StepOutcome { reward: 0.0, done: true, time_out: false, fell: false, fault: true };
    }

    /// Gait clock of each leg in [0, 1): time since the episode start.
    pub fn phase(&self, cfg: &EnvConfig) -> [f64; 2] {
        let t = self.state.episode_step as f64 * cfg.sim.policy_dt();
        let p = (t % cfg.rewards.gait_period) / cfg.rewards.gait_period;
        [p, (p + cfg.rewards.gait_offset) % 1.0]
    }

    /// The observation layout of unitree_rl_gym's G1 (facts sheet), noise on the actor part only.
    pub fn write_obs(&mut self, ctx: &StepContext, base: &BaseState, obs: &mut [f32], critic_obs: &mut [f32]) {
        let (cfg, layout) = (&ctx.cfg, &ctx.layout);
        let dof_pos = self.dof_pos(layout);
        let dof_vel = self.dof_vel(layout);
        let phase = self.phase(cfg)[0];
        let two_pi = 2.0 * std::f64::consts::PI;
        let mut clean = [0.0f64; NUM_OBS];
        for k in 0..3 {
            clean[obs::ANG_VEL.offset + k] = base.ang_vel[k] * ANG_VEL_SCALE;
            clean[obs::GRAVITY.offset + k] = base.gravity[k];
            clean[obs::COMMAND.offset + k] = self.state.command[k] * COMMAND_SCALE[k];
        }
        for i in 0..NUM_DOF {
            clean[obs::DOF_POS.offset + i] = dof_pos[i] - DEFAULT_POSE[i];
            clean[obs::DOF_VEL.offset + i] = dof_vel[i] * DOF_VEL_SCALE;
            clean[obs::LAST_ACTION.offset + i] = self.state.actions[i] as f64;
        }
        clean[obs::PHASE.offset] = (two_pi * phase).sin();
        clean[obs::PHASE.offset + 1] = (two_pi * phase).cos();

        let clip = cfg.control.clip_observations;
        for k in 0..3 {
            critic_obs[obs::CRITIC_LIN_VEL.offset + k] = (base.lin_vel[k] * LIN_VEL_SCALE).clamp(-clip, clip) as f32;
        }
        for k in 0..NUM_OBS {
            critic_obs[obs::CRITIC_LIN_VEL.len + k] = clean[k].clamp(-clip, clip) as f32;
        }
        let n = &cfg.noise;
        for k in 0..NUM_OBS {
            let within = |g: obs::Segment| (g.offset..g.offset + g.len).contains(&k);
            let amp = if !n.enabled {
                0.0
            } else if within(obs::ANG_VEL) {
                n.level * n.ang_vel * ANG_VEL_SCALE
            } else if within(obs::GRAVITY) {
                n.level * n.gravity
            } else if within(obs::DOF_POS) {
                n.level * n.dof_pos
            } else if within(obs::DOF_VEL) {
                n.level * n.dof_vel * DOF_VEL_SCALE
            } else {
                0.0
            };
            let noisy = if amp > 0.0 { clean[k] + amp * (2.0 * self.state.rng.random::<f64>() - 1.0) } else { clean[k] };
            obs[k] = noisy.clamp(-clip, clip) as f32;
        }
        let hs = &cfg.height_scan;
        if hs.actor || hs.critic {
            let yaw = math::heading(base.quat);
            let (c, s) = (yaw.cos(), yaw.sin());
            let scan_noise = if n.enabled { n.level * hs.noise } else { 0.0 };
            for (k, p) in ctx.scan_points.iter().enumerate() {
                let (x, y) = (base.pos[0] + c * p[0] - s * p[1], base.pos[1] + s * p[0] + c * p[1]);
                let h = ctx.ground.height(x, y);
                let clean = (base.pos[2] - hs.offset - h).clamp(-1.0, 1.0) * hs.scale;
                if hs.critic {
                    critic_obs[NUM_CRITIC_OBS + k] = clean as f32;
                }
                if hs.actor {
                    let noisy = if scan_noise > 0.0 { (base.pos[2] - hs.offset - h + scan_noise * (2.0 * self.state.rng.random::<f64>() - 1.0)).clamp(-1.0, 1.0) * hs.scale } else { clean };
                    obs[NUM_OBS + k] = noisy as f32;
                }
            }
        }
    }
}
