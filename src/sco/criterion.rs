//! Design criteria: weighted sums of run metrics, written `ise+ise_dtheta`,
//! `iae+iae_dtheta`, `ise+0.01*control_effort`, …, minimised. The paper's thermodynamic
//! criterion adds the controller's entropy production, `ise+2e-4*entropy_controller`.
//!
//! A design judges a candidate over situations × noise seeds (and design variants); by default
//! the criterion is averaged over them. For a design that must hold in its worst cases,
//! `worst(EXPR)` takes the largest penalised value and `cvar(A, EXPR)` the mean of the worst
//! fraction A of them (the conditional value at risk: `cvar(0.2, ise)` averages the worst 20 %).
//! A criterion is parsed once, against the metric names of its scenario's runs
//! ([`RunMetrics::TERMS`]: the cart-pole's by default, the manipulator's for
//! `Criterion<ManipulatorMetrics>`); an unknown name is refused then.

use std::fmt;
use std::marker::PhantomData;
use std::str::FromStr;

use crate::sim::BalanceMetrics;
use crate::sim::scenario::RunMetrics;

/// `Σ wᵢ·metricᵢ` over the metrics `M` names, parsed once: each term is a weight and an index
/// into `M::TERMS`.
pub struct Criterion<M: RunMetrics = BalanceMetrics> {
    terms: Vec<(f64, usize)>,
    aggregate: Aggregate,
    text: String,
    metrics: PhantomData<fn(&M)>,
}

/// How a design combines a candidate's penalised values over its runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aggregate {
    /// Their mean (the default).
    Mean,
    /// The largest.
    Worst,
    /// The mean of the largest fraction `alpha` (at least one run), alpha in (0, 1].
    Cvar(f64),
}

impl Aggregate {
    /// Combines `scores` (in run order; reordered by the tail aggregates).
    pub fn combine(self, scores: &mut [f64]) -> f64 {
        if scores.is_empty() {
            return 0.0;
        }
        match self {
            // Summed in run order, as the mean always was.
            Aggregate::Mean => scores.iter().sum::<f64>() / scores.len() as f64,
            Aggregate::Worst => scores.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Aggregate::Cvar(alpha) => {
                scores.sort_by(|a, b| b.total_cmp(a));
                let k = ((alpha * scores.len() as f64).ceil() as usize).clamp(1, scores.len());
                scores[..k].iter().sum::<f64>() / k as f64
            }
        }
    }
}

impl<M: RunMetrics> Criterion<M> {
    /// The value for a run that did not fail.
    pub fn value(&self, m: &M) -> f64 {
        self.terms.iter().map(|&(w, i)| w * m.term(i)).sum()
    }

    /// How the design combines the penalised values of a candidate's runs.
    pub fn aggregate(&self) -> Aggregate {
        self.aggregate
    }

    /// The terms as (weight, metric name).
    pub fn terms(&self) -> impl Iterator<Item = (f64, &'static str)> + '_ {
        self.terms.iter().map(|&(w, i)| (w, M::TERMS[i]))
    }

    /// The value with failures penalised: a run that fails at `t_end` of a `duration`-second
    /// run, or whose value is not finite, scores 1000 plus 1000 for each second it did not
    /// survive, above any run that did.
    pub fn penalised(&self, m: &M, duration: f64) -> f64 {
        let penalty = || 1e3 + 1e3 * (duration - m.t_end()).max(0.0);
        if m.failed() {
            return penalty();
        }
        let v = self.value(m);
        if v.is_finite() { v } else { penalty() }
    }
}

impl<M: RunMetrics> Clone for Criterion<M> {
    fn clone(&self) -> Self {
        Criterion {
            terms: self.terms.clone(),
            aggregate: self.aggregate,
            text: self.text.clone(),
            metrics: PhantomData,
        }
    }
}

impl<M: RunMetrics> PartialEq for Criterion<M> {
    fn eq(&self, other: &Self) -> bool {
        self.terms == other.terms && self.aggregate == other.aggregate && self.text == other.text
    }
}

impl<M: RunMetrics> fmt::Debug for Criterion<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Criterion")
            .field("terms", &self.terms().collect::<Vec<_>>())
            .field("aggregate", &self.aggregate)
            .finish()
    }
}

/// A criterion that did not parse, with its text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CriterionError {
    #[error("criterion `{criterion}`: bad weight `{weight}`")]
    Weight { criterion: String, weight: String },
    #[error("criterion `{criterion}`: unknown term `{term}` (expected a sum of {})", .terms.join(", "))]
    Term { criterion: String, term: String, terms: Vec<&'static str> },
    #[error("criterion `{0}`: weights must be finite")]
    NotFinite(String),
    /// A weight of zero, below zero or too small to be a normal number (`0*ise`, `1e-400*ise`,
    /// `-1*ise`): the GA would "optimise" to 0 or maximise the metric.
    #[error(
        "criterion `{criterion}`: weight `{weight}` must be a positive normal number (leave out a term not to count it; a design minimises every term)"
    )]
    NotPositive { criterion: String, weight: String },
    #[error("criterion `{0}`: expected worst(EXPR) or cvar(A, EXPR) with A in (0, 1]")]
    Aggregate(String),
}

/// Parses `w₁*name₁+name₂+…` over `names`: each term's weight (1 when omitted) and index.
fn parse_terms(s: &str, names: &[&'static str]) -> Result<Vec<(f64, usize)>, CriterionError> {
    let mut terms = Vec::new();
    for part in split_terms(s) {
        let part = part.trim();
        let (w, name) = match part.split_once('*') {
            Some((w, n)) => (
                w.trim()
                    .parse::<f64>()
                    .map_err(|_| CriterionError::Weight { criterion: s.into(), weight: w.into() })?,
                n.trim(),
            ),
            None => (1.0, part),
        };
        let Some(i) = names.iter().position(|t| *t == name) else {
            return Err(CriterionError::Term { criterion: s.into(), term: name.into(), terms: names.to_vec() });
        };
        if !w.is_finite() {
            return Err(CriterionError::NotFinite(s.into()));
        }
        if !(w.is_normal() && w > 0.0) {
            let weight = part.split_once('*').map_or("1", |(w, _)| w).trim().to_string();
            return Err(CriterionError::NotPositive { criterion: s.into(), weight });
        }
        terms.push((w, i));
    }
    Ok(terms)
}

/// Splits `a+b+…` at its `+` signs, except the exponent sign of a weight (`1e+3*ise`).
fn split_terms(s: &str) -> Vec<&str> {
    let bytes = s.as_bytes();
    let mut parts = Vec::new();
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b != b'+' {
            continue;
        }
        let term = s[start..i].trim_start();
        let exponent = i >= 2
            && matches!(bytes[i - 1], b'e' | b'E')
            && (bytes[i - 2].is_ascii_digit() || bytes[i - 2] == b'.')
            && !term.contains('*')
            && term.starts_with(|c: char| c.is_ascii_digit() || c == '.' || c == '-');
        if !exponent {
            parts.push(&s[start..i]);
            start = i + 1;
        }
    }
    parts.push(&s[start..]);
    parts
}

impl<M: RunMetrics> FromStr for Criterion<M> {
    type Err = CriterionError;
    fn from_str(s: &str) -> Result<Self, CriterionError> {
        let t = s.trim();
        let bad = || CriterionError::Aggregate(s.to_string());
        let (aggregate, expr) = if let Some(inner) = t.strip_prefix("worst(") {
            (Aggregate::Worst, inner.strip_suffix(')').ok_or_else(bad)?)
        } else if let Some(inner) = t.strip_prefix("cvar(") {
            let inner = inner.strip_suffix(')').ok_or_else(bad)?;
            let (alpha, expr) = inner.split_once(',').ok_or_else(bad)?;
            let alpha: f64 = alpha.trim().parse().map_err(|_| bad())?;
            if !(alpha > 0.0 && alpha <= 1.0) {
                return Err(bad());
            }
            (Aggregate::Cvar(alpha), expr)
        } else if t.contains('(') || t.contains(')') {
            return Err(bad());
        } else {
            (Aggregate::Mean, s)
        };
        Ok(Criterion { terms: parse_terms(expr, M::TERMS)?, aggregate, text: s.to_string(), metrics: PhantomData })
    }
}

impl<M: RunMetrics> fmt::Display for Criterion<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

#[cfg(test)]
mod tests {
    use super::Aggregate;

    #[test]
    fn the_tail_aggregates_take_the_worst_runs() {
        let runs = [3.0, 1.0, 4.0, 1.0, 5.0];
        let of = |a: Aggregate| a.combine(&mut runs.to_vec());
        assert_eq!(of(Aggregate::Mean), 14.0 / 5.0);
        assert_eq!(of(Aggregate::Worst), 5.0);
        // The worst 40 % of five runs: two of them.
        assert_eq!(of(Aggregate::Cvar(0.4)), 4.5);
        // At least one run; all of them at 1.
        assert_eq!(of(Aggregate::Cvar(0.01)), 5.0);
        assert_eq!(of(Aggregate::Cvar(1.0)), of(Aggregate::Mean));
    }

    #[test]
    fn a_criterion_names_its_aggregate() {
        let c: super::Criterion = "worst(ise+0.01*control_effort)".parse().unwrap();
        assert_eq!(c.aggregate(), Aggregate::Worst);
        assert_eq!(c.terms().collect::<Vec<_>>(), vec![(1.0, "ise"), (0.01, "control_effort")]);
        assert_eq!(c.to_string(), "worst(ise+0.01*control_effort)");
        let c: super::Criterion = "cvar(0.2, ise)".parse().unwrap();
        assert_eq!(c.aggregate(), Aggregate::Cvar(0.2));
        assert_eq!("ise".parse::<super::Criterion>().unwrap().aggregate(), Aggregate::Mean);
        for bad in ["cvar(0, ise)", "cvar(1.5, ise)", "cvar(ise)", "worst(ise", "mean(ise)", "worst(isee)"] {
            assert!(bad.parse::<super::Criterion>().is_err(), "{bad}");
        }
    }

    use super::*;

    #[test]
    fn weighted_sums_parse_once() {
        let c: Criterion = "ise+2e-4*entropy_controller".parse().unwrap();
        assert_eq!(c.terms().collect::<Vec<_>>(), vec![(1.0, "ise"), (2e-4, "entropy_controller")]);
        let c: Criterion = "1e+3*iae + control_effort".parse().unwrap();
        assert_eq!(c.terms().collect::<Vec<_>>(), vec![(1e3, "iae"), (1.0, "control_effort")]);
        let m = BalanceMetrics { ise: 2.0, entropy_controller: 100.0, ..BalanceMetrics::default() };
        let c: Criterion = "ise+0.5*entropy_controller".parse().unwrap();
        assert_eq!(c.value(&m), 52.0);
    }

    #[test]
    fn unknown_metrics_and_bad_weights_are_refused() {
        for bad in ["ise+nosuch", "", "ise+", "x*ise", "inf*ise", "ise_sum"] {
            assert!(bad.parse::<Criterion>().is_err(), "{bad}");
        }
        let e = "ise+entropy".parse::<Criterion>().unwrap_err().to_string();
        assert!(e.contains("unknown term `entropy`") && !e.contains('\n'), "{e}");
    }
}
