//! Environment configuration. Defaults are the public G1 setup (unitree_rl_gym on legged_gym);
//! every field can be set from TOML, unknown keys are rejected and values are range-checked.

pub use crate::rewards::RewardScales;
use crate::rewards::{RewardTerm, ALL_TERMS};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    pub sim: SimConfig,
    pub control: ControlConfig,
    /// Episode length in seconds (1000 policy steps at 50 Hz).
    pub episode_length_s: f64,
    pub commands: CommandConfig,
    pub noise: NoiseConfig,
    pub init: InitConfig,
    pub domain_rand: DomainRandConfig,
    pub termination: TerminationConfig,
    pub evaluation: EvaluationCriterion,
    pub rewards: RewardConfig,
    pub terrain: TerrainSetup,
    pub height_scan: HeightScanConfig,
    /// Worker threads for stepping robots; 0 = one per logical CPU.
    pub threads: usize,
    /// On the plane, robots with equal randomized parameters step data of one shared MuJoCo
    /// model instead of a copy each (the same physics, bit for bit; faster, less memory).
    pub share_models: bool,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            sim: SimConfig::default(),
            control: ControlConfig::default(),
            episode_length_s: 20.0,
            commands: CommandConfig::default(),
            noise: NoiseConfig::default(),
            init: InitConfig::default(),
            domain_rand: DomainRandConfig::default(),
            termination: TerminationConfig::default(),
            evaluation: EvaluationCriterion::default(),
            rewards: RewardConfig::default(),
            terrain: TerrainSetup::default(),
            height_scan: HeightScanConfig::default(),
            threads: 0,
            share_models: true,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics time step (s). Unitree's MuJoCo deploy uses 0.002 with decimation 10.
    pub dt: f64,
    /// Physics steps per policy step; PD torques are recomputed at every physics step.
    pub decimation: usize,
    /// Sliding friction of the ground (the paper: 1.0).
    pub ground_friction: f64,
    /// MuJoCo's constraint solver (Newton): most iterations per physics step, most line-search
    /// iterations per solver iteration, and the relative improvement below which it stops.
    /// The defaults are MuJoCo's own; fewer iterations trade constraint accuracy for speed, as
    /// MuJoCo Playground's locomotion scenes do.
    pub solver_iterations: usize,
    pub solver_ls_iterations: usize,
    pub solver_tolerance: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        let mujoco = crate::model::ModelOptions::default();
        Self {
            dt: 0.005,
            decimation: 4,
            ground_friction: 1.0,
            solver_iterations: mujoco.solver_iterations,
            solver_ls_iterations: mujoco.solver_ls_iterations,
            solver_tolerance: mujoco.solver_tolerance,
        }
    }
}

impl SimConfig {
    pub fn policy_dt(&self) -> f64 {
        self.dt * self.decimation as f64
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    pub action_scale: f64,
    pub clip_actions: f64,
    pub clip_observations: f64,
    /// PD stiffness per joint in DoF order.
    pub kp: [f64; 12],
    /// PD damping per joint in DoF order.
    pub kd: [f64; 12],
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            action_scale: 0.25,
            clip_actions: 100.0,
            clip_observations: 100.0,
            kp: crate::model::KP,
            kd: crate::model::KD,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CommandConfig {
    pub resampling_time_s: f64,
    /// Yaw rate follows a heading command: clip(stiffness * wrap(heading_cmd - heading), ±1).
    pub heading_command: bool,
    pub heading_stiffness: f64,
    pub lin_vel_x: [f64; 2],
    pub lin_vel_y: [f64; 2],
    pub ang_vel_yaw: [f64; 2],
    pub heading: [f64; 2],
    /// Planar commands with |v_xy| below this are set to zero (standing still is trained too).
    pub zero_below: f64,
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            resampling_time_s: 10.0,
            heading_command: true,
            heading_stiffness: 0.5,
            lin_vel_x: [-1.0, 1.0],
            lin_vel_y: [-1.0, 1.0],
            ang_vel_yaw: [-1.0, 1.0],
            heading: [-std::f64::consts::PI, std::f64::consts::PI],
            zero_below: 0.2,
        }
    }
}

/// Uniform observation noise, in units of the raw quantity (multiplied by its observation scale),
/// added during training only.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    pub enabled: bool,
    pub level: f64,
    pub ang_vel: f64,
    pub gravity: f64,
    pub dof_pos: f64,
    pub dof_vel: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self { enabled: true, level: 1.0, ang_vel: 0.2, gravity: 0.05, dof_pos: 0.01, dof_vel: 1.5 }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct InitConfig {
    /// Joint positions at reset are q0 scaled by U(lo, hi) per joint.
    pub joint_scale: [f64; 2],
    /// Base linear and angular velocities at reset are U(-v, v) per component.
    pub base_velocity: f64,
    /// Pelvis height at spawn (m).
    pub spawn_height: f64,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self { joint_scale: [0.5, 1.5], base_velocity: 0.5, spawn_height: crate::model::SPAWN_HEIGHT }
    }
}

/// How a robot's sampled friction coefficient and the ground's combine into the contact friction.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FrictionCombine {
    /// The mean of the two, as PhysX (Isaac Gym, hence legged_gym) combines them by default:
    /// a robot drawn at 0.1 on ground of 1.0 grips at 0.55.
    Average,
    /// The robot's coefficient alone.
    Robot,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DomainRandConfig {
    pub randomize_friction: bool,
    /// Range of the robot's friction coefficient.
    pub friction_range: [f64; 2],
    pub friction_combine: FrictionCombine,
    pub randomize_base_mass: bool,
    pub added_mass_range: [f64; 2],
    /// 0: each robot draws its own friction and added mass. K > 0: the robots are cut into K
    /// contiguous blocks (as terrain columns are) and each block draws one friction and one
    /// added mass that all its robots have (legged_gym draws friction from 64 buckets); on the
    /// plane a block's robots then share one MuJoCo model (`share_models`).
    pub buckets: usize,
    pub push_robots: bool,
    pub push_interval_s: f64,
    pub max_push_vel_xy: f64,
}

impl Default for DomainRandConfig {
    fn default() -> Self {
        Self {
            randomize_friction: true,
            friction_range: [0.1, 1.25],
            friction_combine: FrictionCombine::Average,
            randomize_base_mass: true,
            added_mass_range: [-1.0, 3.0],
            buckets: 0,
            push_robots: true,
            push_interval_s: 5.0,
            max_push_vel_xy: 1.5,
        }
    }
}

impl DomainRandConfig {
    /// The nominal robot: friction 1.0, no added mass, no pushes.
    pub fn nominal() -> Self {
        Self { randomize_friction: false, randomize_base_mass: false, push_robots: false, ..Self::default() }
    }

    /// A robot's (or a bucket's) friction coefficient and added pelvis mass, drawn once when
    /// the robot is built.
    pub fn draw(&self, rng: &mut impl rand::Rng) -> (f64, f64) {
        let friction = if self.randomize_friction { rng.random_range(self.friction_range[0]..=self.friction_range[1]) } else { 1.0 };
        let added_mass = if self.randomize_base_mass { rng.random_range(self.added_mass_range[0]..=self.added_mass_range[1]) } else { 0.0 };
        (friction, added_mass)
    }
}

/// Which failure rule ends an episode.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TerminationRule {
    /// unitree_rl_gym's training rule: trunk contact, |pitch| > max_pitch, |roll| > max_roll.
    Training,
    /// The paper's evaluation criterion (section 4.2).
    Evaluation,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TerminationConfig {
    pub rule: TerminationRule,
    /// Contact force norm (N) on a trunk body above which the episode ends.
    pub contact_force: f64,
    pub max_pitch: f64,
    pub max_roll: f64,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self { rule: TerminationRule::Training, contact_force: 1.0, max_pitch: 1.0, max_roll: 0.8 }
    }
}

/// The paper's fall criterion: base height < min_base_height or |pitch| or |roll| > max_tilt.
/// Always evaluated and reported (`fell`), whichever rule terminates episodes.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EvaluationCriterion {
    pub min_base_height: f64,
    pub max_tilt: f64,
}

impl Default for EvaluationCriterion {
    fn default() -> Self {
        Self { min_base_height: 0.3, max_tilt: 0.5 }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    pub scales: RewardScales,
    /// Clip the per-step total at zero from below (legged_gym's only_positive_rewards).
    pub only_positive: bool,
    pub tracking_sigma: f64,
    pub base_height_target: f64,
    /// Soft joint limits: middle ± soft_dof_pos_limit/2 × range.
    pub soft_dof_pos_limit: f64,
    /// Swing foot height target of the ankle_roll origin (m).
    pub feet_swing_height_target: f64,
    /// Raise the swing target by the rise of the stairs-up tile under the base, so that
    /// feet_swing_height asks for feet that clear the next step rather than 0.08 m of lift
    /// (a G1 walking with the flat target trips over risers above ~0.06 m; `docs/method.md`).
    pub feet_swing_height_adds_rise: bool,
    /// feet_swing_height measures a swing foot from the highest ground within this radius of it
    /// (the point under it and eight on a circle), not from the ground under it; 0 keeps the
    /// ground under it. Near a riser the target then holds the foot above the upper step before
    /// it crosses: a G1 walking up 0.15 m box stairs otherwise catches its toe on the nose and
    /// stalls at the front of a tread (`docs/method.md`, session 13).
    pub feet_swing_clearance_radius: f64,
    /// Gait clock period (s); the right leg is offset by `gait_offset` of a period.
    pub gait_period: f64,
    pub gait_offset: f64,
    /// A leg should be in stance while its phase is below this.
    pub stance_fraction: f64,
    /// Terms scaled by each robot's penalty multiplier (the fuzzy supervisor's output).
    pub multiplied_terms: Vec<RewardTerm>,
}

impl Default for RewardConfig {
    fn default() -> Self {
        use RewardTerm::*;
        Self {
            scales: RewardScales::default(),
            only_positive: true,
            tracking_sigma: 0.25,
            base_height_target: 0.78,
            soft_dof_pos_limit: 0.9,
            feet_swing_height_target: 0.08,
            feet_swing_height_adds_rise: false,
            feet_swing_clearance_radius: 0.0,
            gait_period: 0.8,
            gait_offset: 0.5,
            stance_fraction: 0.55,
            multiplied_terms: vec![
                LinVelZ,
                AngVelXy,
                Orientation,
                BaseHeight,
                DofAcc,
                DofVel,
                ActionRate,
                DofPosLimits,
                HipPos,
                ContactNoVel,
                FeetSwingHeight,
                Collision,
                Torques,
            ],
        }
    }
}

/// How robots move between difficulty rows of a terrain grid.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CurriculumMode {
    /// Each robot stays on a random row.
    None,
    /// legged_gym's rule at every reset: up a row after walking more than half a tile, down after
    /// covering less than half the commanded distance; past the last row, a random row.
    Game,
    /// Every robot on the row set by the trainer's progress (the paper's linear baseline).
    Linear,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainSetup {
    /// Terrain spec: `plane`, `flat`, `stairs:0.15`, `slope:0.3`, ..., or `grid`.
    pub spec: String,
    pub generator: afrl_terrain::TerrainConfig,
    /// Side of the heightfield window each robot carries (m).
    pub window_size: f64,
    /// Stairs tiles as heightfield ramps (`heightfield`) or as solid slabs with vertical risers
    /// (`boxes`).
    pub stairs: crate::ground::StairsGeometry,
    /// Size each robot's heightfield window to the heights inside it rather than to the whole
    /// terrain's range, so MuJoCo's first bounding test discards the geoms above it.
    pub tight_window: bool,
    pub curriculum: CurriculumMode,
    /// Robots start on rows 0..=max_init_level (game curriculum).
    pub max_init_level: usize,
    /// Random offset of the spawn point around the tile's spawn point, per axis (m).
    pub spawn_xy_noise: f64,
    /// Linear curriculum: training iterations over which the row rises from the easiest to the
    /// hardest (0 = the whole run, `train.iterations`).
    pub linear_iterations: u64,
}

impl Default for TerrainSetup {
    fn default() -> Self {
        Self {
            spec: "plane".into(),
            generator: afrl_terrain::TerrainConfig::default(),
            window_size: 12.0,
            stairs: crate::ground::StairsGeometry::Heightfield,
            tight_window: false,
            curriculum: CurriculumMode::Game,
            max_init_level: 5,
            spawn_xy_noise: 1.0,
            linear_iterations: 0,
        }
    }
}

impl TerrainSetup {
    pub fn parsed_spec(&self) -> Result<afrl_terrain::TerrainSpec, ConfigError> {
        self.spec.parse().map_err(|e: afrl_terrain::SpecError| bad("terrain.spec", &self.spec, &e.to_string()))
    }
}

/// Terrain heights around the base (legged_gym's measured_heights), rotated by yaw, observed as
/// clip(z_base - offset - h, -1, 1) * scale; appended to the actor and/or critic observation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HeightScanConfig {
    pub actor: bool,
    pub critic: bool,
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub points_x: usize,
    pub points_y: usize,
    pub offset: f64,
    pub scale: f64,
    /// Uniform noise on the actor's scan (m, before scaling), training only.
    pub noise: f64,
}

impl Default for HeightScanConfig {
    fn default() -> Self {
        Self { actor: false, critic: false, x: [-0.8, 0.8], y: [-0.5, 0.5], points_x: 17, points_y: 11, offset: 0.5, scale: 5.0, noise: 0.1 }
    }
}

impl HeightScanConfig {
    pub fn num_points(&self) -> usize {
        self.points_x * self.points_y
    }
    /// Scan points in the yaw frame of the base, x-major like legged_gym.
    pub fn points(&self) -> Vec<[f64; 2]> {
        let lin = |r: [f64; 2], n: usize, k: usize| if n > 1 { r[0] + (r[1] - r[0]) * k as f64 / (n - 1) as f64 } else { (r[0] + r[1]) / 2.0 };
        let mut p = Vec::with_capacity(self.num_points());
        for i in 0..self.points_x {
            for j in 0..self.points_y {
                p.push([lin(self.x, self.points_x, i), lin(self.y, self.points_y, j)]);
            }
        }
        p
    }
}

/// A configuration value outside its allowed range; the env's keys are relative to the `[env]`
/// table (the CLI adds `env.`).
pub use afrl_validate::ConfigError;
use afrl_validate::{non_negative, positive, range as range_ok};

fn bad(key: &str, value: impl std::fmt::Display, reason: &str) -> ConfigError {
    ConfigError::new(key, value, reason)
}

impl EnvConfig {
    /// Sliding friction of the ground the robots stand on.
    pub fn ground_friction(&self) -> f64 {
        if self.terrain.spec.trim() == "plane" {
            self.sim.ground_friction
        } else {
            self.terrain.generator.friction
        }
    }

    /// Contact friction of a robot whose own coefficient is `robot`.
    pub fn contact_friction(&self, robot: f64) -> f64 {
        match self.domain_rand.friction_combine {
            FrictionCombine::Average => 0.5 * (robot + self.ground_friction()),
            FrictionCombine::Robot => robot,
        }
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("sim.dt", self.sim.dt)?;
        if self.sim.dt > 0.05 {
            return Err(bad("sim.dt", self.sim.dt, "must be at most 0.05 s for stable contact"));
        }
        if self.sim.decimation == 0 || self.sim.decimation > 100 {
            return Err(bad("sim.decimation", self.sim.decimation, "must be in 1..=100"));
        }
        non_negative("sim.ground_friction", self.sim.ground_friction)?;
        for (key, n) in [("sim.solver_iterations", self.sim.solver_iterations), ("sim.solver_ls_iterations", self.sim.solver_ls_iterations)] {
            if !(1..=1000).contains(&n) {
                return Err(bad(key, n, "must be in 1..=1000"));
            }
        }
        non_negative("sim.solver_tolerance", self.sim.solver_tolerance)?;
        positive("episode_length_s", self.episode_length_s)?;
        if self.episode_length_s < self.sim.policy_dt() {
            return Err(bad("episode_length_s", self.episode_length_s, "must be at least one policy step"));
        }
        positive("control.action_scale", self.control.action_scale)?;
        positive("control.clip_actions", self.control.clip_actions)?;
        positive("control.clip_observations", self.control.clip_observations)?;
        for i in 0..12 {
            non_negative(&format!("control.kp[{i}]"), self.control.kp[i])?;
            non_negative(&format!("control.kd[{i}]"), self.control.kd[i])?;
        }
        let c = &self.commands;
        positive("commands.resampling_time_s", c.resampling_time_s)?;
        non_negative("commands.heading_stiffness", c.heading_stiffness)?;
        range_ok("commands.lin_vel_x", c.lin_vel_x)?;
        range_ok("commands.lin_vel_y", c.lin_vel_y)?;
        range_ok("commands.ang_vel_yaw", c.ang_vel_yaw)?;
        range_ok("commands.heading", c.heading)?;
        non_negative("commands.zero_below", c.zero_below)?;
        let n = &self.noise;
        for (k, v) in [("noise.level", n.level), ("noise.ang_vel", n.ang_vel), ("noise.gravity", n.gravity), ("noise.dof_pos", n.dof_pos), ("noise.dof_vel", n.dof_vel)] {
            non_negative(k, v)?;
        }
        range_ok("init.joint_scale", self.init.joint_scale)?;
        non_negative("init.base_velocity", self.init.base_velocity)?;
        positive("init.spawn_height", self.init.spawn_height)?;
        let d = &self.domain_rand;
        range_ok("domain_rand.friction_range", d.friction_range)?;
        if d.friction_range[0] < 0.0 {
            return Err(bad("domain_rand.friction_range", d.friction_range[0], "friction must be >= 0"));
        }
        range_ok("domain_rand.added_mass_range", d.added_mass_range)?;
        if d.added_mass_range[0] <= -17.0 {
            return Err(bad("domain_rand.added_mass_range", d.added_mass_range[0], "would make the pelvis mass non-positive"));
        }
        positive("domain_rand.push_interval_s", d.push_interval_s)?;
        non_negative("domain_rand.max_push_vel_xy", d.max_push_vel_xy)?;
        let t = &self.termination;
        non_negative("termination.contact_force", t.contact_force)?;
        positive("termination.max_pitch", t.max_pitch)?;
        positive("termination.max_roll", t.max_roll)?;
        non_negative("evaluation.min_base_height", self.evaluation.min_base_height)?;
        positive("evaluation.max_tilt", self.evaluation.max_tilt)?;
        let ts = &self.terrain;
        ts.parsed_spec()?;
        ts.generator.validate().map_err(|e| e.within("terrain.generator"))?;
        positive("terrain.window_size", ts.window_size)?;
        if ts.window_size < 8.0 {
            return Err(bad("terrain.window_size", ts.window_size, "must be at least 8 m (the robot and its height scan must stay inside)"));
        }
        non_negative("terrain.spawn_xy_noise", ts.spawn_xy_noise)?;
        let hs = &self.height_scan;
        range_ok("height_scan.x", hs.x)?;
        range_ok("height_scan.y", hs.y)?;
        if hs.points_x == 0 || hs.points_y == 0 || hs.num_points() > 10_000 {
            return Err(bad("height_scan.points_x", hs.points_x, "points_x and points_y must be >= 1 with at most 10000 points"));
        }
        positive("height_scan.scale", hs.scale)?;
        non_negative("height_scan.noise", hs.noise)?;
        let r = &self.rewards;
        for t in ALL_TERMS {
            let v = r.scales.get(t);
            if !v.is_finite() {
                return Err(bad(&format!("rewards.scales.{}", t.name()), v, "must be finite"));
            }
        }
        positive("rewards.tracking_sigma", r.tracking_sigma)?;
        positive("rewards.gait_period", r.gait_period)?;
        non_negative("rewards.feet_swing_clearance_radius", r.feet_swing_clearance_radius)?;
        if !(0.0..=1.0).contains(&r.gait_offset) {
            return Err(bad("rewards.gait_offset", r.gait_offset, "must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&r.stance_fraction) {
            return Err(bad("rewards.stance_fraction", r.stance_fraction, "must be in [0, 1]"));
        }
        if !(r.soft_dof_pos_limit > 0.0 && r.soft_dof_pos_limit <= 1.0) {
            return Err(bad("rewards.soft_dof_pos_limit", r.soft_dof_pos_limit, "must be in (0, 1]"));
        }
        Ok(())
    }

    /// Settings for evaluation and `afrl play`: the nominal robot, no observation noise,
    /// episodes ended by the paper's criterion.
    pub fn for_evaluation(mut self) -> Self {
        self.noise.enabled = false;
        self.domain_rand = DomainRandConfig::nominal();
        self.termination.rule = TerminationRule::Evaluation;
        self.terrain.spawn_xy_noise = 0.0;
        self
    }
}
