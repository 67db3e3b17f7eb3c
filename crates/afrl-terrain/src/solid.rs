//! The stairs tiles of a terrain as solid slabs with vertical risers, for training.
//!
//! A heightfield joins neighbouring samples by a sloped cell, so each of its risers is a ramp one
//! sample (5 cm) wide, while real stairs, Unitree's box stairs and `afrl sim2sim` have walls. Here
//! every stairs tile keeps its heights but is also cut into slabs: slab L of a tile covers the
//! samples at least L steps above the tile's lowest height, from L - 1 to L steps up, so its top
//! is the ground there and each riser face belongs to exactly one slab. A riser stands half-way
//! between two samples: each sample's cell carries that sample's height, as the height lookups
//! (`Terrain::height_at`) and the height scan read it.
//!
//! Under the slabs the heightfield is lowered to the tile's floor, so that no heightfield ramp
//! pokes through a tread. The samples on a tile's edge keep the lowest height around them instead,
//! so the cells shared with the next tile stay as they were, with no groove along the seam.

use crate::boxes::BoxGeom;
use crate::Terrain;

/// Slabs of every stairs tile and the heights the heightfield under them carries.
#[derive(Clone, Debug)]
pub struct SolidStairs {
    /// World coordinates; stacked slabs touch, none overlap.
    pub boxes: Vec<BoxGeom>,
    /// `Terrain::heights` with the stairs tiles lowered under their slabs (same layout).
    pub floor: Vec<f32>,
}

impl SolidStairs {
    pub fn new(t: &Terrain) -> Self {
        let mut boxes = Vec::new();
        let mut floor = t.heights.clone();
        for tile in &t.tiles {
            let Some(step) = tile.kind.step_height().filter(|s| *s > 0.0) else { continue };
            let n = ((tile.bounds[2] - tile.bounds[0]) / t.h).round() as usize;
            let i0 = ((tile.bounds[0] - t.x0) / t.h).round() as usize;
            let j0 = ((tile.bounds[1] - t.y0) / t.h).round() as usize;
            let z = |i: usize, j: usize| t.heights[(j0 + j) * t.nx + i0 + i] as f64;
            let lowest = (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| z(i, j)).fold(f64::MAX, f64::min);
            let level: Vec<u32> = (0..n * n).map(|k| ((z(k % n, k / n) - lowest) / step).round().max(0.0) as u32).collect();
            let top = level.iter().copied().max().unwrap_or(0);
            for l in 1..=top {
                let mask: Vec<bool> = level.iter().map(|&v| v >= l).collect();
                for [ia, ib, ja, jb] in rectangles(&mask, n) {
                    let (xa, xb) = (t.x0 + ((i0 + ia) as f64 - 0.5) * t.h, t.x0 + ((i0 + ib) as f64 + 0.5) * t.h);
                    let (ya, yb) = (t.y0 + ((j0 + ja) as f64 - 0.5) * t.h, t.y0 + ((j0 + jb) as f64 + 0.5) * t.h);
                    let (za, zb) = (lowest + (l - 1) as f64 * step, lowest + l as f64 * step);
                    boxes.push(BoxGeom {
                        centre: [(xa + xb) / 2.0, (ya + yb) / 2.0, (za + zb) / 2.0],
                        half: [(xb - xa) / 2.0, (yb - ya) / 2.0, (zb - za) / 2.0],
                    });
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let edge = i == 0 || j == 0 || i == n - 1 || j == n - 1;
                    let v = if edge {
                        // The lowest height of the sample and its neighbours in the tile: the
                        // cells from the edge inward then lie under the slabs too.
                        let mut m = f64::MAX;
                        for jj in j.saturating_sub(1)..=(j + 1).min(n - 1) {
                            for ii in i.saturating_sub(1)..=(i + 1).min(n - 1) {
                                m = m.min(z(ii, jj));
                            }
                        }
                        m
                    } else {
                        lowest
                    };
                    floor[(j0 + j) * t.nx + i0 + i] = v as f32;
                }
            }
        }
        Self { boxes, floor }
    }

    /// The slabs that reach into the square of half side `half` around (x, y).
    pub fn near(&self, x: f64, y: f64, half: f64) -> impl Iterator<Item = &BoxGeom> {
        self.boxes.iter().filter(move |b| (b.centre[0] - x).abs() < b.half[0] + half && (b.centre[1] - y).abs() < b.half[1] + half)
    }

    /// The most slabs that reach into any square of half side `half` over the terrain's extent:
    /// how many box geoms a robot must carry so that none is ever missing around it.
    pub fn most_near(&self, t: &Terrain, half: f64) -> usize {
        // A centre anywhere lies within `lattice / 2` of a lattice point in each axis, so a
        // square grown by that much around the lattice point holds its square.
        let lattice = 0.25;
        let [x0, y0, x1, y1] = t.bounds();
        let (nx, ny) = (((x1 - x0) / lattice).ceil() as usize + 1, ((y1 - y0) / lattice).ceil() as usize + 1);
        let mut most = 0;
        for a in 0..nx {
            for b in 0..ny {
                most = most.max(self.near(x0 + a as f64 * lattice, y0 + b as f64 * lattice, half + lattice / 2.0).count());
            }
        }
        most
    }

    /// Ground height at (x, y) as the slabs and the lowered heightfield samples make it: the top of
    /// the highest slab over the point, or the lowered height of the nearest sample.
    pub fn surface_at(&self, t: &Terrain, x: f64, y: f64) -> Option<f64> {
        let (i, j) = (((x - t.x0) / t.h).round(), ((y - t.y0) / t.h).round());
        if i < 0.0 || j < 0.0 || i as usize >= t.nx || j as usize >= t.ny {
            return None;
        }
        let ground = self.floor[j as usize * t.nx + i as usize] as f64;
        Some(self.near(x, y, 0.0).map(|b| b.centre[2] + b.half[2]).fold(ground, f64::max))
    }
}

/// Greedy cover of a mask (n x n, row-major in y) by disjoint rectangles [ia, ib, ja, jb]
/// (inclusive sample ranges): each grows along x first, then along y while whole rows fit.
/// The level sets of pyramid stairs are squares and square rings, so this gives one slab per
/// square and four per ring.
fn rectangles(mask: &[bool], n: usize) -> Vec<[usize; 4]> {
    let mut used = vec![false; n * n];
    let free = |used: &[bool], i: usize, j: usize| mask[j * n + i] && !used[j * n + i];
    let mut out = Vec::new();
    for j in 0..n {
        for i in 0..n {
            if !free(&used, i, j) {
                continue;
            }
            let mut ib = i;
            while ib + 1 < n && free(&used, ib + 1, j) {
                ib += 1;
            }
            let mut jb = j;
            while jb + 1 < n && (i..=ib).all(|ii| free(&used, ii, jb + 1)) {
                jb += 1;
            }
            for jj in j..=jb {
                for ii in i..=ib {
                    used[jj * n + ii] = true;
                }
            }
            out.push([i, ib, j, jb]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{TerrainConfig, TerrainSpec};

    fn terrain(spec: &str) -> Terrain {
        Terrain::from_spec(&spec.parse::<TerrainSpec>().unwrap(), &TerrainConfig::default()).unwrap().unwrap()
    }

    #[test]
    fn slabs_rebuild_every_sample_of_the_stairs() {
        for (spec, per_level) in [("stairs:0.15", 4), ("stairs-down:0.15", 1), ("straight-stairs:0.1", 1)] {
            let t = terrain(spec);
            let s = SolidStairs::new(&t);
            let levels = s.boxes.iter().map(|b| ((b.centre[2] + b.half[2]) * 1000.0).round() as i64).collect::<std::collections::BTreeSet<_>>();
            assert_eq!(s.boxes.len(), per_level * levels.len(), "{spec}: {} slabs over {} levels", s.boxes.len(), levels.len());
            assert!(levels.len() >= 5, "{spec}: {} levels", levels.len());
            println!("{spec}: {} slabs on {} levels", s.boxes.len(), levels.len());
            // At every sample the slabs and the lowered heightfield give the terrain's height.
            for j in 0..t.ny {
                for i in 0..t.nx {
                    let (x, y) = (t.x0 + i as f64 * t.h, t.y0 + j as f64 * t.h);
                    let want = t.heights[j * t.nx + i] as f64;
                    let got = s.surface_at(&t, x, y).unwrap();
                    assert!((got - want).abs() < 1e-5, "{spec} at ({x:.2}, {y:.2}): slabs {got}, terrain {want}");
                    assert!(s.floor[j * t.nx + i] as f64 <= want + 1e-6, "{spec}: the heightfield rises above the ground");
                }
            }
            // Stacked, not overlapping: any two slabs that share a footprint are on different levels.
            for (a, p) in s.boxes.iter().enumerate() {
                for q in &s.boxes[a + 1..] {
                    let apart = (0..3).any(|k| (p.centre[k] - q.centre[k]).abs() >= p.half[k] + q.half[k] - 1e-9);
                    assert!(apart, "{spec}: slabs {p:?} and {q:?} overlap");
                }
            }
        }
    }

    #[test]
    fn risers_are_walls_half_way_between_samples() {
        let t = terrain("stairs-down:0.1");
        let s = SolidStairs::new(&t);
        // Walk outward from the top platform along +x through the centre line: the ground is
        // constant on each tread and jumps by one step at a riser, with nothing in between.
        let y = 4.0;
        let mut last = s.surface_at(&t, 4.0, y).unwrap();
        let mut drops = 0;
        for k in 1..160 {
            let x = 4.0 + k as f64 * 0.025 + 0.0101;
            let z = s.near(x, y, 0.0).map(|b| b.centre[2] + b.half[2]).fold(f64::MIN, f64::max).max(0.0);
            assert!(z == last || (last - z - 0.1).abs() < 1e-9, "x={x}: {last} -> {z}");
            drops += (z != last) as usize;
            last = z;
        }
        assert!(drops >= 5, "{drops} risers");
    }

    #[test]
    fn every_square_is_covered_by_the_counted_slabs() {
        let t = Terrain::from_spec(&TerrainSpec::Grid, &TerrainConfig::default()).unwrap().unwrap();
        let s = SolidStairs::new(&t);
        let most = s.most_near(&t, 2.0);
        println!("grid: {} slabs, at most {most} within 2 m of a point", s.boxes.len());
        assert!(most > 0 && most < s.boxes.len(), "{most} of {}", s.boxes.len());
        for k in 0..2000 {
            let (x, y) = (-3.0 + (k as f64 * 0.618_034).fract() * 84.0, -3.0 + (k as f64 * 0.414_214).fract() * 38.0);
            assert!(s.near(x, y, 2.0).count() <= most, "({x}, {y})");
        }
        let flat = terrain("slope:0.3");
        assert!(SolidStairs::new(&flat).boxes.is_empty());
    }
}
