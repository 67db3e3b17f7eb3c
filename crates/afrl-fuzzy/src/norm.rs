//! T-norms (conjunction, implication) and S-norms (disjunction, aggregation) by fuzzylite's names.

use crate::ops;
use crate::Compat;

/// numpy's `minimum`/`maximum`: NaN in, NaN out (fuzzylite 7's `Op::min`/`max` ignore NaN).
#[inline(always)]
fn np_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() { f64::NAN } else if a < b { a } else { b }
}
#[inline(always)]
fn np_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() { f64::NAN } else if a > b { a } else { b }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TNorm {
    Minimum,
    AlgebraicProduct,
    BoundedDifference,
    DrasticProduct,
    EinsteinProduct,
    HamacherProduct,
    NilpotentMinimum,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SNorm {
    Maximum,
    AlgebraicSum,
    BoundedSum,
    NormalizedSum,
    DrasticSum,
    EinsteinSum,
    HamacherSum,
    NilpotentMaximum,
    UnboundedSum,
}

impl TNorm {
    pub const ALL: [TNorm; 7] = [
        TNorm::Minimum,
        TNorm::AlgebraicProduct,
        TNorm::BoundedDifference,
        TNorm::DrasticProduct,
        TNorm::EinsteinProduct,
        TNorm::HamacherProduct,
        TNorm::NilpotentMinimum,
    ];

    #[inline]
    pub fn compute(self, a: f64, b: f64) -> f64 {
        match self {
            TNorm::Minimum => ops::min(a, b),
            TNorm::AlgebraicProduct => a * b,
            TNorm::BoundedDifference => ops::max(0.0, a + b - 1.0),
            TNorm::DrasticProduct => {
                if ops::is_eq(ops::max(a, b), 1.0) {
                    ops::min(a, b)
                } else {
                    0.0
                }
            }
            TNorm::EinsteinProduct => (a * b) / (2.0 - (a + b - a * b)),
            TNorm::HamacherProduct => {
                if ops::is_eq(a + b, 0.0) {
                    0.0
                } else {
                    (a * b) / (a + b - a * b)
                }
            }
            TNorm::NilpotentMinimum => {
                if ops::is_gt(a + b, 1.0) {
                    ops::min(a, b)
                } else {
                    0.0
                }
            }
        }
    }

    /// The norm as `compat` computes it.
    #[inline]
    pub fn compute_with(self, a: f64, b: f64, compat: Compat) -> f64 {
        match compat {
            Compat::Fuzzylite7 => self.compute(a, b),
            Compat::Pyfuzzylite8 => self.compute_exact(a, b),
        }
    }

    /// pyfuzzylite 8: exact comparisons, NaN-propagating minimum and maximum.
    #[inline]
    pub fn compute_exact(self, a: f64, b: f64) -> f64 {
        match self {
            TNorm::Minimum => np_min(a, b),
            TNorm::AlgebraicProduct => a * b,
            TNorm::BoundedDifference => np_max(0.0, a + b - 1.0),
            TNorm::DrasticProduct => {
                if np_max(a, b) == 1.0 { np_min(a, b) } else { 0.0 }
            }
            TNorm::EinsteinProduct => (a * b) / (2.0 - (a + b - a * b)),
            TNorm::HamacherProduct => {
                if a + b != 0.0 { (a * b) / (a + b - a * b) } else { 0.0 }
            }
            TNorm::NilpotentMinimum => {
                if a + b > 1.0 { np_min(a, b) } else { 0.0 }
            }
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            TNorm::Minimum => "Minimum",
            TNorm::AlgebraicProduct => "AlgebraicProduct",
            TNorm::BoundedDifference => "BoundedDifference",
            TNorm::DrasticProduct => "DrasticProduct",
            TNorm::EinsteinProduct => "EinsteinProduct",
            TNorm::HamacherProduct => "HamacherProduct",
            TNorm::NilpotentMinimum => "NilpotentMinimum",
        }
    }

    pub fn from_name(s: &str) -> Option<TNorm> {
        TNorm::ALL.into_iter().find(|t| t.name() == s)
    }
}

impl SNorm {
    pub const ALL: [SNorm; 9] = [
        SNorm::Maximum,
        SNorm::AlgebraicSum,
        SNorm::BoundedSum,
        SNorm::NormalizedSum,
        SNorm::DrasticSum,
        SNorm::EinsteinSum,
        SNorm::HamacherSum,
        SNorm::NilpotentMaximum,
        SNorm::UnboundedSum,
    ];

    #[inline]
    pub fn compute(self, a: f64, b: f64) -> f64 {
        match self {
            SNorm::Maximum => ops::max(a, b),
            SNorm::AlgebraicSum => a + b - a * b,
            SNorm::BoundedSum => ops::min(1.0, a + b),
            SNorm::NormalizedSum => (a + b) / ops::max(1.0, a + b),
            SNorm::DrasticSum => {
                if ops::is_eq(ops::min(a, b), 0.0) {
                    ops::max(a, b)
                } else {
                    1.0
                }
            }
            SNorm::EinsteinSum => (a + b) / (1.0 + a * b),
            SNorm::HamacherSum => {
                if ops::is_eq(a * b, 1.0) {
                    1.0
                } else {
                    (a + b - 2.0 * a * b) / (1.0 - a * b)
                }
            }
            SNorm::NilpotentMaximum => {
                if ops::is_lt(a + b, 1.0) {
                    ops::max(a, b)
                } else {
                    1.0
                }
            }
            SNorm::UnboundedSum => a + b,
        }
    }

    /// The norm as `compat` computes it.
    #[inline]
    pub fn compute_with(self, a: f64, b: f64, compat: Compat) -> f64 {
        match compat {
            Compat::Fuzzylite7 => self.compute(a, b),
            Compat::Pyfuzzylite8 => self.compute_exact(a, b),
        }
    }

    /// pyfuzzylite 8: exact comparisons, NaN-propagating minimum and maximum.
    #[inline]
    pub fn compute_exact(self, a: f64, b: f64) -> f64 {
        match self {
            SNorm::Maximum => np_max(a, b),
            SNorm::AlgebraicSum => a + b - a * b,
            SNorm::BoundedSum => np_min(1.0, a + b),
            SNorm::NormalizedSum => (a + b) / np_max(1.0, a + b),
            SNorm::DrasticSum => {
                if np_min(a, b) == 0.0 { np_max(a, b) } else { 1.0 }
            }
            SNorm::EinsteinSum => (a + b) / (1.0 + a * b),
            SNorm::HamacherSum => {
                if a * b != 1.0 { (a + b - 2.0 * a * b) / (1.0 - a * b) } else { 1.0 }
            }
            SNorm::NilpotentMaximum => {
                if a + b < 1.0 { np_max(a, b) } else { 1.0 }
            }
            SNorm::UnboundedSum => a + b,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SNorm::Maximum => "Maximum",
            SNorm::AlgebraicSum => "AlgebraicSum",
            SNorm::BoundedSum => "BoundedSum",
            SNorm::NormalizedSum => "NormalizedSum",
            SNorm::DrasticSum => "DrasticSum",
            SNorm::EinsteinSum => "EinsteinSum",
            SNorm::HamacherSum => "HamacherSum",
            SNorm::NilpotentMaximum => "NilpotentMaximum",
            SNorm::UnboundedSum => "UnboundedSum",
        }
    }

    pub fn from_name(s: &str) -> Option<SNorm> {
        SNorm::ALL.into_iter().find(|t| t.name() == s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_conditions_of_every_norm() {
        // A t-norm has 1 as identity, an s-norm 0, for every a in [0, 1].
        for a in [0.0, 0.25, 0.5, 0.8, 1.0] {
            for t in TNorm::ALL {
                assert!((t.compute(a, 1.0) - a).abs() < 1e-12, "{} {a}", t.name());
                assert!(t.compute(a, 0.0).abs() < 1e-12, "{} {a}", t.name());
            }
            for s in SNorm::ALL {
                assert!((s.compute(a, 0.0) - a).abs() < 1e-12, "{} {a}", s.name());
            }
        }
    }

    #[test]
    fn hand_computed_values() {
        let (a, b) = (0.6, 0.7);
        assert_eq!(TNorm::Minimum.compute(a, b), 0.6);
        assert!((TNorm::AlgebraicProduct.compute(a, b) - 0.42).abs() < 1e-12);
        assert!((TNorm::BoundedDifference.compute(a, b) - 0.3).abs() < 1e-12);
        assert_eq!(TNorm::DrasticProduct.compute(a, b), 0.0);
        assert!((TNorm::EinsteinProduct.compute(a, b) - 0.42 / 1.12).abs() < 1e-12);
        assert!((TNorm::HamacherProduct.compute(a, b) - 0.42 / 0.88).abs() < 1e-12);
        assert_eq!(TNorm::NilpotentMinimum.compute(a, b), 0.6);
        assert_eq!(SNorm::Maximum.compute(a, b), 0.7);
        assert!((SNorm::AlgebraicSum.compute(a, b) - 0.88).abs() < 1e-12);
        assert_eq!(SNorm::BoundedSum.compute(a, b), 1.0);
        assert!((SNorm::NormalizedSum.compute(a, b) - 1.0).abs() < 1e-12);
        assert_eq!(SNorm::DrasticSum.compute(a, b), 1.0);
        assert!((SNorm::EinsteinSum.compute(a, b) - 1.3 / 1.42).abs() < 1e-12);
        assert!((SNorm::HamacherSum.compute(a, b) - (1.3 - 0.84) / 0.58).abs() < 1e-12);
        assert_eq!(SNorm::NilpotentMaximum.compute(a, b), 1.0);
        assert!((SNorm::UnboundedSum.compute(a, b) - 1.3).abs() < 1e-12);
    }

    #[test]
    fn names_round_trip() {
        for t in TNorm::ALL {
            assert_eq!(TNorm::from_name(t.name()), Some(t));
        }
        for s in SNorm::ALL {
            assert_eq!(SNorm::from_name(s.name()), Some(s));
        }
        assert_eq!(TNorm::from_name("Maximum"), None);
    }
}
