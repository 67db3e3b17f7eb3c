//! Differential test against pyfuzzylite 8: random engines (tools/fuzzy_differential.py) whose
//! outputs pyfuzzylite computed, evaluated again by afrl under `Compat::Pyfuzzylite8`.
//!
//! - committed fixtures (tests/fixtures/differential) always;
//! - a fresh set of several hundred engines whenever `python3 -c "import fuzzylite"` works
//!   (pyfuzzylite 8.0.6; otherwise a visible SKIPPED line);
//! - the disagreeing engines of ../shared/conformance/pyfuzzylite when that folder exists.

use std::path::{Path, PathBuf};
use std::process::Command;

use afrl_fuzzy::{engine_from_fll_with, fld, Compat};

#[derive(Default)]
struct Summary {
    engines: usize,
    rows: usize,
    mismatched_rows: usize,
    /// Rows that differ only by float near-ties (see `near_tie`).
    near_tie_rows: usize,
    failures: Vec<String>,
    near_ties: Vec<String>,
    /// Near-tied outputs decided by rules 1 to 4.
    by_rule: [usize; 4],
}

/// Relative width of a near-tie at the maximum of an aggregated set: pyfuzzylite's numpy `exp`
/// differs from the C library's `exp` in the last bit for about a quarter of all arguments, so
/// samples equal in exact arithmetic may differ by a few ulps in either program.
const TIE: f64 = 1e-9;

/// Rule 1 (maximum defuzzifiers): pyfuzzylite's `expected` is one of the samples (SOM, LOM), or
/// lies between the samples (MOM), whose aggregated membership in afrl is within TIE
/// (relative) of the maximum, and more than one sample is that close.
fn maximum_near_tie(d: &str, xs: &[f64], mu: &[f64], expected: f64, tolerance: f64) -> bool {
    let ymax = mu.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if ymax.is_nan() || ymax <= 0.0 || expected.is_nan() {
        return false;
    }
    let near: Vec<f64> = xs.iter().zip(mu).filter(|(_, y)| **y > 0.0 && **y >= ymax * (1.0 - TIE)).map(|(x, _)| *x).collect();
    if near.len() < 2 {
        return false;
    }
    match d {
        "SmallestOfMaximum" | "LargestOfMaximum" => near.iter().any(|x| (x - expected).abs() <= tolerance),
        "MeanOfMaximum" => near[0] - tolerance <= expected && expected <= near[near.len() - 1] + tolerance,
        _ => false,
    }
}

/// Values agree within the FLD tolerance (1e-5 of the output's range), or to 1e-12 relative
/// (outputs of 1e30 and more, from Tsukamoto inversions near a degree of 0 or 1, differ by
/// rounding only), or are both NaN.
fn agree(expected: f64, actual: f64, tolerance: f64) -> bool {
    if expected.is_nan() || actual.is_nan() {
        return expected.is_nan() == actual.is_nan();
    }
    if expected == actual {
        return true; // also equal infinities
    }
    if expected.is_infinite() || actual.is_infinite() {
        return false;
    }
    let e = (expected - actual).abs();
    e <= tolerance || e <= 1e-12 * expected.abs().max(actual.abs())
}

/// A few ulps, up or down.
fn nudge(x: f64, ulps: i64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    // For finite non-zero x, stepping the bit pattern moves by one ulp away from or towards 0.
    let bits = x.to_bits() as i64 + if x > 0.0 { ulps } else { -ulps };
    f64::from_bits(bits as u64)
}

/// Rule 2 (any output): afrl gives pyfuzzylite's answer for inputs a few ulps (1 to 64) away from
/// the row's (after lock-range's clamp), i.e. the result flips below the floating-point
/// resolution of the inputs: HamacherSum(a, 1), 1 in exact arithmetic, rounds to 1 ± 1 ulp, and
/// DrasticProduct/DrasticSum then test it for exactly 1; a Tsukamoto inversion at a degree
/// within an ulp of its height; a discontinuous term at its edge. The engine is rebuilt and the
/// rows before are replayed, so lock-previous sees the same history.
#[allow(clippy::too_many_arguments)]
fn perturbed_near_tie(model: &afrl_fuzzy::Model, compat: Compat, data: &fld::Fld, r: usize, columns: &[(bool, usize)], o: usize, expected: f64, tolerance: f64) -> bool {
    // Inputs are clamped here as lock-range would (exactly, as pyfuzzylite's numpy.clip), and the
    // engine gets no lock-range, so that a clamped value can be nudged past the range's end too.
    let mut free = model.clone();
    for v in &mut free.inputs {
        v.lock_range = false;
    }
    let value = |c: usize, x: f64| {
        let v = &model.inputs[columns[c].1];
        if v.lock_range { x.max(v.minimum).min(v.maximum) } else { x }
    };
    let inputs: Vec<usize> = (0..columns.len()).filter(|&c| columns[c].0).collect();
    for ulps in [1i64, 2, 3, 4, 5, 8, 16, 64] {
        for sign in [1, -1] {
            // every input nudged, then each input alone
            for only in std::iter::once(None).chain(inputs.iter().map(|&c| Some(c))) {
                let mut e = afrl_fuzzy::Engine::with_compat(free.clone(), compat).unwrap();
                for (k, row) in data.rows[..=r].iter().enumerate() {
                    for &c in &inputs {
                        let x = value(c, row[c]);
                        let nudged = k == r && only.is_none_or(|n| n == c);
                        e.set_input(columns[c].1, if nudged { nudge(x, sign * ulps) } else { x });
                    }
                    e.process();
                }
                if agree(expected, e.output(o), tolerance) {
                    return true;
                }
            }
        }
    }
    false
}

/// Rule 3 (integral defuzzifiers): afrl gives pyfuzzylite's answer when the ends of the output's
/// range, hence its sample points, move by a few ulps (1 to 64): the aggregated set is
/// ill-conditioned there (HamacherSum of two memberships within ulps of 1 can give anything from 0
/// to 2, so numpy's last-bit-different `exp`/`pow` move one sample far). The engine is rebuilt
/// and the rows before are replayed, so lock-previous sees the same history.
#[allow(clippy::too_many_arguments)]
fn range_near_tie(model: &afrl_fuzzy::Model, compat: Compat, data: &fld::Fld, r: usize, columns: &[(bool, usize)], o: usize, expected: f64, tolerance: f64) -> bool {
    if model.outputs[o].defuzzifier.and_then(|d| d.resolution()).is_none() {
        return false;
    }
    for ulps in [1i64, 2, 4, 8, 16, 64] {
        for sign in [1, -1] {
            for ends in [(true, false), (false, true), (true, true)] {
                let mut m = model.clone();
                if ends.0 {
                    m.outputs[o].minimum = nudge(m.outputs[o].minimum, sign * ulps);
                }
                if ends.1 {
                    m.outputs[o].maximum = nudge(m.outputs[o].maximum, sign * ulps);
                }
                let mut e = afrl_fuzzy::Engine::with_compat(m, compat).unwrap();
                for row in &data.rows[..=r] {
                    for (c, &(input, i)) in columns.iter().enumerate() {
                        if input {
                            e.set_input(i, row[c]);
                        }
                    }
                    e.process();
                }
                if agree(expected, e.output(o), tolerance) {
                    return true;
                }
            }
        }
    }
    false
}

/// Rule 4 (HamacherSum aggregation): recomputing afrl's aggregation meets a step
/// HamacherSum(a, b) = (a + b − 2ab)/(1 − ab) with 0 < |1 − ab| < 1e-9, where the rounding
/// errors of a and b (numpy's and the C library's `exp` differ in the last bit) are amplified
/// more than 1e7 times: the result is rounding noise in both programs (we saw 24.9 and −7.7
/// for a membership that is 1 in exact arithmetic). Checked per sample point for integral
/// defuzzifiers, per grouped term for weighted ones.
fn hamacher_ill_conditioned(engine: &afrl_fuzzy::Engine, samples: Option<&[f64]>, o: usize) -> bool {
    use afrl_fuzzy::norm::SNorm;
    let var = &engine.model().outputs[o];
    if var.aggregation != Some(SNorm::HamacherSum) {
        return false;
    }
    let bad = |a: f64, b: f64| {
        let p = a * b;
        p != 1.0 && (1.0 - p).abs() < 1e-9
    };
    let acts = engine.activations(o);
    let h = SNorm::HamacherSum;
    match samples {
        Some(xs) => xs.iter().any(|&x| {
            let mut m = 0.0;
            for &(t, d, imp) in &acts {
                let y = var.terms[t].membership_with(x, afrl_fuzzy::term::Ctx::EMPTY, Compat::Pyfuzzylite8);
                let v = imp.map_or(f64::NAN, |i| i.compute_exact(y, d));
                if bad(m, v) {
                    return true;
                }
                m = h.compute_exact(m, v);
            }
            false
        }),
        None => (0..var.terms.len()).any(|t| {
            let mut g: Option<f64> = None;
            for &(u, d, _) in acts.iter().filter(|a| a.0 == t) {
                let _ = u;
                if let Some(a) = g {
                    if bad(a, d) {
                        return true;
                    }
                }
                g = Some(g.map_or(d, |a| h.compute_exact(a, d)));
            }
            false
        }),
    }
}

fn compare_dir(dir: &Path, compat: Compat) -> Summary {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "fll"))
        .collect();
    files.sort();
    let mut s = Summary::default();
    for fll in &files {
        let text = std::fs::read_to_string(fll).unwrap();
        let (mut engine, _) = engine_from_fll_with(&text, compat).unwrap_or_else(|e| panic!("{}: {e}", fll.display()));
        let model = engine.model().clone();
        let data = fld::parse(&std::fs::read_to_string(fll.with_extension("fld")).unwrap()).unwrap();
        let columns: Vec<(bool, usize)> = data
            .names
            .iter()
            .map(|n| match engine.input_index(n) {
                Some(i) => (true, i),
                None => (false, engine.output_index(n).unwrap_or_else(|| panic!("{}: column {n}", fll.display()))),
            })
            .collect();
        s.engines += 1;
        for (r, row) in data.rows.iter().enumerate() {
            for (c, &(input, i)) in columns.iter().enumerate() {
                if input {
                    engine.set_input(i, row[c]);
                }
            }
            engine.process();
            s.rows += 1;
            let (mut wrong, mut tied) = (Vec::new(), Vec::new());
            for (c, &(input, o)) in columns.iter().enumerate() {
                if input {
                    continue;
                }
                let var = &engine.model().outputs[o];
                let range = var.maximum - var.minimum;
                let tolerance = fld::TOLERANCE * if range.is_finite() { range } else { 1.0 };
                let (expected, actual) = (row[c], engine.output(o));
                if agree(expected, actual, tolerance) {
                    continue;
                }
                let d = var.defuzzifier.map_or("none", |d| d.name());
                let what = format!(
                    "{} row {} {} ({d}, {}): pyfuzzylite {expected} afrl {actual}",
                    fll.file_name().unwrap().to_string_lossy(),
                    r + 1,
                    var.name,
                    var.aggregation.map_or("none", |a| a.name())
                );
                let samples = engine.aggregated_samples(o);
                let rule = if samples.as_ref().is_some_and(|(xs, mu)| maximum_near_tie(d, xs, mu, expected, tolerance)) {
                    Some(0)
                } else if perturbed_near_tie(&model, compat, &data, r, &columns, o, expected, tolerance) {
                    Some(1)
                } else if hamacher_ill_conditioned(&engine, samples.as_ref().map(|(xs, _)| &xs[..]), o) {
                    Some(3)
                } else if range_near_tie(&model, compat, &data, r, &columns, o, expected, tolerance) {
                    Some(2)
                } else {
                    None
                };
                match rule {
                    Some(k) => {
                        s.by_rule[k] += 1;
                        tied.push(format!("{what} [near-tie rule {}]", k + 1));
                    }
                    None => wrong.push(what),
                }
            }
            if !wrong.is_empty() {
                s.mismatched_rows += 1;
                s.failures.extend(wrong);
            } else if !tied.is_empty() {
                s.near_tie_rows += 1;
                s.near_ties.extend(tied);
            }
        }
    }
    s
}

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/differential")
}

#[test]
fn committed_fixtures_match_pyfuzzylite8() {
    let s = compare_dir(&fixtures(), Compat::Pyfuzzylite8);
    println!(
        "fixtures: {} engines, {} rows, {} mismatched, {} near-tie rows {:?}",
        s.engines, s.rows, s.mismatched_rows, s.near_tie_rows, s.near_ties
    );
    assert!(s.engines >= 30 && s.rows >= 30 * s.engines, "too few fixtures: {} engines", s.engines);
    assert!(s.failures.is_empty(), "{:#?}", s.failures);
}

/// The setting matters: under fuzzylite 7's conventions some of the same engines differ.
#[test]
fn fuzzylite7_conventions_differ_on_some_fixtures() {
    let s = compare_dir(&fixtures(), Compat::Fuzzylite7);
    println!("fixtures under Fuzzylite7: {} of {} rows differ", s.mismatched_rows, s.rows);
    assert!(s.mismatched_rows > 0);
}

#[test]
fn fresh_random_engines_match_pyfuzzylite8() {
    let ok = Command::new("python3")
        .args(["-c", "import fuzzylite, sys; sys.exit(0 if fuzzylite.__version__.startswith('8.') else 1)"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        println!("SKIPPED: pyfuzzylite not installed (pip install pyfuzzylite==8.0.6)");
        eprintln!("SKIPPED: pyfuzzylite not installed (pip install pyfuzzylite==8.0.6)");
        return;
    }
    if let Ok(dir) = std::env::var("AFRL_DIFFERENTIAL_DIR") {
        // Re-check a folder written earlier by the script (for investigating disagreements).
        let compat = std::env::var("AFRL_DIFFERENTIAL_COMPAT").ok().and_then(|c| Compat::from_name(&c)).unwrap_or(Compat::Pyfuzzylite8);
        let s = compare_dir(Path::new(&dir), compat);
        println!(
            "{dir}: {} engines, {} rows, {} mismatched, {} near-tie rows (outputs by rule 1/2/3/4: {:?})",
            s.engines, s.rows, s.mismatched_rows, s.near_tie_rows, s.by_rule
        );
        println!("{:#?}\n{:#?}", s.failures, s.near_ties);
        assert!(s.failures.is_empty() || compat != Compat::Pyfuzzylite8);
        return;
    }
    let count: usize = std::env::var("AFRL_DIFFERENTIAL_COUNT").ok().and_then(|v| v.parse().ok()).unwrap_or(400);
    let seed: u64 = std::env::var("AFRL_DIFFERENTIAL_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(20261215);
    let dir = std::env::temp_dir().join(format!("afrl-differential-{}-{seed}", std::process::id()));
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/fuzzy_differential.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(["--seed", &seed.to_string(), "--count", &count.to_string(), "--rows", "30"])
        .arg(&dir)
        .output()
        .expect("run tools/fuzzy_differential.py");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    print!("{stderr}");
    let s = compare_dir(&dir, Compat::Pyfuzzylite8);
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "seed {seed}: {} engines, {} rows, {} mismatched rows, {} near-tie rows (outputs by rule 1/2/3/4: {:?})",
        s.engines, s.rows, s.mismatched_rows, s.near_tie_rows, s.by_rule
    );
    for t in &s.near_ties {
        println!("  near-tie: {t}");
    }
    // Near-ties are rare; many would mean a real difference hiding behind the rules.
    assert!(s.near_tie_rows * 100 <= s.rows, "{} near-tie rows of {}", s.near_tie_rows, s.rows);
    assert!(s.engines * 10 >= count * 9, "pyfuzzylite evaluated only {} of {count} engines", s.engines);
    assert!(s.failures.is_empty(), "{:#?}", s.failures);
}

#[test]
fn shared_disagreeing_engines_match_pyfuzzylite8() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/conformance/pyfuzzylite");
    if !dir.is_dir() {
        println!("note: {} not found; skipped", dir.display());
        return;
    }
    let s = compare_dir(&dir, Compat::Pyfuzzylite8);
    println!(
        "shared pyfuzzylite engines: {} engines, {} rows, {} mismatched, {} near-tie rows {:#?}",
        s.engines, s.rows, s.mismatched_rows, s.near_tie_rows, s.near_ties
    );
    assert!(s.engines > 0);
    assert!(s.failures.is_empty(), "{:#?}", s.failures);
}
