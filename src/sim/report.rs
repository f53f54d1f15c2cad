//! Monte Carlo reports: situations × controllers × seeds (optionally swept over one situation
//! field), run in parallel, each run seeded on its own so the table does not depend on the
//! number of threads. The driver ([`run_report`], [`run_cells`], [`run_jobs`],
//! [`summarise_cells`]) serves every [`Scenario`]; each plant family's rows are its own (the
//! cart-pole's in [`super::balance`], the manipulator's in [`super::manipulator`]).

use rayon::prelude::*;

use super::scenario::{Catalogue, Cell, Reporting, RunMetrics, Scenario, Swept};
use super::situation::SetError;
use super::stats::{Comparison, Z95, mean_ci95, mean_sd, wilson};
use crate::control::ControllerError;

/// The first seed of a report by default: test seeds, disjoint from the design steps' noise
/// seeds (1, 2, …), so that a table is measured on seeds the design never saw.
pub const TEST_SEED: u64 = 100_001;

/// What every plant family's cell shows whatever its row holds: the failures with their 95 %
/// Wilson interval and the compared metric's mean over the runs that did not fail, with its 95 %
/// interval (Student's t) — a robustness map's cell and a sweep's curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellStats {
    pub seeds: usize,
    pub failures: usize,
    pub failure_ci95: [f64; 2],
    /// NaN when every run failed.
    pub compared_mean: f64,
    pub compared_ci95: [f64; 2],
    /// The applied kp's total variation per second, mean over every run (`None` without it).
    pub kp_variation_mean: Option<f64>,
}

impl CellStats {
    pub fn of<S: Reporting>(runs: &[S::Metrics]) -> CellStats {
        let kept: Vec<f64> = runs.iter().filter(|m| !m.failed()).map(S::compared).collect();
        let failures = runs.len() - kept.len();
        let (lo, hi) = wilson(failures, runs.len(), Z95);
        let (a, b) = mean_ci95(&kept);
        CellStats {
            seeds: runs.len(),
            failures,
            failure_ci95: [lo, hi],
            compared_mean: mean_sd(&kept).0,
            compared_ci95: [a, b],
            kp_variation_mean: {
                let v: Vec<f64> = runs.iter().filter_map(RunMetrics::kp_variation).collect();
                (!v.is_empty()).then(|| mean_sd(&v).0)
            },
        }
    }

    /// The failure rate.
    pub fn failure_rate(&self) -> f64 {
        self.failures as f64 / self.seeds as f64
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
    pub fn apply<S: Catalogue>(&self, base: &S::Situation) -> Result<Vec<Swept<S::Situation>>, SetError> {
        self.values
            .iter()
            .map(|v| {
                let mut s = base.clone();
                S::set(&mut s, &format!("{}={v}", self.key))?;
                Ok((s, Some((self.key.clone(), *v))))
            })
            .collect()
    }
}

/// A sweep that did not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("`{0}`: expected KEY=START:END:STEP with STEP > 0")]
    Syntax(String),
    #[error("`{spec}`: {values} values is too many")]
    TooMany { spec: String, values: usize },
    #[error("`{spec}`: points {k} and {next} are both {value} (the step is below the values' precision)", next = .k + 1)]
    Collide { spec: String, k: usize, value: f64 },
}

impl std::str::FromStr for Sweep {
    type Err = SweepError;

    fn from_str(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Syntax(s.to_string());
        let (key, range) = s.split_once('=').ok_or_else(bad)?;
        let parts: Vec<f64> =
            range.split(':').map(|p| p.parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let [a, b, step] = parts[..] else { return Err(bad()) };
        if !(step > 0.0 && step.is_finite() && a.is_finite() && b.is_finite() && b >= a) {
            return Err(bad());
        }
        let n = ((b - a) / step + 1e-9).floor();
        if n > Self::MAX_VALUES as f64 {
            return Err(SweepError::TooMany { spec: s.to_string(), values: n.min(usize::MAX as f64) as usize });
        }
        let n = n as usize;
        // a + k·step, cleaned of the float noise of the sum (0.1 + 2·0.1 is 0.3) at a precision
        // relative to the step: a billionth of it, and never coarser than 10⁻¹².
        let scale = 10f64.powi((9 - step.log10().floor() as i32).max(12));
        let clean = |x: f64| {
            if scale <= 1e22 && (x * scale).abs() < 9.0e15 { (x * scale).round() / scale } else { x }
        };
        let values: Vec<f64> = (0..=n).map(|k| clean(a + k as f64 * step)).collect();
        if let Some(k) = values.windows(2).position(|w| w[1] <= w[0]) {
            return Err(SweepError::Collide { spec: s.to_string(), k, value: values[k] });
        }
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
pub fn run_report<S: Reporting>(
    scenario: &S,
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    seeds: &[u64],
    reference: Option<usize>,
) -> Result<Vec<S::Row>, ControllerError> {
    let cells = run_cells(scenario, situations, controllers, seeds)?;
    Ok(summarise_cells::<S>(situations, controllers, &cells, reference))
}

/// Each cell's row from its runs (in seed order, numbered as in [`run_cells`]), compared with
/// the reference's row of the same situation when there is a reference.
pub fn summarise_cells<S: Reporting>(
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
