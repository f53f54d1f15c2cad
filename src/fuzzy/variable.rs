//! Linguistic variables: inputs (a crisp value and its terms) and outputs (terms, the
//! aggregation that builds their fuzzy set, the defuzzifier that reads it, and what happens when
//! no rule fires).

use super::defuzz::Defuzzifier;
use super::norm::SNorm;
use super::term::Term;

/// An input variable.
#[derive(Debug, Clone, PartialEq)]
pub struct InputVariable {
    pub name: String,
    /// The name as the file spelt it, when that is no identifier (see [`names`](super::names)).
    pub original: Option<String>,
    pub description: String,
    pub enabled: bool,
    pub min: f64,
    pub max: f64,
    /// Clamp the crisp value to `[min, max]` before fuzzification.
    pub lock_range: bool,
    pub terms: Vec<Term>,
}

impl InputVariable {
    /// An enabled variable on `[min, max]` without terms.
    pub fn new(name: impl Into<String>, min: f64, max: f64) -> Self {
        InputVariable {
            name: name.into(),
            original: None,
            description: String::new(),
            enabled: true,
            min,
            max,
            lock_range: false,
            terms: Vec::new(),
        }
    }

    /// Index of the term called `name`.
    pub fn term_index(&self, name: &str) -> Option<usize> {
        self.terms.iter().position(|t| t.name == name)
    }

    /// The name as the file spelt it, else the identifier.
    pub fn label(&self) -> &str {
        self.original.as_deref().unwrap_or(&self.name)
    }
}

/// What an output variable reports when no rule fired (its fuzzy set is empty).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoRuleFired {
    /// A fixed value (fuzzylite's `default:`; NaN by default).
    Value(f64),
    /// The last value that was computed (fuzzylite's `lock-previous: true`); the given value
    /// until one was.
    HoldPrevious(f64),
    /// The middle of the variable's range.
    MidRange,
}

impl NoRuleFired {
    /// fuzzylite's `default:` value as it would be written to `.fll` / `.fis`.
    pub fn default_value(self, min: f64, max: f64) -> f64 {
        match self {
            NoRuleFired::Value(v) | NoRuleFired::HoldPrevious(v) => v,
            NoRuleFired::MidRange => 0.5 * (min + max),
        }
    }
}

/// An output variable.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputVariable {
    pub name: String,
    /// The name as the file spelt it, when that is no identifier (see [`names`](super::names)).
    pub original: Option<String>,
    pub description: String,
    pub enabled: bool,
    pub min: f64,
    pub max: f64,
    /// Clamp the defuzzified value to `[min, max]`.
    pub lock_range: bool,
    /// Aggregation of the activated terms (`None` for Takagi–Sugeno and Tsukamoto outputs).
    pub aggregation: Option<SNorm>,
    pub defuzzifier: Option<Defuzzifier>,
    pub no_rule_fired: NoRuleFired,
    pub terms: Vec<Term>,
}

impl OutputVariable {
    /// An enabled output on `[min, max]` without terms, aggregation or defuzzifier; NaN when no
    /// rule fires.
    pub fn new(name: impl Into<String>, min: f64, max: f64) -> Self {
        OutputVariable {
            name: name.into(),
            original: None,
            description: String::new(),
            enabled: true,
            min,
            max,
            lock_range: false,
            aggregation: None,
            defuzzifier: None,
            no_rule_fired: NoRuleFired::Value(f64::NAN),
            terms: Vec::new(),
        }
    }

    /// Index of the term called `name`.
    pub fn term_index(&self, name: &str) -> Option<usize> {
        self.terms.iter().position(|t| t.name == name)
    }

    /// The name as the file spelt it, else the identifier.
    pub fn label(&self) -> &str {
        self.original.as_deref().unwrap_or(&self.name)
    }
}
