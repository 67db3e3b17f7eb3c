//! What several test files of the env share.
use afrl_sim::config::{DomainRandConfig, EnvConfig};

/// The nominal robot (no noise, no randomization, the default pose, no spawn offset) on the
/// terrain `spec`, stepped on one thread.
pub fn on(spec: &str) -> EnvConfig {
    let mut c = EnvConfig::default();
    c.noise.enabled = false;
    c.domain_rand = DomainRandConfig::nominal();
    c.init.joint_scale = [1.0, 1.0];
    c.init.base_velocity = 0.0;
    c.terrain.spec = spec.into();
    c.terrain.spawn_xy_noise = 0.0;
    c.threads = 1;
    c
}
