//! Where C++ fuzzylite 7 and pyfuzzylite 8 disagree, `Compat` picks one; each case here is
//! computed by hand for both settings (docs/fuzzy.md, "fuzzylite 7 and pyfuzzylite 8").

use afrl_fuzzy::{engine_from_fll_with, Compat, Engine};

const TS_HEAD: &str = "InputVariable: x\n  range: 0 1\n  term: low Ramp 1 0\n  term: g Gaussian 0 0.1\n\
    term: tiny Discrete 0 0.0000005 1 0.0000005\n  term: some Discrete 0 0.3 1 0.3\n\
    OutputVariable: y\n  range: 0 10\n  default: nan\n  defuzzifier: DEFUZZ\n  term: a Constant 2\n  term: b Constant 6\n\
    RuleBlock: r\n  conjunction: Minimum\n  disjunction: DISJ\n  activation: General\n";

fn engine(defuzz: &str, disj: &str, rules: &str, compat: Compat) -> Engine {
    let text = TS_HEAD.replace("DEFUZZ", defuzz).replace("DISJ", disj) + rules;
    engine_from_fll_with(&text, compat).unwrap().0
}

fn eval(e: &mut Engine, x: f64) -> f64 {
    let mut out = [0.0];
    e.evaluate(&[x], &mut out);
    out[0]
}

/// pyfuzzylite 8's General activation triggers every rule, so a rule of degree 0 with `not` in its
/// consequent activates its term with degree 1; fuzzylite 7 fires only rules above 1e-6.
#[test]
fn zero_degree_rules_trigger_only_in_pyfuzzylite8() {
    let rules = "  rule: if x is low then y is a\n  rule: if x is low then y is not b\n";
    let mut f7 = engine("WeightedAverage TakagiSugeno", "Maximum", rules, Compat::Fuzzylite7);
    let mut py = engine("WeightedAverage TakagiSugeno", "Maximum", rules, Compat::Pyfuzzylite8);
    // At x = 1 both rules have degree 0: py8 has a at 0 and b at 1 - 0 = 1, so (0·2 + 1·6)/1.
    assert!(eval(&mut f7, 1.0).is_nan());
    assert_eq!(eval(&mut py, 1.0), 6.0);
    // At x = 0.5 both fire with 0.5 in both: (0.5·2 + 0.5·6)/1.
    assert_eq!(eval(&mut f7, 0.5), 4.0);
    assert_eq!(eval(&mut py, 0.5), 4.0);
}

/// A rule whose degree is above 0 but not above 1e-6 (a Gaussian 6 sd from its mean: 1.5e-8).
#[test]
fn tiny_activations_fire_only_in_pyfuzzylite8() {
    let rules = "  rule: if x is g then y is a\n";
    let mut f7 = engine("WeightedAverage TakagiSugeno", "Maximum", rules, Compat::Fuzzylite7);
    let mut py = engine("WeightedAverage TakagiSugeno", "Maximum", rules, Compat::Pyfuzzylite8);
    assert!(eval(&mut f7, 0.6).is_nan(), "nothing fired: default nan");
    assert_eq!(eval(&mut py, 0.6), 2.0);
}

/// DrasticSum is max(a, b) when min(a, b) = 0, else 1: fuzzylite 7 compares with 1e-6, so
/// 5e-7 counts as 0; pyfuzzylite 8 compares exactly.
#[test]
fn norms_compare_with_tolerance_only_in_fuzzylite7() {
    let rules = "  rule: if x is tiny or x is some then y is a\n";
    let mut f7 = engine("WeightedSum TakagiSugeno", "DrasticSum", rules, Compat::Fuzzylite7);
    let mut py = engine("WeightedSum TakagiSugeno", "DrasticSum", rules, Compat::Pyfuzzylite8);
    assert!((eval(&mut f7, 0.5) - 0.3 * 2.0).abs() < 1e-15);
    assert_eq!(eval(&mut py, 0.5), 2.0);
}

/// Maximum defuzzifiers over a set that is 0 at every sample: pyfuzzylite 8 answers NaN, which the
/// output's default then replaces; fuzzylite 7 answers the last sample (LOM) and keeps it.
#[test]
fn maximum_defuzzifiers_of_an_empty_set() {
    let text = "InputVariable: x\n  range: 0 1\n  term: all Rectangle 0 1\n\
                OutputVariable: y\n  range: 0 1\n  default: 0.25\n  aggregation: Maximum\n  defuzzifier: LargestOfMaximum 10\n\
                  term: away Triangle 2 3 4\n\
                RuleBlock: r\n  implication: Minimum\n  activation: General\n  rule: if x is all then y is away\n";
    let mut f7 = engine_from_fll_with(text, Compat::Fuzzylite7).unwrap().0;
    let mut py = engine_from_fll_with(text, Compat::Pyfuzzylite8).unwrap().0;
    assert!((eval(&mut f7, 0.5) - 0.95).abs() < 1e-15);
    assert_eq!(eval(&mut py, 0.5), 0.25);
}

/// A NaN result takes the default in pyfuzzylite 8 even when rules fired; in fuzzylite 7 only
/// when nothing fired. Here WeightedAverage divides 0 by 0 (one rule of weight 0 fires `a`).
#[test]
fn nan_results_take_the_default_in_pyfuzzylite8() {
    let text = TS_HEAD.replace("DEFUZZ", "WeightedAverage TakagiSugeno").replace("DISJ", "Maximum").replace("default: nan", "default: 7")
        + "  rule: if x is some then y is a with 0\n";
    let mut f7 = engine_from_fll_with(&text, Compat::Fuzzylite7).unwrap().0;
    let mut py = engine_from_fll_with(&text, Compat::Pyfuzzylite8).unwrap().0;
    // fuzzylite 7: degree 0 fires nothing, so the default; pyfuzzylite 8: 0/0 = NaN, so the default.
    assert_eq!(eval(&mut f7, 0.5), 7.0);
    assert_eq!(eval(&mut py, 0.5), 7.0);
    // With Threshold >= 0 fuzzylite 7 fires nothing either (trigger needs > 1e-6), pyfuzzylite 8
    // triggers the rule: still 0/0, still the default.
    let text = text.replace("activation: General", "activation: Threshold >= 0");
    let mut py = engine_from_fll_with(&text, Compat::Pyfuzzylite8).unwrap().0;
    assert_eq!(eval(&mut py, 0.5), 7.0);
}

#[test]
fn default_resolution_and_term_conventions() {
    let text = "InputVariable: x\n  range: 0 1\n  term: r Rectangle 1 0\n  term: flat Ramp 0.5 0.5\n\
                OutputVariable: y\n  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid\n  term: t Triangle 0 0.5 1\n";
    let (f7, _) = engine_from_fll_with(text, Compat::Fuzzylite7).unwrap();
    let (py, _) = engine_from_fll_with(text, Compat::Pyfuzzylite8).unwrap();
    assert_eq!(f7.model().outputs[0].defuzzifier.unwrap().resolution(), Some(100));
    assert_eq!(py.model().outputs[0].defuzzifier.unwrap().resolution(), Some(1000));
    let mu = |e: &Engine, t: usize, x: f64, c: Compat| e.model().inputs[0].terms[t].membership_with(x, afrl_fuzzy::term::Ctx::EMPTY, c);
    // pyfuzzylite 8 reads a Rectangle's ends in either order; fuzzylite 7 needs start <= end.
    assert_eq!(mu(&f7, 0, 0.5, Compat::Fuzzylite7), 0.0);
    assert_eq!(mu(&py, 0, 0.5, Compat::Pyfuzzylite8), 1.0);
    // A Ramp that neither rises nor falls: 0 in fuzzylite 7, NaN in pyfuzzylite 8.
    assert_eq!(mu(&f7, 1, 0.7, Compat::Fuzzylite7), 0.0);
    assert!(mu(&py, 1, 0.7, Compat::Pyfuzzylite8).is_nan());
    // Switching an engine's setting later works the same as building it with that setting.
    let mut e = f7.clone();
    e.set_compat(Compat::Pyfuzzylite8);
    assert_eq!(e.compat(), Compat::Pyfuzzylite8);
    assert_eq!(Compat::default(), Compat::Fuzzylite7);
    assert_eq!(Compat::from_name("pyfuzzylite8"), Some(Compat::Pyfuzzylite8));
}
