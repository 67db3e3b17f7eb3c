//! Generators of single tiles (n x n samples, spacing h) and the measurement of what they made.

use crate::spec::TileKind;
use crate::TerrainConfig;
use rand::Rng;
use rand_pcg::Pcg64;

pub struct LocalTile {
    /// Row-major in y: heights[j * n + i].
    pub heights: Vec<f32>,
    /// Spawn point in tile coordinates (m).
    pub spawn: [f64; 2],
    pub measured: f64,
    pub tread: Option<f64>,
}

pub fn generate(kind: TileKind, n: usize, h: f64, cfg: &TerrainConfig, rng: &mut Pcg64) -> LocalTile {
    let ts = n as f64 * h;
    let mut z = vec![0.0f64; n * n];
    let ring = |i: usize, j: usize| (i.min(n - 1 - i).min(j).min(n - 1 - j)) as f64 * h;
    // Rings of stairs from the tile edge to the central platform.
    let max_rings = (((ts - cfg.platform_size) / 2.0) / cfg.step_width).floor().max(0.0);
    let mut spawn = [ts / 2.0, ts / 2.0];
    match kind {
        TileKind::Flat => {}
        TileKind::StairsUp(s) | TileKind::StairsDown(s) => {
            let sign = if matches!(kind, TileKind::StairsUp(_)) { -1.0 } else { 1.0 };
            for j in 0..n {
                for i in 0..n {
                    let k = (ring(i, j) / cfg.step_width).floor().min(max_rings);
                    z[j * n + i] = sign * k * s;
                }
            }
        }
        TileKind::StraightStairs(s) => {
            for j in 0..n {
                for i in 0..n {
                    let u = i as f64 * h;
                    let k = if u < cfg.platform_size { 0.0 } else { ((u - cfg.platform_size) / cfg.step_width).floor() + 1.0 };
                    z[j * n + i] = k * s;
                }
            }
            spawn = [cfg.platform_size / 2.0, ts / 2.0];
        }
        TileKind::Incline(g) => {
            // Rises toward a central platform, like legged_gym's pyramid slope.
            let top = ((ts - cfg.platform_size) / 2.0).max(h);
            for j in 0..n {
                for i in 0..n {
                    z[j * n + i] = g * ring(i, j).min(top);
                }
            }
        }
        TileKind::RoughSlope(v) | TileKind::Random(v) => {
            let noise = smooth_noise(n, h, cfg.roughness_length, rng);
            let slope = matches!(kind, TileKind::RoughSlope(_));
            let half = ts / 2.0;
            for j in 0..n {
                for i in 0..n {
                    // Half of the variation from a pyramid incline, half from the random field.
                    let incline = if slope { ring(i, j) / half } else { 0.0 };
                    z[j * n + i] = incline + noise[j * n + i];
                }
            }
            // Scale so that the tile's peak-to-peak height is exactly the requested variation.
            let (lo, hi) = z.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
            let span = (hi - lo).max(1e-12);
            for x in z.iter_mut() {
                *x = (*x - lo) / span * v;
            }
        }
        TileKind::Obstacles(height) => {
            for _ in 0..20 {
                let (w, l) = (rng.random_range(0.5..2.0), rng.random_range(0.5..2.0));
                let (cx, cy) = (rng.random_range(0.0..ts), rng.random_range(0.0..ts));
                let hh = if rng.random::<bool>() { height } else { -height };
                for j in 0..n {
                    for i in 0..n {
                        let (u, v) = (i as f64 * h, j as f64 * h);
                        if (u - cx).abs() < w / 2.0 && (v - cy).abs() < l / 2.0 {
                            z[j * n + i] = hh;
                        }
                    }
                }
            }
            // A flat spawn platform in the middle.
            for j in 0..n {
                for i in 0..n {
                    let (u, v) = (i as f64 * h - ts / 2.0, j as f64 * h - ts / 2.0);
                    if u.abs() < cfg.platform_size / 2.0 && v.abs() < cfg.platform_size / 2.0 {
                        z[j * n + i] = 0.0;
                    }
                }
            }
        }
    }
    let heights: Vec<f32> = z.iter().map(|&x| x as f32).collect();
    let (measured, tread) = measure(kind, &heights, n, h);
    LocalTile { heights, spawn, measured, tread }
}

/// Uniform noise on a lattice of spacing `len`, interpolated bilinearly to the samples.
fn smooth_noise(n: usize, h: f64, len: f64, rng: &mut Pcg64) -> Vec<f64> {
    let ts = n as f64 * h;
    let m = (ts / len).ceil() as usize + 2;
    let lattice: Vec<f64> = (0..m * m).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut out = vec![0.0; n * n];
    for j in 0..n {
        for i in 0..n {
            let (fu, fv) = (i as f64 * h / len, j as f64 * h / len);
            let (a, b) = (fu.floor() as usize, fv.floor() as usize);
            let (tu, tv) = (fu - a as f64, fv - b as f64);
            let l = |x: usize, y: usize| lattice[y * m + x];
            out[j * n + i] = (1.0 - tu) * (1.0 - tv) * l(a, b) + tu * (1.0 - tv) * l(a + 1, b) + (1.0 - tu) * tv * l(a, b + 1) + tu * tv * l(a + 1, b + 1);
        }
    }
    out
}

/// Measures the tile's defining quantity from its heights alone.
pub fn measure(kind: TileKind, z: &[f32], n: usize, h: f64) -> (f64, Option<f64>) {
    let (lo, hi) = z.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    match kind {
        TileKind::StairsUp(_) | TileKind::StairsDown(_) | TileKind::StraightStairs(_) => {
            // Walk the centre line in +x (outward from the middle for pyramids) and collect risers.
            let j = n / 2;
            let start = if matches!(kind, TileKind::StraightStairs(_)) { 0 } else { n / 2 };
            let mut risers = Vec::new();
            let mut rises = Vec::new();
            for i in start..n - 1 {
                let d = (z[j * n + i + 1] - z[j * n + i]) as f64;
                if d.abs() > 1e-6 {
                    risers.push(i);
                    rises.push(d.abs());
                }
            }
            if rises.is_empty() {
                return (0.0, None);
            }
            rises.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let step = rises[rises.len() / 2];
            let tread = (risers.len() > 1).then(|| (risers[risers.len() - 1] - risers[0]) as f64 * h / (risers.len() - 1) as f64);
            (step, tread)
        }
        TileKind::Incline(_) => {
            // Grade along the centre line from the edge to the top.
            let j = n / 2;
            let mut i_top = 0;
            while i_top + 1 < n / 2 && z[j * n + i_top + 1] > z[j * n + i_top] {
                i_top += 1;
            }
            if i_top == 0 {
                return (0.0, None);
            }
            (((z[j * n + i_top] - z[j * n]) as f64) / (i_top as f64 * h), None)
        }
        TileKind::Obstacles(_) => ((lo.abs().max(hi.abs())) as f64, None),
        TileKind::Flat | TileKind::RoughSlope(_) | TileKind::Random(_) => ((hi - lo) as f64, None),
    }
}
