//! Monte Carlo reports: situations × controllers × seeds (optionally swept over one situation
//! field), run in parallel, each run seeded on its own so the table does not depend on the
//! number of threads.

use rayon::prelude::*;
use serde::Serialize;

use super::run::{Metrics, simulate_cartpole};
use super::situation::Situation;
use crate::control::ControllerSpec;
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
    pub settled: usize,
    /// Means and standard deviations over the runs that did not fail (NaN when all failed).
    pub ise_mean: f64,
    pub ise_sd: f64,
    pub iae_mean: f64,
    pub iae_sd: f64,
    pub max_abs_theta_deg_mean: f64,
    pub entropy_plant_mean: f64,
    pub entropy_controller_mean: f64,
    pub control_effort_mean: f64,
}

/// Mean and sample standard deviation (NaN, NaN for no values).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

/// Summarises the runs of one cell.
pub fn summarise(situation: &str, controller: &str, sweep: Option<(String, f64)>, runs: &[Metrics]) -> Row {
    let ok: Vec<&Metrics> = runs.iter().filter(|m| !m.failed).collect();
    let col = |f: fn(&Metrics) -> f64| -> Vec<f64> { ok.iter().map(|m| f(m)).collect() };
    let (ise_mean, ise_sd) = mean_sd(&col(|m| m.ise));
    let (iae_mean, iae_sd) = mean_sd(&col(|m| m.iae));
    Row {
        situation: situation.to_string(),
        controller: controller.to_string(),
        sweep,
        seeds: runs.len(),
        failures: runs.len() - ok.len(),
        settled: runs.iter().filter(|m| m.settled).count(),
        ise_mean,
        ise_sd,
        iae_mean,
        iae_sd,
        max_abs_theta_deg_mean: mean_sd(&col(|m| m.max_abs_theta_deg)).0,
        entropy_plant_mean: mean_sd(&col(|m| m.entropy_plant)).0,
        entropy_controller_mean: mean_sd(&col(|m| m.entropy_controller)).0,
        control_effort_mean: mean_sd(&col(|m| m.control_effort)).0,
    }
}

/// Runs every situation × controller × seed (in parallel) and summarises each cell.
pub fn run_report(
    model: CartPoleModel,
    situations: &[(Situation, Option<(String, f64)>)],
    controllers: &[ControllerSpec],
    seeds: &[u64],
) -> Result<Vec<Row>, String> {
    let mut cells = Vec::new();
    for (s, sweep) in situations {
        for c in controllers {
            cells.push((s, sweep, c));
        }
    }
    let jobs: Vec<(usize, u64)> = (0..cells.len()).flat_map(|i| seeds.iter().map(move |&seed| (i, seed))).collect();
    let results: Result<Vec<Metrics>, String> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let (s, _, c) = cells[i];
            let mut controller = c.instantiate(s.ts, s.plant.u_max())?;
            Ok(simulate_cartpole(s, model, controller.as_mut(), seed, false).metrics)
        })
        .collect();
    let results = results?;
    Ok(cells
        .iter()
        .enumerate()
        .map(|(i, (s, sweep, c))| {
            let runs = &results[i * seeds.len()..(i + 1) * seeds.len()];
            summarise(&s.name, &c.label(), (*sweep).clone(), runs)
        })
        .collect())
}

fn pm(mean: f64, sd: f64) -> String {
    if mean.is_nan() { "—".into() } else { format!("{mean:.5} ± {sd:.5}") }
}

fn num(x: f64, decimals: usize) -> String {
    if x.is_nan() { "—".into() } else { format!("{x:.decimals$}") }
}

/// The report as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let sweep = rows.iter().find_map(|r| r.sweep.as_ref().map(|(k, _)| k.clone()));
    let mut s = String::new();
    if let Some(k) = &sweep {
        s.push_str(&format!("| {k} "));
    }
    s.push_str("| situation | controller | failures | settled | ISE (rad²·s) | IAE (rad·s) | max \\|θ\\| (°) | entropy plant | entropy controller | effort (N²·s) |\n");
    if sweep.is_some() {
        s.push_str("|---");
    }
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        if let Some((_, v)) = &r.sweep {
            s.push_str(&format!("| {v} "));
        }
        s.push_str(&format!(
            "| {} | {} | {}/{} | {}/{} | {} | {} | {} | {} | {} | {} |\n",
            r.situation,
            r.controller,
            r.failures,
            r.seeds,
            r.settled,
            r.seeds,
            pm(r.ise_mean, r.ise_sd),
            pm(r.iae_mean, r.iae_sd),
            num(r.max_abs_theta_deg_mean, 2),
            num(r.entropy_plant_mean, 4),
            num(r.entropy_controller_mean, 4),
            num(r.control_effort_mean, 3),
        ));
    }
    s.push_str("\nMeans ± standard deviations over the runs that did not fail; failures and settled (|θ| ≤ 1° over the last 20 %) out of the seeds run.\n");
    s
}
