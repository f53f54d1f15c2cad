//! Hedges: unary modifiers of a membership degree (`not`, `very`, `somewhat`, …). The tokens
//! are the rule-language keywords.

use super::norm::token_enum;
use super::op::is_le;

token_enum! {
    /// The closed set of hedges.
    Hedge {
        Not => "not",
        Very => "very",
        Somewhat => "somewhat",
        Extremely => "extremely",
        Seldom => "seldom",
        Any => "any",
    }
}

impl Hedge {
    /// The modified degree.
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Hedge::Not => 1.0 - x,
            Hedge::Very => x * x,
            Hedge::Somewhat => x.sqrt(),
            // fuzzylite's "extremely" is a contrast intensifier, not x³.
            Hedge::Extremely => {
                if is_le(x, 0.5) {
                    2.0 * x * x
                } else {
                    let y = 1.0 - x;
                    1.0 - 2.0 * y * y
                }
            }
            Hedge::Seldom => {
                if is_le(x, 0.5) {
                    (0.5 * x).sqrt()
                } else {
                    1.0 - (0.5 * (1.0 - x)).sqrt()
                }
            }
            Hedge::Any => 1.0,
        }
    }

    /// Applies a hedge list the way it reads: right to left (`not very A` = not(very(μ))).
    #[inline]
    pub fn apply_all(hedges: &[Hedge], x: f64) -> f64 {
        hedges.iter().rev().fold(x, |acc, h| h.apply(acc))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hedges_read_right_to_left() {
        assert_eq!(Hedge::apply_all(&[Hedge::Not, Hedge::Very], 0.5), 0.75);
        assert_eq!(Hedge::Extremely.apply(0.25), 0.125);
        assert_eq!(Hedge::Extremely.apply(0.75), 0.875);
        assert_eq!(Hedge::Any.apply(0.1), 1.0);
    }
}
