//! Terrain spec strings, used everywhere a terrain is chosen: `flat`, `stairs:0.15`,
//! `stairs-down:0.10`, `straight-stairs:0.12`, `slope:0.3`, `incline:0.2`, `random:0.08`,
//! `obstacles:0.1`, or `grid` for the configured training grid.

use serde::{Deserialize, Serialize};
use std::fmt;

/// One kind of sub-terrain tile with its exact parameter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "value", rename_all = "kebab-case")]
pub enum TileKind {
    Flat,
    /// Pyramid stairs climbed going outward from the central platform (the centre is a pit):
    /// step height in metres.
    StairsUp(f64),
    /// Pyramid stairs descended going outward (the centre is the top): step height in metres.
    StairsDown(f64),
    /// One flight of stairs rising along +x: step height in metres.
    StraightStairs(f64),
    /// The paper's rough slope: an incline plus a random field whose maximum height variation
    /// (peak to peak) is the parameter, in metres.
    RoughSlope(f64),
    /// Smooth pyramid slope rising toward the centre: grade (rise over run).
    Incline(f64),
    /// Random uniform heights, peak to peak in metres, on flat ground.
    Random(f64),
    /// Discrete rectangular obstacles of the given height (metres).
    Obstacles(f64),
}

impl TileKind {
    pub fn name(&self) -> &'static str {
        match self {
            TileKind::Flat => "flat",
            TileKind::StairsUp(_) => "stairs",
            TileKind::StairsDown(_) => "stairs-down",
            TileKind::StraightStairs(_) => "straight-stairs",
            TileKind::RoughSlope(_) => "slope",
            TileKind::Incline(_) => "incline",
            TileKind::Random(_) => "random",
            TileKind::Obstacles(_) => "obstacles",
        }
    }

    /// Step height of the stair kinds (their rise); None for tiles without steps.
    pub fn step_height(&self) -> Option<f64> {
        match *self {
            TileKind::StairsUp(h) | TileKind::StairsDown(h) | TileKind::StraightStairs(h) => Some(h),
            _ => None,
        }
    }

    /// Rise that a robot walking out from the tile's spawn point must step *up*: the stairs-up
    /// kinds' rise, 0 for every other tile (stairs down are stepped down, not over).
    pub fn rise_to_climb(&self) -> f64 {
        match *self {
            TileKind::StairsUp(h) | TileKind::StraightStairs(h) => h,
            _ => 0.0,
        }
    }

    /// The requested quantity (step height, height variation, grade, obstacle height).
    pub fn parameter(&self) -> f64 {
        match *self {
            TileKind::Flat => 0.0,
            TileKind::StairsUp(v)
            | TileKind::StairsDown(v)
            | TileKind::StraightStairs(v)
            | TileKind::RoughSlope(v)
            | TileKind::Incline(v)
            | TileKind::Random(v)
            | TileKind::Obstacles(v) => v,
        }
    }
}

impl fmt::Display for TileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TileKind::Flat => write!(f, "flat"),
            k => write!(f, "{}:{}", k.name(), k.parameter()),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TerrainSpec {
    /// A plane (no heightfield at all).
    Plane,
    /// One tile of one kind, all robots on it.
    Single(TileKind),
    /// The configured curriculum grid (rows = difficulty, columns = kinds).
    Grid,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("invalid terrain spec `{spec}`: {reason} (examples: flat, stairs:0.15, stairs-down:0.10, straight-stairs:0.12, slope:0.3, incline:0.2, random:0.08, obstacles:0.1, grid)")]
pub struct SpecError {
    pub spec: String,
    pub reason: String,
}

impl std::str::FromStr for TerrainSpec {
    type Err = SpecError;
    fn from_str(s: &str) -> Result<Self, SpecError> {
        let err = |reason: &str| SpecError { spec: s.to_string(), reason: reason.to_string() };
        let t = s.trim();
        match t {
            "plane" => return Ok(TerrainSpec::Plane),
            "flat" => return Ok(TerrainSpec::Single(TileKind::Flat)),
            "grid" => return Ok(TerrainSpec::Grid),
            _ => {}
        }
        let (name, value) = t.split_once(':').ok_or_else(|| err("expected KIND:VALUE"))?;
        let v: f64 = value.trim().parse().map_err(|_| err(&format!("`{value}` is not a number")))?;
        if !v.is_finite() || v < 0.0 {
            return Err(err("the value must be a finite number >= 0"));
        }
        let (kind, max) = match name.trim() {
            "stairs" => (TileKind::StairsUp(v), 0.5),
            "stairs-down" => (TileKind::StairsDown(v), 0.5),
            "straight-stairs" => (TileKind::StraightStairs(v), 0.5),
            "slope" => (TileKind::RoughSlope(v), 2.0),
            "incline" => (TileKind::Incline(v), 1.0),
            "random" => (TileKind::Random(v), 1.0),
            "obstacles" => (TileKind::Obstacles(v), 1.0),
            other => return Err(err(&format!("unknown terrain kind `{other}`"))),
        };
        if v > max {
            return Err(err(&format!("{} must be at most {max}", name.trim())));
        }
        Ok(TerrainSpec::Single(kind))
    }
}

impl fmt::Display for TerrainSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TerrainSpec::Plane => write!(f, "plane"),
            TerrainSpec::Single(k) => write!(f, "{k}"),
            TerrainSpec::Grid => write!(f, "grid"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_print_round_trip() {
        for s in ["flat", "stairs:0.15", "stairs-down:0.1", "straight-stairs:0.12", "slope:0.3", "incline:0.2", "random:0.08", "obstacles:0.1", "grid", "plane"] {
            let spec: TerrainSpec = s.parse().unwrap();
            assert_eq!(spec.to_string(), s);
        }
        assert_eq!("stairs:0.15".parse::<TerrainSpec>().unwrap(), TerrainSpec::Single(TileKind::StairsUp(0.15)));
    }

    #[test]
    fn bad_specs_say_why() {
        let e = "stairs".parse::<TerrainSpec>().unwrap_err().to_string();
        assert!(e.contains("KIND:VALUE"), "{e}");
        let e = "stairs:high".parse::<TerrainSpec>().unwrap_err().to_string();
        assert!(e.contains("`high` is not a number"), "{e}");
        let e = "ladder:0.1".parse::<TerrainSpec>().unwrap_err().to_string();
        assert!(e.contains("unknown terrain kind `ladder`"), "{e}");
        assert!("stairs:-0.1".parse::<TerrainSpec>().is_err());
        assert!("stairs:3".parse::<TerrainSpec>().is_err());
    }
}
