//! Comparisons and small numeric helpers with fuzzylite's semantics.
//!
//! fuzzylite compares scalars with a tolerance (`macheps = 1e-6`): two values closer than that
//! are equal, and `<`, `<=`, `>`, `>=` follow from it. Term shapes, hedges and norms branch on
//! these comparisons, so reproducing fuzzylite's reference data to 1e-9 means using them too.

/// The deepest nesting of `(` in a token list (unbalanced `)` do not count below 0): what
/// the rule and formula parsers bound before they recurse.
pub fn paren_depth<S: AsRef<str>>(tokens: &[S]) -> usize {
    let mut depth = 0usize;
    let mut deepest = 0;
    for t in tokens {
        match t.as_ref() {
            "(" => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            ")" => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

/// fuzzylite's comparison tolerance (`fuzzylite::macheps()`), and the minimum activation degree
/// a rule needs to fire (`Rule::trigger` uses `Op::isGt(degree, 0.0)`).
pub const MACHEPS: f64 = 1e-6;

/// `a == b` within [`MACHEPS`]; two NaNs compare equal.
#[inline(always)]
pub fn is_eq(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() < MACHEPS || (a.is_nan() && b.is_nan())
}

/// `a < b` and not [`is_eq`].
#[inline(always)]
pub fn is_lt(a: f64, b: f64) -> bool {
    !is_eq(a, b) && a < b
}

/// `a <= b` or [`is_eq`].
#[inline(always)]
pub fn is_le(a: f64, b: f64) -> bool {
    is_eq(a, b) || a < b
}

/// `a > b` and not [`is_eq`].
#[inline(always)]
pub fn is_gt(a: f64, b: f64) -> bool {
    !is_eq(a, b) && a > b
}

/// `a >= b` or [`is_eq`].
#[inline(always)]
pub fn is_ge(a: f64, b: f64) -> bool {
    is_eq(a, b) || a > b
}

/// Linear map of `x` from `[from_min, from_max]` to `[to_min, to_max]` (fuzzylite `Op::scale`).
#[inline(always)]
pub fn scale(x: f64, from_min: f64, from_max: f64, to_min: f64, to_max: f64) -> f64 {
    (to_max - to_min) / (from_max - from_min) * (x - from_min) + to_min
}

/// Clamp `x` to `[min, max]`; NaN stays NaN (fuzzylite `Op::bound`).
#[inline(always)]
pub fn bound(x: f64, min: f64, max: f64) -> f64 {
    if x > max {
        max
    } else if x < min {
        min
    } else {
        x
    }
}

/// fuzzylite's spelling of a non-finite scalar.
fn special(x: f64) -> Option<&'static str> {
    if x.is_nan() {
        Some("nan")
    } else if x == f64::INFINITY {
        Some("inf")
    } else if x == f64::NEG_INFINITY {
        Some("-inf")
    } else {
        None
    }
}

/// Formats a scalar so that parsing it back gives the same `f64` (shortest round-trip form),
/// with fuzzylite's spelling of the special values.
pub fn fmt_scalar(x: f64) -> String {
    special(x).map_or_else(|| format!("{x}"), str::to_string)
}

/// Formats a scalar as a `.fld` field: fixed point with `decimals` places, `nan`, `inf`, `-inf`.
pub fn fmt_fixed(x: f64, decimals: usize) -> String {
    special(x).map_or_else(|| format!("{x:.decimals$}"), str::to_string)
}

/// Parses a scalar the way fuzzylite writes them: decimal numbers, `nan`, `inf`, `-inf`
/// (also `+inf`, `infinity`, any case).
pub fn parse_scalar(s: &str) -> Option<f64> {
    let t = s.trim();
    if t.is_empty() {
        return None;
    }
    match t.to_ascii_lowercase().as_str() {
        "nan" | "-nan" | "+nan" => return Some(f64::NAN),
        "inf" | "+inf" | "infinity" | "+infinity" => return Some(f64::INFINITY),
        "-inf" | "-infinity" => return Some(f64::NEG_INFINITY),
        _ => {}
    }
    // Rust's parser also accepts "inf"/"nan" spellings handled above; reject anything else
    // that is not a plain decimal number.
    if !t.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E')) {
        return None;
    }
    t.parse::<f64>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerant_comparisons() {
        assert!(is_eq(1.0, 1.0 + 5e-7));
        assert!(!is_eq(1.0, 1.0 + 2e-6));
        assert!(is_eq(f64::NAN, f64::NAN));
        assert!(!is_lt(1.0, 1.0 + 5e-7));
        assert!(is_lt(1.0, 1.1));
        assert!(is_le(1.0 + 5e-7, 1.0));
        assert!(is_gt(1e-6, 0.0));
        assert!(!is_gt(9.9e-7, 0.0));
        assert!(is_ge(0.0, 9.9e-7));
    }

    #[test]
    fn scalars_round_trip() {
        for x in [0.1, -2.5e-12, 1.0 / 3.0, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(parse_scalar(&fmt_scalar(x)), Some(x));
        }
        assert!(parse_scalar("nan").unwrap().is_nan());
        assert_eq!(parse_scalar("0x10"), None);
        assert_eq!(parse_scalar(""), None);
        assert_eq!(fmt_fixed(0.5, 9), "0.500000000");
    }
}
