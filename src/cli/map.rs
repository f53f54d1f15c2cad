//! `qfi map`: the robustness map — failure rate and mean ISE of each controller on a 2-D grid of
//! situation fields, as a table, JSON and heat maps; shardable like `qfi report`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::plant::{PlantCommand, dispatch, load_situation};
use super::{CliError, emit, shard};
use qfi::control::ControllerSpec;
use qfi::sim::Role;
use qfi::sim::plant_name::PlantId;
use qfi::sim::report::{CellStats, Sweep, run_jobs};
use qfi::sim::scenario::{Catalogue, Swept};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct MapArgs {
    #[command(subcommand)]
    pub command: Option<MapCommand>,
    /// Plant: cartpole, cartpole-physical, wip or manipulator.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Manipulator only: the chain from this JSON file in every cell.
    #[arg(long)]
    pub chain: Option<PathBuf>,
    /// The situation whose fields the map varies (a preset or a file).
    #[arg(long)]
    pub situation: Option<String>,
    /// The controllers (several after one flag, or the flag repeated), drawn side by side.
    #[arg(long = "controller", num_args = 1.., value_name = "SPEC")]
    pub controllers: Vec<String>,
    /// The horizontal axis: a situation field and its values, KEY=START:END:STEP
    /// (e.g. delay=0:0.06:0.005).
    #[arg(long, value_name = "KEY=A:B:STEP")]
    pub x: Option<String>,
    /// The vertical axis, as --x (e.g. sensor_noise=0:0.03:0.005).
    #[arg(long, value_name = "KEY=A:B:STEP")]
    pub y: Option<String>,
    /// Seeds per cell.
    #[arg(long, default_value_t = 100)]
    pub seeds: u64,
    /// First seed [default: 100001, past the design steps' noise seeds].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a situation field in every cell (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// What the heat map's colour shows: failure (the failure rate) or the plant's compared
    /// metric (ise; position_error_m for the manipulator): its mean over the runs that did not
    /// fail.
    #[arg(long, default_value = "failure")]
    pub metric: String,
    /// Draw the heat maps (.svg or .png), one per controller, with the design situations
    /// (circles) and the test situations (crosses) marked where they fall on the grid.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// No progress bar and no throughput line on stderr.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub sharding: shard::ShardFlags,
}

#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Join the parts of a sharded map: prints exactly what the unsharded map prints (and
    /// draws its --plot).
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    #[command(flatten)]
    pub parts: shard::MergeFlags,
    /// Draw the heat maps.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The heat maps' colour: failure, or the compared metric (ise; position_error_m).
    #[arg(long, default_value = "failure")]
    pub metric: String,
}

/// What a map computes, as a part file records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Work {
    plant: String,
    #[serde(default)]
    chain: Option<PathBuf>,
    situation: String,
    controllers: Vec<String>,
    x: String,
    y: String,
    seeds: u64,
    seed: Option<u64>,
    set: Vec<String>,
}

const PART_FORMAT: &str = "qfi-map-part";

/// The most cells a map may have.
const MAX_CELLS: usize = 100_000;

struct Plan<S: Catalogue> {
    scenario: S,
    plant: PlantId,
    base: S::Situation,
    /// The cells' situations, row-major (`y` outer).
    situations: Vec<Swept<S::Situation>>,
    controllers: Vec<ControllerSpec>,
    x: Sweep,
    y: Sweep,
    seeds: Vec<u64>,
    /// The heat maps show the compared metric's mean, not the failure rate.
    compared: bool,
}

impl<S: Catalogue> Plan<S> {
    fn fingerprint(&self) -> String {
        shard::fingerprint(&format!(
            "{:?}|{:?}|{:?}|{:?}",
            self.scenario, self.situations, self.controllers, self.seeds
        ))
    }
}

fn axis(flag: &str, spec: &str) -> Result<Sweep, CliError> {
    spec.parse::<Sweep>().map_err(|e| CliError::bad(format!("{flag} {e}")))
}

fn plan<S: Catalogue>(
    w: &Work,
    plant: &PlantId,
    scenario: S,
    metric: &str,
    plot: Option<&std::path::Path>,
) -> Result<Plan<S>, CliError> {
    if metric != "failure" && metric != S::COMPARED {
        return Err(CliError::bad(format!("--metric: expected failure or {}, found `{metric}`", S::COMPARED)));
    }
    if let Some(p) = plot {
        super::plot::check_extension(p)?;
    }
    let first = w.seed.unwrap_or(plant.report_first_seed());
    super::report::check_seeds(w.seeds, first)?;
    let (x, y) = (axis("--x", &w.x)?, axis("--y", &w.y)?);
    if x.key == y.key {
        return Err(CliError::bad(format!("--y: the same field as --x ({})", x.key)));
    }
    if x.values.len() * y.values.len() > MAX_CELLS {
        return Err(CliError::bad(format!(
            "--x, --y: {} × {} cells is more than {MAX_CELLS}",
            x.values.len(),
            y.values.len()
        )));
    }
    let base = load_situation(plant, &scenario, "--situation", &w.situation, &w.set, None)?;
    let mut situations = Vec::new();
    for &vy in &y.values {
        for &vx in &x.values {
            let mut s = base.clone();
            S::set(&mut s, &format!("{}={vx}", x.key)).map_err(|e| CliError::bad(e.flagged("--x")))?;
            S::set(&mut s, &format!("{}={vy}", y.key)).map_err(|e| CliError::bad(e.flagged("--y")))?;
            situations.push((s, None));
        }
    }
    if w.controllers.is_empty() {
        return Err(CliError::bad("--controller: name at least one (e.g. --controller fc:kb/cartpole/kb1.json)"));
    }
    let drives = S::drives(&base);
    let controllers: Vec<ControllerSpec> =
        w.controllers.iter().map(|c| ControllerSpec::load(c, drives)).collect::<Result<_, _>>()?;
    let runs = situations.len().checked_mul(controllers.len()).and_then(|c| c.checked_mul(w.seeds as usize));
    shard::check_runs(runs, "--seeds × cells × controllers")?;
    let seeds: Vec<u64> = (first..=first + (w.seeds - 1)).collect();
    Ok(Plan {
        scenario,
        plant: plant.clone(),
        base,
        situations,
        controllers,
        x,
        y,
        seeds,
        compared: metric != "failure",
    })
}

pub fn run(mut a: MapArgs) -> Result<(), CliError> {
    if let Some(MapCommand::Merge(m)) = a.command.take() {
        let parts = shard::read_parts::<Work>(&m.parts.parts, PART_FORMAT)?;
        let work = parts[0].1.work.clone();
        let (plant, chain) = (work.plant.clone(), work.chain.clone());
        return dispatch(&plant, chain.as_deref(), Job::Merge(work, parts, m));
    }
    let need = |v: &Option<String>, flag: &str| {
        v.clone().ok_or_else(|| CliError::bad(format!("{flag}: required (or `qfi map merge PART…`)")))
    };
    let work = Work {
        plant: a.plant.clone(),
        chain: a.chain.clone(),
        situation: need(&a.situation, "--situation")?,
        controllers: a.controllers.clone(),
        x: need(&a.x, "--x")?,
        y: need(&a.y, "--y")?,
        seeds: a.seeds,
        seed: a.seed,
        set: a.set.clone(),
    };
    let (plant, chain) = (work.plant.clone(), work.chain.clone());
    dispatch(&plant, chain.as_deref(), Job::Run(work, Box::new(a)))
}

/// A map to run, or the parts of one to merge.
enum Job {
    Run(Work, Box<MapArgs>),
    Merge(Work, Vec<(PathBuf, shard::Part<Work>)>, MergeArgs),
}

impl PlantCommand for Job {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        match self {
            Job::Run(work, a) => map(work, *a, plant, scenario),
            Job::Merge(work, parts, m) => {
                let plan = plan(&work, plant, scenario, &m.metric, m.plot.as_deref())?;
                let cells = plan.situations.len() * plan.controllers.len();
                let n = plan.controllers.len();
                let problem = |cell: usize, m: &S::Metrics| S::record_problem(m, &plan.controllers[cell % n]);
                let runs =
                    shard::join_runs(&parts, &plan.fingerprint(), cells, plan.seeds.len(), S::from_record, problem)?;
                finish(&work, &plan, &runs, m.parts.json, m.plot.as_deref(), m.parts.out.as_deref())
            }
        }
    }
}

fn map<S: Catalogue>(work: Work, a: MapArgs, plant: &PlantId, scenario: S) -> Result<(), CliError> {
    let shard = a.sharding.shard.as_deref().map(shard::parse_shard).transpose()?;
    if shard.is_some() && a.plot.is_some() {
        return Err(CliError::bad("--shard: the heat maps are drawn by `qfi map merge --plot`"));
    }
    let out = match (shard, &a.sharding.out) {
        (Some(_), None) => return Err(CliError::bad("--shard: needs --out PART.json, the partial result")),
        (_, out) => out.clone(),
    };
    let plan = plan(&work, plant, scenario, &a.metric, a.plot.as_deref())?;
    let total = plan.situations.len() * plan.controllers.len() * plan.seeds.len();
    let jobs = match shard {
        Some((k, n)) => shard::share(k, n, total),
        None => (0..total).collect(),
    };
    let bar = super::progress::RunBar::new("map", jobs.len(), a.quiet).map_err(CliError::failed)?;
    let runs = run_jobs(&plan.scenario, &plan.situations, &plan.controllers, &plan.seeds, &jobs, &|| bar.inc())
        .map_err(CliError::bad)?;
    bar.finish(jobs.len());
    if let (Some(k_n), Some(out)) = (shard, &out) {
        let records = runs.iter().map(S::to_record);
        // The first seed as run, so that `--seed 100001` and the default are one work.
        let work = Work { seed: plan.seeds.first().copied(), ..work };
        return shard::write_part(out, PART_FORMAT, work, plan.fingerprint(), k_n, total, &jobs, records);
    }
    let mut runs = runs.into_iter();
    let cells = plan.situations.len() * plan.controllers.len();
    let cells: Vec<Vec<S::Metrics>> = (0..cells).map(|_| runs.by_ref().take(plan.seeds.len()).collect()).collect();
    finish(&work, &plan, &cells, a.json, a.plot.as_deref(), out.as_deref())
}

/// The table or JSON, and the heat maps.
fn finish<S: Catalogue>(
    w: &Work,
    plan: &Plan<S>,
    cells: &[Vec<S::Metrics>],
    json: bool,
    plot: Option<&std::path::Path>,
    out: Option<&std::path::Path>,
) -> Result<(), CliError> {
    let (nx, nc) = (plan.x.values.len(), plan.controllers.len());
    let stats: Vec<CellStats> = cells.iter().map(|runs| CellStats::of::<S>(runs)).collect();
    // stats[(cell) * nc + c], cell = iy * nx + ix.
    let at = |c: usize, ix: usize, iy: usize| &stats[(iy * nx + ix) * nc + c];
    let labels: Vec<String> = plan.controllers.iter().map(|c| c.label()).collect();
    let (name, unit) = (S::COMPARED_HEADING.0, plan.scenario.compared_unit());
    let situation = S::situation_name(&plan.base);
    if let Some(path) = plot {
        let value = |r: &CellStats| if plan.compared { r.compared_mean } else { r.failure_rate() };
        let panels: Vec<(String, Vec<f64>)> = labels
            .iter()
            .enumerate()
            .map(|(c, l)| {
                let v = (0..plan.y.values.len()).flat_map(|iy| (0..nx).map(move |ix| (ix, iy)));
                (l.clone(), v.map(|(ix, iy)| value(at(c, ix, iy))).collect())
            })
            .collect();
        let max = if plan.compared {
            panels.iter().flat_map(|p| &p.1).copied().filter(|v| v.is_finite()).fold(0.0, f64::max)
        } else {
            1.0
        };
        let marks = marks(plan);
        let title = format!(
            "{} · {situation} · {} seeds a cell (seeds {}–{})",
            w.plant,
            plan.seeds.len(),
            plan.seeds[0],
            plan.seeds[plan.seeds.len() - 1]
        );
        let value_label = if plan.compared {
            format!("mean {name} ({unit}) of the runs that kept up")
        } else {
            "failure rate".to_string()
        };
        let maps = qfi::sim::plot::HeatMaps {
            title: &title,
            x_label: &plan.x.key,
            y_label: &plan.y.key,
            xs: &plan.x.values,
            ys: &plan.y.values,
            value_label: &value_label,
            max: (max * 1e6).ceil() / 1e6,
            cell_text: if plan.compared { |v| format!("{v:.3}") } else { |v| format!("{:.0}", 100.0 * v) },
            marks: &marks,
        };
        qfi::sim::plot::heat_maps(path, &maps, &panels).map_err(CliError::failed)?;
    }
    let text = if json {
        let (mean_key, ci_key) = (format!("{}_mean", S::COMPARED), format!("{}_ci95", S::COMPARED));
        let cells: Vec<serde_json::Value> = (0..plan.y.values.len())
            .flat_map(|iy| (0..nx).map(move |ix| (ix, iy)))
            .flat_map(|(ix, iy)| (0..nc).map(move |c| (ix, iy, c)))
            .map(|(ix, iy, c)| {
                let r = at(c, ix, iy);
                let mut cell = json!({
                    "controller": labels[c], "x": plan.x.values[ix], "y": plan.y.values[iy],
                    "seeds": r.seeds, "failures": r.failures, "failure_ci95": r.failure_ci95,
                });
                cell[&mean_key] = json!(r.compared_mean);
                cell[&ci_key] = json!(r.compared_ci95);
                if let Some(tv) = r.kp_variation_mean {
                    cell["kp_tv_mean"] = json!(tv);
                }
                cell
            })
            .collect();
        let v = json!({
            "plant": w.plant,
            "situation": situation,
            "x": {"key": plan.x.key, "values": plan.x.values},
            "y": {"key": plan.y.key, "values": plan.y.values},
            "seeds": plan.seeds.len(),
            "first_seed": plan.seeds[0],
            "controllers": labels,
            "cells": cells,
        });
        format!("{v}\n")
    } else {
        let mut s = format!(
            "# {} — map of {situation} over {} × {} — {} seeds per cell (seeds {}–{})\n",
            w.plant,
            plan.x.key,
            plan.y.key,
            plan.seeds.len(),
            plan.seeds[0],
            plan.seeds[plan.seeds.len() - 1]
        );
        for (c, label) in labels.iter().enumerate() {
            s.push_str(&format!(
                "\n## {}\n\nfailure rate (mean {name} of the runs that did not fail, {unit})\n\n| {} \\ {} |",
                qfi::sim::table::cell(label),
                plan.y.key,
                plan.x.key
            ));
            for v in &plan.x.values {
                s.push_str(&format!(" {v} |"));
            }
            s.push_str(&format!("\n|---|{}\n", "---|".repeat(nx)));
            for (iy, vy) in plan.y.values.iter().enumerate() {
                s.push_str(&format!("| {vy} |"));
                for ix in 0..nx {
                    let r = at(c, ix, iy);
                    let mean =
                        if r.compared_mean.is_nan() { "—".to_string() } else { format!("{:.5}", r.compared_mean) };
                    s.push_str(&format!(" {:.1} % ({mean}) |", 100.0 * r.failure_rate()));
                }
                s.push('\n');
            }
        }
        s
    };
    emit(out, &text)
}

/// Where the plant's design situations (circles) and test situations (crosses) fall on the
/// map's axes, for those inside its ranges.
fn marks<S: Catalogue>(plan: &Plan<S>) -> Vec<qfi::sim::plot::HeatMark> {
    let names = plan.plant.report_situations();
    let (xs, ys) = (&plan.x.values, &plan.y.values);
    let inside = |v: f64, a: &[f64]| {
        let tol = 1e-9 * (a[a.len() - 1] - a[0]).abs().max(a[0].abs()).max(f64::MIN_POSITIVE);
        v >= a[0] - tol && v <= a[a.len() - 1] + tol
    };
    let mut marks: Vec<qfi::sim::plot::HeatMark> = Vec::new();
    for n in names {
        let Ok(s) = plan.scenario.situation(&n) else { continue };
        let (Some(x), Some(y)) = (S::get(&s, &plan.x.key), S::get(&s, &plan.y.key)) else { continue };
        if !(inside(x, xs) && inside(y, ys)) {
            continue;
        }
        let design = matches!(S::role(&s), Role::Design | Role::Nominal);
        // Situations at one point share its mark: `S1, S2`.
        match marks.iter_mut().find(|m| m.1 == x && m.2 == y && m.3 == design) {
            Some(m) => m.0 = format!("{}, {n}", m.0),
            None => marks.push((n.to_string(), x, y, design)),
        }
    }
    marks
}
