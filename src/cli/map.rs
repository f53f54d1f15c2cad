//! `qfi map`: the robustness map — failure rate and mean ISE of each controller on a 2-D grid of
//! situation fields, as a table, JSON and heat maps; shardable like `qfi report`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::report::TEST_SEED;
use super::{CliError, emit, shard};
use qfi::control::{ControllerSpec, Drives};
use qfi::plant::CartPoleModel;
use qfi::sim::PlantName;
use qfi::sim::report::{CartPoleLoop, Row, Sweep, run_jobs, summarise_cells};
use qfi::sim::situation::Situation;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct MapArgs {
    #[command(subcommand)]
    pub command: Option<MapCommand>,
    /// Plant: cartpole, cartpole-physical or wip.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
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
    /// What the heat map's colour shows: failure (the failure rate) or ise (the mean ISE of the
    /// runs that did not fail).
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
    /// The heat maps' colour: failure or ise.
    #[arg(long, default_value = "failure")]
    pub metric: String,
}

/// What a map computes, as a part file records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Work {
    plant: String,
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

struct Plan {
    model: CartPoleModel,
    plant: PlantName,
    base: Situation,
    /// The cells' situations, row-major (`y` outer).
    situations: Vec<(Situation, Option<(String, f64)>)>,
    controllers: Vec<ControllerSpec>,
    x: Sweep,
    y: Sweep,
    seeds: Vec<u64>,
}

impl Plan {
    fn fingerprint(&self) -> String {
        shard::fingerprint(&format!("{:?}|{:?}|{:?}|{:?}", self.model, self.situations, self.controllers, self.seeds))
    }
}

fn axis(flag: &str, spec: &str) -> Result<Sweep, CliError> {
    spec.parse::<Sweep>().map_err(|e| CliError::bad(format!("{flag} {e}")))
}

fn plan(w: &Work, metric: &str, plot: Option<&std::path::Path>) -> Result<Plan, CliError> {
    if !matches!(metric, "failure" | "ise") {
        return Err(CliError::bad(format!("--metric: expected failure or ise, found `{metric}`")));
    }
    if let Some(p) = plot {
        super::plot::check_extension(p)?;
    }
    let (plant, model) = super::simulate::plant_model(&w.plant)?;
    if plant == PlantName::Manipulator {
        return Err(CliError::bad("--plant manipulator: maps are for the cart-pole and the wheeled robot"));
    }
    let first = w.seed.unwrap_or(TEST_SEED);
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
    let base = super::simulate::situation(&w.situation, &w.set, None)?;
    super::simulate::check_plant(plant, &base)?;
    let mut situations = Vec::new();
    for &vy in &y.values {
        for &vx in &x.values {
            let mut s = base.clone();
            s.set(&format!("{}={vx}", x.key)).map_err(|e| CliError::bad(e.flagged("--x")))?;
            s.set(&format!("{}={vy}", y.key)).map_err(|e| CliError::bad(e.flagged("--y")))?;
            situations.push((s, None));
        }
    }
    if w.controllers.is_empty() {
        return Err(CliError::bad("--controller: name at least one (e.g. --controller fc:kb/cartpole/kb1.json)"));
    }
    let controllers: Vec<ControllerSpec> =
        w.controllers.iter().map(|c| ControllerSpec::load(c, Drives::Loop)).collect::<Result<_, _>>()?;
    let runs = situations.len().checked_mul(controllers.len()).and_then(|c| c.checked_mul(w.seeds as usize));
    shard::check_runs(runs, "--seeds × cells × controllers")?;
    let seeds: Vec<u64> = (first..first + w.seeds).collect();
    Ok(Plan { model, plant, base, situations, controllers, x, y, seeds })
}

pub fn run(mut a: MapArgs) -> Result<(), CliError> {
    if let Some(MapCommand::Merge(m)) = a.command.take() {
        return merge(m);
    }
    let need = |v: &Option<String>, flag: &str| {
        v.clone().ok_or_else(|| CliError::bad(format!("{flag}: required (or `qfi map merge PART…`)")))
    };
    let work = Work {
        plant: a.plant.clone(),
        situation: need(&a.situation, "--situation")?,
        controllers: a.controllers.clone(),
        x: need(&a.x, "--x")?,
        y: need(&a.y, "--y")?,
        seeds: a.seeds,
        seed: a.seed,
        set: a.set.clone(),
    };
    let shard = a.sharding.shard.as_deref().map(shard::parse_shard).transpose()?;
    if shard.is_some() && a.plot.is_some() {
        return Err(CliError::bad("--shard: the heat maps are drawn by `qfi map merge --plot`"));
    }
    let out = match (shard, &a.sharding.out) {
        (Some(_), None) => return Err(CliError::bad("--shard: needs --out PART.json, the partial result")),
        (_, out) => out.clone(),
    };
    let plan = plan(&work, &a.metric, a.plot.as_deref())?;
    let total = plan.situations.len() * plan.controllers.len() * plan.seeds.len();
    let jobs = match shard {
        Some((k, n)) => shard::share(k, n, total),
        None => (0..total).collect(),
    };
    let bar = super::progress::RunBar::new("map", jobs.len(), a.quiet).map_err(CliError::failed)?;
    let runs =
        run_jobs(&CartPoleLoop { model: plan.model }, &plan.situations, &plan.controllers, &plan.seeds, &jobs, &|| {
            bar.inc()
        })
        .map_err(CliError::bad)?;
    bar.finish(jobs.len());
    if let (Some(k_n), Some(out)) = (shard, &out) {
        return shard::write_part(out, PART_FORMAT, work, plan.fingerprint(), k_n, total, &jobs, &runs);
    }
    let mut runs = runs.into_iter();
    let cells = plan.situations.len() * plan.controllers.len();
    let cells: Vec<_> = (0..cells).map(|_| runs.by_ref().take(plan.seeds.len()).collect()).collect();
    let rows = summarise_cells::<CartPoleLoop>(&plan.situations, &plan.controllers, &cells, None);
    finish(&work, &plan, &rows, a.json, a.plot.as_deref(), &a.metric, out.as_deref())
}

fn merge(m: MergeArgs) -> Result<(), CliError> {
    let parts = shard::read_parts::<Work>(&m.parts.parts, PART_FORMAT)?;
    let work = parts[0].1.work.clone();
    let plan = plan(&work, &m.metric, m.plot.as_deref())?;
    let cells = plan.situations.len() * plan.controllers.len();
    let runs = shard::join_runs(&parts, &plan.fingerprint(), cells, plan.seeds.len())?;
    let rows = summarise_cells::<CartPoleLoop>(&plan.situations, &plan.controllers, &runs, None);
    finish(&work, &plan, &rows, m.parts.json, m.plot.as_deref(), &m.metric, m.parts.out.as_deref())
}

/// The table or JSON, and the heat maps.
fn finish(
    w: &Work,
    plan: &Plan,
    rows: &[Row],
    json: bool,
    plot: Option<&std::path::Path>,
    metric: &str,
    out: Option<&std::path::Path>,
) -> Result<(), CliError> {
    let (nx, nc) = (plan.x.values.len(), plan.controllers.len());
    // rows[(cell) * nc + c], cell = iy * nx + ix.
    let at = |c: usize, ix: usize, iy: usize| &rows[(iy * nx + ix) * nc + c];
    let labels: Vec<String> = plan.controllers.iter().map(|c| c.label()).collect();
    if let Some(path) = plot {
        let value = |r: &Row| if metric == "ise" { r.ise_mean } else { r.failures as f64 / r.seeds as f64 };
        let panels: Vec<(String, Vec<f64>)> = labels
            .iter()
            .enumerate()
            .map(|(c, l)| {
                let v = (0..plan.y.values.len()).flat_map(|iy| (0..nx).map(move |ix| (ix, iy)));
                (l.clone(), v.map(|(ix, iy)| value(at(c, ix, iy))).collect())
            })
            .collect();
        let max = if metric == "ise" {
            panels.iter().flat_map(|p| &p.1).copied().filter(|v| v.is_finite()).fold(0.0, f64::max)
        } else {
            1.0
        };
        let marks = marks(plan);
        let title = format!(
            "{} · {} · {} seeds a cell (seeds {}–{})",
            w.plant,
            plan.base.name,
            plan.seeds.len(),
            plan.seeds[0],
            plan.seeds[plan.seeds.len() - 1]
        );
        let maps = qfi::sim::plot::HeatMaps {
            title: &title,
            x_label: &plan.x.key,
            y_label: &plan.y.key,
            xs: &plan.x.values,
            ys: &plan.y.values,
            value_label: if metric == "ise" { "mean ISE (rad²·s) of the runs that kept up" } else { "failure rate" },
            max: (max * 1e6).ceil() / 1e6,
            cell_text: if metric == "ise" { |v| format!("{v:.3}") } else { |v| format!("{:.0}", 100.0 * v) },
            marks: &marks,
        };
        qfi::sim::plot::heat_maps(path, &maps, &panels).map_err(CliError::failed)?;
    }
    let text = if json {
        let cells: Vec<serde_json::Value> = (0..plan.y.values.len())
            .flat_map(|iy| (0..nx).map(move |ix| (ix, iy)))
            .flat_map(|(ix, iy)| (0..nc).map(move |c| (ix, iy, c)))
            .map(|(ix, iy, c)| {
                let r = at(c, ix, iy);
                json!({
                    "controller": labels[c], "x": plan.x.values[ix], "y": plan.y.values[iy],
                    "seeds": r.seeds, "failures": r.failures, "failure_ci95": r.failure_ci95,
                    "ise_mean": r.ise_mean, "ise_ci95": r.ise_ci95,
                })
            })
            .collect();
        let v = json!({
            "plant": w.plant,
            "situation": plan.base.name,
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
            "# {} — map of {} over {} × {} — {} seeds per cell (seeds {}–{})\n",
            w.plant,
            plan.base.name,
            plan.x.key,
            plan.y.key,
            plan.seeds.len(),
            plan.seeds[0],
            plan.seeds[plan.seeds.len() - 1]
        );
        for (c, label) in labels.iter().enumerate() {
            s.push_str(&format!(
                "\n## {label}\n\nfailure rate (mean ISE of the runs that did not fail, rad²·s)\n\n| {} \\ {} |",
                plan.y.key, plan.x.key
            ));
            for v in &plan.x.values {
                s.push_str(&format!(" {v} |"));
            }
            s.push_str(&format!("\n|---|{}\n", "---|".repeat(nx)));
            for (iy, vy) in plan.y.values.iter().enumerate() {
                s.push_str(&format!("| {vy} |"));
                for ix in 0..nx {
                    let r = at(c, ix, iy);
                    let ise = if r.ise_mean.is_nan() { "—".to_string() } else { format!("{:.5}", r.ise_mean) };
                    s.push_str(&format!(" {:.1} % ({ise}) |", 100.0 * r.failures as f64 / r.seeds as f64));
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
fn marks(plan: &Plan) -> Vec<qfi::sim::plot::HeatMark> {
    let names = plan.plant.report_situations();
    let (xs, ys) = (&plan.x.values, &plan.y.values);
    let inside = |v: f64, a: &[f64]| v >= a[0] - 1e-12 && v <= a[a.len() - 1] + 1e-12;
    let mut marks: Vec<qfi::sim::plot::HeatMark> = Vec::new();
    for n in names {
        let Some(s) = Situation::preset(n) else { continue };
        let (Some(x), Some(y)) = (s.get(&plan.x.key), s.get(&plan.y.key)) else { continue };
        if !(inside(x, xs) && inside(y, ys)) {
            continue;
        }
        let design = matches!(s.role, qfi::sim::Role::Design | qfi::sim::Role::Nominal);
        // Situations at one point share its mark: `S1, S2`.
        match marks.iter_mut().find(|m| m.1 == x && m.2 == y && m.3 == design) {
            Some(m) => m.0 = format!("{}, {n}", m.0),
            None => marks.push((n.to_string(), x, y, design)),
        }
    }
    marks
}
