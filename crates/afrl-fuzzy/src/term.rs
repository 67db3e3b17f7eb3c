//! Membership functions of every FLL term type, with fuzzylite's boundary conventions.

use crate::expr::Expr;
use crate::ops::{self, is_eq, is_ge, is_gt, is_le, is_lt};
use crate::Compat;

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Triangle { a: f64, b: f64, c: f64 },
    Trapezoid { a: f64, b: f64, c: f64, d: f64 },
    Rectangle { start: f64, end: f64 },
    /// Points sorted by x.
    Discrete { xy: Vec<(f64, f64)> },
    Bell { center: f64, width: f64, slope: f64 },
    Cosine { center: f64, width: f64 },
    Gaussian { mean: f64, sd: f64 },
    GaussianProduct { mean_a: f64, sd_a: f64, mean_b: f64, sd_b: f64 },
    PiShape { bl: f64, tl: f64, tr: f64, br: f64 },
    SigmoidDifference { left: f64, rising: f64, falling: f64, right: f64 },
    SigmoidProduct { left: f64, rising: f64, falling: f64, right: f64 },
    Spike { center: f64, width: f64 },
    Concave { inflection: f64, end: f64 },
    Ramp { start: f64, end: f64 },
    Sigmoid { inflection: f64, slope: f64 },
    SShape { start: f64, end: f64 },
    ZShape { start: f64, end: f64 },
    Constant { value: f64 },
    /// Coefficients of the input variables in order, optionally followed by a constant.
    Linear { coefficients: Vec<f64> },
    Function { expr: Expr },
    /// Height from `start` on, in the direction of `direction` (`inf` or `-inf`), 0 elsewhere.
    Binary { start: f64, direction: f64 },
    /// Quarter circle from 0 at `start` to 1 at `end`, then 1 beyond `end` (fuzzylite's Arc).
    Arc { start: f64, end: f64 },
    /// Half ellipse over [start, end] (either order), 1 at the middle, 0 outside.
    SemiEllipse { start: f64, end: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Term {
    pub name: String,
    pub shape: Shape,
    /// Scales the membership; Constant, Linear and Function ignore it as in fuzzylite.
    pub height: f64,
}

/// Values of the engine's variables, needed by Linear and Function terms.
#[derive(Clone, Copy)]
pub struct Ctx<'a> {
    pub inputs: &'a [f64],
    pub outputs: &'a [f64],
}

impl Ctx<'_> {
    pub const EMPTY: Ctx<'static> = Ctx { inputs: &[], outputs: &[] };
}

#[inline(always)]
fn cmp_eq<const EXACT: bool>(a: f64, b: f64) -> bool {
    if EXACT { a == b } else { is_eq(a, b) }
}
#[inline(always)]
fn cmp_lt<const EXACT: bool>(a: f64, b: f64) -> bool {
    if EXACT { a < b } else { is_lt(a, b) }
}
#[inline(always)]
fn cmp_le<const EXACT: bool>(a: f64, b: f64) -> bool {
    if EXACT { a <= b } else { is_le(a, b) }
}
#[inline(always)]
fn cmp_gt<const EXACT: bool>(a: f64, b: f64) -> bool {
    if EXACT { a > b } else { is_gt(a, b) }
}
#[inline(always)]
fn cmp_ge<const EXACT: bool>(a: f64, b: f64) -> bool {
    if EXACT { a >= b } else { is_ge(a, b) }
}

#[inline]
fn logistic(slope: f64, x: f64, at: f64) -> f64 {
    1.0 / (1.0 + (-slope * (x - at)).exp())
}

impl Shape {
    /// Name in FLL and the number of numeric parameters it takes (before the optional height).
    pub fn class_name(&self) -> &'static str {
        match self {
            Shape::Triangle { .. } => "Triangle",
            Shape::Trapezoid { .. } => "Trapezoid",
            Shape::Rectangle { .. } => "Rectangle",
            Shape::Discrete { .. } => "Discrete",
            Shape::Bell { .. } => "Bell",
            Shape::Cosine { .. } => "Cosine",
            Shape::Gaussian { .. } => "Gaussian",
            Shape::GaussianProduct { .. } => "GaussianProduct",
            Shape::PiShape { .. } => "PiShape",
            Shape::SigmoidDifference { .. } => "SigmoidDifference",
            Shape::SigmoidProduct { .. } => "SigmoidProduct",
            Shape::Spike { .. } => "Spike",
            Shape::Concave { .. } => "Concave",
            Shape::Ramp { .. } => "Ramp",
            Shape::Sigmoid { .. } => "Sigmoid",
            Shape::SShape { .. } => "SShape",
            Shape::ZShape { .. } => "ZShape",
            Shape::Constant { .. } => "Constant",
            Shape::Linear { .. } => "Linear",
            Shape::Function { .. } => "Function",
            Shape::Binary { .. } => "Binary",
            Shape::Arc { .. } => "Arc",
            Shape::SemiEllipse { .. } => "SemiEllipse",
        }
    }

    /// Builds a shape from its FLL class name and parameters (height handled by the caller).
    pub fn from_params(class: &str, p: &[f64]) -> Result<(Shape, f64), String> {
        let fixed = |n: usize| -> Result<f64, String> {
            match p.len() {
                k if k == n => Ok(1.0),
                k if k == n + 1 => Ok(p[n]),
                k => Err(format!(
                    "term <{class}> takes {n} parameters (or {} with height), found {k}",
                    n + 1
                )),
            }
        };
        let s = match class {
            "Triangle" => (Shape::Triangle { a: 0.0, b: 0.0, c: 0.0 }, fixed(3)?),
            "Trapezoid" => (Shape::Trapezoid { a: 0.0, b: 0.0, c: 0.0, d: 0.0 }, fixed(4)?),
            "Rectangle" => (Shape::Rectangle { start: 0.0, end: 0.0 }, fixed(2)?),
            "Bell" => (Shape::Bell { center: 0.0, width: 0.0, slope: 0.0 }, fixed(3)?),
            "Cosine" => (Shape::Cosine { center: 0.0, width: 0.0 }, fixed(2)?),
            "Gaussian" => (Shape::Gaussian { mean: 0.0, sd: 0.0 }, fixed(2)?),
            "GaussianProduct" => (
                Shape::GaussianProduct { mean_a: 0.0, sd_a: 0.0, mean_b: 0.0, sd_b: 0.0 },
                fixed(4)?,
            ),
            "PiShape" => (Shape::PiShape { bl: 0.0, tl: 0.0, tr: 0.0, br: 0.0 }, fixed(4)?),
            "SigmoidDifference" => (
                Shape::SigmoidDifference { left: 0.0, rising: 0.0, falling: 0.0, right: 0.0 },
                fixed(4)?,
            ),
            "SigmoidProduct" => (
                Shape::SigmoidProduct { left: 0.0, rising: 0.0, falling: 0.0, right: 0.0 },
                fixed(4)?,
            ),
            "Spike" => (Shape::Spike { center: 0.0, width: 0.0 }, fixed(2)?),
            "Concave" => (Shape::Concave { inflection: 0.0, end: 0.0 }, fixed(2)?),
            "Ramp" => (Shape::Ramp { start: 0.0, end: 0.0 }, fixed(2)?),
            "Sigmoid" => (Shape::Sigmoid { inflection: 0.0, slope: 0.0 }, fixed(2)?),
            "SShape" => (Shape::SShape { start: 0.0, end: 0.0 }, fixed(2)?),
            "ZShape" => (Shape::ZShape { start: 0.0, end: 0.0 }, fixed(2)?),
            "Binary" => (Shape::Binary { start: 0.0, direction: 0.0 }, fixed(2)?),
            "Arc" => (Shape::Arc { start: 0.0, end: 0.0 }, fixed(2)?),
            "SemiEllipse" => (Shape::SemiEllipse { start: 0.0, end: 0.0 }, fixed(2)?),
            "Constant" => {
                if p.len() != 1 {
                    return Err(format!("term <Constant> takes 1 parameter, found {}", p.len()));
                }
                return Ok((Shape::Constant { value: p[0] }, 1.0));
            }
            "Linear" => return Ok((Shape::Linear { coefficients: p.to_vec() }, 1.0)),
            "Discrete" => {
                if p.len() < 2 {
                    return Err("term <Discrete> needs at least one x y pair".into());
                }
                let (pairs, height) = if p.len().is_multiple_of(2) { (p, 1.0) } else { (&p[..p.len() - 1], p[p.len() - 1]) };
                let mut xy: Vec<(f64, f64)> = pairs.chunks_exact(2).map(|c| (c[0], c[1])).collect();
                // Interpolation needs ascending x; fuzzylite assumes the file is sorted.
                xy.sort_by(|a, b| a.0.total_cmp(&b.0));
                return Ok((Shape::Discrete { xy }, height));
            }
            "Function" => return Err("term <Function> takes an expression, not numbers".into()),
            other => return Err(format!("unknown term type <{other}>")),
        };
        let (mut shape, height) = s;
        let v = |i: usize| p[i];
        match &mut shape {
            Shape::Triangle { a, b, c } => (*a, *b, *c) = (v(0), v(1), v(2)),
            Shape::Trapezoid { a, b, c, d } => (*a, *b, *c, *d) = (v(0), v(1), v(2), v(3)),
            Shape::Rectangle { start, end }
            | Shape::Ramp { start, end }
            | Shape::SShape { start, end }
            | Shape::ZShape { start, end }
            | Shape::Arc { start, end }
            | Shape::SemiEllipse { start, end } => (*start, *end) = (v(0), v(1)),
            Shape::Binary { start, direction } => (*start, *direction) = (v(0), v(1)),
            Shape::Bell { center, width, slope } => (*center, *width, *slope) = (v(0), v(1), v(2)),
            Shape::Cosine { center, width } | Shape::Spike { center, width } => (*center, *width) = (v(0), v(1)),
            Shape::Gaussian { mean, sd } => (*mean, *sd) = (v(0), v(1)),
            Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => {
                (*mean_a, *sd_a, *mean_b, *sd_b) = (v(0), v(1), v(2), v(3))
            }
            Shape::PiShape { bl, tl, tr, br } => (*bl, *tl, *tr, *br) = (v(0), v(1), v(2), v(3)),
            Shape::SigmoidDifference { left, rising, falling, right }
            | Shape::SigmoidProduct { left, rising, falling, right } => {
                (*left, *rising, *falling, *right) = (v(0), v(1), v(2), v(3))
            }
            Shape::Concave { inflection, end } => (*inflection, *end) = (v(0), v(1)),
            Shape::Sigmoid { inflection, slope } => (*inflection, *slope) = (v(0), v(1)),
            _ => {}
        }
        Ok((shape, height))
    }

    /// Numeric parameters in FLL order (empty for Function).
    pub fn params(&self) -> Vec<f64> {
        match self {
            Shape::Triangle { a, b, c } => vec![*a, *b, *c],
            Shape::Trapezoid { a, b, c, d } => vec![*a, *b, *c, *d],
            Shape::Rectangle { start, end }
            | Shape::Ramp { start, end }
            | Shape::SShape { start, end }
            | Shape::ZShape { start, end }
            | Shape::Arc { start, end }
            | Shape::SemiEllipse { start, end } => vec![*start, *end],
            Shape::Binary { start, direction } => vec![*start, *direction],
            Shape::Discrete { xy } => xy.iter().flat_map(|&(x, y)| [x, y]).collect(),
            Shape::Bell { center, width, slope } => vec![*center, *width, *slope],
            Shape::Cosine { center, width } | Shape::Spike { center, width } => vec![*center, *width],
            Shape::Gaussian { mean, sd } => vec![*mean, *sd],
            Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => vec![*mean_a, *sd_a, *mean_b, *sd_b],
            Shape::PiShape { bl, tl, tr, br } => vec![*bl, *tl, *tr, *br],
            Shape::SigmoidDifference { left, rising, falling, right }
            | Shape::SigmoidProduct { left, rising, falling, right } => vec![*left, *rising, *falling, *right],
            Shape::Concave { inflection, end } => vec![*inflection, *end],
            Shape::Sigmoid { inflection, slope } => vec![*inflection, *slope],
            Shape::Constant { value } => vec![*value],
            Shape::Linear { coefficients } => coefficients.clone(),
            Shape::Function { .. } => vec![],
        }
    }

    pub fn is_monotonic(&self) -> bool {
        matches!(
            self,
            Shape::Concave { .. }
                | Shape::Ramp { .. }
                | Shape::Sigmoid { .. }
                | Shape::SShape { .. }
                | Shape::ZShape { .. }
                | Shape::Arc { .. }
        )
    }

    /// Whether membership depends on variable values rather than on x alone.
    pub fn depends_on_variables(&self) -> bool {
        match self {
            Shape::Linear { .. } => true,
            Shape::Function { expr } => expr.uses_variables(),
            _ => false,
        }
    }

    /// Membership without height, which the caller applies. `EXACT` selects pyfuzzylite 8's
    /// exact comparisons (and its few other conventions, noted where they apply) instead of
    /// fuzzylite 7's tolerance of 1e-6.
    #[inline]
    fn unit<const EXACT: bool>(&self, x: f64, ctx: Ctx) -> f64 {
        let is_eq = cmp_eq::<EXACT>;
        let is_lt = cmp_lt::<EXACT>;
        let is_le = cmp_le::<EXACT>;
        let is_gt = cmp_gt::<EXACT>;
        let is_ge = cmp_ge::<EXACT>;
        match *self {
            Shape::Triangle { a, b, c } => {
                if is_lt(x, a) || is_gt(x, c) {
                    0.0
                } else if is_eq(x, b) {
                    1.0
                } else if is_lt(x, b) {
                    if a == f64::NEG_INFINITY { 1.0 } else { (x - a) / (b - a) }
                } else if c == f64::INFINITY {
                    1.0
                } else {
                    (c - x) / (c - b)
                }
            }
            Shape::Trapezoid { a, b, c, d } => {
                if is_lt(x, a) || is_gt(x, d) {
                    0.0
                } else if is_lt(x, b) {
                    if a == f64::NEG_INFINITY { 1.0 } else { ops::min(1.0, (x - a) / (b - a)) }
                } else if is_le(x, c) {
                    1.0
                } else if is_lt(x, d) {
                    if d == f64::INFINITY { 1.0 } else { (d - x) / (d - c) }
                } else if d == f64::INFINITY {
                    1.0
                } else {
                    0.0
                }
            }
            Shape::Rectangle { start, end } => {
                // pyfuzzylite 8 accepts the ends in either order.
                let (start, end) = if EXACT && start > end { (end, start) } else { (start, end) };
                if is_ge(x, start) && is_le(x, end) { 1.0 } else { 0.0 }
            }
            Shape::Discrete { ref xy } => discrete::<EXACT>(xy, x),
            Shape::Bell { center, width, slope } => 1.0 / (1.0 + ((x - center) / width).abs().powf(2.0 * slope)),
            Shape::Cosine { center, width } => {
                if is_lt(x, center - 0.5 * width) || is_gt(x, center + 0.5 * width) {
                    0.0
                } else {
                    0.5 * (1.0 + (2.0 / width * std::f64::consts::PI * (x - center)).cos())
                }
            }
            Shape::Gaussian { mean, sd } => (-(x - mean) * (x - mean) / (2.0 * sd * sd)).exp(),
            Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => {
                let a = if is_lt(x, mean_a) { (-(x - mean_a) * (x - mean_a) / (2.0 * sd_a * sd_a)).exp() } else { 1.0 };
                let b = if is_gt(x, mean_b) { (-(x - mean_b) * (x - mean_b) / (2.0 * sd_b * sd_b)).exp() } else { 1.0 };
                a * b
            }
            Shape::PiShape { bl, tl, tr, br } => s_curve::<EXACT>(x, bl, tl) * z_curve::<EXACT>(x, tr, br),
            Shape::SigmoidDifference { left, rising, falling, right } => {
                (logistic(rising, x, left) - logistic(falling, x, right)).abs()
            }
            Shape::SigmoidProduct { left, rising, falling, right } => {
                logistic(rising, x, left) * logistic(falling, x, right)
            }
            Shape::Spike { center, width } => (-(10.0 / width * (x - center)).abs()).exp(),
            Shape::Concave { inflection, end } => {
                if EXACT {
                    // pyfuzzylite 8: with inflection = end, x > end takes the decreasing side (0).
                    if inflection <= end && x < end {
                        return (end - inflection) / (2.0 * end - inflection - x);
                    }
                    if inflection >= end && x > end {
                        return (inflection - end) / (inflection - 2.0 * end + x);
                    }
                    return 1.0;
                }
                if is_le(inflection, end) {
                    if is_lt(x, end) {
                        return (end - inflection) / (2.0 * end - inflection - x);
                    }
                } else if is_gt(x, end) {
                    return (inflection - end) / (inflection - 2.0 * end + x);
                }
                1.0
            }
            Shape::Ramp { start, end } => {
                if is_eq(start, end) {
                    // pyfuzzylite 8 answers NaN for a ramp that neither rises nor falls.
                    if EXACT { f64::NAN } else { 0.0 }
                } else if is_lt(start, end) {
                    if is_le(x, start) {
                        0.0
                    } else if is_ge(x, end) {
                        1.0
                    } else {
                        (x - start) / (end - start)
                    }
                } else if is_ge(x, start) {
                    0.0
                } else if is_le(x, end) {
                    1.0
                } else {
                    (start - x) / (start - end)
                }
            }
            Shape::Sigmoid { inflection, slope } => logistic(slope, x, inflection),
            Shape::SShape { start, end } => s_curve::<EXACT>(x, start, end),
            Shape::ZShape { start, end } => z_curve::<EXACT>(x, start, end),
            Shape::Constant { value } => value,
            Shape::Linear { ref coefficients } => linear(coefficients, ctx.inputs),
            Shape::Function { ref expr } => expr.eval(x, ctx.inputs, ctx.outputs),
            Shape::Binary { start, direction } => {
                if (direction > start && is_ge(x, start)) || (direction < start && is_le(x, start)) {
                    1.0
                } else {
                    0.0
                }
            }
            Shape::Arc { start, end } => {
                // Circle of radius |end - start| centred at `end`.
                let r = end - start;
                let rising = start < end && is_ge(x, start) && is_le(x, end);
                let falling = start > end && is_ge(x, end) && is_le(x, start);
                if rising || falling {
                    // The tolerance admits x just outside [start, end]; keep the root real there.
                    let q = r * r - (x - end) * (x - end);
                    (if EXACT { q } else { q.max(0.0) }).sqrt() / r.abs()
                } else if (start < end && is_gt(x, end)) || (start > end && is_lt(x, end)) {
                    1.0
                } else {
                    0.0
                }
            }
            Shape::SemiEllipse { start, end } => {
                let (s, e) = if start <= end { (start, end) } else { (end, start) };
                let r = (e - s) / 2.0;
                let c = s + r;
                if is_ge(x, s) && is_le(x, e) {
                    let q = r * r - (x - c) * (x - c);
                    (if EXACT { q } else { q.max(0.0) }).sqrt() / r
                } else {
                    0.0
                }
            }
        }
    }
}

/// The smooth step from 0 at `start` to 1 at `end` (SShape; PiShape's rising side).
#[inline]
fn s_curve<const EXACT: bool>(x: f64, start: f64, end: f64) -> f64 {
    if cmp_le::<EXACT>(x, start) {
        0.0
    } else if cmp_le::<EXACT>(x, 0.5 * (start + end)) {
        2.0 * ((x - start) / (end - start)).powi(2)
    } else if cmp_lt::<EXACT>(x, end) {
        1.0 - 2.0 * ((x - end) / (end - start)).powi(2)
    } else {
        1.0
    }
}

/// The smooth step from 1 at `start` to 0 at `end` (ZShape; PiShape's falling side).
#[inline]
fn z_curve<const EXACT: bool>(x: f64, start: f64, end: f64) -> f64 {
    if cmp_le::<EXACT>(x, start) {
        1.0
    } else if cmp_le::<EXACT>(x, 0.5 * (start + end)) {
        1.0 - 2.0 * ((x - start) / (end - start)).powi(2)
    } else if cmp_lt::<EXACT>(x, end) {
        2.0 * ((x - end) / (end - start)).powi(2)
    } else {
        0.0
    }
}

fn discrete<const EXACT: bool>(xy: &[(f64, f64)], x: f64) -> f64 {
    let (is_le, is_ge, is_eq) = (cmp_le::<EXACT>, cmp_ge::<EXACT>, cmp_eq::<EXACT>);
    let (first, last) = match (xy.first(), xy.last()) {
        (Some(f), Some(l)) => (*f, *l),
        _ => return f64::NAN,
    };
    if is_le(x, first.0) {
        return first.1;
    }
    if is_ge(x, last.0) {
        return last.1;
    }
    let lower = xy.partition_point(|p| p.0 < x).min(xy.len() - 1);
    if is_eq(x, xy[lower].0) {
        return xy[lower].1;
    }
    let upper = xy.partition_point(|p| p.0 <= x).min(xy.len() - 1);
    let below = xy[lower.saturating_sub(1)];
    let above = xy[upper];
    ops::scale(x, below.0, above.0, below.1, above.1)
}

fn linear(coefficients: &[f64], inputs: &[f64]) -> f64 {
    let mut result = 0.0;
    for (c, v) in coefficients.iter().zip(inputs) {
        result += c * v;
    }
    if coefficients.len() > inputs.len() {
        result += coefficients[coefficients.len() - 1];
    }
    result
}

impl Term {
    pub fn new(name: impl Into<String>, shape: Shape) -> Term {
        Term { name: name.into(), shape, height: 1.0 }
    }

    /// Membership of `x` with fuzzylite 7's comparisons (tolerance 1e-6).
    #[inline]
    pub fn membership(&self, x: f64, ctx: Ctx) -> f64 {
        self.membership_of::<false>(x, ctx)
    }

    /// Membership of `x` under the conventions of `compat`.
    #[inline]
    pub fn membership_with(&self, x: f64, ctx: Ctx, compat: Compat) -> f64 {
        match compat {
            Compat::Fuzzylite7 => self.membership_of::<false>(x, ctx),
            Compat::Pyfuzzylite8 => self.membership_of::<true>(x, ctx),
        }
    }

    #[inline]
    fn membership_of<const EXACT: bool>(&self, x: f64, ctx: Ctx) -> f64 {
        match self.shape {
            Shape::Constant { .. } | Shape::Linear { .. } | Shape::Function { .. } => self.shape.unit::<EXACT>(x, ctx),
            _ => {
                if x.is_nan() {
                    return f64::NAN;
                }
                self.height * self.shape.unit::<EXACT>(x, ctx)
            }
        }
    }

    /// The x at which a monotonic term reaches `w` (fuzzylite 7's closed forms, which produced
    /// the reference data: e.g. a Sigmoid at w = 1 answers ±inf, not the range bound). Other
    /// terms answer their membership of `w`, which makes Constant/Linear/Function consequents
    /// work under Tsukamoto too.
    pub fn tsukamoto(&self, w: f64, ctx: Ctx) -> f64 {
        self.tsukamoto_with(w, ctx, Compat::Fuzzylite7)
    }

    /// [`Term::tsukamoto`], with non-monotonic terms evaluated under the conventions of `compat`.
    pub fn tsukamoto_with(&self, w: f64, ctx: Ctx, compat: Compat) -> f64 {
        let h = self.height;
        match self.shape {
            Shape::Ramp { start, end } => start + (end - start) * w / h,
            Shape::Sigmoid { inflection, slope } => inflection + (h / w - 1.0).ln() / -slope,
            Shape::SShape { start, end } => {
                if w <= h / 2.0 {
                    start + (end - start) * (w / (2.0 * h)).sqrt()
                } else {
                    end - (end - start) * ((h - w) / (2.0 * h)).sqrt()
                }
            }
            Shape::ZShape { start, end } => {
                if w <= h / 2.0 {
                    end - (end - start) * (w / (2.0 * h)).sqrt()
                } else {
                    start + (end - start) * ((h - w) / (2.0 * h)).sqrt()
                }
            }
            Shape::Concave { inflection, end } => h * (inflection - end) / w + 2.0 * end - inflection,
            Shape::Arc { start, end } => {
                // Inverse of h·sqrt(r² − (x − end)²)/|r| on the side between start and end.
                let r = end - start;
                let side = if start < end { -1.0 } else { 1.0 };
                let k = w * r / h;
                end + side * (r * r - k * k).sqrt()
            }
            _ => self.membership_with(w, ctx, compat),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(class: &str, p: &[f64]) -> Term {
        let (shape, height) = Shape::from_params(class, p).unwrap();
        Term { name: "t".into(), shape, height }
    }
    fn mu(term: &Term, x: f64) -> f64 {
        term.membership(x, Ctx::EMPTY)
    }
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn piecewise_linear_terms() {
        let tri = t("Triangle", &[0.0, 1.0, 3.0]);
        assert!(close(mu(&tri, 0.5), 0.5) && close(mu(&tri, 2.0), 0.5) && mu(&tri, 3.5) == 0.0);
        let trap = t("Trapezoid", &[0.0, 1.0, 2.0, 4.0, 0.5]);
        assert!(close(mu(&trap, 1.5), 0.5) && close(mu(&trap, 3.0), 0.25) && close(mu(&trap, 0.5), 0.25));
        let rect = t("Rectangle", &[1.0, 2.0]);
        assert!(mu(&rect, 1.0) == 1.0 && mu(&rect, 2.1) == 0.0);
        let disc = t("Discrete", &[2.0, 1.0, 0.0, 0.0]);
        assert!(close(mu(&disc, 0.5), 0.25) && mu(&disc, -1.0) == 0.0 && mu(&disc, 5.0) == 1.0);
        let ramp = t("Ramp", &[1.0, 0.0]);
        assert!(close(mu(&ramp, 0.25), 0.75));
        assert!(mu(&tri, f64::NAN).is_nan());
    }

    #[test]
    fn smooth_terms() {
        assert!(close(mu(&t("Gaussian", &[1.0, 2.0]), 3.0), (-0.5f64).exp()));
        assert!(close(mu(&t("Bell", &[0.0, 2.0, 1.0]), 2.0), 0.5));
        assert!(close(mu(&t("Cosine", &[0.0, 2.0]), 0.5), 0.5));
        assert!(close(mu(&t("Sigmoid", &[1.0, 3.0]), 1.0), 0.5));
        assert!(close(mu(&t("SShape", &[0.0, 2.0]), 0.5), 0.125));
        assert!(close(mu(&t("ZShape", &[0.0, 2.0]), 1.5), 0.125));
        assert!(close(mu(&t("Spike", &[0.0, 10.0]), 1.0), (-1.0f64).exp()));
        assert!(close(mu(&t("Concave", &[0.0, 1.0]), 0.5), 1.0 / 1.5));
        assert!(close(mu(&t("PiShape", &[0.0, 1.0, 2.0, 3.0]), 1.5), 1.0));
        let gp = t("GaussianProduct", &[0.0, 1.0, 2.0, 1.0]);
        assert!(close(mu(&gp, 1.0), 1.0) && close(mu(&gp, 3.0), (-0.5f64).exp()));
        let sd = t("SigmoidDifference", &[0.0, 10.0, 10.0, 2.0]);
        assert!(mu(&sd, 1.0) > 0.99);
        let sp = t("SigmoidProduct", &[0.0, 10.0, -10.0, 2.0]);
        assert!(mu(&sp, 1.0) > 0.99 && mu(&sp, 4.0) < 0.01);
    }

    #[test]
    fn linear_uses_inputs_and_constant() {
        let lin = t("Linear", &[2.0, 3.0, 1.0]);
        let ctx = Ctx { inputs: &[1.0, 10.0], outputs: &[] };
        assert_eq!(lin.membership(0.0, ctx), 33.0);
        let no_const = t("Linear", &[2.0]);
        assert_eq!(no_const.membership(0.0, ctx), 2.0);
    }

    #[test]
    fn tsukamoto_inverts_monotonic_terms() {
        for (class, p) in [("Ramp", vec![0.0, 2.0]), ("Sigmoid", vec![1.0, 4.0]), ("SShape", vec![0.0, 2.0]), ("ZShape", vec![0.0, 2.0]), ("Concave", vec![0.5, 1.0])] {
            let term = t(class, &p);
            for w in [0.2, 0.5, 0.8] {
                let z = term.tsukamoto(w, Ctx::EMPTY);
                assert!((mu(&term, z) - w).abs() < 1e-9, "{class} {w} -> {z}");
            }
        }
    }

    #[test]
    fn parameter_count_errors() {
        assert!(Shape::from_params("Triangle", &[1.0, 2.0]).is_err());
        assert!(Shape::from_params("Triangle", &[1.0, 2.0, 3.0, 4.0, 5.0]).is_err());
        assert!(Shape::from_params("Nope", &[1.0]).is_err());
        assert!(Shape::from_params("Discrete", &[1.0]).is_err());
        assert!(Shape::from_params("Constant", &[]).is_err());
    }
}
