//! Reading TOML configs: unknown keys and out-of-range values are errors that name the key.
use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use std::path::Path;

pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config file {}", path.display()))?;
    parse_toml(&text).with_context(|| format!("in config file {}", path.display()))
}

pub fn parse_toml<T: DeserializeOwned>(text: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| anyhow::anyhow!("{}", e.to_string().trim_end()))
}

/// Loads an env config file (or the defaults) and checks every value.
pub fn env_config(path: Option<&Path>) -> Result<afrl_sim::EnvConfig> {
    let cfg: afrl_sim::EnvConfig = match path {
        Some(p) => read_toml(p)?,
        None => afrl_sim::EnvConfig::default(),
    };
    cfg.validate()?;
    Ok(cfg)
}
