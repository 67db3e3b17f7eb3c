//! The fuzzy terrain controller in the training loop (paper section 5.3, Tables 6–8): each
//! robot's step height → terrain level in [-2, 2] → five reward coefficients, which become that
//! robot's scales for lin_vel_z, orientation, hip_pos, feet_air_time and feet_swing_height.
//!
//! The step height is that of the tile under the robot's base, looked up every policy step, so
//! the coefficients change as soon as a robot walks onto another tile. Tiles without steps
//! (flat, slopes, random ground, obstacles) and ground off the tiles use `no_step_height_m`.

use afrl_fuzzy::controllers::{TerrainLevels, TERRAIN_OUTPUTS};
use afrl_fuzzy::{Batch, Engine};
use afrl_sim::{RewardTerm, VecEnv};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainControllerConfig {
    /// Set the five terms' scales per robot from the tile it is on (off: the config's scales).
    pub enabled: bool,
    /// FLL file of the controller; empty: the project's `controllers/terrain_controller.fll`.
    pub fll: String,
    /// Step height that maps to level 0 (the paper: the deviation from 0.07 m).
    pub reference_m: f64,
    /// Step-height change per level (the paper leaves it open; 0.05 m puts 0.20 m at level 2).
    pub metres_per_level: f64,
    /// Round to whole levels (the paper's five discrete levels) instead of interpolating.
    pub quantize: bool,
    /// Step height assumed on tiles without steps and off the tiles (0: flat ground).
    pub no_step_height_m: f64,
    /// The outputs that set reward scales (default: all five, the paper's). A term left out
    /// keeps the config's scale, which is what its `Method/terrain_<term>_*` scalars then show.
    pub terms: Vec<RewardTerm>,
}

impl Default for TerrainControllerConfig {
    fn default() -> Self {
        let l = TerrainLevels::default();
        Self { enabled: false, fll: String::new(), reference_m: l.reference_m, metres_per_level: l.metres_per_level, quantize: l.quantize, no_step_height_m: 0.0, terms: five_terms() }
    }
}

/// The controller's five terms, in the tables' order.
pub fn five_terms() -> Vec<RewardTerm> {
    TERRAIN_OUTPUTS.iter().map(|n| RewardTerm::from_name(n).expect("the controller's outputs are reward terms")).collect()
}

#[derive(Debug, thiserror::Error)]
pub enum TerrainControllerError {
    #[error(transparent)]
    Config(#[from] afrl_validate::ConfigError),
    #[error("cannot read the terrain controller's FLL file {path}: {reason}")]
    Fll { path: String, reason: String },
    #[error("the terrain controller's engine needs input `terrain_level` and outputs {TERRAIN_OUTPUTS:?}; {0}")]
    Variables(String),
    #[error("the terrain controller needs a terrain (env.terrain.spec is `plane`)")]
    NoTerrain,
    #[error(transparent)]
    Env(#[from] afrl_sim::EnvError),
}

impl TerrainControllerConfig {
    /// Keys relative to `[method.terrain_controller]`.
    pub fn validate(&self) -> Result<(), TerrainControllerError> {
        use afrl_validate::{non_negative, positive};
        positive("metres_per_level", self.metres_per_level)?;
        non_negative("reference_m", self.reference_m)?;
        non_negative("no_step_height_m", self.no_step_height_m)?;
        let five = five_terms();
        for t in &self.terms {
            if !five.contains(t) {
                return Err(afrl_validate::ConfigError::new("terms", t.name(), format!("not one of the controller's outputs {TERRAIN_OUTPUTS:?}")).into());
            }
        }
        Ok(())
    }

    pub fn levels(&self) -> TerrainLevels {
        TerrainLevels { reference_m: self.reference_m, metres_per_level: self.metres_per_level, quantize: self.quantize }
    }
}

pub struct TerrainController {
    cfg: TerrainControllerConfig,
    engine: Engine,
    batch: Batch,
    input: usize,
    /// (engine output index, reward term) for the five outputs, in TERRAIN_OUTPUTS order.
    outputs: Vec<(usize, RewardTerm)>,
    coefficients: Vec<[f64; 5]>,
    /// One term's scales for all robots, reused every step.
    column: Vec<f64>,
}

impl TerrainController {
    pub fn new(cfg: TerrainControllerConfig, env: &VecEnv) -> Result<Self, TerrainControllerError> {
        cfg.validate()?;
        if env.ground().terrain.is_none() {
            return Err(TerrainControllerError::NoTerrain);
        }
        let (origin, text) = if cfg.fll.is_empty() {
            ("(built-in)".to_string(), afrl_fuzzy::controllers::TERRAIN_CONTROLLER_FLL.to_string())
        } else {
            (cfg.fll.clone(), std::fs::read_to_string(&cfg.fll).map_err(|e| TerrainControllerError::Fll { path: cfg.fll.clone(), reason: e.to_string() })?)
        };
        let engine = afrl_fuzzy::engine_from_fll(&text).map_err(|e| TerrainControllerError::Fll { path: origin, reason: e.to_string() })?;
        let input = engine.input_index("terrain_level").ok_or_else(|| TerrainControllerError::Variables("input `terrain_level` is missing".into()))?;
        let mut outputs = Vec::new();
        for name in TERRAIN_OUTPUTS {
            let o = engine.output_index(name).ok_or_else(|| TerrainControllerError::Variables(format!("output `{name}` is missing")))?;
            let term = RewardTerm::from_name(name).expect("the controller's outputs are reward terms");
            outputs.push((o, term));
        }
        let n = env.num_robots();
        Ok(Self { batch: engine.new_batch(n), engine, input, outputs, coefficients: vec![[0.0; 5]; n], column: vec![0.0; n], cfg })
    }

    pub fn config(&self) -> &TerrainControllerConfig {
        &self.cfg
    }

    /// Step height under robot `i` by this controller's rule.
    pub fn step_height_under(&self, env: &VecEnv, i: usize) -> f64 {
        let p = env.base_state(i).pos;
        env.tile_at(p[0], p[1]).and_then(|t| t.kind.step_height()).unwrap_or(self.cfg.no_step_height_m)
    }

    /// Call after every `env.step` (and once before training): looks up each robot's tile,
    /// evaluates the controller for all robots in one batch and sets the five scales per robot,
    /// effective from the env's next step.
    pub fn update(&mut self, env: &mut VecEnv) -> Result<(), TerrainControllerError> {
        let levels = self.cfg.levels();
        for i in 0..env.num_robots() {
            let h = self.step_height_under(env, i);
            self.batch.input_mut(self.input)[i] = levels.level(h);
        }
        self.engine.process_batch(&mut self.batch);
        for (k, &(o, term)) in self.outputs.iter().enumerate() {
            if !self.cfg.terms.contains(&term) {
                for (i, c) in self.coefficients.iter_mut().enumerate() {
                    c[k] = env.robot_reward_scale(i, term);
                }
                continue;
            }
            for (i, (c, &v)) in self.column.iter_mut().zip(self.batch.output(o)).enumerate() {
                // A NaN (no rule fired in a custom engine) keeps the config's scale.
                *c = if v.is_finite() { v } else { env.reward_scale(term) };
                self.coefficients[i][k] = *c;
            }
            env.set_robot_reward_scales(term, &self.column)?;
        }
        Ok(())
    }

    /// Mean and standard deviation over the robots of each coefficient, for logging.
    pub fn stats(&self) -> [(f64, f64); 5] {
        let n = self.coefficients.len().max(1) as f64;
        let mut out = [(0.0, 0.0); 5];
        for (k, o) in out.iter_mut().enumerate() {
            let mean = self.coefficients.iter().map(|c| c[k]).sum::<f64>() / n;
            let var = self.coefficients.iter().map(|c| (c[k] - mean).powi(2)).sum::<f64>() / n;
            *o = (mean, var.sqrt());
        }
        out
    }
}
