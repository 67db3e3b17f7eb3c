//! One way for every config table of afrl to say that a value is out of range: the key path as
//! the user writes it in TOML, the value, and the rule it breaks. A table checks its own fields
//! with keys relative to itself; the table that contains it adds its own name in front
//! ([`ConfigError::within`]). So a key is spelled once, next to its field, and the message names
//! the full path the user has to edit (`env.terrain.generator.tile_size`, `ppo.learning_rate`).

use std::fmt::Display;

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid config value `{key}` = {value}: {reason}")]
pub struct ConfigError {
    pub key: String,
    pub value: String,
    pub reason: String,
}

pub type Checked = Result<(), ConfigError>;

impl ConfigError {
    pub fn new(key: &str, value: impl Display, reason: impl Into<String>) -> Self {
        Self { key: key.to_string(), value: value.to_string(), reason: reason.into() }
    }

    /// The same error seen from the table that contains this one (`table.key`).
    pub fn within(mut self, table: &str) -> Self {
        self.key = format!("{table}.{}", self.key);
        self
    }
}

/// `Err` with the given rule unless `ok`.
pub fn require(ok: bool, key: &str, value: impl Display, reason: &str) -> Checked {
    if ok { Ok(()) } else { Err(ConfigError::new(key, value, reason)) }
}

pub fn positive(key: &str, v: f64) -> Checked {
    require(v.is_finite() && v > 0.0, key, v, "must be a finite number > 0")
}

pub fn non_negative(key: &str, v: f64) -> Checked {
    require(v.is_finite() && v >= 0.0, key, v, "must be a finite number >= 0")
}

/// In [0, 1], or (0, 1] when `open_low`.
pub fn unit(key: &str, v: f64, open_low: bool) -> Checked {
    let ok = v.is_finite() && v <= 1.0 && if open_low { v > 0.0 } else { v >= 0.0 };
    require(ok, key, v, if open_low { "must be in (0, 1]" } else { "must be in [0, 1]" })
}

/// A finite [low, high] with low <= high.
pub fn range(key: &str, r: [f64; 2]) -> Checked {
    require(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1], key, format!("[{}, {}]", r[0], r[1]), "must be a finite [low, high] with low <= high")
}

pub fn at_least_one(key: &str, v: usize) -> Checked {
    require(v >= 1, key, v, "must be >= 1")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_prefix_keys_and_messages_name_the_path() {
        let e = positive("tile_size", -1.0).unwrap_err().within("generator").within("terrain").within("env");
        assert_eq!(e.key, "env.terrain.generator.tile_size");
        assert_eq!(e.to_string(), "invalid config value `env.terrain.generator.tile_size` = -1: must be a finite number > 0");
        assert!(unit("gamma", 1.0, false).is_ok() && unit("clip", 0.0, true).is_err());
        assert!(range("r", [1.0, 0.0]).is_err() && range("r", [0.0, 0.0]).is_ok());
        assert!(non_negative("x", f64::NAN).is_err() && at_least_one("n", 0).is_err());
    }
}
