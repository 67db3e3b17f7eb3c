//! afrl's recurrent PPO learner, with rsl_rl's semantics (see `docs/learner.md`).
//!
//! - [`config`]: `PpoConfig` (defaults = the G1 facts sheet) and its validation.
//! - [`params`]: the actor-critic's flat parameters under PyTorch names.
//! - [`graph`]: the burn autodiff forward and the PPO loss.
//! - [`inference`]: plain-Rust forward for rollouts.
//! - [`lstm`], [`fused`]: fused CPU LSTM / whole-network forward and backward used by the
//!   training graph on CPUs.
//! - [`storage`]: rollout buffers, GAE, padded recurrent mini-batches.
//! - [`mirror`]: symmetry augmentation of a rollout through the env's mirror maps.
//! - [`ppo`]: Adam, gradient clipping, adaptive learning rate, the update loop.
//! - [`runner`]: the `VecEnv` trait and the `Learner`.
//! - [`checkpoint`]: save / resume / export.
//! - [`collective`]: what data-parallel training needs from its processes (`Solo`: one).
//! - [`bench`]: the learner benchmark behind `afrl bench learner`.
//! - [`envs`]: a tiny vectorised control task used to prove learning.

pub mod bench;
mod bf16;
pub mod checkpoint;
pub mod collective;
pub mod config;
pub mod envs;
pub mod fused;
pub mod graph;
pub mod inference;
mod kernels;
mod linalg;
pub mod lstm;
pub mod mirror;
pub mod params;
pub mod ppo;
pub mod runner;
pub mod storage;

pub use bench::{bench_learner, BenchOptions, BenchResult};
pub use collective::{Collective, Solo};
pub use bf16::amx_available;
pub use config::{Arch, MatmulPrecision, PolicyConfig, PpoConfig, Schedule, Symmetry};
pub use mirror::{MirrorMaps, SignedMap};
pub use params::{Dims, ModelSpec};
pub use runner::{IterationStats, Learner, Observations, StepResult, VecEnv};

#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    #[error(transparent)]
    Config(#[from] afrl_validate::ConfigError),
    #[error("environment: {0}")]
    Env(String),
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    #[error("training diverged: {0}")]
    NonFinite(String),
}
