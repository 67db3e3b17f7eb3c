//! MuJoCo G1 environment.
pub mod model;
