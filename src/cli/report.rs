//! `qfi report`: the Monte Carlo table.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::plant::{PlantCommand, dispatch, load_situation};
use super::progress::RunBar;
use super::{CliError, emit, shard};
use qfi::control::{ControllerSpec, Drives};
use qfi::sim::IntegratorKind;
use qfi::sim::family::Family;
use qfi::sim::plant_name::PlantId;
use qfi::sim::report::{CellStats, Sweep, run_cells_observed, run_jobs, summarise_cells};
use qfi::sim::scenario::{Catalogue, Reporting, Swept};

/// Situations a `--family` report draws without `--count`.
pub const DEFAULT_FAMILY_COUNT: usize = 40;

/// Most seeds a report runs per cell.
pub const MAX_SEEDS: u64 = 10_000_000;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ReportArgs {
    #[command(subcommand)]
    pub command: Option<ReportCommand>,
    /// Plant: cartpole, cartpole-physical, wip or manipulator.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Manipulator only: the chain from this JSON file in every situation.
    #[arg(long)]
    pub chain: Option<std::path::PathBuf>,
    /// Comma-separated situations (presets or files) [default: S1,S2,S3,S4; R1,R2,R3 for wip;
    /// nominal, control-noise, measurement-noise for the manipulator].
    #[arg(long, value_delimiter = ',', conflicts_with = "family")]
    pub situations: Vec<String>,
    /// Report on the situations a family draws (a `qfi-family` file, e.g.
    /// kb/families/cartpole-wide.json): each situation's rows, then every controller across the
    /// family — its failures over all runs, and against `--reference` in how many situations it
    /// is better or worse (each test at 5 %, and after Holm's correction).
    #[arg(long, value_name = "FAMILY.json")]
    pub family: Option<PathBuf>,
    /// With --family: how many of its situations (the first N it draws) [default: 40].
    #[arg(long, requires = "family")]
    pub count: Option<usize>,
    /// Controllers to compare (one SPEC per value; repeat the flag or list them).
    #[arg(long = "controllers", num_args = 1.., value_name = "SPEC")]
    pub controllers: Vec<String>,
    /// Number of seeds per cell (seeds first-seed .. first-seed+N-1) [default: 200; 65 for the
    /// manipulator, as in the paper].
    #[arg(long)]
    pub seeds: Option<u64>,
    /// First seed [default: 100001, past the noise seeds every design step uses (1, 2, …), so
    /// the table is measured on seeds the design never saw; 1 for the manipulator, whose
    /// shipped results were measured on seeds 1–65]. A report warns when its seeds overlap
    /// the design seeds its controllers' files record.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Compare every row with this controller on the same situation and seeds: Fisher's exact
    /// test on failures, Mann–Whitney U on the ISE of the runs both kept up (two-sided, 5 %).
    /// Added to the controllers when not among them.
    #[arg(long, value_name = "SPEC")]
    pub reference: Option<String>,
    /// Override one situation field in every situation (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Sweep one situation field: KEY=START:END:STEP (e.g. delay=0:0.06:0.005).
    #[arg(long)]
    pub sweep: Option<String>,
    /// Draw one run (the first seed) of every controller, overlaid, to this .svg/.png: θ, z and
    /// kp (the paper's Fig. 12); for the manipulator its motion (Fig. 21).
    #[arg(long)]
    pub figure: Option<std::path::PathBuf>,
    /// The situation of `--figure` (default: S3, or control-noise for the manipulator, when it
    /// is reported; else the first).
    #[arg(long)]
    pub figure_situation: Option<String>,
    /// With --sweep: draw failure rate and the compared metric's mean (ISE; the manipulator's
    /// position error) against the swept value, per controller (in the first situation), to
    /// this .svg/.png.
    #[arg(long)]
    pub curve: Option<std::path::PathBuf>,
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
pub enum ReportCommand {
    /// Join the parts of a sharded report (`report … --shard K/N --out PART.json`): prints
    /// exactly what the unsharded report prints. Refuses parts of different reports, or with a
    /// share missing or given twice.
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    #[command(flatten)]
    pub parts: shard::MergeFlags,
}

/// What a report computes (its flags but the output ones), as a part file records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Work {
    plant: String,
    #[serde(default)]
    chain: Option<PathBuf>,
    situations: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    family: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    count: Option<usize>,
    controllers: Vec<String>,
    seeds: Option<u64>,
    seed: Option<u64>,
    reference: Option<String>,
    set: Vec<String>,
    sweep: Option<String>,
}

impl Work {
    fn of(a: &ReportArgs) -> Work {
        Work {
            plant: a.plant.clone(),
            chain: a.chain.clone(),
            situations: a.situations.clone(),
            family: a.family.clone(),
            count: a.count,
            controllers: a.controllers.clone(),
            seeds: a.seeds,
            seed: a.seed,
            reference: a.reference.clone(),
            set: a.set.clone(),
            sweep: a.sweep.clone(),
        }
    }

    fn args(self, json: bool, out: Option<PathBuf>) -> ReportArgs {
        ReportArgs {
            command: None,
            plant: self.plant,
            chain: self.chain,
            situations: self.situations,
            family: self.family,
            count: self.count,
            controllers: self.controllers,
            seeds: self.seeds,
            seed: self.seed,
            reference: self.reference,
            set: self.set,
            sweep: self.sweep,
            figure: None,
            figure_situation: None,
            curve: None,
            json,
            quiet: true,
            sharding: shard::ShardFlags { shard: None, out },
        }
    }
}

/// The tag of a sharded report's part file.
const PART_FORMAT: &str = "qfi-report-part";

/// Everything a report runs, loaded from its flags.
struct Plan<S: Catalogue> {
    scenario: S,
    situations: Vec<Swept<S::Situation>>,
    controllers: Vec<ControllerSpec>,
    reference: Option<usize>,
    seeds: Vec<u64>,
    sweep: Option<Sweep>,
    /// The family the situations were drawn from, and how many.
    family: Option<(Family, usize)>,
}

impl<S: Catalogue> Plan<S> {
    /// A digest of what the runs depend on (the scenario, the situations, the controllers with
    /// everything their files held, the seeds), so that parts of one report are known apart
    /// from parts of another, or of the same flags after a file changed.
    fn fingerprint(&self) -> String {
        shard::fingerprint(&format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}",
            self.scenario, self.situations, self.controllers, self.reference, self.seeds
        ))
    }
}

/// Loads the controllers a report compares and its `--reference` (added to them when not
/// among them, by label); the reference's index.
fn controllers_and_reference(
    names: &[String],
    reference: Option<&str>,
    drives: Drives,
) -> Result<(Vec<ControllerSpec>, Option<usize>), CliError> {
    let mut controllers: Vec<ControllerSpec> =
        names.iter().map(|c| ControllerSpec::load(c, drives)).collect::<Result<_, _>>()?;
    let Some(r) = reference else { return Ok((controllers, None)) };
    let spec = ControllerSpec::load(r, drives).map_err(|e| CliError::bad(format!("--reference: {e}")))?;
    let index = match controllers.iter().position(|c| c.label() == spec.label()) {
        Some(i) => i,
        None => {
            controllers.push(spec);
            controllers.len() - 1
        }
    };
    Ok((controllers, Some(index)))
}

/// The report's Markdown: a title line, then the scenario's table.
fn markdown<S: Reporting>(plant: &str, seeds: &[u64], rows: &[S::Row]) -> String {
    let (first, last) = (seeds.first().copied().unwrap_or(0), seeds.last().copied().unwrap_or(0));
    format!("# {plant} — {} seeds per cell (seeds {first}–{last})\n\n", seeds.len()) + &S::markdown(rows)
}

/// At least one seed, at most [`MAX_SEEDS`], and the last seed representable.
pub(super) fn check_seeds(n: u64, first: u64) -> Result<(), CliError> {
    if n == 0 || n > MAX_SEEDS {
        return Err(CliError::bad(format!("--seeds: expected 1..={MAX_SEEDS}, found {n}")));
    }
    if first.checked_add(n - 1).is_none() {
        return Err(CliError::bad(format!("--seed {first} with --seeds {n}: the seeds run past 2^64 − 1")));
    }
    Ok(())
}

/// Refuses a test family that designed one of the controllers (their files record it as their
/// `design_family`, or it states "role": "design"), and warns (stderr, when `warn`) for each
/// situation that is one of a controller's design draws: its runs test nothing.
fn check_design_families<S: Catalogue>(
    controllers: &[ControllerSpec],
    family: Option<&Family>,
    path: Option<&std::path::Path>,
    situations: &[S::Situation],
    warn: bool,
) -> Result<(), CliError> {
    if let (Some(f), Some(path)) = (family, path)
        && f.role == qfi::sim::Role::Design
    {
        return Err(CliError::bad(format!(
            "--family {}: `{}` is a design family (role design): a report tests on a test family, drawn with another seed",
            path.display(),
            f.name
        )));
    }
    for c in controllers {
        let designs = match c.design_families() {
            Ok(d) => d,
            Err(e) => {
                if warn {
                    eprintln!("warning: {}: cannot tell which design family it was made on: {e}", c.label());
                }
                continue;
            }
        };
        for d in &designs {
            if let (Some(f), Some(path)) = (family, path)
                && f.designed(d)
            {
                return Err(CliError::bad(format!(
                    "--family {}: `{}` designed {} (its first {} draws; seed {}): test on a family drawn with another seed",
                    path.display(),
                    f.name,
                    c.label(),
                    d.count,
                    d.seed
                )));
            }
            if !warn {
                continue;
            }
            for s in situations {
                let name = S::situation_name(s);
                let drawn = name
                    .rsplit_once('#')
                    .filter(|(n, _)| *n == d.name)
                    .and_then(|(_, k)| k.parse::<usize>().ok())
                    .is_some_and(|k| (1..=d.count).contains(&k));
                if drawn {
                    eprintln!(
                        "warning: {name} is one of {}'s design situations (the first {} draws of the design family {}): its runs are not a test",
                        c.label(),
                        d.count,
                        d.name
                    );
                }
            }
        }
    }
    Ok(())
}

/// Warns (stderr) for each controller whose files record design seeds among the test seeds.
fn warn_design_seeds(controllers: &[ControllerSpec], seeds: &[u64]) {
    let (Some(&lo), Some(&hi)) = (seeds.first(), seeds.last()) else { return };
    for c in controllers {
        let design = match c.design_seeds() {
            Ok(seeds) => seeds,
            Err(e) => {
                eprintln!("warning: {}: cannot tell which seeds its design used: {e}", c.label());
                continue;
            }
        };
        let overlap: Vec<u64> = design.into_iter().filter(|s| (lo..=hi).contains(s)).collect();
        if !overlap.is_empty() {
            eprintln!(
                "warning: {}: its design used seeds {overlap:?} among this report's seeds {lo}–{hi}; those runs are not fresh (use --seed past them)",
                c.label()
            );
        }
    }
}

pub fn run(mut a: ReportArgs) -> Result<(), CliError> {
    let job = match a.command.take() {
        Some(ReportCommand::Merge(m)) => {
            let parts = shard::read_parts::<Work>(&m.parts.parts, PART_FORMAT)?;
            let a = parts[0].1.work.clone().args(m.parts.json, m.parts.out.clone());
            Job::Merge(a, parts)
        }
        None => Job::Run(a),
    };
    let (plant, chain) = (job.args().plant.clone(), job.args().chain.clone());
    dispatch(&plant, chain.as_deref(), job)
}

/// A report to run, or the parts of one to merge (`qfi report merge`: the parts are the shares
/// of one report, each once; it reloads what they ran, which must still be what the shards
/// loaded, and summarises the joined runs).
enum Job {
    Run(ReportArgs),
    Merge(ReportArgs, Vec<(PathBuf, shard::Part<Work>)>),
}

impl Job {
    fn args(&self) -> &ReportArgs {
        match self {
            Job::Run(a) | Job::Merge(a, _) => a,
        }
    }
}

impl PlantCommand for Job {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        match self {
            Job::Run(a) => report(a, plant, scenario),
            Job::Merge(mut a, parts) => {
                let plan = plan(&mut a, plant, scenario, false)?;
                let cells = plan.situations.len() * plan.controllers.len();
                let n = plan.controllers.len();
                let problem = |cell: usize, m: &S::Metrics| S::record_problem(m, &plan.controllers[cell % n]);
                let runs =
                    shard::join_runs(&parts, &plan.fingerprint(), cells, plan.seeds.len(), S::from_record, problem)?;
                let rows = summarise_cells::<S>(&plan.situations, &plan.controllers, &runs, plan.reference);
                output(&a, &plan, &rows, &runs)
            }
        }
    }
}

fn report<S: Catalogue>(mut a: ReportArgs, plant: &PlantId, scenario: S) -> Result<(), CliError> {
    let shard = a.sharding.shard.as_deref().map(shard::parse_shard).transpose()?;
    if shard.is_some() {
        if a.figure.is_some() || a.curve.is_some() {
            return Err(CliError::bad("--shard: --figure and --curve are drawn by the unsharded report"));
        }
        if a.sharding.out.is_none() {
            return Err(CliError::bad("--shard: needs --out PART.json, the partial result"));
        }
    }
    let plan = plan(&mut a, plant, scenario, true)?;
    // The work as run (the default situations, seed count and first seed filled in), so that
    // flags left to their defaults and the same values given are one work.
    let work = Work { seeds: Some(plan.seeds.len() as u64), seed: plan.seeds.first().copied(), ..Work::of(&a) };
    let cells = plan.situations.len() * plan.controllers.len();
    let total = cells * plan.seeds.len();
    if let (Some((k, n)), Some(out)) = (shard, &a.sharding.out) {
        let jobs = shard::share(k, n, total);
        let bar = RunBar::new("report", jobs.len(), a.quiet).map_err(CliError::failed)?;
        let runs = run_jobs(&plan.scenario, &plan.situations, &plan.controllers, &plan.seeds, &jobs, &|| bar.inc())
            .map_err(CliError::bad)?;
        bar.finish(jobs.len());
        let records = runs.iter().map(S::to_record);
        shard::write_part(out, PART_FORMAT, work, plan.fingerprint(), (k, n), total, &jobs, records)?;
        return Ok(());
    }
    let bar = RunBar::new("report", total, a.quiet).map_err(CliError::failed)?;
    let runs = run_cells_observed(&plan.scenario, &plan.situations, &plan.controllers, &plan.seeds, &|| bar.inc())
        .map_err(CliError::bad)?;
    bar.finish(total);
    let rows = summarise_cells::<S>(&plan.situations, &plan.controllers, &runs, plan.reference);
    figure(&a, plant, &plan)?;
    curve(&a, &plan, &runs)?;
    output(&a, &plan, &rows, &runs)
}

/// Loads what the flags name (filling in the plant's default situations), checks the seeds and
/// the plot paths, and warns where the controllers' design seeds overlap the report's.
/// `warn`: whether to warn of overlapping design seeds (the shards of a merge have warned).
fn plan<S: Catalogue>(a: &mut ReportArgs, plant: &PlantId, scenario: S, warn: bool) -> Result<Plan<S>, CliError> {
    let n_seeds = a.seeds.unwrap_or(plant.report_seeds());
    let family = match &a.family {
        None => None,
        Some(path) => {
            let family = Family::read(path).map_err(CliError::bad)?;
            let count = a.count.unwrap_or(DEFAULT_FAMILY_COUNT);
            Some((super::situation::draw_family(plant, &scenario, &family, path, count)?, family, count))
        }
    };
    if a.situations.is_empty() && family.is_none() {
        a.situations = plant.report_situations().iter().map(|s| s.to_string()).collect();
    }
    let names: Vec<String> = if a.controllers.is_empty() {
        if plant.report_controllers().is_empty() {
            return Err(CliError::bad(format!(
                "--controllers: --plant {plant} has no default controllers; name its own (e.g. pid:KP,KD,KI)"
            )));
        }
        plant.report_controllers().iter().map(|c| c.to_string()).collect()
    } else {
        a.controllers.clone()
    };
    let first = a.seed.unwrap_or(plant.report_first_seed());
    check_seeds(n_seeds, first)?;
    let sweep: Option<Sweep> =
        a.sweep.as_deref().map(str::parse).transpose().map_err(|e| CliError::bad(format!("--sweep {e}")))?;
    let mut bases = Vec::new();
    for name in &a.situations {
        bases.push(load_situation(plant, &scenario, "--situations", name, &a.set, None)?);
    }
    // A family's situations (`--situations` is refused beside it) take `--set` after the draw.
    let family = match family {
        None => None,
        Some((drawn, family, count)) => {
            for mut s in drawn {
                for kv in &a.set {
                    S::set(&mut s, kv).map_err(|e| CliError::bad(e.flagged("--set")))?;
                }
                bases.push(s);
            }
            Some((family, count))
        }
    };
    let joints = S::joints(&bases[0]);
    if let Some(s) = bases.iter().find(|s| S::joints(s) != joints) {
        return Err(CliError::bad(format!(
            "--situations: {} has {} joints, {} has {joints}; one report compares one chain",
            S::situation_name(s),
            S::joints(s),
            S::situation_name(&bases[0])
        )));
    }
    let (controllers, reference) = controllers_and_reference(&names, a.reference.as_deref(), S::drives(&bases[0]))?;
    check_design_families::<S>(&controllers, family.as_ref().map(|(f, _)| f), a.family.as_deref(), &bases, warn)?;
    let mut situations = Vec::new();
    for base in bases {
        match &sweep {
            None => situations.push((base, None)),
            Some(sweep) => situations.extend(sweep.apply::<S>(&base).map_err(|e| CliError::bad(e.flagged("--set")))?),
        }
    }
    for p in [&a.figure, &a.curve].into_iter().flatten() {
        super::plot::check_extension(p)?;
    }
    if a.curve.is_some() && sweep.is_none() {
        return Err(CliError::bad("--curve needs --sweep KEY=START:END:STEP"));
    }
    let runs = situations.len().checked_mul(controllers.len()).and_then(|c| c.checked_mul(n_seeds as usize));
    shard::check_runs(runs, "--seeds × --situations × --controllers")?;
    let seeds: Vec<u64> = (first..=first + (n_seeds - 1)).collect();
    if warn {
        warn_design_seeds(&controllers, &seeds);
    }
    Ok(Plan { scenario, situations, controllers, reference, seeds, sweep, family })
}

/// `--figure`: one run (the first seed) of every controller in one situation.
fn figure<S: Catalogue>(a: &ReportArgs, plant: &PlantId, plan: &Plan<S>) -> Result<(), CliError> {
    let Some(path) = &a.figure else { return Ok(()) };
    let first = plan.seeds[0];
    let name = a.figure_situation.clone().unwrap_or_else(|| match plant.figure_situation() {
        Some(f) if a.situations.contains(&f) => f,
        _ => S::situation_name(&plan.situations[0].0).to_string(),
    });
    // A situation of the report by its name (a family's `NAME#k`), else a preset or file.
    let s = match plan.situations.iter().find(|(s, sweep)| sweep.is_none() && S::situation_name(s) == name) {
        Some((s, _)) => s.clone(),
        None => load_situation(plant, &plan.scenario, "--figure-situation", &name, &a.set, None)?,
    };
    let mut runs = Vec::new();
    for c in &plan.controllers {
        let out = plan.scenario.simulate(&s, c, first, true, IntegratorKind::Rk4).map_err(CliError::bad)?;
        if let Some(t) = out.trace {
            runs.push((format!("{}{}", c.label(), S::figure_note(&out.metrics)), t));
        }
    }
    let title = format!("{} · {} · seed {}", a.plant, S::situation_name(&s), first);
    S::figure(path, &title, &s, &runs).map_err(CliError::failed)
}

/// `--curve`: the failure rate and the compared metric's mean against the swept value, per
/// controller, in the first situation.
fn curve<S: Catalogue>(a: &ReportArgs, plan: &Plan<S>, cells: &[Vec<S::Metrics>]) -> Result<(), CliError> {
    let (Some(path), Some(Sweep { key, values })) = (&a.curve, &plan.sweep) else { return Ok(()) };
    let nc = plan.controllers.len();
    let mut fail_curves = Vec::new();
    let mut mean_curves = Vec::new();
    for (c, spec) in plan.controllers.iter().enumerate() {
        // The first situation's cells are the first `values.len()` swept ones.
        let stats: Vec<CellStats> = (0..values.len()).map(|i| CellStats::of::<S>(&cells[i * nc + c])).collect();
        let label = spec.label();
        fail_curves.push((label.clone(), stats.iter().zip(values).map(|(st, v)| (*v, st.failure_rate())).collect()));
        mean_curves.push((label, stats.iter().zip(values).map(|(st, v)| (*v, st.compared_mean)).collect()));
    }
    let first = S::situation_name(&plan.situations[0].0);
    let title = format!("{} · {first} · {} seeds per point", a.plant, plan.seeds.len());
    let mean_title = format!("mean {} of runs that did not fail", S::COMPARED_HEADING.0);
    qfi::sim::plot::plot_curves(path, &title, key, &[("failure rate", fail_curves), (&mean_title, mean_curves)])
        .map_err(CliError::failed)
}

/// The table (or JSON) to stdout or `--out`; with a family, its summary after the rows.
fn output<S: Catalogue>(
    a: &ReportArgs,
    plan: &Plan<S>,
    rows: &[S::Row],
    cells: &[Vec<S::Metrics>],
) -> Result<(), CliError> {
    let family = plan.family.as_ref().map(|(f, count)| {
        let summary = qfi::sim::family::summarise::<S>(&plan.situations, &plan.controllers, cells, plan.reference);
        (f, *count, summary)
    });
    let text = if a.json {
        let mut v = json!({
            "plant": a.plant,
            "seeds": plan.seeds.len(),
            "first_seed": plan.seeds[0],
            "sweep": a.sweep,
            "reference": plan.reference.map(|r| plan.controllers[r].label()),
            "rows": rows,
        });
        if let Some((f, count, summary)) = &family {
            v["family"] = json!({"name": f.name, "seed": f.seed, "count": count, "rows": summary});
        }
        format!("{v}\n")
    } else {
        let mut text = markdown::<S>(&a.plant, &plan.seeds, rows);
        if let Some((f, count, summary)) = &family {
            let title = format!("{} ({count} situations drawn with seed {})", f.name, f.seed);
            text += &qfi::sim::family::markdown(&title, S::COMPARED_HEADING.0, summary);
        }
        text
    };
    emit(a.sharding.out.as_deref(), &text)
}
