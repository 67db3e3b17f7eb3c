//! Learner configuration. Defaults are the G1 settings of `G1-FACTS.md` (rsl_rl v1.0.2 as
//! pinned by unitree_rl_gym), so an empty `[ppo]` table trains like that stack.

use afrl_validate::ConfigError;
use serde::{Deserialize, Serialize};

use crate::PpoError;

/// Network family of the actor and the critic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arch {
    /// LSTM memory (one layer) followed by an ELU MLP head, as rsl_rl's `ActorCriticRecurrent`.
    Lstm,
    /// Plain ELU MLP, as rsl_rl's `ActorCritic`.
    Mlp,
}

/// Use of the environment's left-right symmetry in the update (`docs/learner.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Symmetry {
    /// The batch as collected.
    #[default]
    None,
    /// Every trajectory also enters the batch mirrored (observations, actions and the old
    /// policy's mean through the env's maps; advantages and returns unchanged).
    Augment,
    /// The batch as collected, plus `mirror_loss_coef` times the mean squared gap between the
    /// actor's mean on the mirrored history and the mirror of its mean on the original one
    /// (the latter held fixed): a penalty on asymmetry instead of twice the data.
    #[serde(rename = "mirror-loss")]
    MirrorLoss,
}

/// Arithmetic of matrix products (`PpoConfig::backward_precision`: the backward pass of the fused
/// CPU networks in the update). Rollouts, evaluation, exported policies and every forward pass
/// run in f32.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MatmulPrecision {
    /// f32 inputs and sums.
    #[default]
    F32,
    /// Inputs rounded to bf16, exact products, f32 sums, as PyTorch's bf16 autocast does: on
    /// Intel AMX where the CPU has it, else the same rounding before the f32 kernel (slower
    /// than f32 there; it reproduces a bf16 run's arithmetic on another machine). Faster
    /// updates, but slower learning in the G1 runs measured so far (`docs/learner.md`).
    Bf16,
}

/// Learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    /// Adapt the rate to the measured KL divergence of every mini-batch.
    Adaptive,
    /// Keep `learning_rate`.
    Fixed,
}

/// Actor-critic architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    pub arch: Arch,
    /// LSTM hidden size, used when `arch = "lstm"`.
    pub rnn_hidden_size: usize,
    /// Hidden widths of the actor's MLP head (after the LSTM, or on the observation).
    pub actor_hidden_dims: Vec<usize>,
    /// Hidden widths of the critic's MLP head.
    pub critic_hidden_dims: Vec<usize>,
    /// Initial value of the state-independent action standard deviation.
    pub init_noise_std: f32,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            arch: Arch::Lstm,
            rnn_hidden_size: 64,
            actor_hidden_dims: vec![32],
            critic_hidden_dims: vec![32],
            init_noise_std: 0.8,
        }
    }
}

/// PPO hyper-parameters (names follow rsl_rl's `algorithm` / `runner` config where one exists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Transitions collected per environment and iteration.
    pub num_steps_per_env: usize,
    pub num_learning_epochs: usize,
    /// Mini-batches per epoch; the recurrent generator splits the environments into this many groups.
    pub num_mini_batches: usize,
    pub clip_param: f32,
    pub gamma: f32,
    pub lam: f32,
    pub value_loss_coef: f32,
    pub use_clipped_value_loss: bool,
    pub entropy_coef: f32,
    pub learning_rate: f32,
    pub schedule: Schedule,
    pub desired_kl: f32,
    pub min_lr: f32,
    pub max_lr: f32,
    pub max_grad_norm: f32,
    /// Seed of the learner's RNG (action noise, parameter initialisation).
    pub seed: u64,
    pub policy: PolicyConfig,
    pub symmetry: Symmetry,
    /// Weight of the mirror loss (`symmetry = "mirror-loss"` only).
    pub mirror_loss_coef: f32,
    /// With `symmetry = "augment"`: whether the critic also learns on the mirrored twins (true,
    /// as rsl_rl's augmentation does), or on the collected transitions only (false), which
    /// halves the critic's share of the update.
    pub mirror_critic: bool,
    /// Arithmetic of the matrix products in the update's backward pass (the gradients); the
    /// forward, and with it every loss, ratio and KL, stays f32 (`docs/learner.md`).
    pub backward_precision: MatmulPrecision,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            num_steps_per_env: 24,
            num_learning_epochs: 5,
            num_mini_batches: 4,
            clip_param: 0.2,
            gamma: 0.99,
            lam: 0.95,
            value_loss_coef: 1.0,
            use_clipped_value_loss: true,
            entropy_coef: 0.01,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            desired_kl: 0.01,
            min_lr: 1e-5,
            max_lr: 1e-2,
            max_grad_norm: 1.0,
            seed: 1,
            policy: PolicyConfig::default(),
            symmetry: Symmetry::None,
            mirror_loss_coef: 1.0,
            mirror_critic: true,
            backward_precision: MatmulPrecision::F32,
        }
    }
}

// Keys are relative to the `[ppo]` table; the CLI adds `ppo.`.
fn bad(key: &str, value: impl std::fmt::Display, reason: &str) -> PpoError {
    PpoError::Config(ConfigError::new(key, value, reason))
}

fn check_unit(key: &str, v: f32, open_low: bool) -> Result<(), PpoError> {
    Ok(afrl_validate::unit(key, v as f64, open_low)?)
}

fn check_pos(key: &str, v: f32) -> Result<(), PpoError> {
    Ok(afrl_validate::positive(key, v as f64)?)
}

fn check_nonneg(key: &str, v: f32) -> Result<(), PpoError> {
    Ok(afrl_validate::non_negative(key, v as f64)?)
}

impl PpoConfig {
    /// Checks every value; the error names the offending key relative to `[ppo]`.
    pub fn validate(&self) -> Result<(), PpoError> {
        for (key, v) in [
            ("num_steps_per_env", self.num_steps_per_env),
            ("num_learning_epochs", self.num_learning_epochs),
            ("num_mini_batches", self.num_mini_batches),
        ] {
            if v == 0 {
                return Err(bad(key, v, "must be >= 1"));
            }
        }
        check_unit("gamma", self.gamma, false)?;
        check_unit("lam", self.lam, false)?;
        check_unit("clip_param", self.clip_param, true)?;
        check_nonneg("value_loss_coef", self.value_loss_coef)?;
        check_nonneg("entropy_coef", self.entropy_coef)?;
        check_nonneg("mirror_loss_coef", self.mirror_loss_coef)?;
        check_pos("learning_rate", self.learning_rate)?;
        check_pos("desired_kl", self.desired_kl)?;
        check_pos("min_lr", self.min_lr)?;
        check_pos("max_lr", self.max_lr)?;
        check_pos("max_grad_norm", self.max_grad_norm)?;
        if self.min_lr > self.max_lr {
            return Err(bad("min_lr", self.min_lr, &format!("must be <= max_lr ({})", self.max_lr)));
        }
        if self.schedule == Schedule::Adaptive
            && !(self.min_lr..=self.max_lr).contains(&self.learning_rate)
        {
            return Err(bad(
                "learning_rate",
                self.learning_rate,
                &format!("must lie in [min_lr, max_lr] = [{}, {}] with the adaptive schedule", self.min_lr, self.max_lr),
            ));
        }
        if !self.mirror_critic && self.symmetry != Symmetry::Augment {
            return Err(bad("mirror_critic", false, &format!("applies to the mirrored twins of symmetry = \"augment\" only (symmetry is {:?})", self.symmetry)));
        }
        let p = &self.policy;
        if p.arch == Arch::Lstm && p.rnn_hidden_size == 0 {
            return Err(bad("policy.rnn_hidden_size", 0, "must be >= 1"));
        }
        for (key, dims) in [
            ("policy.actor_hidden_dims", &p.actor_hidden_dims),
            ("policy.critic_hidden_dims", &p.critic_hidden_dims),
        ] {
            if dims.contains(&0) {
                return Err(bad(key, format!("{dims:?}"), "widths must be >= 1"));
            }
        }
        check_pos("policy.init_noise_std", p.init_noise_std)?;
        Ok(())
    }

    /// Checks what depends on the environment: the recurrent generator needs whole robots per
    /// mini-batch, so the robot count must divide evenly.
    pub fn validate_for(&self, num_envs: usize) -> Result<(), PpoError> {
        self.validate()?;
        if num_envs == 0 {
            return Err(bad("num_envs", 0, "must be >= 1"));
        }
        if num_envs % self.num_mini_batches != 0 {
            return Err(bad(
                "num_mini_batches",
                self.num_mini_batches,
                &format!("must divide the number of environments ({num_envs})"),
            ));
        }
        Ok(())
    }
}
