//! The functions a model's expressions may call (a plant's derivatives, output and failure
//! condition): the engine's formula grammar ([`crate::fuzzy::function`]: numbers, names,
//! `^ * / % + -`, unary `- ! ~`, `and` / `or`, parentheses, `pi`, `e`, the functions of
//! `<cmath>` and its comparisons) plus `sign`, and what each computes. [`super::tape`] compiles
//! the expressions.

use crate::fuzzy::function::{Expr, FormulaError, parse_expr};

/// Functions a model needs beyond the engine's grammar.
pub(crate) const MODEL_FUNCTIONS: &[(&str, usize)] = &[("sign", 1)];

/// Parses a model expression.
pub(crate) fn parse(text: &str) -> Result<Expr, FormulaError> {
    parse_expr(text, MODEL_FUNCTIONS)
}

/// 1 for true, 0 for false: the grammar's truth values.
pub(crate) fn truth(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

/// Why an expression does not compile.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExprError {
    #[error(transparent)]
    Syntax(#[from] FormulaError),
    /// Names that are no symbol of the model, each once, in order of appearance.
    #[error("unknown symbol{} {}", if .0.len() == 1 { "" } else { "s" }, .0.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "))]
    Unknown(Vec<String>),
}

/// A function of one argument: its name, itself, and the same function callable from C (a
/// wrapper around the same Rust code, so both give the same bits: what the native form of a
/// model, [`super::native`], calls).
pub(crate) struct One {
    pub name: &'static str,
    pub f: fn(f64) -> f64,
    pub c: extern "C" fn(f64) -> f64,
}

/// A function of two arguments (see [`One`]).
pub(crate) struct Two {
    pub name: &'static str,
    pub f: fn(f64, f64) -> f64,
    pub c: extern "C" fn(f64, f64) -> f64,
}

/// A table entry of one argument, its C wrapper made from the same expression.
macro_rules! one {
    ($name:literal, $f:expr) => {
        One {
            name: $name,
            f: $f,
            c: {
                extern "C" fn c(x: f64) -> f64 {
                    ($f)(x)
                }
                c
            },
        }
    };
}

/// A table entry of two arguments (see [`one!`]).
macro_rules! two {
    ($name:literal, $f:expr) => {
        Two {
            name: $name,
            f: $f,
            c: {
                extern "C" fn c(x: f64, y: f64) -> f64 {
                    ($f)(x, y)
                }
                c
            },
        }
    };
}

/// `sign`: −1, 0 or 1; NaN for NaN.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else if x == 0.0 {
        0.0
    } else {
        f64::NAN
    }
}

/// The functions of one argument: those `fuzzy::function` evaluates, and `sign`.
pub(crate) static ONE: [One; 24] = [
    one!("abs", f64::abs),
    one!("fabs", f64::abs),
    one!("acos", f64::acos),
    one!("asin", f64::asin),
    one!("atan", f64::atan),
    one!("ceil", f64::ceil),
    one!("cos", f64::cos),
    one!("cosh", f64::cosh),
    one!("exp", f64::exp),
    one!("floor", f64::floor),
    one!("log", f64::ln),
    one!("log10", f64::log10),
    one!("log1p", f64::ln_1p),
    one!("expm1", f64::exp_m1),
    one!("round", f64::round),
    one!("sin", f64::sin),
    one!("sinh", f64::sinh),
    one!("sqrt", f64::sqrt),
    one!("tan", f64::tan),
    one!("tanh", f64::tanh),
    one!("acosh", f64::acosh),
    one!("asinh", f64::asinh),
    one!("atanh", f64::atanh),
    one!("sign", sign),
];

/// The functions of two arguments: `fmod` is `%` and `pow` is `^`, as the operators compute
/// them.
pub(crate) static TWO: [Two; 11] = [
    two!("atan2", f64::atan2),
    two!("pow", f64::powf),
    two!("fmod", |a: f64, b: f64| a % b),
    two!("min", f64::min),
    two!("max", f64::max),
    two!("gt", |a: f64, b: f64| truth(a > b)),
    two!("ge", |a: f64, b: f64| truth(a >= b)),
    two!("eq", |a: f64, b: f64| truth(a == b)),
    two!("neq", |a: f64, b: f64| truth(a != b)),
    two!("le", |a: f64, b: f64| truth(a <= b)),
    two!("lt", |a: f64, b: f64| truth(a < b)),
];

/// A function of the grammar by name: its index in [`ONE`] or [`TWO`].
pub(crate) enum Fun {
    One(usize),
    Two(usize),
}

/// A function of the grammar by name.
pub(crate) fn function(name: &str) -> Option<Fun> {
    if let Some(k) = ONE.iter().position(|f| f.name == name) {
        return Some(Fun::One(k));
    }
    TWO.iter().position(|f| f.name == name).map(Fun::Two)
}

/// The index of a function of two arguments (one of [`TWO`]'s names).
pub(crate) fn two(name: &str) -> usize {
    TWO.iter().position(|f| f.name == name).unwrap_or_else(|| unreachable!("`{name}` is in TWO"))
}
