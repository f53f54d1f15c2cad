//! Activation methods: which of a block's rules fire, given their activation degrees
//! (fuzzylite's `activation:`).

use std::fmt;
use std::str::FromStr;

use super::SyntaxError;
use super::op::{fmt_scalar, is_eq, is_ge, is_gt, is_le, is_lt, parse_scalar};

/// Comparison used by [`Activation::Threshold`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comparison {
    Lt,
    Le,
    Eq,
    Ne,
    Ge,
    Gt,
}

impl Comparison {
    const TOKENS: [(&'static str, Comparison); 6] = [
        ("<", Comparison::Lt),
        ("<=", Comparison::Le),
        ("==", Comparison::Eq),
        ("!=", Comparison::Ne),
        (">=", Comparison::Ge),
        (">", Comparison::Gt),
    ];

    /// The token (`>=`, …).
    pub fn token(self) -> &'static str {
        Self::TOKENS.iter().find(|(_, c)| *c == self).map(|(t, _)| *t).unwrap_or(">=")
    }

    /// `degree OP threshold` with fuzzylite's tolerant comparisons.
    pub fn holds(self, degree: f64, threshold: f64) -> bool {
        match self {
            Comparison::Lt => is_lt(degree, threshold),
            Comparison::Le => is_le(degree, threshold),
            Comparison::Eq => is_eq(degree, threshold),
            Comparison::Ne => !is_eq(degree, threshold),
            Comparison::Ge => is_ge(degree, threshold),
            Comparison::Gt => is_gt(degree, threshold),
        }
    }
}

/// How a rule block chooses the rules to fire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activation {
    /// Every rule whose degree is above fuzzylite's firing threshold.
    General,
    /// Rules whose degree satisfies `degree OP value`.
    Threshold { comparison: Comparison, value: f64 },
    /// The `n` rules of highest degree.
    Highest(usize),
    /// The `n` rules of lowest (non-zero) degree.
    Lowest(usize),
    /// The first `n` rules, in order, whose degree is at least `threshold`.
    First { n: usize, threshold: f64 },
    /// The last `n` rules whose degree is at least `threshold`.
    Last { n: usize, threshold: f64 },
    /// Every rule, its degree divided by the sum of all degrees.
    Proportional,
}

impl fmt::Display for Activation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Activation::General => f.write_str("General"),
            Activation::Threshold { comparison, value } => {
                write!(f, "Threshold {} {}", comparison.token(), fmt_scalar(value))
            }
            Activation::Highest(n) => write!(f, "Highest {n}"),
            Activation::Lowest(n) => write!(f, "Lowest {n}"),
            Activation::First { n, threshold } => write!(f, "First {n} {}", fmt_scalar(threshold)),
            Activation::Last { n, threshold } => write!(f, "Last {n} {}", fmt_scalar(threshold)),
            Activation::Proportional => f.write_str("Proportional"),
        }
    }
}

impl FromStr for Activation {
    type Err = SyntaxError;
    /// Parses `General`, `Threshold >= 0.5`, `Highest 2`, `First 1 0.0`, … (`none` is General).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split_whitespace().collect();
        let item = || format!("activation {}", parts[0]);
        let count = |i: usize| -> Result<usize, SyntaxError> {
            match parts.get(i) {
                None => Ok(1),
                Some(v) => v.parse::<usize>().map_err(|_| SyntaxError::Expected {
                    item: item(),
                    expected: "a rule count",
                    found: v.to_string(),
                }),
            }
        };
        let number = |i: usize, default: f64| -> Result<f64, SyntaxError> {
            match parts.get(i) {
                None => Ok(default),
                Some(v) => parse_scalar(v).ok_or_else(|| SyntaxError::Expected {
                    item: item(),
                    expected: "a number",
                    found: v.to_string(),
                }),
            }
        };
        let max_parts = |n: usize| -> Result<(), SyntaxError> {
            match parts.get(n) {
                Some(extra) => Err(SyntaxError::Unexpected { item: item(), found: extra.to_string() }),
                None => Ok(()),
            }
        };
        match parts.first().copied() {
            None | Some("none") | Some("General") => {
                max_parts(1)?;
                Ok(Activation::General)
            }
            Some("Proportional") => {
                max_parts(1)?;
                Ok(Activation::Proportional)
            }
            Some("Highest") => {
                max_parts(2)?;
                Ok(Activation::Highest(count(1)?))
            }
            Some("Lowest") => {
                max_parts(2)?;
                Ok(Activation::Lowest(count(1)?))
            }
            Some("First") => {
                max_parts(3)?;
                Ok(Activation::First { n: count(1)?, threshold: number(2, 0.0)? })
            }
            Some("Last") => {
                max_parts(3)?;
                Ok(Activation::Last { n: count(1)?, threshold: number(2, 0.0)? })
            }
            Some("Threshold") => {
                max_parts(3)?;
                // fuzzylite writes `Threshold >= 0.500`; a bare number means `>=`.
                let (comparison, vi) = match parts.get(1) {
                    Some(tok) => match Comparison::TOKENS.iter().find(|(t, _)| t == tok) {
                        Some((_, c)) => (*c, 2),
                        None => (Comparison::Ge, 1),
                    },
                    None => (Comparison::Ge, 1),
                };
                max_parts(vi + 1)?;
                Ok(Activation::Threshold { comparison, value: number(vi, 0.0)? })
            }
            Some(other) => Err(SyntaxError::Unknown {
                what: "activation",
                found: other.to_string(),
                expected: "General, Threshold, Highest, Lowest, First, Last, Proportional".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activation_tokens_round_trip() {
        for a in [
            Activation::General,
            Activation::Threshold { comparison: Comparison::Gt, value: 0.25 },
            Activation::Highest(2),
            Activation::Lowest(3),
            Activation::First { n: 1, threshold: 0.5 },
            Activation::Last { n: 2, threshold: 0.0 },
            Activation::Proportional,
        ] {
            assert_eq!(a.to_string().parse::<Activation>().unwrap(), a);
        }
        assert!("Highest x".parse::<Activation>().is_err());
        assert!("Sometimes".parse::<Activation>().is_err());
    }
}

/// The order in which C++'s `std::priority_queue` (libstdc++'s heap algorithms) pops the
/// `items` pushed in order, for the strict weak order `less` (the greatest first). fuzzylite's
/// Highest and Lowest activations use one, so rules of equal degree fire in its order; emulating
/// it keeps ties identical to fuzzylite. `heap` is scratch; the order is written to `order`.
pub fn priority_queue_order(
    items: &[usize],
    less: impl Fn(usize, usize) -> bool,
    heap: &mut Vec<usize>,
    order: &mut Vec<usize>,
) {
    fn sift_up(h: &mut [usize], mut hole: usize, top: usize, value: usize, less: &impl Fn(usize, usize) -> bool) {
        while hole > top {
            let parent = (hole - 1) / 2;
            if !less(h[parent], value) {
                break;
            }
            h[hole] = h[parent];
            hole = parent;
        }
        h[hole] = value;
    }
    fn adjust(h: &mut [usize], len: usize, value: usize, less: &impl Fn(usize, usize) -> bool) {
        let (top, mut hole) = (0usize, 0usize);
        let mut second = 0usize;
        while len >= 1 && second < (len - 1) / 2 {
            second = 2 * (second + 1);
            if less(h[second], h[second - 1]) {
                second -= 1;
            }
            h[hole] = h[second];
            hole = second;
        }
        if len >= 2 && len.is_multiple_of(2) && second == (len - 2) / 2 {
            second = 2 * (second + 1);
            h[hole] = h[second - 1];
            hole = second - 1;
        }
        sift_up(h, hole, top, value, less);
    }
    heap.clear();
    order.clear();
    for &x in items {
        heap.push(x);
        let last = heap.len() - 1;
        sift_up(heap, last, 0, x, &less);
    }
    while let Some(&top) = heap.first() {
        order.push(top);
        let len = heap.len();
        if len > 1 {
            let value = heap[len - 1];
            heap[len - 1] = heap[0];
            adjust(heap, len - 1, value, &less);
        }
        heap.pop();
    }
}

#[cfg(test)]
mod heap_tests {
    use super::priority_queue_order;

    #[test]
    fn pops_greatest_first() {
        let d = [0.3, 0.9, 0.5, 0.9, 0.1, 0.5];
        let (mut heap, mut order) = (Vec::new(), Vec::new());
        priority_queue_order(&[0, 1, 2, 3, 4, 5], |a, b| d[a] < d[b], &mut heap, &mut order);
        let degrees: Vec<f64> = order.iter().map(|&i| d[i]).collect();
        assert_eq!(degrees, vec![0.9, 0.9, 0.5, 0.5, 0.3, 0.1]);
        assert_eq!(order.len(), 6);
    }
}
