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

/// A function of the grammar: of one argument or of two.
pub(crate) enum Fun {
    One(fn(f64) -> f64),
    Two(fn(f64, f64) -> f64),
}

/// A function of the grammar by name: the operations `fuzzy::function` evaluates, and `sign`
/// (−1, 0 or 1; NaN for NaN).
pub(crate) fn function(name: &str) -> Option<Fun> {
    use Fun::{One, Two};
    Some(match name {
        "abs" | "fabs" => One(f64::abs),
        "acos" => One(f64::acos),
        "asin" => One(f64::asin),
        "atan" => One(f64::atan),
        "ceil" => One(f64::ceil),
        "cos" => One(f64::cos),
        "cosh" => One(f64::cosh),
        "exp" => One(f64::exp),
        "floor" => One(f64::floor),
        "log" => One(f64::ln),
        "log10" => One(f64::log10),
        "log1p" => One(f64::ln_1p),
        "expm1" => One(f64::exp_m1),
        "round" => One(f64::round),
        "sin" => One(f64::sin),
        "sinh" => One(f64::sinh),
        "sqrt" => One(f64::sqrt),
        "tan" => One(f64::tan),
        "tanh" => One(f64::tanh),
        "acosh" => One(f64::acosh),
        "asinh" => One(f64::asinh),
        "atanh" => One(f64::atanh),
        "sign" => One(|x| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else if x == 0.0 {
                0.0
            } else {
                f64::NAN
            }
        }),
        "atan2" => Two(f64::atan2),
        "pow" => Two(f64::powf),
        "fmod" => Two(|a, b| a % b),
        "min" => Two(f64::min),
        "max" => Two(f64::max),
        "gt" => Two(|a, b| truth(a > b)),
        "ge" => Two(|a, b| truth(a >= b)),
        "eq" => Two(|a, b| truth(a == b)),
        "neq" => Two(|a, b| truth(a != b)),
        "le" => Two(|a, b| truth(a <= b)),
        "lt" => Two(|a, b| truth(a < b)),
        _ => return None,
    })
}
