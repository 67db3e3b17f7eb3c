//! Tolerant comparisons with fuzzylite's machine epsilon (1e-6).
//!
//! fuzzylite compares almost everything with this tolerance (term vertices, rule firing,
//! defuzzifier maxima); reproducing its outputs to 1e-5 of the range needs the same tolerance.

pub const MACHEPS: f64 = 1e-6;

#[inline(always)]
pub fn is_eq(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() < MACHEPS || (a.is_nan() && b.is_nan())
}
#[inline(always)]
pub fn is_lt(a: f64, b: f64) -> bool {
    !is_eq(a, b) && a < b
}
#[inline(always)]
pub fn is_le(a: f64, b: f64) -> bool {
    is_eq(a, b) || a < b
}
#[inline(always)]
pub fn is_gt(a: f64, b: f64) -> bool {
    !is_eq(a, b) && a > b
}
#[inline(always)]
pub fn is_ge(a: f64, b: f64) -> bool {
    is_eq(a, b) || a > b
}

/// Minimum that ignores a NaN operand (fuzzylite's `Op::min`).
#[inline(always)]
pub fn min(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else if b.is_nan() || a < b {
        a
    } else {
        b
    }
}

/// Maximum that ignores a NaN operand (fuzzylite's `Op::max`).
#[inline(always)]
pub fn max(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else if b.is_nan() || a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
pub fn scale(x: f64, from_min: f64, from_max: f64, to_min: f64, to_max: f64) -> f64 {
    (to_max - to_min) / (from_max - from_min) * (x - from_min) + to_min
}

/// Clamp with tolerance, as lock-range does.
#[inline]
pub fn bound(x: f64, lo: f64, hi: f64) -> f64 {
    if is_gt(x, hi) {
        hi
    } else if is_lt(x, lo) {
        lo
    } else {
        x
    }
}

/// Parses a number the way FLL files write them (`nan`, `inf`, `-inf` included).
pub fn parse_number(s: &str) -> Option<f64> {
    let t = s.trim();
    if t.is_empty() {
        return None;
    }
    match t.to_ascii_lowercase().as_str() {
        "nan" | "+nan" | "-nan" => Some(f64::NAN),
        "inf" | "+inf" | "infinity" | "+infinity" => Some(f64::INFINITY),
        "-inf" | "-infinity" => Some(f64::NEG_INFINITY),
        _ => {
            // Rust also accepts words like "NaN"/"inf" handled above; reject anything else
            // that is not plain decimal/exponent notation.
            if !t
                .bytes()
                .all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E'))
            {
                return None;
            }
            t.parse::<f64>().ok()
        }
    }
}

/// Shortest text that parses back to the same number, with FLL's spelling of NaN and infinity.
pub fn fmt_number(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else if x == x.trunc() && x.abs() < 1e15 {
        format!("{x:.3}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerant_comparisons() {
        assert!(is_eq(1.0, 1.0 + 5e-7));
        assert!(!is_eq(1.0, 1.0 + 2e-6));
        assert!(is_le(1.0 + 5e-7, 1.0));
        assert!(!is_lt(1.0 - 5e-7, 1.0));
        assert!(is_eq(f64::NAN, f64::NAN));
    }

    #[test]
    fn nan_ignoring_min_max() {
        assert_eq!(min(f64::NAN, 0.3), 0.3);
        assert_eq!(max(0.2, f64::NAN), 0.2);
        assert!(min(f64::NAN, f64::NAN).is_nan());
    }

    #[test]
    fn numbers_round_trip() {
        for x in [0.0, -1.5, 0.1, 1e-9, 123456.789, 7.0, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(parse_number(&fmt_number(x)), Some(x));
        }
        assert!(parse_number("nan").unwrap().is_nan());
        assert_eq!(parse_number("1.2.3"), None);
        assert_eq!(parse_number("abc"), None);
        assert_eq!(parse_number(""), None);
    }
}
