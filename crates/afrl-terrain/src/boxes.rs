//! Terrain as solid boxes with vertical risers, for checking a policy outside afrl's own
//! heightfields (whose risers are one-cell ramps) in any robot model: `afrl sim2sim --terrain`.
//! One straight flight along +x with the tread of afrl's stairs tiles, so a policy meets the
//! same rise and tread it was trained on, now with real edges.

use crate::spec::{TerrainSpec, TileKind};

/// An axis-aligned box: centre and half sizes (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxGeom {
    pub centre: [f64; 3],
    pub half: [f64; 3],
}

/// A straight staircase (or none) ahead of a robot standing at the origin facing +x.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxTerrain {
    /// Step rise (m); 0 for flat ground.
    pub rise: f64,
    pub tread: f64,
    pub steps: usize,
    /// Where the first riser stands (m ahead of the origin).
    pub first_riser_x: f64,
    /// Descending: the robot starts on a platform `steps * rise` high.
    pub down: bool,
    /// Length of the top (up) or bottom (down) landing after the last step (m).
    pub landing: f64,
    pub half_width: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("terrain `{0}` has no box version; box terrains are plane, flat, stairs:H, straight-stairs:H and stairs-down:H")]
pub struct NoBoxVersion(pub String);

impl BoxTerrain {
    /// The box version of a spec, long enough for a walk of `distance` metres along +x.
    pub fn from_spec(spec: &TerrainSpec, tread: f64, steps: usize, distance: f64) -> Result<Self, NoBoxVersion> {
        let (rise, down) = match spec {
            TerrainSpec::Plane | TerrainSpec::Single(TileKind::Flat) => (0.0, false),
            TerrainSpec::Single(TileKind::StairsUp(h)) | TerrainSpec::Single(TileKind::StraightStairs(h)) => (*h, false),
            TerrainSpec::Single(TileKind::StairsDown(h)) => (*h, true),
            other => return Err(NoBoxVersion(other.to_string())),
        };
        let first_riser_x = 0.5;
        let flight = steps as f64 * tread;
        let landing = (distance.abs() + 2.0 - first_riser_x - flight).max(3.0);
        // As wide as the walk is long: a robot whose heading drifts must not fall off the side
        // of a landing, or a side fall would count as a failure to climb.
        Ok(Self { rise, tread, steps: if rise > 0.0 { steps } else { 0 }, first_riser_x, down, landing, half_width: distance.abs().max(2.0) })
    }

    /// The same staircase with its first riser `x` metres ahead of the origin; the landing
    /// keeps its end where it was, and at least 3 m.
    pub fn with_first_riser(mut self, x: f64) -> Self {
        let end = self.first_riser_x + self.steps as f64 * self.tread + self.landing;
        self.first_riser_x = x;
        self.landing = (end - x - self.steps as f64 * self.tread).max(3.0);
        self
    }

    /// Height of the start platform the robot stands on (m).
    pub fn start_height(&self) -> f64 {
        if self.down {
            self.steps as f64 * self.rise
        } else {
            0.0
        }
    }

    /// Number of step tops crossed at x (0 before the first riser, `steps` after the last).
    fn steps_passed(&self, x: f64) -> usize {
        if x < self.first_riser_x {
            0
        } else {
            (((x - self.first_riser_x) / self.tread).floor() as usize + 1).min(self.steps)
        }
    }

    /// Ground height under x (m).
    pub fn height_at(&self, x: f64) -> f64 {
        let k = self.steps_passed(x) as f64;
        if self.down {
            (self.steps as f64 - k) * self.rise
        } else {
            k * self.rise
        }
    }

    /// The boxes; each stands on z = 0, so a floor plane at 0 completes the scene.
    pub fn boxes(&self) -> Vec<BoxGeom> {
        let mut out = Vec::new();
        if self.steps == 0 {
            return out;
        }
        let x_end = self.first_riser_x + self.steps as f64 * self.tread + self.landing;
        let w = self.half_width;
        let block = |x0: f64, x1: f64, top: f64| BoxGeom { centre: [(x0 + x1) / 2.0, 0.0, top / 2.0], half: [(x1 - x0) / 2.0, w, top / 2.0] };
        if self.down {
            // Start platform behind the first edge, then each lower step as its own block.
            out.push(block(-3.0, self.first_riser_x, self.start_height()));
            for i in 1..self.steps {
                let x0 = self.first_riser_x + (i - 1) as f64 * self.tread;
                out.push(block(x0, x0 + self.tread, (self.steps - i) as f64 * self.rise));
            }
        } else {
            // Step i is one block from its riser to the far end, i rises high: no gaps, no seams
            // on the treads.
            for i in 1..=self.steps {
                let x0 = self.first_riser_x + (i - 1) as f64 * self.tread;
                out.push(block(x0, x_end, i as f64 * self.rise));
            }
        }
        out
    }

    /// Signed steps between the start and x: positive climbed, negative descended.
    pub fn steps_gained(&self, x: f64) -> i64 {
        let k = self.steps_passed(x) as i64;
        if self.down {
            -k
        } else {
            k
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_tops_match_height_at() {
        for down in [false, true] {
            let spec = TerrainSpec::Single(if down { TileKind::StairsDown(0.15) } else { TileKind::StairsUp(0.15) });
            let t = BoxTerrain::from_spec(&spec, 0.31, 6, 10.0).unwrap();
            for k in 0..200 {
                let x = -1.0 + 0.05 * k as f64 + 0.001;
                // The highest box covering x is the ground there (0 where none).
                let top = t.boxes().iter().filter(|b| (x - b.centre[0]).abs() < b.half[0]).map(|b| 2.0 * b.half[2]).fold(0.0, f64::max);
                let expect = if x < -3.0 { 0.0 } else { t.height_at(x) };
                assert!((top - expect).abs() < 1e-9, "down={down} x={x}: boxes {top}, height_at {expect}");
            }
        }
        let up = BoxTerrain::from_spec(&"stairs:0.1".parse().unwrap(), 0.31, 10, 10.0).unwrap();
        assert_eq!(up.steps_gained(0.0), 0);
        assert_eq!(up.steps_gained(0.5 + 0.31 * 2.5), 3);
        assert_eq!(up.steps_gained(100.0), 10);
        assert!(up.first_riser_x + 10.0 * 0.31 + up.landing >= 12.0, "the landing fits the walk");
        assert!(BoxTerrain::from_spec(&"slope:0.3".parse().unwrap(), 0.31, 10, 10.0).is_err());
    }

    #[test]
    fn a_later_first_riser_moves_the_flight_and_keeps_the_end() {
        let near = BoxTerrain::from_spec(&"stairs:0.15".parse().unwrap(), 0.31, 10, 10.0).unwrap();
        let far = near.clone().with_first_riser(1.5);
        assert_eq!(far.height_at(1.4), 0.0);
        assert_eq!(far.height_at(1.6), 0.15);
        assert_eq!(far.steps_gained(1.5 + 0.31 * 2.5), 3);
        let end = |t: &BoxTerrain| t.first_riser_x + t.steps as f64 * t.tread + t.landing;
        assert!((end(&far) - end(&near)).abs() < 1e-9);
        assert!(far.landing >= 3.0);
    }
}
