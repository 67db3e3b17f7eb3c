//! The MuJoCo G1 12-DoF model and a vectorized locomotion environment for it.
pub mod mj;
pub mod model;
