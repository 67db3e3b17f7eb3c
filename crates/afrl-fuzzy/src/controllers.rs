//! The paper's two fuzzy controllers, shipped as FLL (see docs/fuzzy.md for every choice).

/// Section 3.4 / Table 2: velocity error and stability index to a penalty multiplier.
pub const STABILITY_SUPERVISOR_FLL: &str = include_str!("../controllers/stability_supervisor.fll");

/// The same supervisor with Rule 1 read as the paper's sections 6.1 and 7 describe it: a stable
/// robot with a large tracking error gets relaxed penalties.
pub const STABILITY_SUPERVISOR_RELAX_STAGNANT_FLL: &str = include_str!("../controllers/stability_supervisor_relax_stagnant.fll");

/// Section 5.3 / Tables 6–8: terrain level to five reward coefficients.
pub const TERRAIN_CONTROLLER_FLL: &str = include_str!("../controllers/terrain_controller.fll");

/// Maps a step height in metres to the terrain controller's level in [-2, 2].
///
/// The paper gives the input as the deviation from 0.07 m but not its quantisation, so both the
/// scale and whether levels are rounded are parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerrainLevels {
    /// Step height that maps to level 0.
    pub reference_m: f64,
    /// Height change per level.
    pub metres_per_level: f64,
    /// Round to the nearest whole level (the paper's discrete levels) instead of interpolating.
    pub quantize: bool,
}

impl Default for TerrainLevels {
    fn default() -> Self {
        TerrainLevels { reference_m: 0.07, metres_per_level: 0.05, quantize: false }
    }
}

impl TerrainLevels {
    pub fn level(&self, step_height_m: f64) -> f64 {
        let raw = (step_height_m - self.reference_m) / self.metres_per_level;
        let level = if self.quantize { raw.round() } else { raw };
        level.clamp(-2.0, 2.0)
    }
}

/// Names of the terrain controller's outputs, in order.
pub const TERRAIN_OUTPUTS: [&str; 5] = ["lin_vel_z", "orientation", "hip_pos", "feet_air_time", "feet_swing_height"];
