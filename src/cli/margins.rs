//! `qfi margins`: each controller's robustness margin on each situation field — the largest
//! change in the harder direction at which its failure rate stays at or below a level.

use std::path::PathBuf;

use clap::Args;
use rayon::prelude::*;
use serde_json::json;

use super::plant::{PlantCommand, dispatch, load_situation};
use super::{CliError, emit};
use qfi::control::ControllerSpec;
use qfi::sim::margins::{Margin, MarginField, margin, markdown};
use qfi::sim::plant_name::PlantId;
use qfi::sim::scenario::Catalogue;

#[derive(Debug, Args)]
pub struct MarginsArgs {
    /// Plant: cartpole, cartpole-physical, wip, manipulator or pendulum.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// The situation the margins are measured from (a preset or a file) [default: the plant's
    /// first design situation].
    #[arg(long)]
    pub situation: Option<String>,
    /// The controllers (several after one flag, or the flag repeated).
    #[arg(long = "controllers", num_args = 1.., value_name = "SPEC", required = true)]
    pub controllers: Vec<String>,
    /// A field and the way it gets harder, with the grid step: KEY[:up|down][:STEP]
    /// (`delay:up:0.005`, `plant.u_max:down:0.25`, `disturbance.sigma:up:0.25`, `plant.l:up`;
    /// default up, step 5 % of the situation's value). Repeatable.
    #[arg(long = "field", value_name = "KEY[:DIR][:STEP]", required = true)]
    pub fields: Vec<String>,
    /// The failure rate a margin allows (a fraction).
    #[arg(long, default_value_t = 0.05)]
    pub level: f64,
    /// Seeds every candidate runs (the same at every change).
    #[arg(long, default_value_t = 100)]
    pub seeds: u64,
    /// First seed [default: 100001, past the design steps' noise seeds].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a situation field (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Draw the margins as bars, one panel per field (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write the table (or JSON) here instead of stdout (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No line per margin found on stderr.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: MarginsArgs) -> Result<(), CliError> {
    let plant = a.plant.clone();
    dispatch(&plant, None, a)
}

impl PlantCommand for MarginsArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let a = self;
        let name = a.situation.clone().unwrap_or_else(|| plant.design_situation().to_string());
        let situation = load_situation(plant, &scenario, "--situation", &name, &a.set, None)?;
        let controllers: Vec<ControllerSpec> =
            a.controllers.iter().map(|c| ControllerSpec::load(c, S::drives(&situation))).collect::<Result<_, _>>()?;
        let fields: Vec<MarginField> = a
            .fields
            .iter()
            .map(|f| f.parse().map_err(|e| CliError::bad(format!("--field {e}"))))
            .collect::<Result<_, _>>()?;
        if !(a.level.is_finite() && (0.0..1.0).contains(&a.level)) {
            return Err(CliError::bad(format!("--level: expected a fraction in [0, 1), found {}", a.level)));
        }
        let first = a.seed.unwrap_or(plant.report_first_seed());
        super::report::check_seeds(a.seeds, first)?;
        if a.seeds > 100_000 {
            return Err(CliError::bad(format!("--seeds: expected 1..=100000, found {}", a.seeds)));
        }
        if let Some(p) = &a.plot {
            super::plot::check_extension(p)?;
        }
        let seeds: Vec<u64> = (first..=first + (a.seeds - 1)).collect();
        let labels: Vec<String> = controllers.iter().map(|c| c.label()).collect();
        // Every (controller, field) search at once; each runs its seeds in parallel too.
        let pairs: Vec<(usize, usize)> =
            (0..controllers.len()).flat_map(|c| (0..fields.len()).map(move |f| (c, f))).collect();
        let found: Vec<Margin> = pairs
            .par_iter()
            .map(|&(c, f)| {
                let m = margin(&scenario, &situation, &controllers[c], &fields[f], &seeds, a.level)?;
                if !a.quiet {
                    let at = m.margin.map_or("fails at the situation itself".to_string(), |d| format!("{d}"));
                    eprintln!("margins: {} / {}: {at} ({} points)", labels[c], fields[f].key, m.probes.len());
                }
                Ok(m)
            })
            .collect::<Result<_, qfi::sim::margins::MarginError>>()
            .map_err(CliError::bad)?;
        let mut found = found.into_iter();
        let all: Vec<Vec<Margin>> =
            (0..controllers.len()).map(|_| found.by_ref().take(fields.len()).collect()).collect();
        let title = format!(
            "{} — margins from {} at a failure rate ≤ {:.1} % over {} seeds ({}–{})",
            a.plant,
            S::situation_name(&situation),
            100.0 * a.level,
            seeds.len(),
            first,
            first + a.seeds - 1
        );
        if let Some(path) = &a.plot {
            let panels: Vec<qfi::sim::plot::Bars> = fields
                .iter()
                .enumerate()
                .map(|(f, field)| (format!("{} change", field.key), all.iter().map(|per| per[f].margin).collect()))
                .collect();
            qfi::sim::plot::plot_bars(path, &title, &labels, &panels).map_err(CliError::failed)?;
        }
        let text = if a.json {
            let rows: Vec<serde_json::Value> =
                labels.iter().zip(&all).map(|(l, per)| json!({"controller": l, "margins": per})).collect();
            let v = json!({
                "plant": a.plant,
                "situation": S::situation_name(&situation),
                "level": a.level,
                "seeds": seeds.len(),
                "first_seed": first,
                "rows": rows,
            });
            format!("{v}\n")
        } else {
            markdown(&title, &labels, &fields, &all)
        };
        emit(a.out.as_deref(), &text)
    }
}
