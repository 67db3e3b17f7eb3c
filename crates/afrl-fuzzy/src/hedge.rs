//! Linguistic hedges of fuzzylite.

use crate::ops;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hedge {
    Not,
    Very,
    Somewhat,
    Extremely,
    Seldom,
    /// Always 1; ends a proposition without a term (`x is any`).
    Any,
}

impl Hedge {
    pub const ALL: [Hedge; 6] =
        [Hedge::Not, Hedge::Very, Hedge::Somewhat, Hedge::Extremely, Hedge::Seldom, Hedge::Any];

    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Hedge::Not => 1.0 - x,
            Hedge::Very => x * x,
            Hedge::Somewhat => x.sqrt(),
            Hedge::Extremely => {
                if ops::is_le(x, 0.5) {
                    2.0 * x * x
                } else {
                    1.0 - 2.0 * (1.0 - x) * (1.0 - x)
                }
            }
            Hedge::Seldom => {
                if ops::is_le(x, 0.5) {
                    (0.5 * x).sqrt()
                } else {
                    1.0 - (0.5 * (1.0 - x)).sqrt()
                }
            }
            Hedge::Any => 1.0,
        }
    }

    /// The hedge as `compat` computes it (pyfuzzylite 8 compares with 0.5 exactly; both
    /// sides meet at 0.5, so this changes results by rounding only).
    #[inline]
    pub fn apply_with(self, x: f64, compat: crate::Compat) -> f64 {
        match (compat, self) {
            (crate::Compat::Pyfuzzylite8, Hedge::Extremely) => {
                if x <= 0.5 { 2.0 * x * x } else { 1.0 - 2.0 * (1.0 - x) * (1.0 - x) }
            }
            (crate::Compat::Pyfuzzylite8, Hedge::Seldom) => {
                if x <= 0.5 { (0.5 * x).sqrt() } else { 1.0 - (0.5 * (1.0 - x)).sqrt() }
            }
            _ => self.apply(x),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Hedge::Not => "not",
            Hedge::Very => "very",
            Hedge::Somewhat => "somewhat",
            Hedge::Extremely => "extremely",
            Hedge::Seldom => "seldom",
            Hedge::Any => "any",
        }
    }

    pub fn from_name(s: &str) -> Option<Hedge> {
        Hedge::ALL.into_iter().find(|h| h.name() == s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_hedges() {
        assert!((Hedge::Not.apply(0.3) - 0.7).abs() < 1e-12);
        assert!((Hedge::Very.apply(0.5) - 0.25).abs() < 1e-12);
        assert!((Hedge::Somewhat.apply(0.25) - 0.5).abs() < 1e-12);
        assert!((Hedge::Extremely.apply(0.25) - 0.125).abs() < 1e-12);
        assert!((Hedge::Extremely.apply(0.75) - 0.875).abs() < 1e-12);
        assert!((Hedge::Seldom.apply(0.32) - 0.4).abs() < 1e-12);
        assert!((Hedge::Seldom.apply(0.68) - 0.6).abs() < 1e-12);
        assert_eq!(Hedge::Any.apply(f64::NAN), 1.0);
    }
}
