//! Robustness margins: for one situation field, the largest change from the situation's value
//! in the harder direction at which a controller's failure rate on fixed seeds stays at or
//! below a stated level — the nonlinear, Monte Carlo counterpart of a delay or gain margin.
//!
//! The change is searched on a grid of the field's step (`KEY:up:0.005`: the delay in whole
//! 5-ms samples): doubling from one step until the level is exceeded (bracketing), then
//! bisection to one step. Every candidate runs the same seeds (common random numbers), so the
//! rate is a step function of the change that the same seeds reproduce: at the margin the
//! rate is at or below the level, one step further it is above (unless the field's own limit or
//! the search's end came first). The interval the seeds allow is read off the points the search
//! ran: the largest change whose failure rate's 95 % Wilson interval lies wholly at or below the
//! level, and the smallest whose interval lies wholly above it.

use super::report::run_cells;
use super::scenario::{Catalogue, RunMetrics};
use super::stats::{Z95, wilson};
use crate::control::ControllerError;

/// The most grid steps a search goes out to (2²⁰ steps past the situation's value).
pub const MAX_STEPS: u64 = 1 << 20;

/// Which way a field gets harder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Up,
    Down,
}

/// A field to find a margin on: `KEY[:up|down][:STEP]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MarginField {
    pub key: String,
    pub harder: Direction,
    /// The grid step; `None`: 5 % of the situation's value (0.001 when it is 0).
    pub step: Option<f64>,
}

/// A field spec that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{0}`: expected KEY[:up|down][:STEP] with STEP a positive number")]
pub struct FieldSpecError(pub String);

impl std::str::FromStr for MarginField {
    type Err = FieldSpecError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || FieldSpecError(s.to_string());
        let mut parts = s.split(':');
        let key = parts.next().filter(|k| !k.is_empty()).ok_or_else(bad)?.to_string();
        let mut field = MarginField { key, harder: Direction::Up, step: None };
        for (i, p) in parts.enumerate() {
            match (i, p) {
                (0, "up") => field.harder = Direction::Up,
                (0, "down") => field.harder = Direction::Down,
                (_, p) if field.step.is_none() => {
                    let step = p.parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0).ok_or_else(bad)?;
                    field.step = Some(step);
                }
                _ => return Err(bad()),
            }
        }
        Ok(field)
    }
}

/// One candidate change the search ran.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Probe {
    /// The change from the situation's value (≥ 0, in the harder direction).
    pub change: f64,
    /// The field's value there.
    pub value: f64,
    pub failures: usize,
    pub seeds: usize,
}

/// A controller's margin on one field.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Margin {
    pub field: String,
    pub harder: Direction,
    pub step: f64,
    pub base: f64,
    pub level: f64,
    /// The largest change on the grid at which the failure rate is at or below the level;
    /// `None` when it is already above at the situation itself.
    pub margin: Option<f64>,
    /// The field's value at the margin.
    pub value: Option<f64>,
    /// Why the search stopped: `exceeded` (one step further fails the level), `field_limit`
    /// (one step further is a value the situation refuses, so the margin is at least this) or
    /// `search_end` (no failure within [`MAX_STEPS`] steps).
    pub stopped: &'static str,
    /// The largest change the search ran whose failure rate's 95 % interval lies at or below
    /// the level, and the smallest whose interval lies above it (`None`: no such point).
    pub surely_holds: Option<f64>,
    pub surely_fails: Option<f64>,
    /// Every point the search ran, in order of change.
    pub probes: Vec<Probe>,
}

/// Why a margin could not be searched.
#[derive(Debug, thiserror::Error)]
pub enum MarginError {
    #[error("--field {0}: not a number of the situation")]
    NoField(String),
    #[error("--field {key}: the value {base} has no 5 % step the field takes ({message}); give KEY:DIRECTION:STEP")]
    Step { key: String, base: f64, message: String },
    #[error(transparent)]
    Controller(#[from] ControllerError),
}

/// The margin of `spec` in `situation` on `field`: the failure rate judged on `seeds` against
/// `level` (a fraction).
pub fn margin<S: Catalogue>(
    scenario: &S,
    situation: &S::Situation,
    spec: &S::Spec,
    field: &MarginField,
    seeds: &[u64],
    level: f64,
) -> Result<Margin, MarginError> {
    let base = S::get(situation, &field.key).ok_or_else(|| MarginError::NoField(field.key.clone()))?;
    let step = field.step.unwrap_or(if base == 0.0 { 1e-3 } else { 0.05 * base.abs() });
    let sign = if field.harder == Direction::Up { 1.0 } else { -1.0 };
    let round = |x: f64| (x * 1e12).round() / 1e12;
    let value_at = |n: u64| round(base + sign * n as f64 * step);
    let change_at = |n: u64| round(n as f64 * step);
    let mut probes: Vec<Probe> = Vec::new();
    // The failures at n steps, or `None` where the situation refuses the value.
    let run = |n: u64, probes: &mut Vec<Probe>| -> Result<Option<usize>, MarginError> {
        let value = value_at(n);
        let mut s = situation.clone();
        if n > 0 && S::set(&mut s, &format!("{}={value}", field.key)).is_err() {
            return Ok(None);
        }
        let runs = run_cells(scenario, &[(s, None)], std::slice::from_ref(spec), seeds)?;
        let failures = runs[0].iter().filter(|m| m.failed()).count();
        probes.push(Probe { change: change_at(n), value, failures, seeds: seeds.len() });
        Ok(Some(failures))
    };
    let holds = |failures: usize| failures as f64 <= level * seeds.len() as f64 + 1e-9;
    // The first step must be one the field takes, or the step is not one it takes.
    {
        let mut s = situation.clone();
        if let (Err(e), None) = (S::set(&mut s, &format!("{}={}", field.key, value_at(1))), field.step) {
            return Err(MarginError::Step { key: field.key.clone(), base, message: e.to_string() });
        }
    }
    let finish = |margin: Option<u64>, stopped: &'static str, mut probes: Vec<Probe>| {
        probes.sort_by(|a, b| a.change.total_cmp(&b.change));
        let bounds = |p: &Probe| wilson(p.failures, p.seeds, Z95);
        let surely_holds = probes.iter().filter(|p| bounds(p).1 <= level).map(|p| p.change).reduce(f64::max);
        let surely_fails = probes.iter().filter(|p| bounds(p).0 > level).map(|p| p.change).reduce(f64::min);
        Margin {
            field: field.key.clone(),
            harder: field.harder,
            step,
            base,
            level,
            margin: margin.map(change_at),
            value: margin.map(value_at),
            stopped,
            surely_holds,
            surely_fails,
            probes,
        }
    };
    if !holds(run(0, &mut probes)?.unwrap_or(usize::MAX)) {
        return Ok(finish(None, "exceeded", probes));
    }
    // Bracketing: `lo` holds; `hi` fails the level or is refused.
    let (mut lo, mut hi, mut hi_refused) = (0u64, 1u64, false);
    loop {
        match run(hi, &mut probes)? {
            Some(f) if holds(f) => {
                lo = hi;
                if hi >= MAX_STEPS {
                    return Ok(finish(Some(lo), "search_end", probes));
                }
                hi *= 2;
            }
            Some(_) => break,
            None => {
                hi_refused = true;
                break;
            }
        }
    }
    // Bisection on the grid down to one step.
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        match run(mid, &mut probes)? {
            Some(f) if holds(f) => lo = mid,
            Some(_) => {
                hi = mid;
                hi_refused = false;
            }
            None => {
                hi = mid;
                hi_refused = true;
            }
        }
    }
    Ok(finish(Some(lo), if hi_refused { "field_limit" } else { "exceeded" }, probes))
}

/// The margins as Markdown: one row per field, one column per controller.
pub fn markdown(title: &str, controllers: &[String], fields: &[MarginField], margins: &[Vec<Margin>]) -> String {
    let mut out = format!("# {title}\n\n| field (harder) |");
    for c in controllers {
        out += &format!(" {} |", super::table::cell(c));
    }
    out += "\n|---|";
    out += &"---|".repeat(controllers.len());
    out += "\n";
    for (f, field) in fields.iter().enumerate() {
        let first = &margins[0][f];
        let dir = if field.harder == Direction::Up { "up" } else { "down" };
        out += &format!("| {} from {} ({dir}, step {}) |", field.key, first.base, first.step);
        for m in margins.iter().map(|per| &per[f]) {
            let cell = match (m.margin, m.value) {
                (Some(d), Some(v)) => {
                    let bound = if m.stopped == "exceeded" { "" } else { "≥ " };
                    let sure = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{x}"));
                    format!("{bound}{d} (→ {v}) [{}, {}]", sure(m.surely_holds), sure(m.surely_fails))
                }
                _ => "fails at the situation itself".to_string(),
            };
            out += &format!(" {cell} |");
        }
        out += "\n";
    }
    let level = margins.first().and_then(|m| m.first()).map_or(0.05, |m| m.level);
    out += &format!(
        "\nEach cell: the largest change of the field from the situation's value, in the harder \
         direction, at which the failure rate over the seeds stays at or below {:.1} % (on the \
         field's grid; `≥` where the field's own limit or the search's end came first), the \
         field's value there, and in brackets the interval the seeds allow: the largest change \
         the search ran whose 95 % Wilson interval lies at or below the level and the smallest \
         whose interval lies above it (— where none did).\n",
        100.0 * level
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_spec_names_its_key_direction_and_step() {
        let f: MarginField = "delay:up:0.005".parse().unwrap();
        assert_eq!(f, MarginField { key: "delay".into(), harder: Direction::Up, step: Some(0.005) });
        let f: MarginField = "plant.u_max:down".parse().unwrap();
        assert_eq!((f.harder, f.step), (Direction::Down, None));
        let f: MarginField = "plant.l".parse().unwrap();
        assert_eq!((f.harder, f.step), (Direction::Up, None));
        for bad in ["", ":up", "delay:left", "delay:up:0", "delay:up:x", "delay:up:0.1:0.2"] {
            assert!(bad.parse::<MarginField>().is_err(), "{bad}");
        }
    }
}
