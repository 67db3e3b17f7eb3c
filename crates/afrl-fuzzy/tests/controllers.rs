//! The paper's two controllers behave as documented in docs/fuzzy.md.

use afrl_fuzzy::controllers::{TerrainLevels, STABILITY_SUPERVISOR_FLL, TERRAIN_CONTROLLER_FLL, TERRAIN_OUTPUTS};
use afrl_fuzzy::term::Ctx;
use afrl_fuzzy::{engine_from_fll, Engine};

fn supervisor() -> Engine {
    engine_from_fll(STABILITY_SUPERVISOR_FLL).unwrap()
}

fn penalty(e: &mut Engine, error: f64, stability: f64) -> f64 {
    let mut out = [0.0];
    e.evaluate(&[error, stability], &mut out);
    out[0]
}

/// Centroid (100 midpoint samples) of one output term alone at full activation: what the engine
/// gives when only that term fires.
fn centroid_of(e: &Engine, term: &str) -> f64 {
    let o = &e.model().outputs[0];
    let t = o.terms.iter().find(|t| t.name == term).unwrap();
    let dx = (o.maximum - o.minimum) / 100.0;
    let (mut a, mut m) = (0.0, 0.0);
    for i in 0..100 {
        let x = o.minimum + (i as f64 + 0.5) * dx;
        let y = t.membership(x, Ctx::EMPTY);
        a += y;
        m += x * y;
    }
    m / a
}

fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
}

#[test]
fn safety_lock_gives_the_maximum_at_every_velocity_error() {
    let mut e = supervisor();
    let large = centroid_of(&e, "Large");
    assert!(large > 3.6 && large < 4.0, "{large}");
    // Stability fully Low (s <= 0.3): Rule 5 alone decides, whatever the error.
    for s in grid(0.0, 0.3, 7) {
        for err in grid(-1.0, 1.0, 201) {
            let p = penalty(&mut e, err, s);
            assert!((p - large).abs() < 1e-12, "e={err} s={s}: {p} != {large}");
        }
    }
    // And that is the largest multiplier the supervisor ever gives.
    for s in grid(0.0, 1.0, 101) {
        for err in grid(-1.0, 1.0, 101) {
            assert!(penalty(&mut e, err, s) <= large + 1e-12);
        }
    }
}

#[test]
fn table2_rules_hold_where_they_fire_alone() {
    let mut e = supervisor();
    let (small, medium, large) = (centroid_of(&e, "Small"), centroid_of(&e, "Medium"), centroid_of(&e, "Large"));
    // Rule 2: on target and smooth.
    assert!((penalty(&mut e, 0.0, 1.0) - small).abs() < 1e-12);
    // Rule 4: small error while smooth.
    assert!((penalty(&mut e, 0.3, 0.9) - medium).abs() < 1e-12);
    assert!((penalty(&mut e, -0.3, 0.9) - medium).abs() < 1e-12);
    // Rule 1: large error, also while smooth.
    assert!((penalty(&mut e, 1.0, 1.0) - large).abs() < 1e-12);
    assert!((penalty(&mut e, -0.8, 0.8) - large).abs() < 1e-12);
    // Rule 3 in the transition band: Medium takes part, so the result lies strictly between
    // Small and Large.
    let mid = penalty(&mut e, 0.0, 0.5);
    assert!(mid > small + 0.1 && mid < large - 0.1, "{mid}");
    // Inputs outside the domains are clamped (lock-range).
    assert_eq!(penalty(&mut e, 5.0, -3.0), penalty(&mut e, 1.0, 0.0));
    // Less stability never lowers the multiplier.
    for err in grid(-1.0, 1.0, 41) {
        let mut last = f64::INFINITY;
        for s in grid(0.0, 1.0, 101) {
            let p = penalty(&mut e, err, s);
            assert!(p <= last + 1e-12, "e={err} s={s}: {p} > {last}");
            last = p;
        }
    }
}

/// Table 8, columns NB, NS, O, PS, PB (the 4th heading is PS).
const TABLE8: [[f64; 5]; 5] = [
    [-0.5, -0.4, -0.3, -0.2, -0.1],
    [-1.5, -0.8, -0.6, -0.5, -0.5],
    [-1.5, -1.2, -0.9, -0.7, -0.5],
    [0.3, 0.8, 1.0, 1.2, 1.3],
    [-1.6, -1.5, -0.8, -0.5, -0.5],
];

#[test]
fn terrain_centroids_by_hand_at_and_between_levels() {
    let mut e = engine_from_fll(TERRAIN_CONTROLLER_FLL).unwrap();
    let names: Vec<&str> = e.model().outputs.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, TERRAIN_OUTPUTS);
    // Memberships of NB, NS, O, PS, PB read off Table 6 (rows NB/NS swapped back), and
    // interpolated linearly between levels.
    let cases: [(f64, [f64; 5]); 9] = [
        (-2.0, [1.0, 0.3, 0.0, 0.0, 0.0]),
        (-1.0, [0.3, 1.0, 0.3, 0.0, 0.0]),
        (0.0, [0.0, 0.3, 1.0, 0.3, 0.0]),
        (1.0, [0.0, 0.0, 0.3, 1.0, 0.3]),
        (2.0, [0.0, 0.0, 0.0, 0.3, 1.0]),
        (-1.5, [0.65, 0.65, 0.15, 0.0, 0.0]),
        (0.5, [0.0, 0.15, 0.65, 0.65, 0.15]),
        (1.25, [0.0, 0.0, 0.225, 0.825, 0.475]),
        (-0.25, [0.075, 0.475, 0.825, 0.225, 0.0]),
    ];
    let mut out = [0.0; 5];
    for (level, mu) in cases {
        e.evaluate(&[level], &mut out);
        for (k, row) in TABLE8.iter().enumerate() {
            let expected: f64 = mu.iter().zip(row).map(|(m, x)| m * x).sum::<f64>() / mu.iter().sum::<f64>();
            assert!((out[k] - expected).abs() < 1e-12, "level {level} {}: {} != {expected}", TERRAIN_OUTPUTS[k], out[k]);
        }
    }
    // Spot values written out: level 0, lin_vel_z = (0.3*-0.4 + 1*-0.3 + 0.3*-0.2) / 1.6.
    e.evaluate(&[0.0], &mut out);
    assert!((out[0] - (-0.3)).abs() < 1e-12);
    e.evaluate(&[-2.0], &mut out);
    assert!((out[3] - (0.3 + 0.3 * 0.8) / 1.3).abs() < 1e-12);
    // Levels beyond the table are clamped to its ends.
    let mut at_end = [0.0; 5];
    e.evaluate(&[2.0], &mut at_end);
    e.evaluate(&[3.5], &mut out);
    assert_eq!(out, at_end);
}

#[test]
fn step_heights_map_to_levels() {
    let m = TerrainLevels::default();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
    assert!(close(m.level(0.07), 0.0));
    assert!(close(m.level(0.12), 1.0));
    assert!(close(m.level(0.17), 2.0));
    assert!(close(m.level(0.30), 2.0));
    assert!(close(m.level(0.02), -1.0));
    assert!(close(m.level(-0.5), -2.0));
    assert!(close(m.level(0.095), 0.5));
    let q = TerrainLevels { quantize: true, ..m };
    assert_eq!(q.level(0.10), 1.0);
    assert_eq!(q.level(0.08), 0.0);
    let fine = TerrainLevels { metres_per_level: 0.02, ..m };
    assert!(close(fine.level(0.11), 2.0) && close(fine.level(0.09), 1.0));
}
