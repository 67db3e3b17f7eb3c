//! No input can make the FLL reader, the engine builder or evaluation panic: 100k+ mutated and
//! random texts, each evaluated when it happens to be valid.

use afrl_fuzzy::fll;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

const SEEDS: [&str; 4] = [
    include_str!("fixtures/features.fll"),
    include_str!("fixtures/hand.fll"),
    afrl_fuzzy::controllers::STABILITY_SUPERVISOR_FLL,
    afrl_fuzzy::controllers::TERRAIN_CONTROLLER_FLL,
];

const TOKENS: &[&str] = &[
    "Engine:", "InputVariable:", "OutputVariable:", "RuleBlock:", "term:", "rule:", "range:", "enabled:",
    "lock-range:", "aggregation:", "defuzzifier:", "default:", "lock-previous:", "activation:",
    "conjunction:", "disjunction:", "implication:", "description:", "if", "then", "is", "and", "or",
    "with", "not", "very", "any", "somewhat", "(", ")", "Triangle", "Trapezoid", "Discrete", "Binary", "Arc", "SemiEllipse",
    "Function", "Linear", "Constant", "Centroid", "Bisector", "WeightedAverage", "Highest", "First",
    "Threshold", "Maximum", "Minimum", "none", "nan", "inf", "-inf", "0", "-1", "1e308", "1e-320",
    "99999999999", "1000000", "0.5", "x", "sin(", "^", "/", ",", "#", ":", "\n", "true", "false",
];

fn mutate(rng: &mut Pcg64, text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let rounds = rng.random_range(1..4);
    for _ in 0..rounds {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..7) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(rng.random_range(0..=lines.len()), l);
            }
            2 => {
                let j = rng.random_range(0..lines.len());
                lines.swap(i, j);
            }
            3 | 4 => {
                let mut words: Vec<String> = lines[i].split(' ').map(str::to_string).collect();
                let w = rng.random_range(0..words.len());
                words[w] = TOKENS[rng.random_range(0..TOKENS.len())].to_string();
                lines[i] = words.join(" ");
            }
            5 => {
                let mut bytes = lines[i].clone().into_bytes();
                if !bytes.is_empty() {
                    let k = rng.random_range(0..bytes.len());
                    bytes[k] = rng.random_range(0..=255u8);
                }
                lines[i] = String::from_utf8_lossy(&bytes).into_owned();
            }
            _ => {
                let cut = rng.random_range(0..=lines[i].len());
                lines[i] = lines[i].chars().take(cut).collect();
            }
        }
    }
    lines.join("\n")
}

fn random_text(rng: &mut Pcg64) -> String {
    let n = rng.random_range(0..40);
    (0..n).map(|_| TOKENS[rng.random_range(0..TOKENS.len())]).collect::<Vec<_>>().join(" ")
}

fn value(rng: &mut Pcg64) -> f64 {
    match rng.random_range(0..8) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => rng.random_range(-1e6..1e6),
        _ => rng.random_range(-3.0..3.0),
    }
}

#[test]
fn hundred_thousand_inputs_never_panic() {
    let mut rng = Pcg64::seed_from_u64(0xF1122);
    let (mut parsed, mut built, mut total) = (0usize, 0usize, 0usize);
    let start = std::time::Instant::now();
    for k in 0..100_000 {
        let text = if k % 10 == 0 { random_text(&mut rng) } else { mutate(&mut rng, SEEDS[k % SEEDS.len()]) };
        total += 1;
        if let Ok(model) = fll::parse(&text) {
            parsed += 1;
            // What was read must also be writable and readable again.
            let again = fll::parse(&fll::write(&model));
            assert!(again.is_ok(), "written FLL does not parse: {:?}\n{text}", again.err());
            if let Ok(mut engine) = afrl_fuzzy::Engine::new(model) {
                built += 1;
                let (ni, no) = (engine.model().inputs.len(), engine.model().outputs.len());
                let mut out = vec![0.0; no];
                for _ in 0..2 {
                    let inputs: Vec<f64> = (0..ni).map(|_| value(&mut rng)).collect();
                    engine.evaluate(&inputs, &mut out);
                }
            }
        }
    }
    println!("{total} inputs: {parsed} parsed, {built} evaluated, {:?}", start.elapsed());
    assert!(total >= 100_000);
    assert!(parsed > 1000 && built > 1000, "mutations too destructive to exercise evaluation");
}
