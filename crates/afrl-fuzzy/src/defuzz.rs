//! Defuzzification over a compiled plan: output terms tabulated once at the sample points of
//! their integral defuzzifier, so that an evaluation only combines tables.

use crate::model::{Defuzzifier, OutputVariable, WeightedType};
use crate::norm::{SNorm, TNorm};
use crate::ops;
use crate::term::Ctx;
use crate::Compat;

/// A term of an output variable activated by a rule in the current cycle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Activated {
    pub term: usize,
    pub degree: f64,
    pub implication: Option<TNorm>,
}

/// Sample points of an integral defuzzifier and, per term, its membership there when the
/// term depends on x alone.
#[derive(Clone, Debug)]
pub(crate) struct Samples {
    xs: Vec<f64>,
    table: Vec<Option<Vec<f64>>>,
    /// Every term is tabulated with finite, non-negative values, so activations of one term can
    /// be merged exactly under Maximum aggregation (see `aggregate`).
    mergeable: bool,
}

/// Sample points x = min + (i + 0.5)·dx of an integral defuzzifier, as fuzzylite walks them;
/// `None` for weighted defuzzifiers and infinite ranges.
#[derive(Clone, Debug, Default)]
pub(crate) struct OutputPlan(Option<Samples>);

/// Buffers reused by every evaluation.
#[derive(Clone, Debug)]
pub(crate) struct Scratch {
    mu: Vec<f64>,
    /// Bisector's normalised cumulative areas.
    work: Vec<f64>,
    /// Per output term: combined degree (NaN = not activated) or merged clip level.
    grouped: Vec<f64>,
}

impl Scratch {
    pub fn new(plans: &[OutputPlan], outputs: &[OutputVariable]) -> Scratch {
        let res = plans.iter().filter_map(|p| p.0.as_ref()).map(|s| s.xs.len()).max().unwrap_or(0);
        let terms = outputs.iter().map(|o| o.terms.len()).max().unwrap_or(0);
        Scratch { mu: vec![0.0; res], work: vec![0.0; res], grouped: vec![f64::NAN; terms] }
    }
}

impl OutputPlan {
    /// Resolutions are bounded by `Model::validate`.
    pub fn new(o: &OutputVariable, compat: Compat) -> OutputPlan {
        let res = match o.defuzzifier.and_then(|d| d.resolution()) {
            Some(res) if (o.minimum + o.maximum).is_finite() => res,
            _ => return OutputPlan(None),
        };
        let dx = (o.maximum - o.minimum) / res as f64;
        OutputPlan(Some(tabulate(o, (0..res).map(|i| o.minimum + (i as f64 + 0.5) * dx).collect(), compat)))
    }
}

fn tabulate(o: &OutputVariable, xs: Vec<f64>, compat: Compat) -> Samples {
    let table = o
        .terms
        .iter()
        .map(|t| {
            if t.shape.depends_on_variables() {
                None
            } else {
                Some(xs.iter().map(|&x| t.membership_with(x, Ctx::EMPTY, compat)).collect())
            }
        })
        .collect::<Vec<Option<Vec<f64>>>>();
    let mergeable = table.iter().all(|t| t.as_ref().is_some_and(|v| v.iter().all(|y| y.is_finite() && *y >= 0.0)));
    Samples { xs, table, mergeable }
}

/// Aggregated membership at every sample point: fold_k agg(mu, imp(term_k(x), degree_k)).
fn aggregate(samples: &Samples, var: &OutputVariable, acts: &[Activated], ctx: Ctx, mu: &mut [f64], merged: &mut [f64], compat: Compat) {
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
    // The NaN-ignoring fast paths equal pyfuzzylite's NaN-propagating norms when no NaN occurs.
    let fast = compat == Compat::Fuzzylite7 || samples.mergeable;
    for a in acts {
        let Some(imp) = a.implication else {
            mu.fill(f64::NAN);
            return;
        };
        let d = a.degree;
        match &samples.table[a.term] {
            Some(tab) if fast => aggregate_tabulated(agg, imp, d, tab, mu, compat),
            Some(tab) => {
                for (m, &t) in mu.iter_mut().zip(tab) {
                    *m = agg.compute_exact(*m, imp.compute_exact(t, d));
                }
            }
            None => {
                let term = &var.terms[a.term];
                for (m, &x) in mu.iter_mut().zip(&samples.xs) {
                    *m = agg.compute_with(*m, imp.compute_with(term.membership_with(x, ctx, compat), d, compat), compat);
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
fn aggregate_tabulated(agg: SNorm, imp: TNorm, d: f64, tab: &[f64], mu: &mut [f64], compat: Compat) {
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
        _ if compat == Compat::Fuzzylite7 => run(mu, tab, |m, t| agg.compute(m, imp.compute(t, d))),
        _ => run(mu, tab, |m, t| agg.compute_exact(m, imp.compute_exact(t, d))),
    }
}

/// The crisp value of a non-empty fuzzy output.
pub(crate) fn defuzzify(
    d: Defuzzifier,
    var: &OutputVariable,
    plan: &OutputPlan,
    acts: &[Activated],
    ctx: Ctx,
    scratch: &mut Scratch,
    compat: Compat,
) -> f64 {
    match d {
        Defuzzifier::WeightedAverage(kind) | Defuzzifier::WeightedSum(kind) => {
            // As fuzzylite 7, activations of the same term are first combined into one, by the
            // aggregation operator or, without one, by their sum.
            let grouped = &mut scratch.grouped[..var.terms.len()];
            grouped.fill(f64::NAN);
            for a in acts {
                let g = &mut grouped[a.term];
                *g = if g.is_nan() {
                    a.degree
                } else {
                    match var.aggregation {
                        Some(s) => s.compute_with(*g, a.degree, compat),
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
                    WeightedType::TakagiSugeno => term.membership_with(w, ctx, compat),
                    // Automatic: monotonic terms are inverted, all others answer their
                    // membership, i.e. the Takagi-Sugeno value.
                    WeightedType::Tsukamoto | WeightedType::Automatic => term.tsukamoto_with(w, ctx, compat),
                };
                sum += w * z;
                weights += w;
            }
            match (d, compat) {
                (Defuzzifier::WeightedAverage(_), _) => sum / weights,
                (_, Compat::Fuzzylite7) => sum,
                // pyfuzzylite 8 computes (sum / weights) · weights, NaN when the weights add to 0.
                (_, Compat::Pyfuzzylite8) => sum / weights * weights,
            }
        }
        _ => integral(d, var, plan, acts, ctx, scratch, compat),
    }
}

/// Centroid, Bisector and the maximum defuzzifiers over the sampled aggregated membership, as
/// fuzzylite 7 computes them (exact comparisons; LOM is the last and MOM the mean of all
/// samples at the maximum).
fn integral(d: Defuzzifier, var: &OutputVariable, plan: &OutputPlan, acts: &[Activated], ctx: Ctx, scratch: &mut Scratch, compat: Compat) -> f64 {
    // No samples means an infinite range, where fuzzylite answers NaN.
    let Some(samples) = &plan.0 else { return f64::NAN };
    aggregate(samples, var, acts, ctx, &mut scratch.mu, &mut scratch.grouped, compat);
    let xs = &samples.xs[..];
    let mu = &scratch.mu[..xs.len()];
    let points = mu.iter().copied().zip(xs.iter().copied());
    let maximum = matches!(d, Defuzzifier::SmallestOfMaximum(_) | Defuzzifier::LargestOfMaximum(_) | Defuzzifier::MeanOfMaximum(_));
    if compat == Compat::Pyfuzzylite8 && maximum {
        return of_maximum_py8(d, mu, xs);
    }
    match d {
        Defuzzifier::Centroid(_) => {
            let (mut area, mut moment) = (0.0, 0.0);
            for (y, x) in points {
                moment += y * x;
                area += y;
            }
            moment / area
        }
        Defuzzifier::SmallestOfMaximum(_) | Defuzzifier::LargestOfMaximum(_) => {
            let last = matches!(d, Defuzzifier::LargestOfMaximum(_));
            let (mut ymax, mut best) = (f64::NEG_INFINITY, f64::NAN);
            for (y, x) in points {
                if y > ymax || (last && y == ymax) {
                    ymax = y;
                    best = x;
                }
            }
            best
        }
        Defuzzifier::MeanOfMaximum(_) => {
            let (mut ymax, mut sum, mut count) = (f64::NEG_INFINITY, 0.0, 0usize);
            for (y, x) in points {
                if y > ymax {
                    (ymax, sum, count) = (y, x, 1);
                } else if y == ymax {
                    sum += x;
                    count += 1;
                }
            }
            sum / count as f64
        }
        Defuzzifier::Bisector(_) => bisector(mu, xs, &mut scratch.work[..xs.len()]),
        _ => f64::NAN,
    }
}

/// The aggregated membership at the sample points, for inspection (e.g. of near-ties).
pub(crate) fn sampled(var: &OutputVariable, plan: &OutputPlan, acts: &[Activated], ctx: Ctx, scratch: &mut Scratch, compat: Compat) -> Option<(Vec<f64>, Vec<f64>)> {
    let samples = plan.0.as_ref()?;
    aggregate(samples, var, acts, ctx, &mut scratch.mu, &mut scratch.grouped, compat);
    let n = samples.xs.len();
    Some((samples.xs.clone(), scratch.mu[..n].to_vec()))
}

/// pyfuzzylite 8's maximum defuzzifiers: the samples where the membership is above 0 and equals
/// the maximum exactly (NaN anywhere makes the maximum NaN); none gives NaN.
fn of_maximum_py8(d: Defuzzifier, mu: &[f64], xs: &[f64]) -> f64 {
    let mut ymax = f64::NEG_INFINITY;
    for &y in mu {
        if y.is_nan() {
            return f64::NAN;
        }
        if y > ymax {
            ymax = y;
        }
    }
    if ymax.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return f64::NAN;
    }
    let at_max = || mu.iter().zip(xs).filter(|(y, _)| **y == ymax).map(|(_, x)| *x);
    match d {
        Defuzzifier::SmallestOfMaximum(_) => at_max().next().unwrap_or(f64::NAN),
        Defuzzifier::LargestOfMaximum(_) => at_max().next_back().unwrap_or(f64::NAN),
        _ => {
            let (sum, count) = at_max().fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
            sum / count as f64
        }
    }
}

/// Mean of the samples where the cumulative area is closest to half of the total.
fn bisector(mu: &[f64], xs: &[f64], distance: &mut [f64]) -> f64 {
    let mut total = 0.0;
    for (d, &y) in distance.iter_mut().zip(mu) {
        if y.is_finite() {
            total += y;
        }
        *d = total;
    }
    let mut closest = f64::INFINITY;
    for d in distance.iter_mut() {
        *d = (*d / total - 0.5).abs();
        if *d < closest {
            closest = *d;
        }
    }
    let (mut sum, mut count) = (0.0, 0usize);
    for (&d, &x) in distance.iter().zip(xs) {
        if d == closest {
            sum += x;
            count += 1;
        }
    }
    sum / count as f64
}
