//! The MuJoCo G1 12-DoF model and a vectorized locomotion environment for it, with the
//! conventions of unitree_rl_gym (observations, rewards, commands, randomization).
//! Knows nothing of learning algorithms.
pub mod bench;
pub mod config;
pub mod env;
pub mod ground;
pub mod math;
pub mod mj;
pub mod mjbatch;
pub mod model;
pub mod obs;
pub mod render;
pub mod rewards;
pub mod symmetry;
pub mod robot;

pub use config::EnvConfig;
pub use env::{EnvError, EnvState, VecEnv};
pub use rewards::{RewardTerm, ALL_TERMS, NUM_TERMS};
pub use robot::{EpisodeRecord, NUM_ACTIONS, NUM_CRITIC_OBS, NUM_OBS};
