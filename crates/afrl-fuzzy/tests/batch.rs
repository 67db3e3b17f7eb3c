//! Batched evaluation equals one-at-a-time evaluation, and the tabulated fast paths equal a
//! direct transcription of fuzzylite's centroid.

use afrl_fuzzy::controllers::STABILITY_SUPERVISOR_FLL;
use afrl_fuzzy::term::Ctx;
use afrl_fuzzy::{engine_from_fll, Engine};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn batch_equals_single(fll: &str, steps: usize) {
    let mut rng = Pcg64::seed_from_u64(7);
    let mut batch_engine = engine_from_fll(fll).unwrap();
    let rows = 257;
    let ni = batch_engine.model().inputs.len();
    let no = batch_engine.model().outputs.len();
    let mut singles: Vec<Engine> = (0..rows).map(|_| engine_from_fll(fll).unwrap()).collect();
    let mut batch = batch_engine.new_batch(rows);
    let mut out = vec![0.0; no];
    for _ in 0..steps {
        for r in 0..rows {
            for i in 0..ni {
                let v = &batch_engine.model().inputs[i];
                let span = v.maximum - v.minimum;
                // Some values outside the range and some NaN, so that defaults, lock-range and
                // lock-previous all take part.
                batch.input_mut(i)[r] = match rng.random_range(0..10) {
                    0 => f64::NAN,
                    _ => v.minimum + span * rng.random_range(-0.2..1.2),
                };
            }
        }
        batch_engine.process_batch(&mut batch);
        for (r, single) in singles.iter_mut().enumerate() {
            let inputs: Vec<f64> = (0..ni).map(|i| batch.input(i)[r]).collect();
            single.evaluate(&inputs, &mut out);
            for (o, &v) in out.iter().enumerate() {
                assert!(same(v, batch.output(o)[r]), "row {r} output {o}: {v} vs {}", batch.output(o)[r]);
            }
        }
    }
}

#[test]
fn batch_equals_single_for_the_controllers_and_fixtures() {
    batch_equals_single(STABILITY_SUPERVISOR_FLL, 3);
    batch_equals_single(afrl_fuzzy::controllers::TERRAIN_CONTROLLER_FLL, 3);
    batch_equals_single(include_str!("fixtures/hand.fll"), 3);
    // lock-previous makes every row stateful.
    let stateful = include_str!("fixtures/hand.fll").replace("lock-previous: false", "lock-previous: true");
    batch_equals_single(&stateful, 4);
}

/// fuzzylite's centroid, written out with no tables and no merging of activations.
fn reference_centroid(engine: &Engine, inputs: &[f64]) -> f64 {
    let m = engine.model();
    let (ev, si) = (&m.inputs[0], &m.inputs[1]);
    let deg = |v: &afrl_fuzzy::model::InputVariable, name: &str, x: f64| {
        v.terms.iter().find(|t| t.name == name).unwrap().membership(x, Ctx::EMPTY)
    };
    let (e, s) = (inputs[0].clamp(-1.0, 1.0), inputs[1].clamp(0.0, 1.0));
    let min = f64::min;
    let max = f64::max;
    let rules = [
        (max(deg(ev, "NB", e), deg(ev, "PB", e)), "Large"),
        (min(deg(ev, "ZE", e), deg(si, "High", s)), "Small"),
        (min(min(deg(ev, "ZE", e), deg(si, "Low", s)), deg(si, "High", s)), "Medium"),
        (min(max(deg(ev, "NS", e), deg(ev, "PS", e)), deg(si, "High", s)), "Medium"),
        (deg(si, "Low", s), "Large"),
    ];
    let out = &m.outputs[0];
    let res = 100;
    let dx = (out.maximum - out.minimum) / res as f64;
    let (mut area, mut moment) = (0.0, 0.0);
    for i in 0..res {
        let x = out.minimum + (i as f64 + 0.5) * dx;
        let mut mu = 0.0;
        for (d, term) in rules {
            if d > 1e-6 {
                let t = out.terms.iter().find(|t| t.name == term).unwrap().membership(x, Ctx::EMPTY);
                mu = max(mu, min(t, d));
            }
        }
        moment += mu * x;
        area += mu;
    }
    moment / area
}

#[test]
fn tabulated_engine_equals_direct_fuzzylite_centroid() {
    let mut engine = engine_from_fll(STABILITY_SUPERVISOR_FLL).unwrap();
    let mut rng = Pcg64::seed_from_u64(11);
    let mut out = [0.0];
    for _ in 0..20_000 {
        let inputs = [rng.random_range(-1.2..1.2), rng.random_range(-0.1..1.1)];
        engine.evaluate(&inputs, &mut out);
        let want = reference_centroid(&engine, &inputs);
        assert!(same(out[0], want), "{inputs:?}: {} vs {want}", out[0]);
    }
}
