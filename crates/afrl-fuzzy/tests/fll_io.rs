//! FLL reading and writing: round trips and error messages.

use std::path::PathBuf;

use afrl_fuzzy::controllers::{STABILITY_SUPERVISOR_FLL, TERRAIN_CONTROLLER_FLL};
use afrl_fuzzy::fll::{parse, write};

const FEATURES: &str = include_str!("fixtures/features.fll");

fn round_trip(text: &str) {
    let model = parse(text).unwrap_or_else(|e| panic!("{e}"));
    let written = write(&model);
    let again = parse(&written).unwrap_or_else(|e| panic!("re-reading written FLL: {e}\n{written}"));
    // Debug text compares NaN defaults as equal, which `PartialEq` on f64 does not.
    assert_eq!(format!("{model:?}"), format!("{again:?}"), "model changed through write/parse:\n{written}");
    assert_eq!(written, write(&again), "writing is not stable");
}

#[test]
fn round_trips_every_feature_and_the_controllers() {
    round_trip(FEATURES);
    round_trip(STABILITY_SUPERVISOR_FLL);
    round_trip(TERRAIN_CONTROLLER_FLL);
    round_trip(include_str!("fixtures/hand.fll"));
}

#[test]
fn round_trips_the_shared_conformance_engines() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/conformance/fuzzylite");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        println!("note: {} not found; shared round trips skipped", dir.display());
        return;
    };
    let mut n = 0;
    for e in entries.flatten() {
        if e.path().extension().is_some_and(|x| x == "fll") {
            round_trip(&std::fs::read_to_string(e.path()).unwrap());
            n += 1;
        }
    }
    assert!(n > 0, "no FLL files in {}", dir.display());
}

#[test]
fn written_numbers_are_exact() {
    let m = parse("InputVariable: v\n  range: 0.1 0.30000000000000004\n  term: t Triangle 0.1 0.2 0.3").unwrap();
    let back = parse(&write(&m)).unwrap();
    assert_eq!(back.inputs[0].maximum, 0.30000000000000004);
    assert_eq!(back.inputs[0].terms[0], m.inputs[0].terms[0]);
    assert_eq!(back.inputs[0].minimum, 0.1);
}

fn error_of(text: &str) -> String {
    parse(text).err().map(|e| e.to_string()).unwrap_or_else(|| panic!("accepted:\n{text}"))
}

#[test]
fn errors_name_line_and_reason() {
    let cases = [
        ("Engine: e\nInputVariable: a\n  rangee: 0 1\n", "line 3: unknown key <rangee> in InputVariable"),
        ("InputVariable: a\n  range: 0 x\n", "line 2: bad number <x> for range"),
        ("InputVariable: a\n  range: 0\n", "line 2: range needs two numbers"),
        ("InputVariable: a\n  term: t Triangle 0 1\n", "line 2: term <Triangle> takes 3 parameters"),
        ("InputVariable: a\n  term: t Blob 0 1\n", "line 2: unknown term type <Blob>"),
        ("InputVariable: a\n  term: t Function 1 +\n", "line 2: function expression ends unexpectedly"),
        ("InputVariable: a\n  term: t Function b * x\n", "line 2: unknown variable <b> in function"),
        ("InputVariable: a\n  enabled: yes\n", "line 2: expected <true> or <false>"),
        ("OutputVariable: o\n  defuzzifier: Centroid 0\n", "line 2: resolution must be a whole number"),
        ("OutputVariable: o\n  defuzzifier: Middle\n", "line 2: unknown defuzzifier <Middle>"),
        ("OutputVariable: o\n  aggregation: Maximal\n", "line 2: unknown S-norm <Maximal>"),
        ("RuleBlock: r\n  conjunction: Maximum\n", "line 2: unknown T-norm <Maximum>"),
        ("RuleBlock: r\n  activation: Sometimes\n", "line 2: unknown activation <Sometimes>"),
        ("just words\n", "line 1: expected <key: value>"),
        ("\n\nterm: t Ramp 0 1\n", "line 3: unknown key <term> outside any variable"),
        (
            "InputVariable: a\n  term: t Ramp 0 1\nOutputVariable: o\n  aggregation: Maximum\n  defuzzifier: Centroid\n  term: u Ramp 0 1\nRuleBlock: r\n  implication: Minimum\n  rule: if a is t then o is v\n",
            "line 9: output variable <o> has no term <v>",
        ),
        ("InputVariable: a\n  term: t Ramp 0 1\nRuleBlock: r\n  rule: if a is t\n", "line 4: keyword <then> not found"),
        ("InputVariable: a\n  term: t Ramp 0 1\nRuleBlock: r\n  rule: if q is t then a is t\n", "line 4: unknown variable <q>"),
        ("InputVariable: a\n  term: t Ramp 0 1\nRuleBlock: r\n  rule: if a is t then a is t\n", "line 4: <a> in consequent is not an output variable"),
        (
            "InputVariable: a\n  term: t Ramp 0 1\nOutputVariable: o\n  defuzzifier: WeightedAverage\n  term: c Constant 1\nRuleBlock: r\n  rule: if a is t and a is t then o is c\n",
            "has a rule with <and> but no conjunction",
        ),
        (
            "InputVariable: a\n  term: t Ramp 0 1\nOutputVariable: o\n  defuzzifier: Centroid 10\n  term: c Ramp 0 1\nRuleBlock: r\n  implication: Minimum\n  rule: if a is t then o is c\n",
            "needs an aggregation for Centroid",
        ),
        ("InputVariable: a\nInputVariable: a\n", "variable <a> is defined twice"),
    ];
    for (text, expected) in cases {
        let got = error_of(text);
        assert!(got.contains(expected), "for\n{text}\nexpected <{expected}>, got <{got}>");
    }
}

#[test]
fn huge_rules_are_bounded_not_fatal() {
    let head = "InputVariable: a\n  range: 0 1\n  term: t Ramp 0 1\nOutputVariable: o\n  range: 0 1\n  defuzzifier: WeightedSum\n  term: c Constant 1\nRuleBlock: r\n  conjunction: Minimum\n";
    let rule = |n: usize| format!("{head}  rule: if {} then o is c\n", vec!["a is t"; n].join(" and "));
    let mut e = afrl_fuzzy::engine_from_fll(&rule(400)).unwrap();
    let mut out = [0.0];
    e.evaluate(&[0.5], &mut out);
    assert_eq!(out[0], 0.5);
    assert!(error_of(&rule(100_000)).contains("line 10: antecedent has more than 512 levels"));
    let nested = format!("{head}  rule: if {}a is t{} then o is c\n", "(".repeat(1000), ")".repeat(1000));
    assert!(error_of(&nested).contains("line 10: antecedent nested too deeply"));
}

#[test]
fn comments_blank_lines_and_legacy_keys_are_accepted() {
    let m = parse(
        "# comment\n\nEngine: e # trailing\nInputVariable: a\n  range: 0 1 # range\n  term: t Ramp 0 1\n\
         OutputVariable: o\n  range: 0 1\n  accumulation: Maximum\n  lock-valid: true\n  defuzzifier: Centroid\n  term: c Ramp 0 1\n\
         RuleBlock: r\n  implication: Minimum\n  rule: if a is t then o is c\n",
    )
    .unwrap();
    assert_eq!(m.name, "e");
    assert!(m.outputs[0].lock_previous);
    assert_eq!(m.outputs[0].defuzzifier.and_then(|d| d.resolution()), Some(100));
}

/// fuzzylite loads a variable that defines a term name twice (MATLAB conversions do, e.g.
/// takagi-sugeno/matlab/juggler) and its rules use the first term of that name; afrl does the
/// same and reports a warning.
#[test]
fn duplicate_term_names_load_with_a_warning_and_use_the_first() {
    let text = "InputVariable: a\n  range: 0 1\n  term: t Ramp 0 1\n  term: t Ramp 1 0\n\
                OutputVariable: o\n  range: 0 1\n  defuzzifier: WeightedAverage TakagiSugeno\n  default: nan\n\
                  term: c Constant 2\n  term: c Constant 5\n\
                RuleBlock: r\n  activation: General\n  rule: if a is t then o is c\n";
    let parsed = afrl_fuzzy::fll::parse_with(text, afrl_fuzzy::Compat::Fuzzylite7).unwrap();
    assert_eq!(parsed.warnings.len(), 2, "{:?}", parsed.warnings);
    assert!(parsed.warnings[0].contains("term <t> is defined twice in variable <a>"), "{:?}", parsed.warnings);
    assert!(parsed.warnings[1].contains("term <c> is defined twice in variable <o>"), "{:?}", parsed.warnings);
    let mut engine = afrl_fuzzy::Engine::new(parsed.model).unwrap();
    let mut out = [0.0];
    // The first t (rising ramp) at 0.25 fires with 0.25; the first c answers 2.
    engine.evaluate(&[0.25], &mut out);
    assert_eq!(out[0], 2.0);
    engine.evaluate(&[0.0], &mut out);
    assert!(out[0].is_nan(), "the rising ramp is 0 at 0, so nothing fires");
    // Writing keeps both terms, so the file reads back the same.
    let written = afrl_fuzzy::fll::write(engine.model());
    assert_eq!(written.matches("term: t Ramp").count(), 2, "{written}");
    assert_eq!(afrl_fuzzy::fll::write(&parse(&written).unwrap()), written);
}

#[test]
fn new_terms_read_write_and_evaluate() {
    let text = "InputVariable: a\n  range: -1 3\n  term: up Binary 1 inf\n  term: down Binary 1 -inf 0.5\n\
                  term: arc Arc 0 2\n  term: back Arc 2 0\n  term: half SemiEllipse 2 0 0.8\n";
    let m = parse(text).unwrap();
    let written = afrl_fuzzy::fll::write(&m);
    assert!(written.contains("term: up Binary 1.000 inf"), "{written}");
    assert!(written.contains("term: down Binary 1.000 -inf 0.5"), "{written}");
    assert!(written.contains("term: arc Arc 0.000 2.000"), "{written}");
    assert!(written.contains("term: half SemiEllipse 2.000 0.000 0.8"), "{written}");
    assert_eq!(parse(&written).unwrap(), m);
    let mu = |t: usize, x: f64| m.inputs[0].terms[t].membership(x, afrl_fuzzy::term::Ctx::EMPTY);
    assert_eq!((mu(0, 0.5), mu(0, 1.0), mu(0, 2.0)), (0.0, 1.0, 1.0));
    assert_eq!((mu(1, 0.5), mu(1, 1.0), mu(1, 2.0)), (0.5, 0.5, 0.0));
    // Arc 0 2: circle of radius 2 around 2, so sqrt(4 - 1)/2 at x = 1; 1 beyond the end.
    assert!((mu(2, 1.0) - 3f64.sqrt() / 2.0).abs() < 1e-15);
    assert_eq!((mu(2, -0.5), mu(2, 0.0), mu(2, 2.5)), (0.0, 0.0, 1.0));
    assert!((mu(3, 1.0) - 3f64.sqrt() / 2.0).abs() < 1e-15);
    assert_eq!((mu(3, -0.5), mu(3, 2.5)), (1.0, 0.0));
    // SemiEllipse over [0, 2] (ends in either order), height 0.8: 0.8 at the middle.
    assert!((mu(4, 1.0) - 0.8).abs() < 1e-15);
    assert!((mu(4, 0.5) - 0.8 * 0.75f64.sqrt()).abs() < 1e-15);
    assert_eq!((mu(4, -0.1), mu(4, 2.1)), (0.0, 0.0));
    for bad in ["Binary 1", "Arc 0 1 1 1", "SemiEllipse"] {
        assert!(parse(&format!("InputVariable: a\n  term: t {bad}\n")).is_err(), "{bad}");
    }
}

/// An Arc is monotonic, so Tsukamoto inverts it.
#[test]
fn arc_is_inverted_by_tsukamoto() {
    for (start, end) in [(0.0, 2.0), (2.0, 0.0), (-1.0, 3.0)] {
        let (shape, _) = afrl_fuzzy::term::Shape::from_params("Arc", &[start, end, 0.9]).unwrap();
        let term = afrl_fuzzy::term::Term { name: "a".into(), shape, height: 0.9 };
        assert!(term.shape.is_monotonic());
        for w in [0.1, 0.45, 0.8] {
            let z = term.tsukamoto(w, afrl_fuzzy::term::Ctx::EMPTY);
            let back = term.membership(z, afrl_fuzzy::term::Ctx::EMPTY);
            assert!((back - w).abs() < 1e-12, "Arc {start} {end}: w {w} -> z {z} -> {back}");
        }
    }
}
