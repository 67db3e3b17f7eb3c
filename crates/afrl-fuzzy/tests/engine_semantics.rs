//! Engine behaviour on small engines whose outputs are computed by hand.

use afrl_fuzzy::{engine_from_fll, Engine};

const HAND: &str = include_str!("fixtures/hand.fll");

fn eval1(engine: &mut Engine, x: f64) -> Vec<f64> {
    let mut out = vec![0.0; engine.model().outputs.len()];
    engine.evaluate(&[x], &mut out);
    out
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn mamdani_takagi_sugeno_and_tsukamoto_by_hand() {
    let mut e = engine_from_fll(HAND).unwrap();
    for x in [0.0, 0.1, 0.25, 0.5, 0.6, 0.9, 1.0] {
        let out = eval1(&mut e, x);
        assert!(close(out[0], 1.0 + 8.0 * x, 1e-12), "y({x}) = {}", out[0]);
        assert!(close(out[1], 2.0 - x + 4.0 * x * x, 1e-12), "z({x}) = {}", out[1]);
        assert!(close(out[2], 10.0 - 10.0 * x, 1e-12), "t({x}) = {}", out[2]);
    }
}

#[test]
fn maximum_defuzzifiers_and_bisector_by_hand() {
    // At x = 0.25, A is clipped at 0.75 (samples 0.05..1.95) and B at 0.25 (8.05..9.95).
    let with = |d: &str| engine_from_fll(&HAND.replace("Centroid 100", d)).unwrap();
    let y = |d: &str, x: f64| eval1(&mut with(d), x)[0];
    assert!(close(y("MeanOfMaximum 100", 0.25), 1.0, 1e-12));
    assert!(close(y("SmallestOfMaximum 100", 0.25), 0.05, 1e-12));
    assert!(close(y("LargestOfMaximum 100", 0.25), 1.95, 1e-12));
    assert!(close(y("MeanOfMaximum 100", 0.75), 9.0, 1e-12));
    assert!(close(y("SmallestOfMaximum 100", 0.75), 8.05, 1e-12));
    assert!(close(y("LargestOfMaximum 100", 0.75), 9.95, 1e-12));
    // Equal clips: the maximum is on both plateaus; MOM averages all 40 samples.
    assert!(close(y("MeanOfMaximum 100", 0.5), 5.0, 1e-12));
    assert!(close(y("SmallestOfMaximum 100", 0.5), 0.05, 1e-12));
    assert!(close(y("LargestOfMaximum 100", 0.5), 9.95, 1e-12));
    // Total area 20 * 0.75 + 20 * 0.25 = 20 samples' worth; after 13 samples of A the cumulative
    // area is 9.75 (|9.75/20 - 0.5| = 0.0125), after 14 it is 10.5 (0.025): the 13th sample,
    // x = 1.25. The continuous bisector is 1/0.75 = 4/3.
    assert!(close(y("Bisector 100", 0.25), 1.25, 1e-12), "{}", y("Bisector 100", 0.25));
    assert!(close(y("Bisector 1000", 0.25), 4.0 / 3.0, 0.01));
    // Product implication scales the rectangles: same centroid.
    let mut p = engine_from_fll(&HAND.replace("implication: Minimum", "implication: AlgebraicProduct")).unwrap();
    assert!(close(eval1(&mut p, 0.3)[0], 1.0 + 8.0 * 0.3, 1e-12));
}

const PROBES: &str = r#"
Engine: probes
InputVariable: x
  range: 0.000 1.000
  term: high Ramp 0.000 1.000
  term: low Ramp 1.000 0.000
  term: square Function x * x
OutputVariable: p
  range: 0.000 1.000
  aggregation: none
  defuzzifier: WeightedSum TakagiSugeno
  default: 0.000
  term: one Constant 1.000
"#;

/// One rule per probe output; WeightedSum of a Constant 1 reports the rule's degree.
fn probe(antecedent: &str, x: f64) -> f64 {
    probe_rule(&format!("if {antecedent} then p is one"), x)
}

fn probe_rule(rule: &str, x: f64) -> f64 {
    let fll = format!(
        "{PROBES}OutputVariable: q\n  range: 0 1\n  aggregation: none\n  defuzzifier: WeightedSum TakagiSugeno\n  default: 0\n  term: one Constant 1\n\
         RuleBlock: b\n  conjunction: AlgebraicProduct\n  disjunction: AlgebraicSum\n  implication: none\n  activation: General\n  rule: {rule}\n  rule: if p is one then q is one\n"
    );
    let mut e = engine_from_fll(&fll).unwrap_or_else(|err| panic!("{rule}: {err}"));
    let out = eval1(&mut e, x);
    // The chained rule reads p's activation in the same cycle.
    assert!(close(out[1], out[0], 1e-15), "chained output differs for {rule}");
    out[0]
}

#[test]
fn hedges_weights_connectives_by_hand() {
    let x = 0.6;
    assert!(close(probe("x is high", x), 0.6, 1e-12));
    assert!(close(probe("x is very high", x), 0.36, 1e-12));
    assert!(close(probe("x is not high", x), 0.4, 1e-12));
    assert!(close(probe("x is somewhat high", x), 0.6f64.sqrt(), 1e-12));
    assert!(close(probe("x is extremely high", x), 1.0 - 2.0 * 0.4 * 0.4, 1e-12));
    assert!(close(probe("x is seldom high", x), 1.0 - 0.2f64.sqrt(), 1e-12));
    assert!(close(probe("x is seldom low", x), 0.2f64.sqrt(), 1e-12));
    assert!(close(probe("x is extremely low", x), 2.0 * 0.4 * 0.4, 1e-12));
    assert!(close(probe("x is very not high", x), 0.16, 1e-12));
    assert!(close(probe("x is any", x), 1.0, 1e-12));
    assert!(close(probe("x is not any", x), 0.0, 1e-12));
    assert!(close(probe_rule("if x is high then p is one with 0.5", x), 0.3, 1e-12));
    assert!(close(probe("x is high and x is low", x), 0.24, 1e-12));
    assert!(close(probe("x is high or x is low", x), 0.76, 1e-12));
    assert!(close(probe("x is low or x is high and x is high", x), 0.4 + 0.36 - 0.4 * 0.36, 1e-12));
    assert!(close(probe("(x is low or x is high) and x is high", x), 0.76 * 0.6, 1e-12));
    assert!(close(probe("x is square", x), 0.36, 1e-12));
}

#[test]
fn consequent_hedges_and_chained_blocks() {
    let fll = format!(
        "{PROBES}OutputVariable: q\n  range: 0 1\n  aggregation: none\n  defuzzifier: WeightedSum TakagiSugeno\n  term: one Constant 1\n\
         RuleBlock: first\n  implication: none\n  rule: if x is high then p is very one\nRuleBlock: second\n  rule: if p is one then q is one\n"
    );
    let mut e = engine_from_fll(&fll).unwrap();
    let out = eval1(&mut e, 0.5);
    assert!(close(out[0], 0.25, 1e-12) && close(out[1], 0.25, 1e-12), "{out:?}");
}

fn activation(method: &str) -> f64 {
    let fll = format!(
        "Engine: act\nInputVariable: x\n  range: 0 1\n  term: t1 Ramp 0 1\n  term: t2 Ramp 1 0\n  term: t3 Rectangle 0 1\n\
         OutputVariable: w\n  range: 0 100\n  aggregation: none\n  defuzzifier: WeightedSum TakagiSugeno\n  default: 0\n\
           term: k1 Constant 1\n  term: k2 Constant 10\n  term: k3 Constant 100\n\
         RuleBlock: b\n  activation: {method}\n  rule: if x is t1 then w is k1\n  rule: if x is t2 then w is k2\n  rule: if x is t3 then w is k3 with 0.5\n"
    );
    let mut e = engine_from_fll(&fll).unwrap();
    eval1(&mut e, 0.2)[0]
}

#[test]
fn activation_methods_by_hand() {
    // Rule degrees at x = 0.2: 0.2 (k1 = 1), 0.8 (k2 = 10), 0.5 (k3 = 100).
    let cases = [
        ("General", 0.2 + 8.0 + 50.0),
        ("First 1", 0.2),
        ("First 2 0.3", 8.0 + 50.0),
        ("Last 1", 50.0),
        ("Last 2", 50.0 + 8.0),
        ("Highest 1", 8.0),
        ("Highest 2", 8.0 + 50.0),
        ("Lowest 1", 0.2),
        ("Lowest 2", 0.2 + 50.0),
        ("Proportional", (0.2 + 8.0 + 50.0) / 1.5),
        ("Threshold > 0.4", 58.0),
        ("Threshold < 0.4", 0.2),
        ("Threshold == 0.5", 50.0),
    ];
    for (method, expected) in cases {
        let got = activation(method);
        assert!(close(got, expected, 1e-12), "{method}: {got} != {expected}");
    }
}

#[test]
fn defaults_lock_previous_and_lock_range() {
    let base = "Engine: locks\nInputVariable: x\n  range: 0 1\n  lock-range: LOCKIN\n  term: pos Ramp 0 1\n\
                OutputVariable: y\n  range: 0 0.5\n  lock-range: LOCKOUT\n  aggregation: none\n  defuzzifier: WeightedAverage TakagiSugeno\n  default: 7\n  lock-previous: LOCKPREV\n  term: lin Linear 1 0\n\
                RuleBlock: b\n  rule: if x is pos then y is lin\n";
    let make = |a: &str, b: &str, c: &str| engine_from_fll(&base.replace("LOCKIN", a).replace("LOCKOUT", b).replace("LOCKPREV", c)).unwrap();
    let mut e = make("false", "false", "false");
    assert!(close(eval1(&mut e, 0.3)[0], 0.3, 1e-12));
    assert_eq!(eval1(&mut e, 0.0)[0], 7.0, "no rule fires: default");
    assert!(eval1(&mut e, f64::NAN)[0] == 7.0, "NaN input fires nothing");
    let mut e = make("false", "false", "true");
    assert!(close(eval1(&mut e, 0.3)[0], 0.3, 1e-12));
    assert!(close(eval1(&mut e, 0.0)[0], 0.3, 1e-12), "lock-previous keeps the last value");
    e.restart();
    assert_eq!(eval1(&mut e, 0.0)[0], 7.0, "after restart there is no previous value");
    let mut e = make("false", "true", "false");
    assert!(close(eval1(&mut e, 0.8)[0], 0.5, 1e-12), "output clamped to its range");
    let mut e = make("true", "false", "false");
    assert!(close(eval1(&mut e, 5.0)[0], 1.0, 1e-12), "input clamped to its range");
    assert_eq!(e.input(0), 1.0);
}

#[test]
fn disabled_parts_do_not_fire() {
    let on = "Engine: d\nInputVariable: x\n  range: 0 1\n  term: pos Ramp 0 1\nOutputVariable: y\n  range: 0 1\n  aggregation: none\n  defuzzifier: WeightedSum\n  default: 0\n  term: one Constant 1\nRuleBlock: b\n  enabled: BLOCK\n  rule: if x is pos then y is one\n";
    let mut e = engine_from_fll(&on.replace("BLOCK", "true")).unwrap();
    assert!(close(eval1(&mut e, 0.4)[0], 0.4, 1e-12));
    let mut e = engine_from_fll(&on.replace("BLOCK", "false")).unwrap();
    assert_eq!(eval1(&mut e, 0.4)[0], 0.0);
    let off_input = on.replace("BLOCK", "true").replace("  range: 0 1\n  term: pos", "  enabled: false\n  range: 0 1\n  term: pos");
    let mut e = engine_from_fll(&off_input).unwrap();
    assert_eq!(eval1(&mut e, 0.4)[0], 0.0);
}

#[test]
fn norms_in_mamdani_aggregation() {
    // Overlapping triangles: aggregation by AlgebraicSum differs from Maximum where both are > 0.
    let fll = "Engine: n\nInputVariable: x\n  range: 0 1\n  term: a Ramp 1 0\n  term: b Ramp 0 1\n\
               OutputVariable: y\n  range: 0 2\n  aggregation: AGG\n  defuzzifier: Centroid 200\n  term: l Triangle 0 0.5 1.5\n  term: r Triangle 0.5 1.5 2\n\
               RuleBlock: r\n  implication: Minimum\n  rule: if x is a then y is l\n  rule: if x is b then y is r\n";
    let mut max = engine_from_fll(&fll.replace("AGG", "Maximum")).unwrap();
    let mut sum = engine_from_fll(&fll.replace("AGG", "AlgebraicSum")).unwrap();
    let mut bsum = engine_from_fll(&fll.replace("AGG", "BoundedSum")).unwrap();
    // Symmetric shapes clipped equally give the centre whatever the aggregation.
    for e in [&mut max, &mut sum, &mut bsum] {
        assert!(close(eval1(e, 0.5)[0], 1.0, 1e-9));
    }
    // Clipped unequally, the aggregation operator changes the overlap and so the centroid.
    let (a, b) = (eval1(&mut max, 0.3)[0], eval1(&mut sum, 0.3)[0]);
    assert!(a < 1.0 && b < 1.0 && (a - b).abs() > 1e-4, "{a} {b}");
}

#[test]
fn function_consequent_reads_variables_and_the_degree() {
    // Takagi-Sugeno evaluates a consequent term at the rule's degree w: z = 10a + w, and the
    // weighted average of one rule is that value.
    let fll = "Engine: f\nInputVariable: a\n  range: 0 1\n  term: hi Ramp 0 1\n\
               OutputVariable: z\n  range: 0 20\n  aggregation: none\n  defuzzifier: WeightedAverage TakagiSugeno\n  term: f Function 10 * a + x\n\
               RuleBlock: r\n  rule: if a is hi then z is f\n";
    let mut e = engine_from_fll(fll).unwrap();
    assert!(close(eval1(&mut e, 0.5)[0], 5.5, 1e-12));
    assert!(close(eval1(&mut e, 0.8)[0], 8.8, 1e-12));
}
