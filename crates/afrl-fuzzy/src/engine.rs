//! Evaluation: fuzzylite's inference cycle over a [`Model`], with output terms tabulated at the
//! defuzzifier's sample points once, so `process` neither allocates nor re-evaluates shapes.

use crate::defuzz::{self, Activated, OutputPlan, Scratch};
use crate::model::*;
use crate::norm::{SNorm, TNorm};
use crate::ops::{self, is_ge, is_gt};
use crate::term::Ctx;

#[derive(Clone, Debug)]
pub(crate) struct State {
    // Values per variable; `process_batch` swaps them in and out per row.
    pub(crate) inputs: Vec<f64>,
    pub(crate) outputs: Vec<f64>,
    pub(crate) previous: Vec<f64>,
    fuzzy: Vec<Vec<Activated>>,
    degrees: Vec<f64>,
    order: Vec<usize>,
    scratch: Scratch,
}

/// Which fuzzylite an engine reproduces where the two current ones disagree (see
/// `docs/fuzzy.md`, "fuzzylite 7 and pyfuzzylite 8").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Compat {
    /// C++ fuzzylite 7 (the default): comparisons with tolerance 1e-6, a rule fires only when
    /// its activation exceeds 1e-6, NaN-ignoring min/max, an output that nothing activated
    /// takes its previous (lock-previous) or default value.
    #[default]
    Fuzzylite7,
    /// pyfuzzylite 8: exact comparisons, NaN-propagating min/max; General and Threshold
    /// activate every selected rule whatever its degree (NaN counted as 0); an output whose
    /// defuzzified value is NaN takes its previous (lock-previous) or default value; maximum
    /// defuzzifiers answer NaN where the aggregated set is 0 everywhere.
    Pyfuzzylite8,
}

impl Compat {
    pub const ALL: [Compat; 2] = [Compat::Fuzzylite7, Compat::Pyfuzzylite8];

    /// Resolution of an integral defuzzifier whose FLL gives none.
    pub fn default_resolution(self) -> usize {
        match self {
            Compat::Fuzzylite7 => 100,
            Compat::Pyfuzzylite8 => 1000,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Compat::Fuzzylite7 => "fuzzylite7",
            Compat::Pyfuzzylite8 => "pyfuzzylite8",
        }
    }

    pub fn from_name(s: &str) -> Option<Compat> {
        Compat::ALL.into_iter().find(|c| c.name() == s)
    }
}

#[derive(Clone, Debug)]
pub struct Engine {
    pub(crate) model: Model,
    plans: Vec<OutputPlan>,
    pub(crate) state: State,
    compat: Compat,
}

impl Engine {
    /// An engine that follows C++ fuzzylite 7 ([`Compat::Fuzzylite7`]).
    pub fn new(model: Model) -> Result<Engine, String> {
        Engine::with_compat(model, Compat::Fuzzylite7)
    }

    /// An engine that follows the fuzzylite `compat` names.
    pub fn with_compat(model: Model, compat: Compat) -> Result<Engine, String> {
        model.validate()?;
        let plans: Vec<OutputPlan> = model.outputs.iter().map(|o| OutputPlan::new(o, compat)).collect();
        let max_rules = model.blocks.iter().map(|b| b.rules.len()).max().unwrap_or(0);
        let state = State {
            inputs: vec![f64::NAN; model.inputs.len()],
            outputs: vec![f64::NAN; model.outputs.len()],
            previous: vec![f64::NAN; model.outputs.len()],
            fuzzy: (0..model.outputs.len())
                .map(|o| {
                    let n = model.blocks.iter().flat_map(|b| &b.rules).flat_map(|r| &r.consequent).filter(|c| c.output == o).count();
                    Vec::with_capacity(n)
                })
                .collect(),
            degrees: vec![0.0; max_rules],
            order: Vec::with_capacity(max_rules),
            scratch: Scratch::new(&plans, &model.outputs),
        };
        Ok(Engine { model, plans, state, compat })
    }

    pub fn compat(&self) -> Compat {
        self.compat
    }

    /// Switches to the other fuzzylite's conventions (rebuilds the tabulated output terms).
    pub fn set_compat(&mut self, compat: Compat) {
        if compat != self.compat {
            self.compat = compat;
            self.plans = self.model.outputs.iter().map(|o| OutputPlan::new(o, compat)).collect();
        }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.model.input_index(name)
    }
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.model.output_index(name)
    }

    /// Sets an input; lock-range clamps it to the variable's range.
    pub fn set_input(&mut self, i: usize, value: f64) {
        let v = &self.model.inputs[i];
        self.state.inputs[i] = if v.lock_range { bound(value, v.minimum, v.maximum, self.compat) } else { value };
    }
    pub fn input(&self, i: usize) -> f64 {
        self.state.inputs[i]
    }
    pub fn output(&self, o: usize) -> f64 {
        self.state.outputs[o]
    }
    pub fn outputs(&self) -> &[f64] {
        &self.state.outputs
    }

    /// Sample points and aggregated membership of output `o` in the last evaluation, for outputs
    /// with an integral defuzzifier over a finite range (`None` otherwise). Allocates; meant for
    /// inspection, e.g. of maximum defuzzifiers on near-tied samples.
    pub fn aggregated_samples(&mut self, o: usize) -> Option<(Vec<f64>, Vec<f64>)> {
        let var = &self.model.outputs[o];
        let state = &mut self.state;
        if state.fuzzy[o].is_empty() {
            return None;
        }
        let ctx = Ctx { inputs: &state.inputs, outputs: &state.outputs };
        defuzz::sampled(var, &self.plans[o], &state.fuzzy[o], ctx, &mut state.scratch, self.compat)
    }

    /// The activations of output `o` in the last evaluation, in order: (term index, degree,
    /// implication of the rule block). For inspection; allocates.
    pub fn activations(&self, o: usize) -> Vec<(usize, f64, Option<TNorm>)> {
        self.state.fuzzy[o].iter().map(|a| (a.term, a.degree, a.implication)).collect()
    }

    /// Forgets output values and the previous values that lock-previous falls back on.
    pub fn restart(&mut self) {
        self.state.outputs.fill(f64::NAN);
        self.state.previous.fill(f64::NAN);
        for f in &mut self.state.fuzzy {
            f.clear();
        }
    }

    /// One evaluation: sets the first `inputs.len()` inputs (others keep their values),
    /// processes, and copies as many outputs as `outputs` holds.
    pub fn evaluate(&mut self, inputs: &[f64], outputs: &mut [f64]) {
        for (i, &x) in inputs.iter().enumerate().take(self.model.inputs.len()) {
            self.set_input(i, x);
        }
        self.process();
        let n = outputs.len().min(self.state.outputs.len());
        outputs[..n].copy_from_slice(&self.state.outputs[..n]);
    }

    /// Fires every enabled rule block in order, then defuzzifies every output variable.
    pub fn process(&mut self) {
        for f in &mut self.state.fuzzy {
            f.clear();
        }
        for b in 0..self.model.blocks.len() {
            if self.model.blocks[b].enabled {
                self.activate(b);
            }
        }
        for o in 0..self.model.outputs.len() {
            self.defuzzify(o);
        }
    }

    fn activate(&mut self, b: usize) {
        if self.compat == Compat::Pyfuzzylite8 {
            return self.activate_py8(b);
        }
        let model = &self.model;
        let state = &mut self.state;
        let block = &model.blocks[b];
        let n = block.rules.len();
        let compat = Compat::Fuzzylite7;
        let rule_degree = |model: &Model, state: &State, block: &RuleBlock, r: usize| rule_degree(model, state, block, r, compat);
        let fire = |state: &mut State, r: usize, degree: f64| {
            trigger(model, state, &block.rules[r], degree, block.implication, compat);
        };
        match block.activation {
            // Rules fire one after another, so a later rule may read an output that an earlier
            // rule of the same block has just activated.
            Activation::General => {
                for r in 0..n {
                    let d = rule_degree(model, state, block, r);
                    fire(state, r, d);
                }
            }
            Activation::First { rules, threshold } | Activation::Last { rules, threshold } => {
                let reverse = matches!(block.activation, Activation::Last { .. });
                let mut fired = 0i64;
                for k in 0..n {
                    let r = if reverse { n - 1 - k } else { k };
                    let d = rule_degree(model, state, block, r);
                    if fired < rules && is_gt(d, 0.0) && is_ge(d, threshold) {
                        fire(state, r, d);
                        fired += 1;
                    }
                }
            }
            Activation::Threshold { comparison, value } => {
                for r in 0..n {
                    let d = rule_degree(model, state, block, r);
                    let pass = match comparison {
                        Comparison::Lt => ops::is_lt(d, value),
                        Comparison::Le => ops::is_le(d, value),
                        Comparison::Eq => ops::is_eq(d, value),
                        Comparison::Ne => !ops::is_eq(d, value),
                        Comparison::Ge => is_ge(d, value),
                        Comparison::Gt => is_gt(d, value),
                    };
                    if pass {
                        fire(state, r, d);
                    }
                }
            }
            Activation::Highest { rules } | Activation::Lowest { rules } => {
                for r in 0..n {
                    state.degrees[r] = rule_degree(model, state, block, r);
                }
                rank_rules(&mut state.order, &state.degrees[..n], matches!(block.activation, Activation::Highest { .. }), rules, |d| is_gt(d, 0.0));
                for k in 0..state.order.len() {
                    let r = state.order[k];
                    let d = state.degrees[r];
                    fire(state, r, d);
                }
            }
            Activation::Proportional => {
                let mut sum = 0.0;
                for r in 0..n {
                    let d = rule_degree(model, state, block, r);
                    state.degrees[r] = d;
                    sum += d;
                }
                for r in 0..n {
                    let d = state.degrees[r] / sum;
                    fire(state, r, d);
                }
            }
        }
    }

    /// pyfuzzylite 8's activation methods: exact comparisons; General and Threshold trigger every
    /// rule they select, whatever its degree; the others only rules with a degree above 0.
    fn activate_py8(&mut self, b: usize) {
        let compat = Compat::Pyfuzzylite8;
        let model = &self.model;
        let state = &mut self.state;
        let block = &model.blocks[b];
        let n = block.rules.len();
        let fire = |state: &mut State, r: usize, degree: f64| {
            trigger(model, state, &block.rules[r], degree, block.implication, compat);
        };
        match block.activation {
            Activation::General => {
                for r in 0..n {
                    let d = rule_degree(model, state, block, r, compat);
                    fire(state, r, d);
                }
            }
            Activation::First { rules, threshold } | Activation::Last { rules, threshold } => {
                let reverse = matches!(block.activation, Activation::Last { .. });
                let mut fired = 0i64;
                for k in 0..n {
                    let r = if reverse { n - 1 - k } else { k };
                    let d = rule_degree(model, state, block, r, compat);
                    if fired < rules && d > 0.0 && d >= threshold {
                        fire(state, r, d);
                        fired += 1;
                    }
                }
            }
            Activation::Threshold { comparison, value } => {
                for r in 0..n {
                    let d = rule_degree(model, state, block, r, compat);
                    let pass = match comparison {
                        Comparison::Lt => d < value,
                        Comparison::Le => d <= value,
                        Comparison::Eq => d == value,
                        Comparison::Ne => d != value,
                        Comparison::Ge => d >= value,
                        Comparison::Gt => d > value,
                    };
                    if pass {
                        fire(state, r, d);
                    }
                }
            }
            Activation::Highest { rules } | Activation::Lowest { rules } => {
                for r in 0..n {
                    state.degrees[r] = rule_degree(model, state, block, r, compat);
                }
                rank_rules(&mut state.order, &state.degrees[..n], matches!(block.activation, Activation::Highest { .. }), rules, |d| d > 0.0);
                for k in 0..state.order.len() {
                    let r = state.order[k];
                    let d = state.degrees[r];
                    fire(state, r, d);
                }
            }
            Activation::Proportional => {
                let mut sum = 0.0;
                for r in 0..n {
                    let d = rule_degree(model, state, block, r, compat);
                    state.degrees[r] = d;
                    if d > 0.0 {
                        sum += d;
                    }
                }
                for r in 0..n {
                    let d = state.degrees[r];
                    if d > 0.0 {
                        fire(state, r, d / sum);
                    }
                }
            }
        }
    }

    fn defuzzify(&mut self, o: usize) {
        let var = &self.model.outputs[o];
        if !var.enabled {
            return;
        }
        if self.compat == Compat::Pyfuzzylite8 {
            return self.defuzzify_py8(o);
        }
        let state = &mut self.state;
        if state.outputs[o].is_finite() {
            state.previous[o] = state.outputs[o];
        }
        let result = if state.fuzzy[o].is_empty() {
            if var.lock_previous && !state.previous[o].is_nan() {
                state.previous[o]
            } else {
                var.default_value
            }
        } else {
            // Validation guarantees a defuzzifier for every output that rules conclude on.
            match var.defuzzifier {
                Some(d) => {
                    let ctx = Ctx { inputs: &state.inputs, outputs: &state.outputs };
                    defuzz::defuzzify(d, var, &self.plans[o], &state.fuzzy[o], ctx, &mut state.scratch, self.compat)
                }
                None => var.default_value,
            }
        };
        state.outputs[o] = if var.lock_range { ops::bound(result, var.minimum, var.maximum) } else { result };
    }

    /// pyfuzzylite 8: always defuzzify (nothing activated gives NaN); a NaN result takes the
    /// previous value under lock-previous, then the default unless that is NaN; lock-range clips.
    fn defuzzify_py8(&mut self, o: usize) {
        let var = &self.model.outputs[o];
        let state = &mut self.state;
        let previous = state.outputs[o];
        state.previous[o] = previous;
        let mut result = match var.defuzzifier {
            Some(d) if !state.fuzzy[o].is_empty() => {
                let ctx = Ctx { inputs: &state.inputs, outputs: &state.outputs };
                defuzz::defuzzify(d, var, &self.plans[o], &state.fuzzy[o], ctx, &mut state.scratch, Compat::Pyfuzzylite8)
            }
            _ => f64::NAN,
        };
        if result.is_nan() && var.lock_previous {
            result = previous;
        }
        if result.is_nan() {
            result = var.default_value;
        }
        state.outputs[o] = if var.lock_range { bound(result, var.minimum, var.maximum, Compat::Pyfuzzylite8) } else { result };
    }
}

/// Lock-range: fuzzylite 7 clamps with tolerance, pyfuzzylite 8 with `numpy.clip`.
#[inline]
fn bound(x: f64, lo: f64, hi: f64, compat: Compat) -> f64 {
    match compat {
        Compat::Fuzzylite7 => ops::bound(x, lo, hi),
        Compat::Pyfuzzylite8 => {
            if x > hi {
                hi
            } else if x < lo {
                lo
            } else {
                x
            }
        }
    }
}

fn rule_degree(model: &Model, state: &State, block: &RuleBlock, r: usize, compat: Compat) -> f64 {
    let rule = &block.rules[r];
    // Monomorphised per setting, so the fuzzylite 7 path carries no per-operator branch.
    rule.weight
        * match compat {
            Compat::Fuzzylite7 => antecedent_degree::<false>(model, state, block, &rule.antecedent),
            Compat::Pyfuzzylite8 => antecedent_degree::<true>(model, state, block, &rule.antecedent),
        }
}

#[inline(always)]
fn compat_of<const PY8: bool>() -> Compat {
    if PY8 { Compat::Pyfuzzylite8 } else { Compat::Fuzzylite7 }
}

fn antecedent_degree<const PY8: bool>(model: &Model, state: &State, block: &RuleBlock, a: &Antecedent) -> f64 {
    let compat = compat_of::<PY8>();
    match a {
        Antecedent::Is(p) => proposition_degree::<PY8>(model, state, p),
        Antecedent::And(l, r) => {
            let (l, r) = (antecedent_degree::<PY8>(model, state, block, l), antecedent_degree::<PY8>(model, state, block, r));
            block.conjunction.map_or(f64::NAN, |t| t.compute_with(l, r, compat))
        }
        Antecedent::Or(l, r) => {
            let (l, r) = (antecedent_degree::<PY8>(model, state, block, l), antecedent_degree::<PY8>(model, state, block, r));
            block.disjunction.map_or(f64::NAN, |s| s.compute_with(l, r, compat))
        }
    }
}

fn proposition_degree<const PY8: bool>(model: &Model, state: &State, p: &Proposition) -> f64 {
    let compat = compat_of::<PY8>();
    let enabled = match p.var {
        VarRef::Input(i) => model.inputs[i].enabled,
        VarRef::Output(o) => model.outputs[o].enabled,
    };
    if !enabled {
        return 0.0;
    }
    let mut degree = match p.term {
        None => 1.0,
        Some(t) => match p.var {
            VarRef::Input(i) => {
                let ctx = Ctx { inputs: &state.inputs, outputs: &state.outputs };
                model.inputs[i].terms[t].membership_with(state.inputs[i], ctx, compat)
            }
            VarRef::Output(o) => activation_degree(&state.fuzzy[o], t, model.outputs[o].aggregation, compat),
        },
    };
    let hedges = match p.term {
        // `any` has already produced 1; the hedges before it apply on top.
        None => &p.hedges[..p.hedges.len().saturating_sub(1)],
        Some(_) => &p.hedges[..],
    };
    for h in hedges.iter().rev() {
        degree = h.apply_with(degree, compat);
    }
    degree
}

/// How strongly a term of an output variable has been activated so far in this cycle:
/// fuzzylite 7 folds from 0, pyfuzzylite 8 from the first activation (the same but for NaN).
fn activation_degree(acts: &[Activated], term: usize, aggregation: Option<SNorm>, compat: Compat) -> f64 {
    let combine = |r: f64, d: f64| match aggregation {
        Some(s) => s.compute_with(r, d, compat),
        None => r + d,
    };
    match compat {
        Compat::Fuzzylite7 => acts.iter().filter(|a| a.term == term).fold(0.0, |r, a| combine(r, a.degree)),
        Compat::Pyfuzzylite8 => {
            let mut result: Option<f64> = None;
            for a in acts.iter().filter(|a| a.term == term) {
                result = Some(result.map_or(a.degree, |r| combine(r, a.degree)));
            }
            result.unwrap_or(0.0)
        }
    }
}

fn trigger(model: &Model, state: &mut State, rule: &Rule, degree: f64, implication: Option<TNorm>, compat: Compat) {
    if compat == Compat::Fuzzylite7 && !is_gt(degree, 0.0) {
        return;
    }
    // As in fuzzylite, hedges of one conclusion carry over to the conclusions after it.
    let mut d = degree;
    for c in &rule.consequent {
        if model.outputs[c.output].enabled {
            for h in c.hedges.iter().rev() {
                d = h.apply_with(d, compat);
            }
            // pyfuzzylite 8 stores activation degrees with NaN and -inf as 0, inf as 1.
            let stored = match compat {
                Compat::Fuzzylite7 => d,
                Compat::Pyfuzzylite8 => {
                    if d.is_nan() || d == f64::NEG_INFINITY {
                        0.0
                    } else if d == f64::INFINITY {
                        1.0
                    } else {
                        d
                    }
                }
            };
            state.fuzzy[c.output].push(Activated { term: c.term, degree: stored, implication });
        }
    }
}

/// Highest / Lowest activation: of the rules whose degree `keep` accepts, the `rules` of
/// largest (smallest) degree, in that order. The sorts are stable, so ties stay in rule order
/// (as pyfuzzylite's heap of (degree, index) and fuzzylite's priority queue order them).
fn rank_rules(order: &mut Vec<usize>, degrees: &[f64], highest: bool, rules: i64, keep: impl Fn(f64) -> bool) {
    order.clear();
    order.extend((0..degrees.len()).filter(|&r| keep(degrees[r])));
    if highest {
        order.sort_by(|&a, &b| degrees[b].total_cmp(&degrees[a]));
    } else {
        order.sort_by(|&a, &b| degrees[a].total_cmp(&degrees[b]));
    }
    order.truncate(rules.clamp(0, degrees.len() as i64) as usize);
}
