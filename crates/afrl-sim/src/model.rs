use mujoco_rs::prelude::*;
pub fn version() -> i32 { unsafe { mujoco_rs::mujoco_c::mj_version() } }
