//! Monte Carlo reports: situations × controllers × seeds (optionally swept over one situation
//! field), run in parallel, each run seeded on its own so the table does not depend on the
//! number of threads. The driver ([`run_report`], [`run_cells`]) serves every
//! [`Scenario`]; the cart-pole's row ([`Row`], [`markdown`]) is here, the manipulator's in
//! [`super::arm`].

use rayon::prelude::*;
use serde::Serialize;

use super::metrics::Metrics;
use super::run::{RunOutput, simulate_cartpole, simulate_cartpole_metrics, simulate_spec};
use super::scenario::{Cell, RunMetrics, Scenario, Swept};
use super::situation::{SetError, Situation};
use super::stats::{Comparison, Z95, mean_ci95, mean_sd, wilson};
use crate::control::{Controller, ControllerError, ControllerSpec, GainSchedule, Gains, PidController};
use crate::plant::CartPoleModel;

/// One (situation, controller[, sweep value]) row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub situation: String,
    pub controller: String,
    /// The swept field and its value, when sweeping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<(String, f64)>,
    pub seeds: usize,
    pub failures: usize,
    /// The failure rate's 95 % Wilson score interval.
    pub failure_ci95: [f64; 2],
    pub settled: usize,
    /// Means and standard deviations over the runs that did not fail (NaN when all failed),
    /// with the 95 % interval of each mean (Student's t; NaN below two runs).
    pub ise_mean: f64,
    pub ise_sd: f64,
    pub ise_ci95: [f64; 2],
    pub iae_mean: f64,
    pub iae_sd: f64,
    pub iae_ci95: [f64; 2],
    pub max_abs_theta_deg_mean: f64,
    pub entropy_plant_mean: f64,
    pub entropy_controller_mean: f64,
    pub control_effort_mean: f64,
    /// Diagnostics, means over all runs: per FC the fraction of samples where no rule fired;
    /// the fraction with the command at its limit; the applied gains' time means and
    /// within-run standard deviations; for QFI the fraction of qubits at p = 0 or 1.
    pub no_rule_fraction_mean: Vec<f64>,
    pub saturation_fraction_mean: f64,
    pub gain_mean: Option<Gains>,
    pub gain_sd_mean: Option<Gains>,
    pub qubit_bound_fraction_mean: Option<f64>,
    /// The comparison with `--reference` (absent on the reference's own rows).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Comparison>,
}

/// Summarises the runs of one cell.
pub fn summarise(situation: &str, controller: &str, sweep: Option<(String, f64)>, runs: &[Metrics]) -> Row {
    let ok: Vec<&Metrics> = runs.iter().filter(|m| !m.failed).collect();
    let col = |f: fn(&Metrics) -> f64| -> Vec<f64> { ok.iter().map(|m| f(m)).collect() };
    let (ise, iae) = (col(|m| m.ise), col(|m| m.iae));
    let (ise_mean, ise_sd) = mean_sd(&ise);
    let (iae_mean, iae_sd) = mean_sd(&iae);
    let failures = runs.len() - ok.len();
    let pair = |(a, b): (f64, f64)| [a, b];
    let all = |f: &dyn Fn(&Metrics) -> f64| -> f64 { mean_sd(&runs.iter().map(f).collect::<Vec<_>>()).0 };
    let fcs = runs.iter().map(|m| m.no_rule_fraction.len()).max().unwrap_or(0);
    let gains = |f: fn(&Metrics) -> Option<Gains>| -> Option<Gains> {
        let v: Vec<Gains> = runs.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| {
            let m = |g: fn(&Gains) -> f64| mean_sd(&v.iter().map(g).collect::<Vec<_>>()).0;
            Gains { kp: m(|g| g.kp), kd: m(|g| g.kd), ki: m(|g| g.ki) }
        })
    };
    let qubits: Vec<f64> = runs.iter().filter_map(|m| m.qubit_bound_fraction).collect();
    Row {
        situation: situation.to_string(),
        controller: controller.to_string(),
        sweep,
        seeds: runs.len(),
        failures,
        failure_ci95: pair(wilson(failures, runs.len(), Z95)),
        settled: runs.iter().filter(|m| m.settled).count(),
        ise_mean,
        ise_sd,
        ise_ci95: pair(mean_ci95(&ise)),
        iae_mean,
        iae_sd,
        iae_ci95: pair(mean_ci95(&iae)),
        max_abs_theta_deg_mean: mean_sd(&col(|m| m.max_abs_theta_deg)).0,
        entropy_plant_mean: mean_sd(&col(|m| m.entropy_plant)).0,
        entropy_controller_mean: mean_sd(&col(|m| m.entropy_controller)).0,
        control_effort_mean: mean_sd(&col(|m| m.control_effort)).0,
        no_rule_fraction_mean: (0..fcs)
            .map(|i| all(&|m: &Metrics| m.no_rule_fraction.get(i).copied().unwrap_or(f64::NAN)))
            .collect(),
        saturation_fraction_mean: all(&|m: &Metrics| m.saturation_fraction),
        gain_mean: gains(|m| m.gain_mean),
        gain_sd_mean: gains(|m| m.gain_sd),
        qubit_bound_fraction_mean: (!qubits.is_empty()).then(|| mean_sd(&qubits).0),
        reference: None,
    }
}

/// One situation field swept over a range: `KEY=START:END:STEP` (`delay=0:0.05:0.005`).
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub key: String,
    /// START, START + STEP, … up to END, each rounded to 10⁻¹² (so that e.g. 0.035 is a whole
    /// number of samples).
    pub values: Vec<f64>,
}

impl Sweep {
    /// The most values a sweep may have.
    pub const MAX_VALUES: usize = 10_000;

    /// The situation at every value of the sweep, each with the key and value it was set to.
    pub fn apply(&self, base: &Situation) -> Result<Vec<Swept<Situation>>, SetError> {
        self.values
            .iter()
            .map(|v| {
                let mut s = base.clone();
                s.set(&format!("{}={v}", self.key))?;
                Ok((s, Some((self.key.clone(), *v))))
            })
            .collect()
    }
}

/// A sweep that did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SweepError {
    #[error("`{0}`: expected KEY=START:END:STEP with STEP > 0")]
    Syntax(String),
    #[error("`{spec}`: {values} values is too many")]
    TooMany { spec: String, values: usize },
}

impl std::str::FromStr for Sweep {
    type Err = SweepError;

    fn from_str(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Syntax(s.to_string());
        let (key, range) = s.split_once('=').ok_or_else(bad)?;
        let parts: Vec<f64> =
            range.split(':').map(|p| p.parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let [a, b, step] = parts[..] else { return Err(bad()) };
        if !(step > 0.0 && a.is_finite() && b.is_finite() && b >= a) {
            return Err(bad());
        }
        let n = ((b - a) / step + 1e-9).floor() as usize;
        if n > Self::MAX_VALUES {
            return Err(SweepError::TooMany { spec: s.to_string(), values: n });
        }
        let values = (0..=n).map(|k| ((a + k as f64 * step) * 1e12).round() / 1e12).collect();
        Ok(Sweep { key: key.to_string(), values })
    }
}

/// Runs every situation × controller × seed (in parallel, each run seeded on its own) and
/// returns each cell's runs, in seed order: `cells[i * controllers.len() + j]` is situation `i`
/// under controller `j`.
pub fn run_cells<S: Scenario>(
    scenario: &S,
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    seeds: &[u64],
) -> Result<Vec<Vec<S::Metrics>>, ControllerError> {
    run_cells_observed(scenario, situations, controllers, seeds, &|| {})
}

/// [`run_cells`], calling `done` after each run (a progress bar).
pub fn run_cells_observed<S: Scenario>(
    scenario: &S,
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    seeds: &[u64],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<S::Metrics>>, ControllerError> {
    let cells = situations.len() * controllers.len();
    let jobs: Vec<usize> = (0..cells * seeds.len()).collect();
    let mut runs = run_jobs(scenario, situations, controllers, seeds, &jobs, done)?.into_iter();
    Ok((0..cells).map(|_| runs.by_ref().take(seeds.len()).collect()).collect())
}

/// Runs the given jobs (in parallel, each seeded on its own): job `j` is situation × controller
/// cell `j / seeds.len()` (numbered as in [`run_cells`]) on seed `seeds[j % seeds.len()]`. A
/// sharded report runs every N-th job of the whole list. `done` is called after each run (a
/// progress bar).
pub fn run_jobs<S: Scenario>(
    scenario: &S,
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    seeds: &[u64],
    jobs: &[usize],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<S::Metrics>, ControllerError> {
    jobs.par_iter()
        .map(|&j| {
            let (i, seed) = (j / seeds.len(), seeds[j % seeds.len()]);
            let (s, c) = (&situations[i / controllers.len()].0, &controllers[i % controllers.len()]);
            let m = scenario.run(s, c, seed);
            done();
            m
        })
        .collect()
}

/// Runs every situation × controller × seed (in parallel) and summarises each cell; with a
/// reference (an index into `controllers`), every other row is compared with the reference's
/// row of the same situation.
pub fn run_report<S: Scenario>(
    scenario: &S,
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    seeds: &[u64],
    reference: Option<usize>,
) -> Result<Vec<S::Row>, ControllerError> {
    run_report_observed(scenario, situations, controllers, seeds, reference, &|| {})
}

/// [`run_report`], calling `done` after each run (a progress bar).
pub fn run_report_observed<S: Scenario>(
    scenario: &S,
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    seeds: &[u64],
    reference: Option<usize>,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<S::Row>, ControllerError> {
    let cells = run_cells_observed(scenario, situations, controllers, seeds, done)?;
    Ok(summarise_cells::<S>(situations, controllers, &cells, reference))
}

/// Each cell's row from its runs (in seed order, numbered as in [`run_cells`]), compared with
/// the reference's row of the same situation when there is a reference.
pub fn summarise_cells<S: Scenario>(
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    cells: &[Vec<S::Metrics>],
    reference: Option<usize>,
) -> Vec<S::Row> {
    let n = controllers.len();
    let pick = |r: &[S::Metrics]| -> Vec<(bool, f64)> { r.iter().map(|m| (m.failed(), S::compared(m))).collect() };
    cells
        .iter()
        .enumerate()
        .map(|(i, runs)| {
            let ((situation, sweep), spec) = (&situations[i / n], &controllers[i % n]);
            let comparison = reference.filter(|&r| r != i % n).map(|r| {
                Comparison::of(&pick(runs), &pick(&cells[i - i % n + r]), &S::label(&controllers[r]), S::COMPARED)
            });
            S::summarise(Cell { situation, sweep: sweep.as_ref(), spec }, runs, comparison)
        })
        .collect()
}

/// The cart-pole (in either form) and the wheeled robot: every run with one plant model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleLoop {
    pub model: CartPoleModel,
}

impl Scenario for CartPoleLoop {
    type Situation = Situation;
    type Spec = ControllerSpec;
    type Metrics = Metrics;
    type Row = Row;
    const COMPARED: &'static str = "ise";

    fn compared(m: &Metrics) -> f64 {
        m.ise
    }

    fn situation_name(s: &Situation) -> &str {
        &s.name
    }

    fn label(spec: &ControllerSpec) -> String {
        spec.label()
    }

    fn run(&self, s: &Situation, spec: &ControllerSpec, seed: u64) -> Result<Metrics, ControllerError> {
        Ok(simulate_spec(s, self.model, spec, seed, false)?.metrics)
    }

    fn summarise(cell: Cell<'_, Self>, runs: &[Metrics], reference: Option<Comparison>) -> Row {
        let mut row = summarise(&cell.situation.name, &cell.spec.label(), cell.sweep.cloned(), runs);
        row.reference = reference;
        row
    }

    fn markdown(rows: &[Row]) -> String {
        markdown(rows)
    }

    fn joints(_: &Situation) -> usize {
        1
    }

    fn duration(s: &Situation) -> f64 {
        s.duration
    }

    fn sample_period(s: &Situation) -> f64 {
        s.ts
    }

    fn run_controller(&self, s: &Situation, controller: &mut dyn Controller, seed: u64) -> Metrics {
        simulate_cartpole_metrics(s, self.model, controller, seed)
    }

    fn run_recorded(&self, s: &Situation, controller: &mut dyn Controller, seed: u64) -> RunOutput {
        simulate_cartpole(s, self.model, controller, seed, true)
    }

    fn pid<'c, G: GainSchedule + 'c>(s: &Situation, schedules: Vec<G>) -> Box<dyn Controller + 'c> {
        let Some(g) = schedules.into_iter().next() else { unreachable!("the cart-pole has one PID") };
        Box::new(PidController::new(g, s.ts, s.plant.u_max()))
    }
}

/// A mean with its interval, `d` decimals; `—` for NaN.
pub(super) fn ci(mean: f64, ci: [f64; 2], d: usize) -> String {
    if mean.is_nan() {
        "—".into()
    } else if ci[0].is_nan() {
        format!("{mean:.d$}")
    } else {
        format!("{mean:.d$} [{:.d$}, {:.d$}]", ci[0], ci[1])
    }
}

pub(super) fn num(x: f64, decimals: usize) -> String {
    if x.is_nan() { "—".into() } else { format!("{x:.decimals$}") }
}

pub(super) fn percent(x: f64) -> String {
    if x.is_nan() { "—".into() } else { format!("{:.1} %", 100.0 * x) }
}

pub(super) fn p_value(p: f64) -> String {
    if p < 0.001 { "p < 0.001".into() } else { format!("p = {p:.3}") }
}

/// The comparison column: each test's verdict with its p-value.
fn versus(r: &Row, has_reference: bool) -> String {
    let Some(c) = &r.reference else {
        return if has_reference { "reference".into() } else { String::new() };
    };
    let mut s = format!("failures: {} ({})", c.failures.verdict.as_str(), p_value(c.failures.p));
    match &c.on_metric {
        Some(t) => s.push_str(&format!("; ISE: {} ({}, {} runs)", t.verdict.as_str(), p_value(t.p), t.runs)),
        None => s.push_str("; ISE: no seed both kept up"),
    }
    s
}

/// The report as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let sweep = rows.iter().find_map(|r| r.sweep.as_ref().map(|(k, _)| k.clone()));
    let reference = rows.iter().find_map(|r| r.reference.as_ref().map(|c| c.controller.clone()));
    let mut s = String::new();
    if let Some(k) = &sweep {
        s.push_str(&format!("| {k} "));
    }
    s.push_str("| situation | controller | failures | failure rate [95 % CI] | settled | ISE (rad²·s) [95 % CI] | IAE (rad·s) [95 % CI] | max \\|θ\\| (°) | entropy plant | entropy controller | effort (N²·s) | no rule fired | saturated | kp sd / mean | qubits at 0 or 1 |");
    if let Some(r) = &reference {
        s.push_str(&format!(" vs {r} |"));
    }
    s.push('\n');
    if sweep.is_some() {
        s.push_str("|---");
    }
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    if reference.is_some() {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        if let Some((_, v)) = &r.sweep {
            s.push_str(&format!("| {v} "));
        }
        let no_rule = if r.no_rule_fraction_mean.is_empty() {
            "—".to_string()
        } else {
            r.no_rule_fraction_mean.iter().map(|&f| percent(f)).collect::<Vec<_>>().join(", ")
        };
        let kp_cv = match (r.gain_mean, r.gain_sd_mean) {
            (Some(m), Some(sd)) if m.kp != 0.0 => percent(sd.kp / m.kp.abs()),
            _ => "—".into(),
        };
        s.push_str(&format!(
            "| {} | {} | {}/{} | {}–{} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.situation,
            r.controller,
            r.failures,
            r.seeds,
            percent(r.failure_ci95[0]),
            percent(r.failure_ci95[1]),
            r.settled,
            r.seeds,
            ci(r.ise_mean, r.ise_ci95, 5),
            ci(r.iae_mean, r.iae_ci95, 5),
            num(r.max_abs_theta_deg_mean, 2),
            num(r.entropy_plant_mean, 4),
            num(r.entropy_controller_mean, 4),
            num(r.control_effort_mean, 3),
            no_rule,
            percent(r.saturation_fraction_mean),
            kp_cv,
            r.qubit_bound_fraction_mean.map_or("—".into(), percent),
        ));
        if reference.is_some() {
            s.push_str(&format!(" {} |", versus(r, true)));
        }
        s.push('\n');
    }
    s.push_str("\nISE and IAE: means over the runs that did not fail, with the mean's 95 % interval (Student's t); failure rate: the 95 % Wilson interval; settled: |θ| ≤ 1° over the last 20 % of the run. Diagnostics (means over all runs): the fraction of samples at which each FC fired no rule, the fraction with |u| at its limit, the applied kp's within-run standard deviation over its mean, and the QFI gate's qubits with probability 0 or 1.");
    if reference.is_some() {
        s.push_str(" Against the reference, on the same seeds: Fisher's exact test on failures, Mann–Whitney U on the ISE of the seeds both kept up, two-sided; `better` or `worse` only where p < 0.05.");
    }
    s.push('\n');
    s
}
