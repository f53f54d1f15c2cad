//! What is wrong with a piece of a knowledge base's text — an operator's or a shape's name, a
//! rule, a parameter list, an extension line — carrying the text found. The file readers
//! ([`super::format`]) put it at its line in a [`super::format::FormatError`].

use super::function::FormulaError;
use super::term::TermError;

/// A piece of KB text that did not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SyntaxError {
    /// A name outside its closed set (an operator, a shape, a defuzzifier, an activation).
    #[error("unknown {what} `{found}` (expected one of: {expected})")]
    Unknown { what: &'static str, found: String, expected: String },
    /// A name outside a format's own closed set (`unknown t-norm `x` (expected min, …)`).
    #[error("unknown {what} `{found}` (expected {expected})")]
    NotOneOf { what: &'static str, found: String, expected: &'static str },
    /// A name the format does not support.
    #[error("unsupported {what} `{found}` (expected {expected})")]
    Unsupported { what: &'static str, found: String, expected: &'static str },
    /// A name unknown where it stands (`unknown variable `x` in antecedent`).
    #[error("unknown {what} `{found}` {place}")]
    UnknownHere { what: &'static str, found: String, place: String },
    /// A section's key or a file's section outside the set (`qfi extension: unknown section`).
    #[error("{item}: unknown {what} `{found}`")]
    UnknownIn { item: String, what: &'static str, found: String },
    /// A value of the wrong kind: `ITEM: expected EXPECTED, found `FOUND``.
    #[error("{item}: expected {expected}, found `{found}`")]
    Expected { item: String, expected: &'static str, found: String },
    /// `WHAT, found `FOUND`` (`rule must start with `if`, found …`).
    #[error("{what}, found `{found}`")]
    Found { what: String, found: String },
    /// A JSON string of the wrong kind: `expected EXPECTED, found "FOUND"`.
    #[error("expected {expected}, found \"{found}\"")]
    ExpectedJson { expected: &'static str, found: String },
    /// A token left over: `ITEM: unexpected `FOUND``.
    #[error("{item}: unexpected `{found}`")]
    Unexpected { item: String, found: String },
    /// A token where none belongs: `unexpected `FOUND` PLACE`.
    #[error("unexpected `{found}` {place}")]
    UnexpectedHere { found: String, place: &'static str },
    /// Something missing: `expected WHAT`.
    #[error("expected {0}")]
    Missing(String),
    /// A count that does not match: `ITEM: expected N WHAT, found M`.
    #[error("{item}: expected {expected} {what}, found {found}")]
    Count { item: &'static str, expected: usize, what: &'static str, found: usize },
    /// Too few parameters for a membership function.
    #[error("{item} needs {needs} parameters, found {found}")]
    Parameters { item: String, needs: usize, found: usize },
    /// A `.fis` term index beyond the variable's terms.
    #[error("rule: {side} `{variable}` has {terms} terms, found index {index}")]
    TermIndex { side: &'static str, variable: String, terms: usize, index: usize },
    /// A `.fis` hedge code outside the table.
    #[error("unknown hedge code .{code:02} in `{value}` (expected .05, .2, .3, .4, .01 or .99)")]
    HedgeCode { code: i64, value: f64 },
    /// A `.fis` output index with a hedge code that has no meaning in a consequent: `any`
    /// (`.99`) anywhere, or a NOT (negative index) of a Sugeno output under MATLAB's semantics,
    /// which MATLAB refuses too.
    #[error("rule: output index `{index}` of `{output}`: {why}")]
    ConsequentHedge { index: f64, output: String, why: &'static str },
    /// Hedges the `.fis` format has no code for (as the rule lists them: `[Very, Seldom]`).
    #[error("hedges {0} have no .fis code")]
    NoFisCode(String),
    /// Past one of [`crate::limits`]: `WHAT: FOUND, over the limit of MAX`.
    #[error("{what}: {found}, over the limit of {max}")]
    Limit { what: &'static str, found: usize, max: usize },
    /// A structural problem of a fixed description (`empty rule`, `rule has no `then``).
    #[error("{0}")]
    Malformed(&'static str),
    #[error(transparent)]
    Term(#[from] TermError),
    #[error(transparent)]
    Formula(#[from] FormulaError),
    /// The same problem, inside a named part (`term small: …`, `engine.outputs[0].defuzzifier: …`).
    #[error("{place}: {source}")]
    In { place: String, source: Box<SyntaxError> },
}

impl SyntaxError {
    /// This error inside `place`.
    pub fn at(self, place: impl Into<String>) -> SyntaxError {
        SyntaxError::In { place: place.into(), source: Box::new(self) }
    }
}
