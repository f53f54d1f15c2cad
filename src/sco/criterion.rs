//! Design criteria: weighted sums of run metrics, written `ise+ise_dtheta`,
//! `iae+iae_dtheta`, `ise+0.01*control_effort`, …, minimised.

use std::fmt;
use std::str::FromStr;

use crate::sim::Metrics;

/// The metrics a criterion may combine.
pub const TERMS: [&str; 7] =
    ["ise", "iae", "ise_dtheta", "iae_dtheta", "control_effort", "entropy_plant", "entropy_controller"];

/// `Σ wᵢ·metricᵢ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    terms: Vec<(f64, String)>,
    text: String,
}

impl Criterion {
    /// The value for a run that did not fail.
    pub fn value(&self, m: &Metrics) -> f64 {
        self.terms
            .iter()
            .map(|(w, name)| {
                w * match name.as_str() {
                    "ise" => m.ise,
                    "iae" => m.iae,
                    "ise_dtheta" => m.ise_dtheta,
                    "iae_dtheta" => m.iae_dtheta,
                    "control_effort" => m.control_effort,
                    "entropy_plant" => m.entropy_plant,
                    _ => m.entropy_controller,
                }
            })
            .sum()
    }

    /// The value with failures penalised: a run that fails at `t_end` of a `duration`-second
    /// run scores 1000 plus 1000 for each second it did not survive, above any run that did.
    pub fn penalised(&self, m: &Metrics, duration: f64) -> f64 {
        if m.failed { 1e3 + 1e3 * (duration - m.t_end).max(0.0) } else { self.value(m) }
    }
}

/// Parses `w₁*name₁+name₂+…` over `names`: each term's weight (1 when omitted) and index.
pub fn parse_terms(s: &str, names: &[&str]) -> Result<Vec<(f64, usize)>, String> {
    let mut terms = Vec::new();
    for part in s.split('+') {
        let part = part.trim();
        let (w, name) = match part.split_once('*') {
            Some((w, n)) => {
                (w.trim().parse::<f64>().map_err(|_| format!("criterion `{s}`: bad weight `{w}`"))?, n.trim())
            }
            None => (1.0, part),
        };
        let Some(i) = names.iter().position(|t| *t == name) else {
            return Err(format!("criterion `{s}`: unknown term `{name}` (expected a sum of {})", names.join(", ")));
        };
        if !w.is_finite() {
            return Err(format!("criterion `{s}`: weights must be finite"));
        }
        terms.push((w, i));
    }
    Ok(terms)
}

impl FromStr for Criterion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let terms = parse_terms(s, &TERMS)?.into_iter().map(|(w, i)| (w, TERMS[i].to_string())).collect();
        Ok(Criterion { terms, text: s.to_string() })
    }
}

impl fmt::Display for Criterion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}
