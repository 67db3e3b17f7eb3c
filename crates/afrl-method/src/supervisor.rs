//! Velocity error and stability index per robot → the fuzzy engine (batched) → penalty
//! multipliers in the env.

use afrl_fuzzy::{Batch, Engine};
use afrl_sim::VecEnv;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorConfig {
    /// Drive the penalty multiplier during training (off: every multiplier stays 1).
    pub enabled: bool,
    /// FLL file of the supervisor; empty: the project's `controllers/stability_supervisor.fll`.
    pub fll: String,
    /// Velocity error is (|cmd_xy| - v · cmd_xy/|cmd_xy|) / this, clamped to [-1, 1] (m/s).
    pub velocity_error_scale: f64,
    /// Time constant of the average of the vibration measure (s).
    pub stability_time_constant_s: f64,
    /// Mean squared joint acceleration ((rad/s²)²) at which the stability index is exp(-1).
    pub vibration_ref: f64,
    /// Training iteration from which the multipliers are applied (before it they stay 1 while the
    /// inputs are still tracked), e.g. after the exploration noise has come down.
    pub start_iteration: u64,
    /// Start the multipliers (not before `start_iteration`) only once the in-training
    /// evaluation shows a plateau: its robots stand (survival ≥ `plateau_min_survival` on the
    /// first of `train.eval.terrains`) and their forward speed has not risen by more than
    /// `plateau_min_gain_mps` over its best for `plateau_iterations` (see `plateau`). Needs
    /// `train.eval.interval` > 0.
    pub start_on_plateau: bool,
    pub plateau_min_survival: f64,
    /// m/s.
    pub plateau_min_gain_mps: f64,
    pub plateau_iterations: u64,
    /// Vibration that PPO's exploration noise itself causes, per unit of action-noise variance
    /// ((rad/s²)² per std²): the stability index reads only the vibration beyond
    /// this × std², so exploration is not mistaken for shaking. 0: no discount (the raw
    /// measure). Calibrated on the flat walker (docs/method.md).
    pub noise_vibration_per_std2: f64,
    /// Which reading of the paper's Rule 1 the built-in engine uses (ignored with `fll`).
    pub variant: SupervisorVariant,
}

/// The two readings of Table 2's Rule 1 (see docs/method.md and the paper notes).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SupervisorVariant {
    /// Table 2 as printed: a large tracking error gives Large penalties whatever the stability.
    #[default]
    Table2,
    /// Sections 6.1 and 7: a stable robot with a large tracking error (stagnant) gets relaxed
    /// penalties (Small); Rule 5's lock still gives Large to an unstable one.
    RelaxStagnant,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            fll: String::new(),
            velocity_error_scale: 1.0,
            stability_time_constant_s: 0.25,
            vibration_ref: 2.0e4,
            start_iteration: 0,
            start_on_plateau: false,
            plateau_min_survival: 0.95,
            plateau_min_gain_mps: 0.05,
            plateau_iterations: 150,
            noise_vibration_per_std2: NOISE_VIBRATION_PER_STD2,
            variant: SupervisorVariant::Table2,
        }
    }
}

/// Calibrated on the flat walker with Gaussian action noise (test
/// `exploration_noise_is_discounted_but_a_shaking_robot_still_locks`, docs/method.md).
pub const NOISE_VIBRATION_PER_STD2: f64 = 1.5e5;

#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    #[error(transparent)]
    Config(#[from] afrl_validate::ConfigError),
    #[error("cannot read the supervisor's FLL file {path}: {reason}")]
    Fll { path: String, reason: String },
    #[error("the supervisor's engine needs inputs `velocity_error`, `stability_index` and output `penalty_multiplier`; {0}")]
    Variables(String),
    #[error(transparent)]
    Env(#[from] afrl_sim::EnvError),
}

impl SupervisorConfig {
    /// Keys relative to `[method.supervisor]`.
    pub fn validate(&self) -> Result<(), SupervisorError> {
        use afrl_validate::{non_negative, positive};
        positive("velocity_error_scale", self.velocity_error_scale)?;
        positive("stability_time_constant_s", self.stability_time_constant_s)?;
        positive("vibration_ref", self.vibration_ref)?;
        non_negative("noise_vibration_per_std2", self.noise_vibration_per_std2)?;
        afrl_validate::require((0.0..=1.0).contains(&self.plateau_min_survival), "plateau_min_survival", self.plateau_min_survival, "must be in [0, 1]")?;
        non_negative("plateau_min_gain_mps", self.plateau_min_gain_mps)?;
        afrl_validate::at_least_one("plateau_iterations", self.plateau_iterations as usize)?;
        Ok(())
    }

    /// The plateau rule's settings.
    pub fn plateau_rule(&self) -> crate::plateau::PlateauRule {
        crate::plateau::PlateauRule { min_survival: self.plateau_min_survival, min_gain_mps: self.plateau_min_gain_mps, iterations: self.plateau_iterations }
    }
}

/// What the supervisor carries between iterations: per robot, the averaged vibration, the
/// joint velocities it is measured from, and the multiplier last applied. (Earlier versions
/// saved the three as a JSON array, which this type also reads.)
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SupervisorState {
    pub vibration: Vec<f64>,
    pub last_dof_vel: Vec<[f64; 12]>,
    pub multipliers: Vec<f32>,
}

pub struct StabilitySupervisor {
    cfg: SupervisorConfig,
    engine: Engine,
    batch: Batch,
    inputs: [usize; 2],
    output: usize,
    last_dof_vel: Vec<[f64; 12]>,
    vibration: Vec<f64>,
    multipliers: Vec<f32>,
    policy_dt: f64,
    /// Current std of PPO's action noise (set by the trainer before each iteration).
    action_std: f64,
}

impl StabilitySupervisor {
    pub fn new(cfg: SupervisorConfig, env: &VecEnv) -> Result<Self, SupervisorError> {
        cfg.validate()?;
        let text = if cfg.fll.is_empty() {
            match cfg.variant {
                SupervisorVariant::Table2 => afrl_fuzzy::controllers::STABILITY_SUPERVISOR_FLL.to_string(),
                SupervisorVariant::RelaxStagnant => afrl_fuzzy::controllers::STABILITY_SUPERVISOR_RELAX_STAGNANT_FLL.to_string(),
            }
        } else {
            std::fs::read_to_string(&cfg.fll).map_err(|e| SupervisorError::Fll { path: cfg.fll.clone(), reason: e.to_string() })?
        };
        let engine = afrl_fuzzy::engine_from_fll(&text).map_err(|e| SupervisorError::Fll { path: if cfg.fll.is_empty() { "(built-in)".into() } else { cfg.fll.clone() }, reason: e.to_string() })?;
        let find_in = |n: &str| engine.input_index(n).ok_or_else(|| SupervisorError::Variables(format!("input `{n}` is missing")));
        let inputs = [find_in("velocity_error")?, find_in("stability_index")?];
        let output = engine.output_index("penalty_multiplier").ok_or_else(|| SupervisorError::Variables("output `penalty_multiplier` is missing".into()))?;
        let n = env.num_robots();
        Ok(Self {
            batch: engine.new_batch(n),
            engine,
            inputs,
            output,
            last_dof_vel: (0..n).map(|i| env.dof_vel(i)).collect(),
            vibration: vec![0.0; n],
            multipliers: vec![1.0; n],
            policy_dt: env.config().sim.policy_dt(),
            action_std: 0.0,
            cfg,
        })
    }

    pub fn config(&self) -> &SupervisorConfig {
        &self.cfg
    }

    /// Signed, normalized velocity tracking error: positive when slower than commanded.
    pub fn velocity_error(&self, cmd: [f64; 3], lin_vel: [f64; 3]) -> f64 {
        let c = (cmd[0] * cmd[0] + cmd[1] * cmd[1]).sqrt();
        let along = if c > 1e-9 { (lin_vel[0] * cmd[0] + lin_vel[1] * cmd[1]) / c } else { -(lin_vel[0] * lin_vel[0] + lin_vel[1] * lin_vel[1]).sqrt() };
        ((c - along) / self.cfg.velocity_error_scale).clamp(-1.0, 1.0)
    }

    /// The std of the policy's action noise during the coming rollout (mean over actions).
    pub fn set_action_std(&mut self, std: f64) {
        self.action_std = if std.is_finite() { std.max(0.0) } else { 0.0 };
    }

    /// Stability index in [0, 1] (1 = smooth) of robot `i`: its averaged vibration beyond what
    /// the current exploration noise explains.
    pub fn stability_index(&self, i: usize) -> f64 {
        let noise = self.cfg.noise_vibration_per_std2 * self.action_std * self.action_std;
        (-(self.vibration[i] - noise).max(0.0) / self.cfg.vibration_ref).exp()
    }

    /// The q-quantiles (each in 0..1) of the robots' current multipliers (nearest rank), from
    /// one sort.
    pub fn multiplier_percentiles<const N: usize>(&self, qs: [f64; N]) -> [f64; N] {
        let mut m: Vec<f32> = self.multipliers.clone();
        m.sort_by(|a, b| a.total_cmp(b));
        qs.map(|q| {
            let k = ((q.clamp(0.0, 1.0) * (m.len() as f64 - 1.0)).round() as usize).min(m.len().saturating_sub(1));
            m.get(k).map_or(f64::NAN, |&v| v as f64)
        })
    }

    /// Mean and largest raw vibration measure over the robots ((rad/s²)²).
    pub fn vibration_means(&self) -> (f64, f64) {
        let n = self.vibration.len().max(1) as f64;
        (self.vibration.iter().sum::<f64>() / n, self.vibration.iter().cloned().fold(0.0, f64::max))
    }

    pub fn multipliers(&self) -> &[f32] {
        &self.multipliers
    }

    /// Call after every `env.step`: updates each robot's vibration average (restarted where an
    /// episode ended), evaluates the supervisor for all robots in one batch and, if `apply`, sets
    /// the multipliers that the env applies from its next step (otherwise they stay 1).
    pub fn update(&mut self, env: &mut VecEnv, apply: bool) -> Result<(), SupervisorError> {
        let alpha = (self.policy_dt / self.cfg.stability_time_constant_s).min(1.0);
        for i in 0..env.num_robots() {
            let qd = env.dof_vel(i);
            if env.dones()[i] {
                self.vibration[i] = 0.0;
            } else {
                let acc2 = (0..12).map(|j| ((qd[j] - self.last_dof_vel[i][j]) / self.policy_dt).powi(2)).sum::<f64>() / 12.0;
                self.vibration[i] += alpha * (acc2 - self.vibration[i]);
            }
            self.last_dof_vel[i] = qd;
            let e = self.velocity_error(env.command(i), env.base_state(i).lin_vel);
            let s = self.stability_index(i);
            self.batch.input_mut(self.inputs[0])[i] = e;
            self.batch.input_mut(self.inputs[1])[i] = s;
        }
        self.engine.process_batch(&mut self.batch);
        for (m, &v) in self.multipliers.iter_mut().zip(self.batch.output(self.output)) {
            // A NaN (no rule fired in a custom engine) leaves the penalties unscaled.
            *m = if apply && v.is_finite() { v.max(0.0) as f32 } else { 1.0 };
        }
        env.set_penalty_multipliers(&self.multipliers)?;
        Ok(())
    }

    /// The supervisor's own state, so a resumed run continues exactly.
    pub fn state(&self) -> SupervisorState {
        SupervisorState { vibration: self.vibration.clone(), last_dof_vel: self.last_dof_vel.clone(), multipliers: self.multipliers.clone() }
    }

    pub fn restore(&mut self, s: &SupervisorState) -> Result<(), String> {
        let n = self.vibration.len();
        if s.vibration.len() != n || s.last_dof_vel.len() != n || s.multipliers.len() != n {
            return Err(format!("supervisor state has {} robots, this run {n}", s.vibration.len()));
        }
        self.vibration.clone_from(&s.vibration);
        self.last_dof_vel.clone_from(&s.last_dof_vel);
        self.multipliers.clone_from(&s.multipliers);
        Ok(())
    }

    /// Mean stability index and multiplier over the robots, for logging.
    pub fn means(&self) -> (f64, f64) {
        let n = self.multipliers.len() as f64;
        let s = (0..self.multipliers.len()).map(|i| self.stability_index(i)).sum::<f64>() / n;
        let m = self.multipliers.iter().map(|&v| v as f64).sum::<f64>() / n;
        (s, m)
    }
}
