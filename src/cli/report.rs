//! `qfi report`: the Monte Carlo table.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::{CliError, emit, shard};
use qfi::control::{ControllerSpec, Drives};
use qfi::plant::CartPoleModel;
use qfi::sim::PlantName;
use qfi::sim::report::{CartPoleLoop, Row, Sweep, run_jobs, run_report_observed, summarise_cells};

use super::progress::RunBar;
use qfi::sim::scenario::{Scenario, Swept};
use qfi::sim::situation::Situation;

/// The first seed of a report: test seeds, disjoint from the design steps' noise seeds.
pub const TEST_SEED: u64 = 100_001;

/// Most seeds a report runs per cell.
pub const MAX_SEEDS: u64 = 10_000_000;

/// The controllers a report compares when none are named: the GA-PID baseline of S1, FC1,
/// FC2, QFI over FC1 and FC2 with each correlation (default gate settings) and with the
/// settings `qfi sco qfi` chose on S1 and S2, and the two baselines every QFI claim needs: a
/// fixed PID at the tuned QFI's own time-mean gains (same situation and seed), and one PID
/// designed by GA on S1 and S2 together with the criterion of the QFI design.
pub const DEFAULT_CONTROLLERS: [&str; 9] = [
    "pid:kb/cartpole/pid-s1.json",
    "fc:kb/cartpole/kb1.json",
    "fc:kb/cartpole/kb2.json",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json:spatial",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json:temporal",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json:spacetime",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json",
    "mean-gains:qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json",
    "pid:kb/cartpole/pid-s1s2.json",
];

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
    /// Comma-separated situations (presets or files) [default: S1,S2,S3,S4; R1,R2,R3 for wip].
    #[arg(long, value_delimiter = ',')]
    pub situations: Vec<String>,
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
    /// Draw θ, z and kp of one run (the first seed) of every controller, overlaid (the paper's
    /// Fig. 12), to this .svg/.png.
    #[arg(long)]
    pub figure: Option<std::path::PathBuf>,
    /// The situation of `--figure` (default: S3 when it is reported, else the first).
    #[arg(long)]
    pub figure_situation: Option<String>,
    /// With --sweep: draw failure rate and mean ISE against the swept value, per controller (in
    /// the first situation), to this .svg/.png.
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
    situations: Vec<String>,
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
            situations: a.situations.clone(),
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
            chain: None,
            situations: self.situations,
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

/// Everything a cart-pole report runs, loaded from its flags.
struct Plan {
    model: CartPoleModel,
    situations: Vec<Swept<Situation>>,
    controllers: Vec<ControllerSpec>,
    reference: Option<usize>,
    seeds: Vec<u64>,
    sweep: Option<Sweep>,
}

impl Plan {
    /// A digest of what the runs depend on (the situations, the controllers with everything
    /// their files held, the seeds, the model), so that parts of one report are known apart
    /// from parts of another, or of the same flags after a file changed.
    fn fingerprint(&self) -> String {
        shard::fingerprint(&format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}",
            self.model, self.situations, self.controllers, self.reference, self.seeds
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

/// The situations a plant's report covers by default.
fn plant_situations(plant: PlantName) -> Vec<String> {
    plant.report_situations().iter().map(|s| s.to_string()).collect()
}

/// The report's Markdown: a title line, then the scenario's table.
fn markdown<S: Scenario>(plant: &str, seeds: &[u64], rows: &[S::Row]) -> String {
    let (first, last) = (seeds.first().copied().unwrap_or(0), seeds.last().copied().unwrap_or(0));
    format!("# {plant} — {} seeds per cell (seeds {first}–{last})\n\n", seeds.len()) + &S::markdown(rows)
}

/// At least one seed, at most [`MAX_SEEDS`], and the last seed representable.
pub(super) fn check_seeds(n: u64, first: u64) -> Result<(), CliError> {
    if n == 0 || n > MAX_SEEDS {
        return Err(CliError::bad(format!("--seeds: expected 1..={MAX_SEEDS}, found {n}")));
    }
    if first.checked_add(n).is_none() {
        return Err(CliError::bad(format!("--seed {first} with --seeds {n}: the seeds run past 2^64 − 1")));
    }
    Ok(())
}

/// Warns (stderr) for each controller whose files record design seeds among the test seeds.
fn warn_design_seeds(controllers: &[ControllerSpec], seeds: &[u64]) {
    warn_overlap(controllers.iter().map(|c| (c.label(), c.design_seeds())), seeds);
}

fn warn_overlap(controllers: impl Iterator<Item = (String, Vec<u64>)>, seeds: &[u64]) {
    let (Some(&lo), Some(&hi)) = (seeds.first(), seeds.last()) else { return };
    for (label, design) in controllers {
        let overlap: Vec<u64> = design.into_iter().filter(|s| (lo..=hi).contains(s)).collect();
        if !overlap.is_empty() {
            eprintln!(
                "warning: {label}: its design used seeds {overlap:?} among this report's seeds {lo}–{hi}; those runs are not fresh (use --seed past them)"
            );
        }
    }
}

/// The manipulator's controllers when none are named: the per-joint GA-PID, the seven FCs and
/// QFI over neighbouring links, as `qfi sco arm` built them.
pub const ARM_CONTROLLERS: [&str; 3] = [
    "pid:kb/manipulator/arm-pid.json",
    "fc:kb/manipulator/arm-fc.json",
    "qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json",
];

pub fn run(mut a: ReportArgs) -> Result<(), CliError> {
    if let Some(ReportCommand::Merge(m)) = a.command.take() {
        return merge(m);
    }
    if super::simulate::plant_name(&a.plant)? == PlantName::Manipulator {
        if a.sharding.shard.is_some() {
            return Err(CliError::bad(
                "--shard: not available for --plant manipulator (its 65-run report runs in seconds)",
            ));
        }
        return run_arm(a);
    }
    let shard = a.sharding.shard.as_deref().map(shard::parse_shard).transpose()?;
    if shard.is_some() {
        if a.figure.is_some() || a.curve.is_some() {
            return Err(CliError::bad("--shard: --figure and --curve are drawn by the unsharded report"));
        }
        if a.sharding.out.is_none() {
            return Err(CliError::bad("--shard: needs --out PART.json, the partial result"));
        }
    }
    let work = Work::of(&a);
    let plan = plan(&mut a)?;
    if let (Some((k, n)), Some(out)) = (shard, &a.sharding.out) {
        let cells = plan.situations.len() * plan.controllers.len();
        let total = cells * plan.seeds.len();
        let jobs = shard::share(k, n, total);
        let bar = RunBar::new("report", jobs.len(), a.quiet).map_err(CliError::failed)?;
        let runs = run_jobs(
            &CartPoleLoop { model: plan.model },
            &plan.situations,
            &plan.controllers,
            &plan.seeds,
            &jobs,
            &|| bar.inc(),
        )
        .map_err(CliError::bad)?;
        bar.finish(jobs.len());
        shard::write_part(out, PART_FORMAT, work, plan.fingerprint(), (k, n), total, &jobs, &runs)?;
        return Ok(());
    }
    let total = plan.situations.len() * plan.controllers.len() * plan.seeds.len();
    let bar = RunBar::new("report", total, a.quiet).map_err(CliError::failed)?;
    let rows = run_report_observed(
        &CartPoleLoop { model: plan.model },
        &plan.situations,
        &plan.controllers,
        &plan.seeds,
        plan.reference,
        &|| bar.inc(),
    )
    .map_err(CliError::bad)?;
    bar.finish(total);
    draw(&a, &plan, &rows)?;
    output(&a, &plan, &rows)
}

/// Loads what the flags name (filling in the plant's default situations), checks the seeds and
/// the plot paths, and warns where the controllers' design seeds overlap the report's.
fn plan(a: &mut ReportArgs) -> Result<Plan, CliError> {
    if a.chain.is_some() {
        return Err(CliError::bad("--chain: only for --plant manipulator"));
    }
    let n_seeds = a.seeds.unwrap_or(200);
    let (plant, model) = super::simulate::plant_model(&a.plant)?;
    if a.situations.is_empty() {
        a.situations = plant_situations(plant);
    }
    if plant == PlantName::Wip && a.controllers.is_empty() {
        return Err(CliError::bad(
            "--controllers: the default controllers are the cart-pole's; name the robot's (e.g. pid:KP,KD,KI)",
        ));
    }
    let first = a.seed.unwrap_or(TEST_SEED);
    check_seeds(n_seeds, first)?;
    let names: Vec<String> =
        if a.controllers.is_empty() { DEFAULT_CONTROLLERS.map(String::from).to_vec() } else { a.controllers.clone() };
    let (controllers, reference) = controllers_and_reference(&names, a.reference.as_deref(), Drives::Loop)?;
    let sweep: Option<Sweep> =
        a.sweep.as_deref().map(str::parse).transpose().map_err(|e| CliError::bad(format!("--sweep {e}")))?;
    let mut situations = Vec::new();
    for name in &a.situations {
        let base = super::simulate::situation(name, &a.set, None)?;
        super::simulate::check_plant(plant, &base)?;
        match &sweep {
            None => situations.push((base, None)),
            Some(sweep) => situations.extend(sweep.apply(&base).map_err(|e| CliError::bad(e.flagged("--set")))?),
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
    let seeds: Vec<u64> = (first..first + n_seeds).collect();
    warn_design_seeds(&controllers, &seeds);
    Ok(Plan { model, situations, controllers, reference, seeds, sweep })
}

/// `--figure` and `--curve`.
fn draw(a: &ReportArgs, plan: &Plan, rows: &[Row]) -> Result<(), CliError> {
    let (model, controllers, first) = (plan.model, &plan.controllers, plan.seeds[0]);
    if let Some(path) = &a.figure {
        let name = a.figure_situation.clone().unwrap_or_else(|| {
            if a.situations.iter().any(|s| s == "S3") { "S3".into() } else { a.situations[0].clone() }
        });
        let s = super::simulate::situation(&name, &a.set, None)?;
        let mut runs = Vec::new();
        for c in controllers {
            let out = qfi::sim::simulate_spec(&s, model, c, first, true).map_err(CliError::bad)?;
            let status = match out.metrics.failure {
                Some(_) => format!(" (fell at {:.1} s)", out.metrics.t_end),
                None => String::new(),
            };
            if let Some(t) = out.trace {
                runs.push((format!("{}{status}", c.label()), t));
            }
        }
        let title = format!("{} · {} · seed {}", a.plant, s.name, first);
        qfi::sim::plot::plot_overlay(path, &title, &runs, &["theta", "z", "kp"]).map_err(CliError::failed)?;
    }
    if let (Some(path), Some(Sweep { key, values })) = (&a.curve, &plan.sweep) {
        let first = &plan.situations[0].0.name;
        let mut fail_curves = Vec::new();
        let mut ise_curves = Vec::new();
        for c in controllers {
            let label = c.label();
            let cells: Vec<&Row> = rows.iter().filter(|r| r.controller == label && &r.situation == first).collect();
            fail_curves.push((
                label.clone(),
                cells.iter().zip(values).map(|(r, v)| (*v, r.failures as f64 / r.seeds as f64)).collect(),
            ));
            ise_curves.push((label, cells.iter().zip(values).map(|(r, v)| (*v, r.ise_mean)).collect()));
        }
        let title = format!("{} · {} · {} seeds per point", a.plant, first, plan.seeds.len());
        qfi::sim::plot::plot_curves(
            path,
            &title,
            key,
            &[("failure rate", fail_curves), ("mean ISE of runs that did not fail", ise_curves)],
        )
        .map_err(CliError::failed)?;
    }
    Ok(())
}

/// The table (or JSON) to stdout or `--out`.
fn output(a: &ReportArgs, plan: &Plan, rows: &[Row]) -> Result<(), CliError> {
    let text = if a.json {
        let v = json!({
            "plant": a.plant,
            "seeds": plan.seeds.len(),
            "first_seed": plan.seeds[0],
            "sweep": a.sweep,
            "reference": plan.reference.map(|r| plan.controllers[r].label()),
            "rows": rows,
        });
        format!("{v}\n")
    } else {
        markdown::<CartPoleLoop>(&a.plant, &plan.seeds, rows)
    };
    emit(a.sharding.out.as_deref(), &text)
}

/// `qfi report merge`: checks that the parts are the shares of one report, each once, reloads
/// what it ran (which must still be what the shards loaded) and summarises the joined runs.
fn merge(m: MergeArgs) -> Result<(), CliError> {
    let m = m.parts;
    let parts = shard::read_parts::<Work>(&m.parts, PART_FORMAT)?;
    let mut a = parts[0].1.work.clone().args(m.json, m.out.clone());
    let plan = plan(&mut a)?;
    let cells = plan.situations.len() * plan.controllers.len();
    let runs = shard::join_runs(&parts, &plan.fingerprint(), cells, plan.seeds.len())?;
    let rows = summarise_cells::<CartPoleLoop>(&plan.situations, &plan.controllers, &runs, plan.reference);
    output(&a, &plan, &rows)
}

/// `--plant manipulator`: FC vs QFC (and the GA-PID) over 65 seeds per situation.
fn run_arm(a: ReportArgs) -> Result<(), CliError> {
    use qfi::sim::arm::{ArmSituation, ManipulatorLoop};
    if !a.set.is_empty() || a.sweep.is_some() || a.curve.is_some() {
        return Err(CliError::bad("--plant manipulator: --set, --sweep and --curve are not available for the arm"));
    }
    let n_seeds = a.seeds.unwrap_or(65);
    let first = a.seed.unwrap_or(super::simulate::DEFAULT_SEED);
    check_seeds(n_seeds, first)?;

    let names: Vec<String> =
        if a.situations.is_empty() { plant_situations(PlantName::Manipulator) } else { a.situations.clone() };
    let load = |n: &str| -> Result<ArmSituation, CliError> {
        let mut s = ArmSituation::load(n).map_err(|e| CliError::bad(format!("--situations: {e}")))?;
        if let Some(c) = &a.chain {
            s.use_chain(c).map_err(|e| CliError::bad(format!("--chain: {e}")))?;
        }
        Ok(s)
    };
    let situations: Vec<ArmSituation> = names.iter().map(|n| load(n)).collect::<Result<_, _>>()?;
    let joints = situations[0].arm.links.len();
    if let Some(s) = situations.iter().find(|s| s.arm.links.len() != joints) {
        return Err(CliError::bad(format!(
            "--situations: {} has {} joints, {} has {joints}; one report compares one chain",
            s.name,
            s.arm.links.len(),
            situations[0].name
        )));
    }
    let specs: Vec<String> =
        if a.controllers.is_empty() { ARM_CONTROLLERS.map(String::from).to_vec() } else { a.controllers.clone() };
    let (controllers, reference) = controllers_and_reference(&specs, a.reference.as_deref(), Drives::Chain(joints))?;
    if let Some(p) = &a.figure {
        super::plot::check_extension(p)?;
    }
    let seeds: Vec<u64> = (first..first + n_seeds).collect();
    warn_overlap(controllers.iter().map(|c| (c.label().to_string(), c.design_seeds())), &seeds);
    let situations: Vec<(ArmSituation, Option<(String, f64)>)> = situations.into_iter().map(|s| (s, None)).collect();
    let total = situations.len() * controllers.len() * seeds.len();
    let bar = RunBar::new("report", total, a.quiet).map_err(CliError::failed)?;
    let rows = run_report_observed(&ManipulatorLoop, &situations, &controllers, &seeds, reference, &|| bar.inc())
        .map_err(CliError::bad)?;
    bar.finish(total);
    if let Some(path) = &a.figure {
        let name = a.figure_situation.clone().unwrap_or_else(|| {
            if names.iter().any(|s| s == "control-noise") { "control-noise".into() } else { names[0].clone() }
        });
        let s = load(&name)?;
        let mut traces = Vec::new();
        for c in &controllers {
            let out = qfi::sim::arm::simulate_arm_spec(&s, c, first, true).map_err(CliError::bad)?;
            let label = format!("{} — error {:.3} m", c.label(), out.metrics.position_error_m);
            if let Some(t) = out.trace {
                traces.push((label, t));
            }
        }
        let runs: Vec<(String, &qfi::sim::Trace)> = traces.iter().map(|(l, t)| (l.clone(), t)).collect();
        let title = format!("manipulator · {} · seed {}", s.name, first);
        qfi::sim::plot::arm_figure(path, &title, &s, &runs).map_err(CliError::failed)?;
    }
    if a.json {
        let v = json!({
            "plant": "manipulator",
            "seeds": seeds.len(),
            "first_seed": first,
            "reference": reference.map(|r| controllers[r].label().to_string()),
            "rows": rows,
        });
        emit(a.sharding.out.as_deref(), &format!("{v}\n"))
    } else {
        emit(a.sharding.out.as_deref(), &markdown::<ManipulatorLoop>("manipulator", &seeds, &rows))
    }
}
