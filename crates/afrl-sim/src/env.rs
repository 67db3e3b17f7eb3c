//! N G1 robots stepped in parallel (rayon over per-robot MuJoCo data), with legged_gym's
//! observation, reward, command, termination and randomization conventions.

use crate::config::{ConfigError, CurriculumMode, EnvConfig};
use crate::ground::Ground;
use crate::mj::{self, RobotModel};
use crate::model::{g1_mjcf_with_ground, ModelOptions};
use crate::rewards::{RewardTerm, ALL_TERMS, NUM_TERMS};
use crate::robot::{BaseState, EpisodeRecord, Layout, Robot, Task, NUM_ACTIONS, NUM_CRITIC_OBS, NUM_OBS};
use mujoco_rs::prelude::MjModel;
use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;

#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    MuJoCo(#[from] mj::MjError),
    #[error("expected {expected} action values ({robots} robots x 12), got {got}")]
    ActionShape { expected: usize, got: usize, robots: usize },
    #[error("expected {expected} penalty multipliers (one per robot), got {got}")]
    MultiplierShape { expected: usize, got: usize },
    #[error("penalty multiplier of robot {robot} is {value}; it must be finite and >= 0")]
    MultiplierValue { robot: usize, value: f32 },
    #[error("{got} per-robot reward scales given for {expected} robots")]
    ScaleShape { expected: usize, got: usize },
    #[error("reward scale of `{term}` for robot {robot} is {value}; it must be finite")]
    ScaleValue { robot: usize, term: &'static str, value: f64 },
    #[error("could not start {0} worker threads: {1}")]
    Threads(usize, String),
    #[error("need at least one robot")]
    NoRobots,
    #[error("robots {start}..{end} are not a share of a population of {total}")]
    BadShare { start: usize, end: usize, total: usize },
    #[error("state of {qpos} qpos and {qvel} qvel values given for a model with nq = {nq}, nv = {nv}")]
    StateShape { qpos: usize, qvel: usize, nq: usize, nv: usize },
}

const SNAPSHOT_FORMAT: &str = "afrl-env-snapshot-2";
/// Session 4's: each robot's state and MuJoCo state flat in one object.
const LEGACY_SNAPSHOT_FORMAT: &str = "afrl-env-snapshot-1";

/// The whole environment as saved: every robot's state and MuJoCo state, the shared
/// curriculum and scales, and the observation buffers. One serde type: a checkpoint embeds it
/// (next to the method's state), `save_state` writes it as JSON.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EnvState<R = crate::robot::RobotSnapshot> {
    format: String,
    config: String,
    common_step: u64,
    fault_resets: u64,
    linear_level: usize,
    scales: Vec<f64>,
    fixed_command: Option<[f64; 3]>,
    obs: Vec<f32>,
    critic_obs: Vec<f32>,
    robots: Vec<R>,
}

impl EnvState {
    /// Reads an env state from JSON: this version's format or session 4's.
    pub fn from_json(bytes: &[u8]) -> Result<Self, String> {
        #[derive(serde::Deserialize)]
        struct Format {
            format: String,
        }
        let bad = |e: serde_json::Error| format!("not an afrl env snapshot: {e}");
        let f: Format = serde_json::from_slice(bytes).map_err(bad)?;
        match f.format.as_str() {
            SNAPSHOT_FORMAT => serde_json::from_slice(bytes).map_err(bad),
            LEGACY_SNAPSHOT_FORMAT => {
                #[derive(serde::Deserialize)]
                struct Robots {
                    robots: Vec<crate::robot::LegacyMujocoState>,
                }
                let old: EnvState<crate::robot::RobotState> = serde_json::from_slice(bytes).map_err(bad)?;
                let mj: Robots = serde_json::from_slice(bytes).map_err(bad)?;
                let robots = old.robots.into_iter().zip(mj.robots).map(|(state, m)| crate::robot::RobotSnapshot { state, mujoco_state: m.mujoco_state }).collect();
                Ok(EnvState { format: SNAPSHOT_FORMAT.into(), config: old.config, common_step: old.common_step, fault_resets: old.fault_resets, linear_level: old.linear_level, scales: old.scales, fixed_command: old.fixed_command, obs: old.obs, critic_obs: old.critic_obs, robots })
            }
            other => Err(format!("env snapshot format `{other}`, expected `{SNAPSHOT_FORMAT}` (or `{LEGACY_SNAPSHOT_FORMAT}`)")),
        }
    }
}

pub struct VecEnv {
    task: Task,
    num_obs: usize,
    num_critic_obs: usize,
    robots: Vec<Robot>,
    obs: Vec<f32>,
    critic_obs: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    time_outs: Vec<bool>,
    fell: Vec<bool>,
    finished: Vec<EpisodeRecord>,
    common_step: u64,
    fault_resets: u64,
    pool: rayon::ThreadPool,
    shared: SharedModels,
}

/// The ground a configuration asks for (plane, or a generated terrain).
pub fn build_ground(cfg: &EnvConfig) -> Result<Ground, EnvError> {
    let spec = cfg.terrain.parsed_spec()?;
    Ok(match afrl_terrain::Terrain::from_spec(&spec, &cfg.terrain.generator).map_err(|e| e.within("terrain.generator"))? {
        None => Ground::plane(),
        Some(t) => Ground::new(t, cfg.terrain.window_size, cfg.terrain.stairs).with_tight_window(cfg.terrain.tight_window),
    })
}

/// Compiles the G1 model on the given ground.
pub fn build_model_on(cfg: &EnvConfig, ground: &Ground) -> Result<MjModel, EnvError> {
    let (assets, geom) = ground.mjcf(cfg.sim.ground_friction);
    let opts = ModelOptions {
        timestep: cfg.sim.dt,
        floor_friction: cfg.sim.ground_friction,
        solver_iterations: cfg.sim.solver_iterations,
        solver_ls_iterations: cfg.sim.solver_ls_iterations,
        solver_tolerance: cfg.sim.solver_tolerance,
    };
    let xml = g1_mjcf_with_ground(&opts, &assets, &geom, ground.paired_floor());
    Ok(mj::compile(&xml)?)
}

/// Compiles the G1 model for a configuration.
pub fn build_model(cfg: &EnvConfig) -> Result<MjModel, EnvError> {
    build_model_on(cfg, &build_ground(cfg)?)
}

pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, EnvError> {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| EnvError::Threads(threads, e.to_string()))
}

impl VecEnv {
    pub fn new(cfg: EnvConfig, num_robots: usize, seed: u64) -> Result<Self, EnvError> {
        Self::new_share(cfg, num_robots, 0..num_robots, seed)
    }

    /// Robots `share` of a population of `total` (one data-parallel process's part): robot
    /// `share.start + j` here is robot `share.start + j` of `VecEnv::new(cfg, total, seed)` —
    /// its terrain column, start row and random streams come from its index in the population,
    /// so they do not depend on how the population is split.
    pub fn new_share(cfg: EnvConfig, total: usize, share: std::ops::Range<usize>, seed: u64) -> Result<Self, EnvError> {
        cfg.validate()?;
        if share.is_empty() {
            return Err(EnvError::NoRobots);
        }
        if share.end > total {
            return Err(EnvError::BadShare { start: share.start, end: share.end, total });
        }
        let num_robots = share.len();
        let ground = build_ground(&cfg)?;
        let model = build_model_on(&cfg, &ground)?;
        let layout = Layout::new(&model, cfg.rewards.soft_dof_pos_limit)?;
        let pool = thread_pool(cfg.threads)?;
        let scan_points = cfg.height_scan.points();
        let scan = cfg.height_scan.num_points();
        let num_obs = NUM_OBS + if cfg.height_scan.actor { scan } else { 0 };
        let num_critic_obs = NUM_CRITIC_OBS + if cfg.height_scan.critic { scan } else { 0 };
        // Rows and columns of each robot on a terrain grid: columns in contiguous blocks of
        // robots (as legged_gym), rows drawn from the robot's own RNG stream.
        let (rows, cols) = ground.terrain.as_ref().map_or((1, 1), |t| (t.rows, t.cols));
        let max_init = match cfg.terrain.curriculum {
            CurriculumMode::Game => cfg.terrain.max_init_level.min(rows - 1),
            CurriculumMode::None => rows - 1,
            CurriculumMode::Linear => 0,
        };
        let mut multiplied = [false; NUM_TERMS];
        for t in &cfg.rewards.multiplied_terms {
            multiplied[t.index()] = true;
        }
        let task = Task { scales: cfg.rewards.scales.to_array(), multiplied, layout, ground, scan_points, linear_level: 0, fixed_command: None, cfg };
        // Each robot's randomization, drawn before the robots are built so that the model of a
        // draw is built once and shared. A bucket is a contiguous block of robots, so that a
        // thread steps runs of robots on one model (it stays in cache).
        let dr = &task.cfg.domain_rand;
        let draws: Vec<(Pcg64, (f64, f64))> = share
            .clone()
            .map(|i| {
                use crate::robot::{robot_stream, Stream};
                let mut rng = robot_stream(seed, i, Stream::Robot);
                let d = match dr.buckets {
                    0 => dr.draw(&mut rng),
                    k => dr.draw(&mut robot_stream(seed, i * k / total, Stream::Bucket)),
                };
                (rng, d)
            })
            .collect();
        let mut shared = SharedModels::new(task.cfg.share_models && task.ground.terrain.is_none());
        let models: Vec<Option<std::sync::Arc<MjModel>>> = draws.iter().map(|(_, d)| shared.get(&model, &task.cfg, &task.layout, *d)).collect();
        let robots: Vec<Robot> = {
            let ctx = task.context(false);
            pool.install(|| {
                share
                    .clone()
                    .into_par_iter()
                    .zip(draws.into_par_iter().zip(models))
                    .map(|(i, ((rng, d), m))| {
                        let col = i * cols / total;
                        let level = crate::robot::robot_stream(seed, i, crate::robot::Stream::InitialLevel).random_range(0..=max_init);
                        let m = m.map_or_else(|| model.clone().into(), RobotModel::Shared);
                        Robot::new(i, m, &ctx, rng, d, level, col)
                    })
                    .collect()
            })
        };
        let mut env = Self {
            task,
            num_obs,
            num_critic_obs,
            robots,
            obs: vec![0.0; num_robots * num_obs],
            critic_obs: vec![0.0; num_robots * num_critic_obs],
            rewards: vec![0.0; num_robots],
            dones: vec![false; num_robots],
            time_outs: vec![false; num_robots],
            fell: vec![false; num_robots],
            finished: Vec::new(),
            common_step: 0,
            fault_resets: 0,
            pool,
            shared,
        };
        env.write_all_obs();
        Ok(env)
    }

    fn write_all_obs(&mut self) {
        let (no, nc) = (self.num_obs, self.num_critic_obs);
        let ctx = self.task.context(false);
        for ((r, o), c) in self.robots.iter_mut().zip(self.obs.chunks_mut(no)).zip(self.critic_obs.chunks_mut(nc)) {
            let b = r.base_state();
            r.write_obs(&ctx, &b, o, c);
        }
    }

    pub fn num_robots(&self) -> usize {
        self.robots.len()
    }

    /// Gives every robot a new random stream from `seed` (and its global index), keeping its
    /// state: replicates forked from one snapshot (`train --continue-from` with another
    /// `train.seed`) draw different commands, pushes, resets and noise from the fork on.
    /// Randomized models stay as they are.
    pub fn reseed(&mut self, seed: u64) {
        for r in &mut self.robots {
            r.state.rng = crate::robot::robot_stream(seed, r.index, crate::robot::Stream::Reseed);
        }
    }

    /// Puts one robot in a given physical state (MuJoCo qpos, qvel) and rewrites its
    /// observations; its command, previous action and episode clock stay. For tests and
    /// analysis (e.g. checking the mirror maps on real observations).
    pub fn set_robot_state(&mut self, robot: usize, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        let r = &mut self.robots[robot];
        {
            let mut w = mj::view_mut(&mut r.data);
            if qpos.len() != w.qpos().len() || qvel.len() != w.qvel().len() {
                return Err(EnvError::StateShape { qpos: qpos.len(), qvel: qvel.len(), nq: w.qpos().len(), nv: w.qvel().len() });
            }
            w.qpos().copy_from_slice(qpos);
            w.qvel().copy_from_slice(qvel);
        }
        mj::forward(&mut r.data);
        let (no, nc) = (self.num_obs, self.num_critic_obs);
        let ctx = self.task.context(false);
        let b = r.base_state();
        r.write_obs(&ctx, &b, &mut self.obs[robot * no..(robot + 1) * no], &mut self.critic_obs[robot * nc..(robot + 1) * nc]);
        Ok(())
    }

    /// Sets one robot's command (vx, vy, yaw rate) without resampling.
    pub fn set_robot_command(&mut self, robot: usize, command: [f64; 3]) {
        self.robots[robot].state.command[..3].copy_from_slice(&command);
    }
    pub fn config(&self) -> &EnvConfig {
        &self.task.cfg
    }
    /// Distinct MuJoCo models shared by the robots (0: every robot owns its copy).
    pub fn num_shared_models(&self) -> usize {
        self.shared.len()
    }
    pub fn num_threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Every robot starts a new episode.
    pub fn reset_all(&mut self) {
        let ctx = self.task.context(false);
        let robots = &mut self.robots;
        self.pool.install(|| robots.par_iter_mut().for_each(|r| r.reset(&ctx)));
        self.write_all_obs();
    }

    /// Linear curriculum: the grid row every robot gets at its next reset.
    pub fn set_linear_level(&mut self, level: usize) {
        self.task.linear_level = level;
    }

    /// Terrain rows of all robots (difficulty levels).
    pub fn terrain_levels(&self) -> Vec<usize> {
        self.robots.iter().map(|r| r.state.level).collect()
    }

    /// Terrain grid columns of all robots (which kind of tile each one trains on).
    pub fn terrain_columns(&self) -> Vec<usize> {
        self.robots.iter().map(|r| r.state.col).collect()
    }

    pub fn ground(&self) -> &Ground {
        &self.task.ground
    }

    /// Actor observation size (47, plus the height scan when enabled for the actor).
    pub fn num_obs(&self) -> usize {
        self.num_obs
    }
    pub fn num_critic_obs(&self) -> usize {
        self.num_critic_obs
    }

    /// Commands every robot with (vx, vy, yaw rate) from now on, instead of sampled commands.
    pub fn set_fixed_command(&mut self, command: Option<[f64; 3]>) {
        self.task.fixed_command = command;
        if let Some(c) = command {
            for r in &mut self.robots {
                r.state.command = [c[0], c[1], c[2], 0.0];
            }
            self.write_all_obs();
        }
    }

    /// Per-robot penalty multipliers for the configured penalty terms (the fuzzy supervisor's
    /// output). Takes effect from the next step.
    pub fn set_penalty_multipliers(&mut self, m: &[f32]) -> Result<(), EnvError> {
        if m.len() != self.robots.len() {
            return Err(EnvError::MultiplierShape { expected: self.robots.len(), got: m.len() });
        }
        if let Some((robot, &value)) = m.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
            return Err(EnvError::MultiplierValue { robot, value });
        }
        for (r, &v) in self.robots.iter_mut().zip(m) {
            r.state.penalty_multiplier = v;
        }
        Ok(())
    }

    /// Current scale of a reward term (e.g. set by the terrain controller).
    pub fn reward_scale(&self, t: RewardTerm) -> f64 {
        self.task.scales[t.index()]
    }
    pub fn set_reward_scale(&mut self, t: RewardTerm, scale: f64) {
        self.task.scales[t.index()] = scale;
    }

    /// Per-robot scale of one reward term (the terrain controller's output for the tile each
    /// robot is on). Takes effect from the next step; other terms keep the task's scales, and
    /// a later `set_reward_scale` of this term no longer reaches these robots.
    pub fn set_robot_reward_scales(&mut self, t: RewardTerm, scales: &[f64]) -> Result<(), EnvError> {
        if scales.len() != self.robots.len() {
            return Err(EnvError::ScaleShape { expected: self.robots.len(), got: scales.len() });
        }
        if let Some((robot, &value)) = scales.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EnvError::ScaleValue { robot, term: t.name(), value });
        }
        for (r, &v) in self.robots.iter_mut().zip(scales) {
            let own = r.state.own_scales.get_or_insert_with(|| Box::new(self.task.scales));
            own[t.index()] = v;
        }
        Ok(())
    }

    /// The reward scale robot `robot` uses for term `t`.
    pub fn robot_reward_scale(&self, robot: usize, t: RewardTerm) -> f64 {
        self.robots[robot].state.own_scales.as_ref().map_or(self.task.scales[t.index()], |s| s[t.index()])
    }

    /// Terrain tile under (x, y): row and column of the grid, or None off the tiles (border,
    /// plane).
    pub fn tile_at(&self, x: f64, y: f64) -> Option<&afrl_terrain::Tile> {
        self.task.ground.terrain.as_ref()?.tile_at(x, y)
    }

    /// One policy step for every robot. `actions` is row-major, 12 per robot.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), EnvError> {
        let n = self.robots.len();
        if actions.len() != n * NUM_ACTIONS {
            return Err(EnvError::ActionShape { expected: n * NUM_ACTIONS, got: actions.len(), robots: n });
        }
        self.common_step += 1;
        let policy_dt = self.task.cfg.sim.policy_dt();
        let dr = &self.task.cfg.domain_rand;
        let push_every = (dr.push_interval_s / policy_dt).round().max(1.0) as u64;
        let ctx = self.task.context(dr.push_robots && self.common_step % push_every == 0);
        let robots = &mut self.robots;
        let (no, nc) = (self.num_obs, self.num_critic_obs);
        let (obs, cobs) = (&mut self.obs, &mut self.critic_obs);
        self.pool.install(|| {
            robots
                .par_iter_mut()
                .zip(actions.par_chunks(NUM_ACTIONS))
                .zip(obs.par_chunks_mut(no))
                .zip(cobs.par_chunks_mut(nc))
                .for_each(|(((r, a), o), c)| r.step(&ctx, a, o, c));
        });
        self.finished.clear();
        for (i, r) in self.robots.iter_mut().enumerate() {
            let o = r.outcome;
            self.rewards[i] = o.reward;
            self.dones[i] = o.done;
            self.time_outs[i] = o.time_out;
            self.fell[i] = o.fell;
            if o.fault {
                self.fault_resets += 1;
            }
            if let Some(e) = r.finished.take() {
                self.finished.push(e);
            }
        }
        Ok(())
    }

    /// Time spent stepping MuJoCo (the PD law and `mj_step` over each action's `decimation`
    /// physics steps) since the last call, summed over the robots and divided by the env's
    /// threads: the share of a rollout's wall time the physics takes when the threads are evenly
    /// loaded. Everything else a step does (observations, rewards, resets, terrain windows) is
    /// left out, and so is the policy.
    pub fn take_physics_seconds(&mut self) -> f64 {
        let total: f64 = self.robots.iter_mut().map(|r| std::mem::take(&mut r.physics_seconds)).sum();
        total / self.num_threads() as f64
    }

    /// Actor observations, `num_obs()` per robot.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }
    /// Critic observations, `num_critic_obs()` per robot.
    pub fn critic_obs(&self) -> &[f32] {
        &self.critic_obs
    }
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }
    /// The episode ended at this step (termination, time-out or fault); the robot was reset and
    /// its observation is the first of the new episode.
    pub fn dones(&self) -> &[bool] {
        &self.dones
    }
    /// The episode ended by time limit only (bootstrap the value, it is not a failure).
    pub fn time_outs(&self) -> &[bool] {
        &self.time_outs
    }
    /// The paper's fall criterion held at this step.
    pub fn fell(&self) -> &[bool] {
        &self.fell
    }
    /// Episodes that ended at the last step.
    pub fn finished_episodes(&self) -> &[EpisodeRecord] {
        &self.finished
    }
    /// Robots reset because their state became non-finite or MuJoCo flagged instability.
    pub fn fault_resets(&self) -> u64 {
        self.fault_resets
    }

    /// The robot's MuJoCo model and data (read-only: for pictures and inspection).
    pub fn robot_data(&self, robot: usize) -> &crate::mj::Data {
        &self.robots[robot].data
    }

    pub fn base_state(&self, robot: usize) -> BaseState {
        self.robots[robot].base_state()
    }
    pub fn command(&self, robot: usize) -> [f64; 3] {
        let c = self.robots[robot].state.command;
        [c[0], c[1], c[2]]
    }
    /// The robot's sampled friction coefficient (`domain_rand.friction_range`).
    pub fn friction(&self, robot: usize) -> f64 {
        self.robots[robot].state.friction
    }
    /// The friction its contacts actually have (see `domain_rand.friction_combine`).
    pub fn contact_friction(&self, robot: usize) -> f64 {
        self.task.cfg.contact_friction(self.robots[robot].state.friction)
    }
    pub fn added_mass(&self, robot: usize) -> f64 {
        self.robots[robot].state.added_mass
    }
    pub fn episode_step(&self, robot: usize) -> u32 {
        self.robots[robot].state.episode_step
    }
    pub fn dof_pos(&self, robot: usize) -> [f64; 12] {
        self.robots[robot].dof_pos(&self.task.layout)
    }
    /// Net world-frame contact force on the left and right foot at the last step (N).
    pub fn foot_forces(&self, robot: usize) -> [[f64; 3]; 2] {
        self.robots[robot].foot_force
    }
    /// World positions of the left and right ankle_roll origins (as of the last physics step).
    pub fn foot_positions(&self, robot: usize) -> [[f64; 3]; 2] {
        let x = mj::view(&self.robots[robot].data).xpos();
        self.task.layout.feet.map(|b| [x[3 * b], x[3 * b + 1], x[3 * b + 2]])
    }
    pub fn dof_vel(&self, robot: usize) -> [f64; 12] {
        self.robots[robot].dof_vel(&self.task.layout)
    }
    /// Current penalty multiplier of a robot.
    pub fn penalty_multiplier(&self, robot: usize) -> f32 {
        self.robots[robot].state.penalty_multiplier
    }
    pub fn torques(&self, robot: usize) -> [f64; 12] {
        self.robots[robot].state.torques
    }

    /// Overwrites a robot's base velocity (tests and scripted disturbances).
    pub fn set_base_velocity(&mut self, robot: usize, lin: [f64; 3], ang: [f64; 3]) {
        let mut w = mj::view_mut(&mut self.robots[robot].data);
        w.qvel()[0..3].copy_from_slice(&lin);
        w.qvel()[3..6].copy_from_slice(&ang);
    }

    /// Moves a robot's base (tests and scripted scenarios); joints keep their angles.
    pub fn set_base_position(&mut self, robot: usize, pos: [f64; 3]) {
        let d = &mut self.robots[robot].data;
        mj::view_mut(d).qpos()[0..3].copy_from_slice(&pos);
        mj::forward(d);
    }

    /// Centre (world x, y) of the heightfield window a robot carries; None on the plane.
    pub fn window_centre(&self, robot: usize) -> Option<[f64; 2]> {
        self.task.ground.window_centre(self.robots[robot].window())
    }

    /// Spawn point of a robot's current episode (world; z is the ground height there).
    pub fn robot_origin(&self, robot: usize) -> [f64; 3] {
        self.robots[robot].state.origin
    }

    /// Distance from (x, y) straight down to the ground as robot `robot`'s MuJoCo model sees it,
    /// by ray casting (tests compare it with the terrain's own heights).
    pub fn raycast_ground(&self, robot: usize, x: f64, y: f64) -> f64 {
        let top = 50.0;
        top - mj::ray_to_ground(&self.robots[robot].data, [x, y, top], [0.0, 0.0, -1.0], crate::ground::GROUND_GROUP)
    }

    /// Makes a robot's state non-finite, as a diverging simulation would; the next step must
    /// detect it, reset the robot and count a fault (used by the robustness tests).
    pub fn inject_fault(&mut self, robot: usize) {
        let mut w = mj::view_mut(&mut self.robots[robot].data);
        w.qvel()[7] = f64::NAN;
    }

    /// The whole environment (every robot's MuJoCo state, RNG stream, commands, gait and
    /// episode bookkeeping), so that `restore` on an env built from the same config continues
    /// bit for bit.
    pub fn state(&self) -> EnvState {
        EnvState {
            format: SNAPSHOT_FORMAT.into(),
            config: serde_json::to_string(&self.task.cfg).expect("config serializes"),
            common_step: self.common_step,
            fault_resets: self.fault_resets,
            linear_level: self.task.linear_level,
            scales: self.task.scales.to_vec(),
            fixed_command: self.task.fixed_command,
            obs: self.obs.clone(),
            critic_obs: self.critic_obs.clone(),
            robots: self.robots.iter().map(|r| r.snapshot()).collect(),
        }
    }

    pub fn restore(&mut self, snap: &EnvState) -> Result<(), String> {
        self.restore_with(snap, false).map(|_| ())
    }

    /// `restore` for a fork into a new run: the reward may differ from the snapshot's in what
    /// leaves the simulated state and the stored scales alone (targets, gait clock, clearance;
    /// not `rewards.scales` or `rewards.multiplied_terms`, which the snapshot carries per robot).
    /// Returns the differences it let through, one per changed key.
    pub fn restore_forking_rewards(&mut self, snap: &EnvState) -> Result<Vec<String>, String> {
        self.restore_with(snap, true)
    }

    fn restore_with(&mut self, snap: &EnvState, fork_rewards: bool) -> Result<Vec<String>, String> {
        if snap.format != SNAPSHOT_FORMAT {
            return Err(format!("env snapshot format `{}`, expected `{SNAPSHOT_FORMAT}`", snap.format));
        }
        if snap.robots.len() != self.robots.len() {
            return Err(format!("env snapshot has {} robots, this env {}", snap.robots.len(), self.robots.len()));
        }
        let diffs = config_diffs(&snap.config, &self.task.cfg)?;
        let forkable = |d: &String| fork_rewards && d.starts_with("env.rewards.") && !d.starts_with("env.rewards.scales.") && !d.starts_with("env.rewards.multiplied_terms");
        let (allowed, refused): (Vec<String>, Vec<String>) = diffs.into_iter().partition(forkable);
        if !refused.is_empty() {
            return Err(format!("env snapshot was taken with a different env config: {}", refused.join("; ")));
        }
        if snap.obs.len() != self.obs.len() || snap.critic_obs.len() != self.critic_obs.len() || snap.scales.len() != NUM_TERMS {
            return Err("env snapshot buffers do not match this env".into());
        }
        let pristine = build_model_on(&self.task.cfg, &self.task.ground).map_err(|e| e.to_string())?;
        for (r, s) in self.robots.iter_mut().zip(&snap.robots) {
            let d = (s.state.friction, s.state.added_mass);
            let m = self.shared.get(&pristine, &self.task.cfg, &self.task.layout, d);
            r.restore(s, &self.task.cfg, &self.task.layout, &self.task.ground, &pristine, m)?;
        }
        self.shared.retain_used();
        self.common_step = snap.common_step;
        self.fault_resets = snap.fault_resets;
        self.task.linear_level = snap.linear_level;
        self.task.scales.copy_from_slice(&snap.scales);
        self.task.fixed_command = snap.fixed_command;
        self.obs.clone_from(&snap.obs);
        self.critic_obs.clone_from(&snap.critic_obs);
        Ok(allowed)
    }

    /// `state()` as JSON.
    pub fn save_state(&self) -> Vec<u8> {
        serde_json::to_vec(&self.state()).expect("snapshot serializes")
    }

    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.restore(&EnvState::from_json(bytes)?)
    }

    /// Names of the reward terms in the order of `EpisodeRecord::term_sums`.
    pub fn term_names() -> [&'static str; NUM_TERMS] {
        ALL_TERMS.map(|t| t.name())
    }
}

/// Where a snapshot's env config differs from this env's, one entry per differing key (the
/// restore refuses them, or lets reward settings through for a fork). The stored config is read
/// with today's defaults, so a field added since the snapshot was taken (at its default) does not
/// break the resume of an older run; thread counts and model sharing are left out because what is
/// simulated does not depend on them.
fn config_diffs(stored: &str, now: &EnvConfig) -> Result<Vec<String>, String> {
    let mut then: EnvConfig =
        serde_json::from_str(stored).map_err(|e| format!("env snapshot was taken with a different env config (it does not read as one today: {e})"))?;
    then.threads = now.threads;
    then.share_models = now.share_models;
    let (a, b) = (serde_json::to_value(&then).expect("config serializes"), serde_json::to_value(now).expect("config serializes"));
    let mut diffs = Vec::new();
    json_diff("", &a, &b, &mut diffs);
    Ok(diffs)
}

/// Both sides serialize one `EnvConfig` (no maps in it), so their objects have the same keys;
/// what differs is a leaf or an array, reported by its dotted key.
fn json_diff(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    match (a, b) {
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
            for (k, u) in x {
                let p = if path.is_empty() { format!("env.{k}") } else { format!("{path}.{k}") };
                json_diff(&p, u, y.get(k).unwrap_or(&serde_json::Value::Null), out);
            }
        }
        _ if a != b => out.push(format!("{} = {a} in the snapshot, {b} now", if path.is_empty() { "env" } else { path })),
        _ => {}
    }
}

#[cfg(test)]
mod snapshot_config_tests {
    use super::*;

    #[test]
    fn an_older_config_without_a_new_field_and_another_thread_count_still_matches() {
        let now = EnvConfig { threads: 2, ..EnvConfig::default() };
        let mut old = serde_json::to_value(EnvConfig::default()).unwrap();
        old["rewards"].as_object_mut().unwrap().remove("feet_swing_height_adds_rise").expect("the field exists today");
        assert_eq!(config_diffs(&old.to_string(), &now).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn a_changed_value_is_refused_by_name() {
        let mut then = EnvConfig::default();
        then.sim.ground_friction = 0.5;
        let diffs = config_diffs(&serde_json::to_string(&then).unwrap(), &EnvConfig::default()).unwrap();
        assert_eq!(diffs, ["env.sim.ground_friction = 0.5 in the snapshot, 1.0 now"]);
    }
}

#[cfg(test)]
mod slab_parking_tests {
    use super::*;
    use crate::ground::StairsGeometry;

    fn grid_on_slabs() -> EnvConfig {
        let mut c = EnvConfig::default();
        c.noise.enabled = false;
        c.terrain.spec = "grid".into();
        c.terrain.stairs = StairsGeometry::Boxes;
        c.terrain.tight_window = true;
        c.terrain.curriculum = crate::config::CurriculumMode::None;
        c.threads = 1;
        c
    }

    /// Makes every slab box of every robot collide again, as all did before parked boxes were
    /// taken out of the broad phase.
    fn all_slabs_collide(env: &mut VecEnv) {
        for r in env.robots.iter_mut() {
            let slots = env.task.layout.slab_slots.as_ref().unwrap();
            let m = unsafe { r.data.model_mut() };
            for k in 0..slots.geom.len() {
                slots.set_colliding(m, k, true);
            }
        }
    }

    /// Robots on the grid's stairs, resets and slab moves included, step bit for bit as they
    /// did when the parked boxes stayed in the broad phase; and parked boxes are out of it.
    #[test]
    fn parked_slabs_leave_the_broad_phase_and_change_no_number() {
        let (mut parked, mut colliding) = (VecEnv::new(grid_on_slabs(), 8, 5).unwrap(), VecEnv::new(grid_on_slabs(), 8, 5).unwrap());
        let slots = parked.task.layout.slab_slots.clone().expect("the grid's stairs are slabs");
        let (mut slab_contacts, mut resets, mut slab_moves) = (0, 0, 0);
        let actions: Vec<f32> = (0..8 * crate::NUM_ACTIONS).map(|k| 0.3 * ((k * 7) % 11) as f32 / 11.0 - 0.15).collect();
        for step in 0..150 {
            if step % 40 == 20 {
                // Carry each robot 1.3 m across its tile, so that its slabs are placed anew.
                for r in 0..8 {
                    let p = parked.base_state(r).pos;
                    let (x, y) = (p[0] + 1.3, p[1] - 0.4);
                    let z = parked.ground().height(x, y) + 0.9;
                    parked.set_base_position(r, [x, y, z]);
                    colliding.set_base_position(r, [x, y, z]);
                }
            }
            all_slabs_collide(&mut colliding);
            let before: Vec<_> = parked.robots.iter().map(|r| r.state.slabs).collect();
            parked.step(&actions).unwrap();
            slab_moves += parked.robots.iter().zip(&before).filter(|(r, &w)| r.state.slabs != w).count();
            colliding.step(&actions).unwrap();
            resets += parked.dones().iter().filter(|&&d| d).count();
            for (a, b) in parked.robots.iter().zip(&colliding.robots) {
                let (va, vb) = (mj::view(&a.data), mj::view(&b.data));
                assert_eq!(va.qpos(), vb.qpos(), "step {step}");
                assert_eq!(va.qvel(), vb.qvel(), "step {step}");
                slab_contacts += va.contacts().iter().filter(|c| slots.geom.contains(&(c.geom2 as usize)) || slots.geom.contains(&(c.geom1 as usize))).count();
            }
        }
        assert!(slab_contacts > 500 && resets > 0 && slab_moves > 0, "{slab_contacts} contacts with slabs, {resets} resets, {slab_moves} slab moves");
        for (i, r) in parked.robots.iter().enumerate() {
            let m = r.data.model();
            let mut out_of_broad_phase = 0;
            for (&g, &b) in slots.geom.iter().zip(&slots.body) {
                let placed = m.geom_size()[g][0] > 0.011;
                let want = if placed { (1, 2, 1, 2) } else { (0, 0, 0, 0) };
                assert_eq!((m.geom_contype()[g], m.geom_conaffinity()[g], m.body_contype()[b], m.body_conaffinity()[b]), want);
                out_of_broad_phase += !placed as usize;
            }
            assert!(out_of_broad_phase > 0, "robot {i}: all {} boxes carry slabs, none is parked", slots.geom.len());
        }
    }
}

/// The models that robots share, one per distinct randomization (`EnvConfig::share_models`).
struct SharedModels {
    enabled: bool,
    models: std::collections::HashMap<(u64, u64), std::sync::Arc<MjModel>>,
}

impl SharedModels {
    fn new(enabled: bool) -> Self {
        Self { enabled, models: Default::default() }
    }

    fn key(d: (f64, f64)) -> (u64, u64) {
        (d.0.to_bits(), d.1.to_bits())
    }

    /// The shared model of a draw, built on first use; None when models are not shared.
    fn get(&mut self, base: &MjModel, cfg: &EnvConfig, layout: &Layout, d: (f64, f64)) -> Option<std::sync::Arc<MjModel>> {
        if !self.enabled {
            return None;
        }
        let m = self.models.entry(Self::key(d)).or_insert_with(|| std::sync::Arc::new(crate::robot::randomized_model(base, cfg, layout, d)));
        Some(m.clone())
    }

    /// Forgets models no robot uses any more (after a restore swapped them out).
    fn retain_used(&mut self) {
        self.models.retain(|_, m| std::sync::Arc::strong_count(m) > 1);
    }

    /// How many distinct models the robots share.
    fn len(&self) -> usize {
        self.models.len()
    }
}
