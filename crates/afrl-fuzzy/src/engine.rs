//! Evaluation: fuzzylite's inference cycle over a [`Model`], with output terms tabulated at the
//! defuzzifier's sample points once, so `process` neither allocates nor re-evaluates shapes.

use crate::model::*;
use crate::norm::{SNorm, TNorm};
use crate::ops::{self, is_ge, is_gt};
use crate::term::Ctx;

#[derive(Clone, Copy, Debug)]
struct Activated {
    term: usize,
    degree: f64,
    implication: Option<TNorm>,
}

/// Sample points of an integral defuzzifier and, per term, its membership there when the
/// term depends on x alone.
#[derive(Clone, Debug)]
struct Samples {
    xs: Vec<f64>,
    table: Vec<Option<Vec<f64>>>,
    /// Every term is tabulated with finite, non-negative values, so activations of one term can
    /// be merged exactly under Maximum aggregation (see `aggregate`).
    mergeable: bool,
}

#[derive(Clone, Debug, Default)]
struct OutputPlan {
    /// x = min + (i + 0.5) dx, the order fuzzylite walks for Centroid, SOM, MOM and Bisector.
    ascending: Option<Samples>,
    /// x = max - (i + 0.5) dx, walked by LOM and by the right half of Bisector.
    descending: Option<Samples>,
}

#[derive(Clone, Debug)]
struct State {
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    previous: Vec<f64>,
    fuzzy: Vec<Vec<Activated>>,
    degrees: Vec<f64>,
    order: Vec<usize>,
    mu_up: Vec<f64>,
    mu_down: Vec<f64>,
    /// Per output term: combined degree for the weighted defuzzifiers (NaN = not activated).
    grouped: Vec<f64>,
}

/// Largest resolution accepted, to keep the tabulated terms within memory.
pub const MAX_RESOLUTION: usize = 1_000_000;

#[derive(Clone, Debug)]
pub struct Engine {
    model: Model,
    plans: Vec<OutputPlan>,
    state: State,
}

impl Engine {
    pub fn new(model: Model) -> Result<Engine, String> {
        model.validate()?;
        let mut plans = Vec::with_capacity(model.outputs.len());
        let mut max_res = 0;
        for o in &model.outputs {
            let mut plan = OutputPlan::default();
            if let Some(d) = o.defuzzifier {
                if let Some(res) = d.resolution() {
                    if res > MAX_RESOLUTION {
                        return Err(format!(
                            "resolution {res} of <{}> exceeds the supported {MAX_RESOLUTION}",
                            o.name
                        ));
                    }
                    max_res = max_res.max(res);
                    let finite = (o.minimum + o.maximum).is_finite();
                    if finite {
                        let dx = (o.maximum - o.minimum) / res as f64;
                        let up: Vec<f64> = (0..res).map(|i| o.minimum + (i as f64 + 0.5) * dx).collect();
                        let down: Vec<f64> = (0..res).map(|i| o.maximum - (i as f64 + 0.5) * dx).collect();
                        let needs_down = matches!(d, Defuzzifier::Bisector(_) | Defuzzifier::LargestOfMaximum(_));
                        plan.ascending = Some(tabulate(o, up));
                        if needs_down {
                            plan.descending = Some(tabulate(o, down));
                        }
                    }
                }
            }
            plans.push(plan);
        }
        let max_rules = model.blocks.iter().map(|b| b.rules.len()).max().unwrap_or(0);
        let state = State {
            inputs: vec![f64::NAN; model.inputs.len()],
            outputs: vec![f64::NAN; model.outputs.len()],
            previous: vec![f64::NAN; model.outputs.len()],
            fuzzy: model
                .outputs
                .iter()
                .enumerate()
                .map(|(o, _)| {
                    let n = model.blocks.iter().flat_map(|b| &b.rules).flat_map(|r| &r.consequent).filter(|c| c.output == o).count();
                    Vec::with_capacity(n)
                })
                .collect(),
            degrees: vec![0.0; max_rules],
            order: Vec::with_capacity(max_rules),
            mu_up: vec![0.0; max_res],
            mu_down: vec![0.0; max_res],
            grouped: vec![f64::NAN; model.outputs.iter().map(|o| o.terms.len()).max().unwrap_or(0)],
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

    /// One evaluation: sets all inputs, processes, copies all outputs.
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
                Some(d) => defuzzify_with(d, var, &self.plans[o], state, o),
                None => var.default_value,
            }
        };
        state.outputs[o] = if var.lock_range { ops::bound(result, var.minimum, var.maximum) } else { result };
    }

    /// Evaluates every row of `batch` as its own engine instance would (see [`Batch`]).
    pub fn process_batch(&mut self, batch: &mut Batch) {
        assert_eq!(batch.inputs.len(), self.model.inputs.len(), "batch made for another engine");
        assert_eq!(batch.outputs.len(), self.model.outputs.len(), "batch made for another engine");
        for r in 0..batch.rows {
            for (i, col) in batch.inputs.iter().enumerate() {
                self.set_input(i, col[r]);
            }
            for (o, col) in batch.outputs.iter().enumerate() {
                self.state.outputs[o] = col[r];
                self.state.previous[o] = batch.previous[o][r];
            }
            self.process();
            for (o, col) in batch.outputs.iter_mut().enumerate() {
                col[r] = self.state.outputs[o];
                batch.previous[o][r] = self.state.previous[o];
            }
        }
    }

    pub fn new_batch(&self, rows: usize) -> Batch {
        Batch {
            rows,
            inputs: vec![vec![0.0; rows]; self.model.inputs.len()],
            outputs: vec![vec![f64::NAN; rows]; self.model.outputs.len()],
            previous: vec![vec![f64::NAN; rows]; self.model.outputs.len()],
        }
    }
}

/// N independent evaluations in structure-of-arrays layout: one column per variable.
///
/// Each row keeps its own output and previous values, so lock-previous and functions of output
/// variables behave per row exactly as N separate engines would.
#[derive(Clone, Debug)]
pub struct Batch {
    pub rows: usize,
    /// `inputs[i][r]`: value of input variable i in row r.
    pub inputs: Vec<Vec<f64>>,
    /// `outputs[o][r]`: value of output variable o in row r after the last evaluation.
    pub outputs: Vec<Vec<f64>>,
    previous: Vec<Vec<f64>>,
}

fn tabulate(o: &OutputVariable, xs: Vec<f64>) -> Samples {
    let table = o
        .terms
        .iter()
        .map(|t| {
            if t.shape.depends_on_variables() {
                None
            } else {
                Some(xs.iter().map(|&x| t.membership(x, Ctx::EMPTY)).collect())
            }
        })
        .collect::<Vec<Option<Vec<f64>>>>();
    let mergeable = table.iter().all(|t| t.as_ref().is_some_and(|v| v.iter().all(|y| y.is_finite() && *y >= 0.0)));
    Samples { xs, table, mergeable }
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

/// Aggregated membership at every sample point: fold_k agg(mu, imp(term_k(x), degree_k)).
fn aggregate(samples: &Samples, var: &OutputVariable, acts: &[Activated], ctx: Ctx, mu: &mut [f64], merged: &mut [f64]) {
    let n = samples.xs.len();
    let mu = &mut mu[..n];
    mu.fill(0.0);
    let Some(agg) = var.aggregation else {
        mu.fill(f64::NAN);
        return;
    };
    if merge_exactly(samples, agg, acts, merged) {
        return aggregate_merged(samples, acts[0].implication, merged, mu);
    }
    for a in acts {
        let Some(imp) = a.implication else {
            mu.fill(f64::NAN);
            return;
        };
        let d = a.degree;
        match &samples.table[a.term] {
            Some(tab) => aggregate_tabulated(agg, imp, d, tab, mu),
            None => {
                let term = &var.terms[a.term];
                for (m, &x) in mu.iter_mut().zip(&samples.xs) {
                    *m = agg.compute(*m, imp.compute(term.membership(x, ctx), d));
                }
            }
        }
    }
}

/// With Maximum aggregation and a Minimum or AlgebraicProduct implication, activations of the
/// same term combine exactly: max(imp(t, d1), imp(t, d2)) = imp(t, max(d1, d2)) for t >= 0,
/// because min and max are exact and rounding is monotonic. Then each term is swept once.
fn merge_exactly(samples: &Samples, agg: SNorm, acts: &[Activated], merged: &mut [f64]) -> bool {
    let imp = acts.first().and_then(|a| a.implication);
    let ok = samples.mergeable
        && agg == SNorm::Maximum
        && matches!(imp, Some(TNorm::Minimum | TNorm::AlgebraicProduct))
        && acts.iter().all(|a| a.implication == imp && a.degree.is_finite() && a.degree >= 0.0);
    if !ok {
        return false;
    }
    let merged = &mut merged[..samples.table.len()];
    merged.fill(0.0);
    for a in acts {
        merged[a.term] = merged[a.term].max(a.degree);
    }
    true
}

fn aggregate_merged(samples: &Samples, imp: Option<TNorm>, merged: &[f64], mu: &mut [f64]) {
    for (t, &d) in merged[..samples.table.len()].iter().enumerate() {
        let Some(tab) = &samples.table[t] else { continue };
        if d <= 0.0 {
            continue;
        }
        // No NaN can occur here, so plain comparisons replace the NaN-aware norms.
        if imp == Some(TNorm::Minimum) {
            for (m, &y) in mu.iter_mut().zip(tab) {
                let v = if y < d { y } else { d };
                *m = if v > *m { v } else { *m };
            }
        } else {
            for (m, &y) in mu.iter_mut().zip(tab) {
                let v = y * d;
                *m = if v > *m { v } else { *m };
            }
        }
    }
}

/// Monomorphised per norm pair so the common min/max loop compiles to vector code.
fn aggregate_tabulated(agg: SNorm, imp: TNorm, d: f64, tab: &[f64], mu: &mut [f64]) {
    #[inline(always)]
    fn run(mu: &mut [f64], tab: &[f64], f: impl Fn(f64, f64) -> f64) {
        for (m, &t) in mu.iter_mut().zip(tab) {
            *m = f(*m, t);
        }
    }
    match (agg, imp) {
        (SNorm::Maximum, TNorm::Minimum) => run(mu, tab, |m, t| ops::max(m, ops::min(t, d))),
        (SNorm::Maximum, TNorm::AlgebraicProduct) => run(mu, tab, |m, t| ops::max(m, t * d)),
        (SNorm::AlgebraicSum, TNorm::Minimum) => run(mu, tab, |m, t| {
            let v = ops::min(t, d);
            m + v - m * v
        }),
        (SNorm::AlgebraicSum, TNorm::AlgebraicProduct) => run(mu, tab, |m, t| {
            let v = t * d;
            m + v - m * v
        }),
        _ => run(mu, tab, |m, t| agg.compute(m, imp.compute(t, d))),
    }
}

fn defuzzify_with(d: Defuzzifier, var: &OutputVariable, plan: &OutputPlan, state: &mut State, o: usize) -> f64 {
    let ctx = Ctx { inputs: &state.inputs, outputs: &state.outputs };
    let acts = &state.fuzzy[o];
    let (min, max) = (var.minimum, var.maximum);
    match d {
        Defuzzifier::WeightedAverage(kind) | Defuzzifier::WeightedSum(kind) => {
            // As fuzzylite 7, activations of the same term are first combined into one, by the
            // aggregation operator or, without one, by their sum.
            let grouped = &mut state.grouped[..var.terms.len()];
            grouped.fill(f64::NAN);
            for a in acts {
                let g = &mut grouped[a.term];
                *g = if g.is_nan() {
                    a.degree
                } else {
                    match var.aggregation {
                        Some(s) => s.compute(*g, a.degree),
                        None => *g + a.degree,
                    }
                };
            }
            let (mut sum, mut weights) = (0.0, 0.0);
            for (t, &w) in grouped.iter().enumerate() {
                if w.is_nan() {
                    continue;
                }
                let term = &var.terms[t];
                let z = match kind {
                    WeightedType::TakagiSugeno => term.membership(w, ctx),
                    // Automatic: monotonic terms are inverted, all others answer their
                    // membership, i.e. the Takagi-Sugeno value.
                    WeightedType::Tsukamoto | WeightedType::Automatic => term.tsukamoto(w, ctx),
                };
                sum += w * z;
                weights += w;
            }
            if matches!(d, Defuzzifier::WeightedAverage(_)) {
                sum / weights
            } else {
                sum
            }
        }
        _ => {
            let Some(up) = &plan.ascending else {
                return f64::NAN; // infinite range, as fuzzylite
            };
            aggregate(up, var, acts, ctx, &mut state.mu_up, &mut state.grouped);
            let mu = &state.mu_up[..up.xs.len()];
            let xs = &up.xs;
            match d {
                Defuzzifier::Centroid(_) => {
                    let (mut area, mut moment) = (0.0, 0.0);
                    for (&y, &x) in mu.iter().zip(xs) {
                        moment += y * x;
                        area += y;
                    }
                    moment / area
                }
                Defuzzifier::SmallestOfMaximum(_) => {
                    let (mut ymax, mut best) = (-1.0, min);
                    for (&y, &x) in mu.iter().zip(xs) {
                        if is_gt(y, ymax) {
                            ymax = y;
                            best = x;
                        }
                    }
                    best
                }
                Defuzzifier::MeanOfMaximum(_) => {
                    let (mut ymax, mut lo, mut hi, mut plateau) = (-1.0, min, max, false);
                    for (&y, &x) in mu.iter().zip(xs) {
                        if is_gt(y, ymax) {
                            ymax = y;
                            lo = x;
                            hi = x;
                            plateau = true;
                        } else if plateau && ops::is_eq(y, ymax) {
                            hi = x;
                        } else if ops::is_lt(y, ymax) {
                            plateau = false;
                        }
                    }
                    0.5 * (hi + lo)
                }
                Defuzzifier::LargestOfMaximum(_) | Defuzzifier::Bisector(_) => {
                    let Some(down) = &plan.descending else {
                        return f64::NAN;
                    };
                    let ctx = Ctx { inputs: &state.inputs, outputs: &state.outputs };
                    aggregate(down, var, acts, ctx, &mut state.mu_down, &mut state.grouped);
                    let mu_down = &state.mu_down[..down.xs.len()];
                    if matches!(d, Defuzzifier::LargestOfMaximum(_)) {
                        let (mut ymax, mut best) = (-1.0, max);
                        for (&y, &x) in mu_down.iter().zip(&down.xs) {
                            if is_gt(y, ymax) {
                                ymax = y;
                                best = x;
                            }
                        }
                        best
                    } else {
                        bisector(&state.mu_up[..xs.len()], xs, mu_down, &down.xs, min, max)
                    }
                }
                _ => f64::NAN,
            }
        }
    }
}

/// Grows areas from both ends, always extending the smaller one, as fuzzylite does.
fn bisector(mu_up: &[f64], xs_up: &[f64], mu_down: &[f64], xs_down: &[f64], min: f64, max: f64) -> f64 {
    let (mut left, mut right) = (0usize, 0usize);
    let (mut left_area, mut right_area) = (0.0, 0.0);
    let (mut x_left, mut x_right) = (min, max);
    for _ in 0..xs_up.len() {
        if ops::is_le(left_area, right_area) {
            x_left = xs_up[left];
            left_area += mu_up[left];
            left += 1;
        } else {
            x_right = xs_down[right];
            right_area += mu_down[right];
            right += 1;
        }
    }
    (left_area * x_right + right_area * x_left) / (left_area + right_area)
}
