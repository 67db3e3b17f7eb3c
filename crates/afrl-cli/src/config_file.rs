//! The project's TOML config file: `[env]` (and, as they land, the learner's and the method's
//! tables). Unknown keys anywhere and out-of-range values are errors that name the key.
use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConfigFile {
    pub env: afrl_sim::EnvConfig,
}

pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config file {}", path.display()))?;
    parse_toml(&text).with_context(|| format!("in config file {}", path.display()))
}

pub fn parse_toml<T: DeserializeOwned>(text: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| anyhow::anyhow!("{}", e.to_string().trim_end()))
}

/// Loads a config file (or the defaults) and checks every value.
pub fn load(path: Option<&Path>) -> Result<ConfigFile> {
    let cfg: ConfigFile = match path {
        Some(p) => read_toml(p)?,
        None => ConfigFile::default(),
    };
    cfg.env.validate().with_context(|| match path {
        Some(p) => format!("in config file {}", p.display()),
        None => "in the built-in config".into(),
    })?;
    Ok(cfg)
}

pub fn env_config(path: Option<&Path>) -> Result<afrl_sim::EnvConfig> {
    Ok(load(path)?.env)
}
