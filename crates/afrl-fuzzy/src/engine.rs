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

#[derive(Clone, Debug)]
pub struct Engine {
    pub(crate) model: Model,
    plans: Vec<OutputPlan>,
    pub(crate) state: State,
}

impl Engine {
    pub fn new(model: Model) -> Result<Engine, String> {
        model.validate()?;
        let plans: Vec<OutputPlan> = model.outputs.iter().map(OutputPlan::new).collect();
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
        Ok(Engine { model, plans, state })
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
        self.state.inputs[i] = if v.lock_range { ops::bound(value, v.minimum, v.maximum) } else { value };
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
        let model = &self.model;
        let state = &mut self.state;
        let block = &model.blocks[b];
        let n = block.rules.len();
        let fire = |state: &mut State, r: usize, degree: f64| {
            trigger(model, state, &block.rules[r], degree, block.implication);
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
                state.order.clear();
                state.order.extend((0..n).filter(|&r| is_gt(state.degrees[r], 0.0)));
                let degrees = &state.degrees;
                if matches!(block.activation, Activation::Highest { .. }) {
                    state.order.sort_by(|&a, &b| degrees[b].total_cmp(&degrees[a]));
                } else {
                    state.order.sort_by(|&a, &b| degrees[a].total_cmp(&degrees[b]));
                }
                let take = rules.clamp(0, n as i64) as usize;
                for k in 0..take.min(state.order.len()) {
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

    fn defuzzify(&mut self, o: usize) {
        let var = &self.model.outputs[o];
        if !var.enabled {
            return;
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
                    defuzz::defuzzify(d, var, &self.plans[o], &state.fuzzy[o], ctx, &mut state.scratch)
                }
                None => var.default_value,
            }
        };
        state.outputs[o] = if var.lock_range { ops::bound(result, var.minimum, var.maximum) } else { result };
    }
}

fn rule_degree(model: &Model, state: &State, block: &RuleBlock, r: usize) -> f64 {
    let rule = &block.rules[r];
    rule.weight * antecedent_degree(model, state, block, &rule.antecedent)
}

fn antecedent_degree(model: &Model, state: &State, block: &RuleBlock, a: &Antecedent) -> f64 {
    match a {
        Antecedent::Is(p) => proposition_degree(model, state, p),
        Antecedent::And(l, r) => {
            let (l, r) = (antecedent_degree(model, state, block, l), antecedent_degree(model, state, block, r));
            block.conjunction.map_or(f64::NAN, |t| t.compute(l, r))
        }
        Antecedent::Or(l, r) => {
            let (l, r) = (antecedent_degree(model, state, block, l), antecedent_degree(model, state, block, r));
            block.disjunction.map_or(f64::NAN, |s| s.compute(l, r))
        }
    }
}

fn proposition_degree(model: &Model, state: &State, p: &Proposition) -> f64 {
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
                model.inputs[i].terms[t].membership(state.inputs[i], ctx)
            }
            VarRef::Output(o) => activation_degree(&state.fuzzy[o], t, model.outputs[o].aggregation),
        },
    };
    let hedges = match p.term {
        // `any` has already produced 1; the hedges before it apply on top.
        None => &p.hedges[..p.hedges.len().saturating_sub(1)],
        Some(_) => &p.hedges[..],
    };
    for h in hedges.iter().rev() {
        degree = h.apply(degree);
    }
    degree
}

/// How strongly a term of an output variable has been activated so far in this cycle.
fn activation_degree(acts: &[Activated], term: usize, aggregation: Option<SNorm>) -> f64 {
    let mut result = 0.0;
    for a in acts.iter().filter(|a| a.term == term) {
        result = match aggregation {
            Some(s) => s.compute(result, a.degree),
            None => result + a.degree,
        };
    }
    result
}

fn trigger(model: &Model, state: &mut State, rule: &Rule, degree: f64, implication: Option<TNorm>) {
    if !is_gt(degree, 0.0) {
        return;
    }
    // As in fuzzylite, hedges of one conclusion carry over to the conclusions after it.
    let mut d = degree;
    for c in &rule.consequent {
        if model.outputs[c.output].enabled {
            for h in c.hedges.iter().rev() {
                d = h.apply(d);
            }
            state.fuzzy[c.output].push(Activated { term: c.term, degree: d, implication });
        }
    }
}

