//! T-norms (conjunction, implication) and s-norms (disjunction, aggregation), as fuzzylite
//! defines them. Each enum's variant names are the `.fll` tokens.

use super::op::{is_eq, is_gt, is_lt};

macro_rules! token_enum {
    ($(#[$m:meta])* $name:ident { $($variant:ident => $token:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name { $($variant),+ }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The file-format token.
            pub fn name(self) -> &'static str {
                match self { $($name::$variant => $token),+ }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::fuzzy::SyntaxError;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s {
                    $($token => Ok($name::$variant),)+
                    _ => Err($crate::fuzzy::SyntaxError::Unknown {
                        what: stringify!($name),
                        found: s.to_string(),
                        expected: [$($token),+].join(", "),
                    }),
                }
            }
        }
    };
}

pub(crate) use token_enum;

token_enum! {
    /// Triangular norms.
    TNorm {
        Minimum => "Minimum",
        AlgebraicProduct => "AlgebraicProduct",
        BoundedDifference => "BoundedDifference",
        DrasticProduct => "DrasticProduct",
        EinsteinProduct => "EinsteinProduct",
        HamacherProduct => "HamacherProduct",
        NilpotentMinimum => "NilpotentMinimum",
    }
}

token_enum! {
    /// Triangular conorms (and fuzzylite's non-standard sums used for aggregation).
    SNorm {
        Maximum => "Maximum",
        AlgebraicSum => "AlgebraicSum",
        BoundedSum => "BoundedSum",
        DrasticSum => "DrasticSum",
        EinsteinSum => "EinsteinSum",
        HamacherSum => "HamacherSum",
        NilpotentMaximum => "NilpotentMaximum",
        NormalizedSum => "NormalizedSum",
        UnboundedSum => "UnboundedSum",
    }
}

impl TNorm {
    /// `a ⊤ b`.
    #[inline]
    pub fn compute(self, a: f64, b: f64) -> f64 {
        match self {
            TNorm::Minimum => a.min(b),
            TNorm::AlgebraicProduct => a * b,
            TNorm::BoundedDifference => 0.0f64.max(a + b - 1.0),
            TNorm::DrasticProduct => {
                if is_eq(a.max(b), 1.0) {
                    a.min(b)
                } else {
                    0.0
                }
            }
            TNorm::EinsteinProduct => (a * b) / (2.0 - (a + b - a * b)),
            TNorm::HamacherProduct => {
                if is_eq(a + b, 0.0) {
                    0.0
                } else {
                    (a * b) / (a + b - a * b)
                }
            }
            TNorm::NilpotentMinimum => {
                if is_gt(a + b, 1.0) {
                    a.min(b)
                } else {
                    0.0
                }
            }
        }
    }
}

impl SNorm {
    /// `a ⊥ b`.
    #[inline]
    pub fn compute(self, a: f64, b: f64) -> f64 {
        match self {
            SNorm::Maximum => a.max(b),
            SNorm::AlgebraicSum => a + b - a * b,
            SNorm::BoundedSum => 1.0f64.min(a + b),
            SNorm::DrasticSum => {
                if is_eq(a.min(b), 0.0) {
                    a.max(b)
                } else {
                    1.0
                }
            }
            SNorm::EinsteinSum => (a + b) / (1.0 + a * b),
            SNorm::HamacherSum => {
                if is_eq(a * b, 1.0) {
                    1.0
                } else {
                    (a + b - 2.0 * a * b) / (1.0 - a * b)
                }
            }
            SNorm::NilpotentMaximum => {
                if is_lt(a + b, 1.0) {
                    a.max(b)
                } else {
                    1.0
                }
            }
            // fuzzylite 6: the sum normalised by itself when it exceeds 1.
            SNorm::NormalizedSum => (a + b) / 1.0f64.max(a + b),
            SNorm::UnboundedSum => a + b,
        }
    }

    /// Whether the operator is a proper s-norm (result in [0, 1] for inputs in [0, 1]).
    pub fn is_bounded(self) -> bool {
        !matches!(self, SNorm::UnboundedSum)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_round_trip() {
        for t in TNorm::ALL {
            assert_eq!(t.name().parse::<TNorm>().unwrap(), *t);
        }
        for s in SNorm::ALL {
            assert_eq!(s.name().parse::<SNorm>().unwrap(), *s);
        }
        assert!("Min".parse::<TNorm>().is_err());
    }

    #[test]
    fn known_values() {
        assert_eq!(TNorm::AlgebraicProduct.compute(0.5, 0.4), 0.2);
        assert!((SNorm::AlgebraicSum.compute(0.5, 0.4) - 0.7).abs() < 1e-15);
        assert_eq!(TNorm::DrasticProduct.compute(1.0, 0.3), 0.3);
        assert_eq!(TNorm::DrasticProduct.compute(0.9, 0.3), 0.0);
        assert_eq!(SNorm::BoundedSum.compute(0.7, 0.6), 1.0);
    }
}
