//! `qfi sco …`: the soft computing optimizer's commands.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, Subcommand};
use serde_json::json;

use super::runs::{design_only, interrupt_flag, interrupted};
use super::{CliError, emit};
use qfi::sco::ga;

use super::plant::PlantCommand;
use super::progress::Progress;
use qfi::control::Gains;
use qfi::sco::pid::{GainCoding, PidDesign, PidTuning};
use qfi::sco::{Criterion, GaConfig, RunControl, StopReason};
use qfi::sim::plant_name::PlantId;
use qfi::sim::scenario::Catalogue;

#[derive(Debug, Subcommand)]
pub enum ScoCommand {
    /// The GA-tuned fixed-gain PID baseline for a design situation and criterion.
    Pid(PidArgs),
    /// The teaching signal: a GA-found step-coded gain schedule and the samples it produces.
    Teach(TeachArgs),
    /// The SCO chain: a fuzzy PID knowledge base from a teaching signal.
    Train(TrainArgs),
    /// The QFI gate's settings for a set of KBs, by GA on the design situations.
    Qfi(QfiArgs),
    /// The manipulator's design: per-joint GA-PID, teaching signals, seven KBs, QFI gate
    /// (`sco arm` is its old name).
    #[command(alias = "arm")]
    Manipulator(super::sco_manipulator::ManipulatorArgs),
}

#[derive(Debug, Args)]
pub struct QfiArgs {
    /// The knowledge bases to fuse: KB1.json,KB2.json,… for one loop; one `qfi-arm-fc` file
    /// (a KB per joint) for the manipulator.
    #[arg(long, value_delimiter = ',', required = true)]
    pub kbs: Vec<PathBuf>,
    /// Design situations, comma-separated (never a test situation such as S3/S4) [default: the
    /// plant's design situations: S1,S2; R1 for wip; nominal; P1].
    #[arg(long, visible_alias = "situation")]
    pub situations: Option<String>,
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Criterion to minimise, averaged over situations and noise seeds (see `sco pid
    /// --criterion`) [default: the metric its report compares: ise; position_error_m for the
    /// manipulator].
    #[arg(long)]
    pub criterion: Option<String>,
    #[arg(long, default_value_t = 3)]
    pub noise_seeds: u64,
    /// Override situation fields (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Let the design see a test-only situation (for experiments; never for shipped results).
    #[arg(long)]
    pub allow_test_situation: bool,
    /// Variants of each design situation, as `sco pid --variants` (repeatable).
    #[arg(long = "variants", value_name = "KEY=V1,V2,…")]
    pub variants: Vec<String>,
    /// How far a variant may move a plant parameter (a fraction, at most 0.1).
    #[arg(long, default_value_t = MAX_VARIANT_BAND)]
    pub variant_band: f64,
    /// Design on a family's first --count draws as well (a `qfi-family` file stating
    /// "role": "design": a test family is refused): beside the situations named, or instead of
    /// the plant's default ones. Every candidate is judged on each draw (a criterion's
    /// `cvar(…)` or `worst(…)` then takes the family's tail); the family is recorded in the
    /// provenance, and a report refuses to test on it.
    #[arg(long, value_name = "FAMILY.json")]
    pub design_family: Option<PathBuf>,
    /// With --design-family: how many of its draws (the first N) [default: 20].
    #[arg(long, requires = "design_family")]
    pub count: Option<usize>,
    /// The PID core the QFI controller runs with, written into its settings (`pid`)
    /// (DESIGN §4.2): KEY=VALUE,… of tf (the derivative filter's time constant, s), anti_windup
    /// (none, conditional or back-calculation), tt (back-calculation's tracking time constant,
    /// s) and derivative (error or measurement) [default: the
    /// one the FCs state; the default core when they state none].
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',')]
    pub pid: Vec<String>,
    /// Fix the correlation (else the GA chooses it).
    #[arg(long)]
    pub correlation: Option<String>,
    /// Largest Δt of temporal correlations, in control samples.
    #[arg(long, default_value_t = 20)]
    pub max_lag: i64,
    /// Let the GA choose qfi's extensions too (`amplified` decoding: the selected state's
    /// probability after interference, which is not in the paper). Without it the GA chooses
    /// among the paper's options only (decoding Q·P_max or the measured state's classical
    /// value).
    #[arg(long)]
    pub extensions: bool,
    /// Let the GA choose a first-order low-pass on each fused gain among these time constants
    /// (seconds; 0: none) — qfi's extension, not the paper's: the gains then follow the state,
    /// not the sensor noise that reaches them through the FCs. Default: none (the paper's gate).
    #[arg(long, value_name = "TAU,…", value_delimiter = ',')]
    pub gain_filters: Vec<f64>,
    /// Hold the fused gains near this fixed PID's (a gains file, e.g. the GA-PID designed on
    /// the same situations): each within a relative band δ the GA chooses in [0, --delta-max]
    /// per gain — qfi's extension, not the paper's. δ = 0 is exactly that PID, and the GA starts
    /// from it too, so the design can always fall back to the gains that hold.
    #[arg(long, value_name = "GAINS.json")]
    pub anchor: Option<PathBuf>,
    /// With --anchor: the widest band the GA may choose (a fraction of each gain).
    #[arg(long, default_value_t = 0.5, requires = "anchor")]
    pub delta_max: f64,
    #[command(flatten)]
    pub ga: GaArgs,
    /// Write the gate config here (atomically); for one loop its provenance goes beside it
    /// (`NAME.provenance.json`), for the manipulator inside it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Teaching signal CSV (t,e,de,ie,kp,kd,ki), from `sco teach` or measured; several
    /// (comma-separated) are merged, rows in the order given. (`--ts` is its old name; elsewhere
    /// `ts` is the sample period.)
    #[arg(long = "signal", alias = "ts", value_name = "TS.csv", value_delimiter = ',', required = true)]
    pub signals: Vec<PathBuf>,
    /// Widen each input range beyond the TS's min/max by this fraction of its width on each
    /// side.
    #[arg(long, default_value_t = 0.0)]
    pub margin: f64,
    /// Complete the grid: cells no rated rule covers get the consequents of the nearest rated
    /// rule, so some rule fires for every input (the paper keeps only the rated rules; where
    /// none fires, its KB outputs the TS's mean gains, a constant). Sugeno only.
    #[arg(long)]
    pub complete: bool,
    /// Each gain's stated maximum KP,KD,KI: every stage keeps every gain the KB can output in
    /// [0, max] [default: the bounds the teaching signal records (`# max_gains:`, as `sco teach`
    /// writes them), else its largest value of each gain].
    #[arg(long, value_name = "KP,KD,KI", value_delimiter = ',')]
    pub gain_max: Vec<f64>,
    /// Write the KB (native JSON) here, atomically, only when the whole chain finished.
    #[arg(long)]
    pub out: PathBuf,
    /// FIS model of the KB: sugeno (zero-order), mamdani or tsukamoto.
    #[arg(long, default_value = "sugeno")]
    pub model: String,
    /// Most terms per input (2..=9).
    #[arg(long, default_value_t = 9)]
    pub max_mfs: usize,
    /// Rule-rating threshold level TL as a fraction of the best rule's rating (default: the
    /// largest TL that keeps 99.5 % of all firing).
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Consequent levels GA2 chooses among.
    #[arg(long, default_value_t = 25)]
    pub levels: usize,
    /// GA3's fitness: error or mutual-information.
    #[arg(long, default_value = "error")]
    pub refine: String,
    /// Epochs of BP on the Sugeno consequents.
    #[arg(long, default_value_t = 300)]
    pub bp_epochs: usize,
    /// Generations of GA1, GA2, GA3.
    #[arg(long, value_delimiter = ',', default_value = "25,40,40")]
    pub stage_generations: Vec<usize>,
    #[arg(long, default_value_t = 30)]
    pub population: usize,
    #[arg(long, default_value_t = super::plant::DEFAULT_SEED)]
    pub seed: u64,
    /// TS rows (evenly strided) that score GA candidates.
    #[arg(long, default_value_t = 3000)]
    pub max_rows: usize,
    /// Checkpoint directory (one file per GA stage); the same command resumes.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    #[arg(long)]
    pub quiet: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct TeachArgs {
    #[command(flatten)]
    pub design: DesignArgs,
    /// How the genome codes the gains: `time` (the paper's step-coded K(t), one gain triple
    /// per segment) or `state` (one gain triple per node of a grid over |e| × |ė|,
    /// interpolated: K depends on the state, so the TS carries state).
    #[arg(long, default_value = "time")]
    pub coding: String,
    /// Time segments of the step-coded schedule (one gain triple each).
    #[arg(long, default_value_t = 10)]
    pub segments: usize,
    /// `--coding state`: the |e| nodes (rad), increasing.
    #[arg(long, value_delimiter = ',', default_value = "0,0.02,0.08,0.25")]
    pub e_nodes: Vec<f64>,
    /// `--coding state`: the |ė| nodes (rad/s), increasing.
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.4,1.5")]
    pub de_nodes: Vec<f64>,
    /// Seed the GA's first population with this PID's gains in every segment (a gains file),
    /// so the schedule found is at least as good as that fixed PID.
    #[arg(long)]
    pub start_from: Option<PathBuf>,
    #[command(flatten)]
    pub ga: GaArgs,
    /// Write the teaching signal CSV here (t,e,de,ie,kp,kd,ki; metadata as # comments).
    #[arg(long)]
    pub out: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// GA settings shared by the SCO commands.
#[derive(Debug, Args)]
pub struct GaArgs {
    /// Population size.
    #[arg(long, default_value_t = 40)]
    pub population: usize,
    /// Generations.
    #[arg(long, default_value_t = 40)]
    pub generations: usize,
    /// Stop after this many generations without improvement.
    #[arg(long)]
    pub stall: Option<usize>,
    /// Stop after this many seconds (checked between generations).
    #[arg(long)]
    pub time_budget: Option<f64>,
    /// Seed of the GA (noise seeds are listed separately).
    #[arg(long, default_value_t = super::plant::DEFAULT_SEED)]
    pub seed: u64,
    /// Checkpoint directory: the run resumes from it and saves to it after every generation.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Append each generation (best, mean fitness) to this CSV.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl GaArgs {
    pub fn config(&self) -> Result<GaConfig, CliError> {
        if let Some(t) = self.time_budget
            && !(t.is_finite() && t > 0.0)
        {
            return Err(CliError::bad("--time-budget: expected a positive number of seconds"));
        }
        Ok(GaConfig {
            population: self.population,
            generations: self.generations,
            stall: self.stall,
            time_budget: self.time_budget.map(std::time::Duration::from_secs_f64),
            seed: self.seed,
            elitism: 2.min(self.population.saturating_sub(1)),
            // The default tournament, within a small population.
            tournament: GaConfig::default().tournament.min(self.population.max(1)),
            ..GaConfig::default()
        })
    }

    pub fn control(&self, name: &str) -> RunControl {
        let interrupt = Arc::new(AtomicBool::new(false));
        let flag = interrupt.clone();
        // A second Ctrl-C kills as usual; the first stops after the current generation.
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        RunControl {
            checkpoint: self.checkpoint.as_ref().map(|d| d.join(format!("{name}.json"))),
            interrupt: Some(interrupt),
            stop_after: None,
        }
    }
}

/// What a design step optimises, and on what.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Plant: cartpole (default), cartpole-physical, wip, manipulator (`sco pid`; `sco teach` for
    /// plants of one joint), or another the library knows.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Design situation (S1 or S2, or a file whose role is not `contingency`); `sco pid` takes
    /// a comma-separated list (`--situations S1,S2`: one PID, the criterion averaged over both)
    /// [default: the plant's first design situation: S1; R1 for wip; nominal].
    #[arg(long, visible_alias = "situations")]
    pub situation: Option<String>,
    /// Criterion to minimise: a sum of the plant's metrics with optional weights
    /// (`ise+0.01*control_effort`; the balancing plants' ise, iae, ise_dtheta, iae_dtheta,
    /// control_effort, entropy_plant, entropy_controller; the manipulator's position_error_m,
    /// joint_ise, overshoot, settling_time_s, control_effort) [default: the metric its report
    /// compares: ise; position_error_m for the manipulator].
    #[arg(long)]
    pub criterion: Option<String>,
    /// Noise seeds each candidate is judged on.
    #[arg(long, default_value_t = 3)]
    pub noise_seeds: u64,
    /// Upper bounds of kp, kd, ki [default: 1000,200,100 for `sco pid`, wide enough for the
    /// gains the shipped KBs reach; 500,100,100 for `sco teach`].
    #[arg(long, value_delimiter = ',')]
    pub max_gains: Vec<f64>,
    /// Override situation fields (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Let a design step see a test-only situation (for experiments; never for shipped results).
    #[arg(long)]
    pub allow_test_situation: bool,
    /// Variants of each design situation, KEY=V1,V2,… (repeatable; every combination is run):
    /// e.g. `--variants init.theta0_deg=5,10,15 --variants plant.m=0.095,0.105`. Every
    /// candidate is judged on all of them (and `sco teach`'s signal records all their runs, so it
    /// covers more of the states the closed loop visits). A plant parameter (`plant.*`,
    /// `arm.*`) may move at most --variant-band from the design situation's own value.
    #[arg(long = "variants", value_name = "KEY=V1,V2,…")]
    pub variants: Vec<String>,
    /// How far a variant may move a plant parameter, as a fraction of the design situation's
    /// value (at most 0.1: every test family goes further); recorded in the provenance.
    #[arg(long, default_value_t = MAX_VARIANT_BAND)]
    pub variant_band: f64,
    /// Design on a family's first --count draws as well (a `qfi-family` file stating
    /// "role": "design": a test family is refused): beside the situations named, or instead of
    /// the plant's default ones. Every candidate is judged on each draw (a criterion's
    /// `cvar(…)` or `worst(…)` then takes the family's tail); the family is recorded in the
    /// provenance, and a report refuses to test on it.
    #[arg(long, value_name = "FAMILY.json")]
    pub design_family: Option<PathBuf>,
    /// With --design-family: how many of its draws (the first N) [default: 20].
    #[arg(long, requires = "design_family")]
    pub count: Option<usize>,
    /// The PID core every candidate runs with, written into the file the design makes
    /// (DESIGN §4.2): KEY=VALUE,… of tf (the derivative filter's time constant, s), anti_windup
    /// (none, conditional or back-calculation), tt (back-calculation's tracking time constant,
    /// s) and derivative (error or measurement) [default: Tf 0.05 s on the error, no
    /// anti-windup].
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',')]
    pub pid: Vec<String>,
}

/// The PID core `--pid` states over `base`.
pub fn core_over(base: qfi::control::PidCore, items: &[String]) -> Result<qfi::control::PidCore, CliError> {
    base.with_items(items.iter().map(String::as_str)).map_err(|e| CliError::bad(format!("--pid: {e}")))
}

/// The widest band a design variant may move a plant parameter by (±10 %).
pub const MAX_VARIANT_BAND: f64 = 0.1;

#[derive(Debug, Args)]
pub struct PidArgs {
    #[command(flatten)]
    pub design: DesignArgs,
    #[command(flatten)]
    pub ga: GaArgs,
    /// Write the gains file here (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: ScoCommand) -> Result<(), CliError> {
    match cmd {
        ScoCommand::Pid(a) => pid(a),
        ScoCommand::Teach(a) => teach(a),
        ScoCommand::Train(a) => train(a),
        ScoCommand::Qfi(a) => qfi(a),
        ScoCommand::Manipulator(a) => super::sco_manipulator::run(a),
    }
}

/// The validated design inputs.
struct Design<S: Catalogue> {
    scenario: S,
    situations: Vec<S::Situation>,
    criterion: Criterion<S::Metrics>,
    max: [f64; 3],
    noise: Vec<u64>,
    /// The design family the situations include the first draws of.
    family: Option<qfi::control::spec::DesignDraws>,
}

/// The most design situations (named, drawn and their variants) one design judges on.
pub const MAX_DESIGN_SITUATIONS: usize = 1000;

/// A design family's first `count` draws (default 20) for `plant`, checked: a family stating
/// "role": "design", of this plant, a count within the limit.
pub fn design_draws<S: Catalogue>(
    plant: &PlantId,
    scenario: &S,
    path: &std::path::Path,
    count: Option<usize>,
) -> Result<(Vec<S::Situation>, qfi::control::spec::DesignDraws), CliError> {
    let family = qfi::sim::family::Family::read(path).map_err(CliError::bad)?;
    if family.role != qfi::sim::Role::Design {
        return Err(CliError::bad(format!(
            "--design-family {}: `{}` is a test family (role {}): no design step may see its draws; a design family states \"role\": \"design\" and a seed no test family shares",
            path.display(),
            family.name,
            family.role
        )));
    }
    let count = count.unwrap_or(DEFAULT_DESIGN_DRAWS);
    if count == 0 || count > MAX_DESIGN_SITUATIONS {
        return Err(CliError::bad(format!(
            "--count: expected 1..={MAX_DESIGN_SITUATIONS} design draws, found {count}"
        )));
    }
    let drawn = super::situation::draw_family(plant, scenario, &family, path, count)
        .map_err(|e| CliError::bad(e.message.replacen("--family", "--design-family", 1)))?;
    Ok((drawn, family.design_draws(count)))
}

/// The draws a design takes of its `--design-family` without `--count`.
pub const DEFAULT_DESIGN_DRAWS: usize = 20;

impl DesignArgs {
    /// Each design situation with every combination of its `--variants`.
    fn expand<S: Catalogue>(&self, situations: Vec<S::Situation>) -> Result<Vec<S::Situation>, CliError> {
        let mut out = Vec::new();
        for s in situations {
            out.extend(variants::<S>(s, &self.variants, self.variant_band)?);
        }
        if out.len() > MAX_DESIGN_SITUATIONS {
            return Err(CliError::bad(format!(
                "--variants: {} design situations (at most {MAX_DESIGN_SITUATIONS})",
                out.len()
            )));
        }
        let ts = out.first().map(S::sample_period);
        if out.iter().any(|s| Some(S::sample_period(s)) != ts) {
            return Err(CliError::bad("--variants: every variant must keep the sample period (one PID has one)"));
        }
        Ok(out)
    }

    /// `several`: whether `--situation` may list more than one; `max_default`: the gain bounds
    /// without `--max-gains`.
    fn load<S: Catalogue>(
        &self,
        plant: &PlantId,
        scenario: S,
        several: bool,
        max_default: [f64; 3],
    ) -> Result<Design<S>, CliError> {
        let drawn = match &self.design_family {
            None => None,
            Some(path) => Some(design_draws(plant, &scenario, path, self.count)?),
        };
        let default = plant.design_situation();
        // With a design family and no situation named, its draws alone.
        let list = match (&self.situation, &drawn) {
            (Some(l), _) => l.as_str(),
            (None, Some(_)) => "",
            (None, None) => &default,
        };
        let names: Vec<&str> = if list.is_empty() { Vec::new() } else { list.split(',').map(str::trim).collect() };
        if names.len() > 1 && !several && drawn.is_none() {
            return Err(CliError::bad(format!("--situation `{list}`: expected one situation")));
        }
        let mut situations = Vec::new();
        for name in names {
            if name.is_empty() {
                return Err(CliError::bad(format!("--situation `{list}`: an empty name")));
            }
            let situation = super::plant::load_situation(plant, &scenario, "--situation", name, &self.set, None)?;
            design_only(
                "--situation",
                S::situation_name(&situation),
                S::role(&situation),
                Some(self.allow_test_situation),
            )?;
            situations.push(situation);
        }
        let family = drawn.map(|(draws, family)| {
            situations.extend(draws);
            family
        });
        let (first, ts) = (&situations[0], S::sample_period(&situations[0]));
        if let Some(s) = situations.iter().find(|s| S::sample_period(s) != ts) {
            return Err(CliError::bad(format!(
                "--situation: {} samples every {ts} s and {} every {} s; one PID has one sample period",
                S::situation_name(first),
                S::situation_name(s),
                S::sample_period(s)
            )));
        }
        if let Some(s) = situations.iter().find(|s| S::joints(s) != S::joints(first)) {
            return Err(CliError::bad(format!(
                "--situation: {} has {} joints and {} has {}; one design has one chain",
                S::situation_name(first),
                S::joints(first),
                S::situation_name(s),
                S::joints(s)
            )));
        }
        let criterion: Criterion<S::Metrics> =
            self.criterion.as_deref().unwrap_or(S::COMPARED).parse().map_err(CliError::bad)?;
        let max: [f64; 3] = match self.max_gains.as_slice() {
            [] => max_default,
            [p, d, i] if [p, d, i].iter().all(|v| v.is_finite() && **v > 0.0) => [*p, *d, *i],
            _ => return Err(CliError::bad("--max-gains: expected three positive numbers KP,KD,KI")),
        };
        if self.noise_seeds == 0 || self.noise_seeds > 10_000 {
            return Err(CliError::bad("--noise-seeds: expected 1..=10000"));
        }
        Ok(Design { scenario, situations, criterion, max, noise: (1..=self.noise_seeds).collect(), family })
    }
}

/// `sco teach`'s gain bounds (those the shipped teaching signals were found in).
const TEACH_MAX_GAINS: [f64; 3] = [500.0, 100.0, 100.0];
/// `sco pid`'s gain bounds: above every gain the shipped KBs can output (kp ≤ 558, kd ≤ 115,
/// ki ≤ 33), so the baseline can reach the gains the fuzzy controllers use.
const PID_MAX_GAINS: [f64; 3] = [1000.0, 200.0, 100.0];

/// The design situation and every combination of the `--variants` values; a plant parameter's
/// values within `band` of the design situation's own.
fn variants<S: Catalogue>(base: S::Situation, specs: &[String], band: f64) -> Result<Vec<S::Situation>, CliError> {
    if !(band.is_finite() && (0.0..=MAX_VARIANT_BAND).contains(&band)) {
        return Err(CliError::bad(format!("--variant-band: expected 0..={MAX_VARIANT_BAND}, found {band}")));
    }
    let own = base.clone();
    let mut out = vec![base];
    for spec in specs {
        let bad = || CliError::bad(format!("--variants `{spec}`: expected KEY=V1,V2,…"));
        let (key, values) = spec.split_once('=').ok_or_else(bad)?;
        let values: Vec<&str> = values.split(',').map(str::trim).filter(|v| !v.is_empty()).collect();
        if values.is_empty() {
            return Err(bad());
        }
        if key.starts_with("plant.") || key.starts_with("arm.") {
            let Some(v0) = S::get(&own, key) else {
                return Err(CliError::bad(format!("--variants {key}: not a number of {}", S::situation_name(&own))));
            };
            for v in &values {
                let x: f64 = v.parse().map_err(|_| bad())?;
                if (x - v0).abs() > band * v0.abs() * (1.0 + 1e-12) {
                    return Err(CliError::bad(format!(
                        "--variants {key}={v}: {:.1} % from the design situation's {v0}; a design variant may move a plant parameter at most ±{:.0} % (--variant-band; test families go further)",
                        100.0 * (x - v0).abs() / v0.abs().max(f64::MIN_POSITIVE),
                        100.0 * band
                    )));
                }
            }
        }
        let mut next = Vec::new();
        for s in &out {
            for v in &values {
                let mut s = s.clone();
                S::set(&mut s, &format!("{key}={v}")).map_err(|e| CliError::bad(format!("--variants: {e}")))?;
                design_only("--variants", S::situation_name(&s), S::role(&s), None)?;
                next.push(s);
            }
        }
        if next.len() > 1000 {
            return Err(CliError::bad(format!("--variants: {} combinations (at most 1000)", next.len())));
        }
        out = next;
    }
    Ok(out)
}

fn teach(a: TeachArgs) -> Result<(), CliError> {
    let plant = a.design.plant.clone();
    super::plant::dispatch(&plant, None, a)
}

impl PlantCommand for TeachArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        use qfi::sco::teach::{Coding, CodingKind};
        let a = self;
        let Design { scenario, situations, criterion, max, noise, family } =
            a.design.load(plant, scenario, false, TEACH_MAX_GAINS)?;
        let situation = situations[0].clone();
        let joints = S::joints(&situation);
        if joints != 1 {
            return Err(CliError::bad(format!(
                "--plant {plant}: its {joints} joints have a teaching signal each and `sco teach` writes one (`qfi sco manipulator` designs the manipulator's)"
            )));
        }
        let samples = (S::duration(&situation) / S::sample_period(&situation)).round() as usize;
        let kind: CodingKind = a.coding.parse().map_err(|e| CliError::bad(format!("--coding: {e}")))?;
        let coding = match kind {
            CodingKind::Time => {
                if a.segments == 0 || a.segments > samples {
                    return Err(CliError::bad(format!("--segments: expected 1..={samples}")));
                }
                Coding::Time { segments: a.segments }
            }
            CodingKind::State => {
                let coding = Coding::State { e: a.e_nodes.clone(), de: a.de_nodes.clone() };
                coding.check().map_err(|e| CliError::bad(format!("--e-nodes/--de-nodes: {e}")))?;
                if a.e_nodes.len() * a.de_nodes.len() > 400 {
                    return Err(CliError::bad("--e-nodes/--de-nodes: at most 400 nodes"));
                }
                coding
            }
        };
        // Every design situation (the named one, a design family's draws) with its variants.
        let runs = a.design.expand::<S>(situations)?;
        let config = a.ga.config()?;
        let problem = qfi::sco::teach::Teaching::new(
            scenario,
            runs,
            criterion.clone(),
            noise.clone(),
            coding,
            max,
            GainCoding::Linear,
        )
        .map_err(|e| CliError::bad(format!("--e-nodes/--de-nodes: {e}")))?
        .with_core(core_over(Default::default(), &a.design.pid)?);
        config.check_for(qfi::sco::Fitness::genes(&problem)).map_err(|e| CliError::bad(e.to_string()))?;
        let control = a.ga.control("sco-teach");
        let mut progress = Progress::new("sco teach", config.generations, a.ga.quiet || a.json, a.ga.log.as_deref())
            .map_err(CliError::bad)?;
        let mut start = Vec::new();
        if let Some(path) = &a.start_from {
            let spec = qfi::control::ControllerSpec::load(&format!("pid:{}", path.display()), S::drives(&situation))?;
            if let qfi::control::ControllerSpec::Pid { gains, .. } = spec {
                start.push(problem.constant(&gains));
            }
        }
        let result = ga::run(&problem, &config, &start, &control, &mut progress).map_err(CliError::bad)?;
        if result.reason == StopReason::Interrupted {
            return Err(interrupted(Some(result.state.generation), &a.ga.checkpoint));
        }
        let about = qfi::sco::teach::SignalProvenance {
            plant: &a.design.plant,
            start_from: a.start_from.as_deref(),
            seed: config.seed,
            generations: result.state.generation,
            variant_keys: &a.design.variants,
            design_family: family.as_ref(),
        };
        let signal = problem.signal(&result.best, result.state.best_fitness, &about).map_err(CliError::bad)?;
        emit(Some(&a.out), &signal.to_csv())?;
        let name = S::situation_name(&situation);
        let v = json!({
            "out": a.out.display().to_string(),
            "situation": name,
            "criterion": criterion.to_string(),
            "seed": config.seed,
            "noise_seeds": noise,
            "coding": a.coding,
            "segments": a.segments,
            "variants": problem.situations.len(),
            "fitness": result.state.best_fitness,
            "rows": signal.rows.len(),
            "stop": result.reason,
            "schedule": problem.schedule(&result.best, 0),
        });
        if a.json {
            emit(None, &format!("{v}\n"))
        } else {
            emit(
                None,
                &format!(
                    "teaching signal for {} / {}: fitness {:.6e} over noise seeds {:?}; {} samples written to {} (seed {})\n",
                    name,
                    criterion,
                    result.state.best_fitness,
                    noise,
                    signal.rows.len(),
                    a.out.display(),
                    config.seed
                ),
            )
        }
    }
}

fn train(a: TrainArgs) -> Result<(), CliError> {
    use qfi::sco::train::{Model, Refine, StageControl, TrainConfig, TrainConfigError, document};
    let model: Model = a.model.parse().map_err(|e| CliError::bad(format!("--model: {e}")))?;
    let refine: Refine = a.refine.parse().map_err(|e| CliError::bad(format!("--refine: {e}")))?;
    let generations: [usize; 3] = match a.stage_generations.as_slice() {
        [x, y, z] => [*x, *y, *z],
        _ => return Err(CliError::bad("--stage-generations: expected three numbers G1,G2,G3")),
    };
    let config = TrainConfig {
        model,
        max_mfs: a.max_mfs,
        threshold: a.threshold,
        levels: a.levels,
        refine,
        bp_epochs: a.bp_epochs,
        generations,
        ga: GaConfig {
            population: a.population,
            seed: a.seed,
            elitism: 2.min(a.population.saturating_sub(1)),
            tournament: GaConfig::default().tournament.min(a.population.max(1)),
            ..GaConfig::default()
        },
        max_rows: a.max_rows,
        margin: a.margin,
        complete: a.complete,
        gain_max: match a.gain_max.as_slice() {
            [] => None,
            [p, d, i] => Some([*p, *d, *i]),
            _ => return Err(CliError::bad("--gain-max: expected three positive numbers KP,KD,KI")),
        },
    };
    config.check().map_err(|e| {
        // Each setting by the flag the user typed.
        let requirement = match &e {
            TrainConfigError::CompleteNeedsSugeno => "only for --model sugeno".to_string(),
            other => other.requirement(),
        };
        CliError::bad(format!("--{}: {requirement}", e.field().replace('_', "-")))
    })?;
    config.ga.check().map_err(|e| CliError::bad(e.to_string()))?;
    let (signal, signal_hash) = qfi::control::TeachingSignal::read_all(&a.signals, 10)?;
    let interrupt = interrupt_flag();
    let checkpoint = a.checkpoint.clone();
    let control = move |stage: &str| RunControl {
        checkpoint: checkpoint.as_ref().map(|d| d.join(format!("{stage}.json"))),
        interrupt: Some(interrupt.clone()),
        stop_after: None,
    };
    let quiet = a.quiet || a.json;
    let mut observer = |stage: &str, generations: usize| -> Box<dyn qfi::sco::Observer> {
        match Progress::new(stage, generations, quiet, None) {
            Ok(p) => Box::new(p),
            Err(_) => Box::new(ga::Silent),
        }
    };
    let outcome = qfi::sco::train::train(&signal, &config, StageControl { control: &control, observer: &mut observer })
        .map_err(|e| match e {
            qfi::sco::train::TrainError::NoRuleKept => CliError::bad("rule rating kept no rule (lower --threshold)"),
            e => CliError::bad(e),
        })?;
    let Some((mut engine, report)) = outcome else {
        return Err(interrupted(None, &a.checkpoint));
    };
    let name = a.out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "kb".into());
    engine.name = name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '_', "_");
    engine.validate().map_err(|e| CliError::failed(format!("the trained KB is invalid: {e}")))?;
    let doc = document(engine, &report, &signal, &signal_hash, &config);
    emit(Some(&a.out), &qfi::fuzzy::format::json::to_string(&doc))?;
    let summary = json!({
        "out": a.out.display().to_string(),
        "terms": report.terms,
        "grid_cells": report.grid_cells,
        "kept_rules": report.kept_rules,
        "threshold": report.threshold,
        "error": {"ga1": report.error_ga1, "rating": report.error_rating, "ga2": report.error_ga2, "ga3": report.error_ga3, "bp": report.error_bp, "engine": report.error_engine},
        "seed": a.seed,
    });
    if a.json {
        emit(None, &format!("{summary}\n"))
    } else {
        emit(
            None,
            &format!(
                "KB {} ({:?}): terms {:?}, {} of {} grid rules kept (TL {:.4}); error GA1 {:.4} → rating {:.4} → GA2 {:.4} → GA3 {:.4} → BP {} (engine {:.4}); seed {}\n",
                a.out.display(),
                config.model,
                report.terms,
                report.kept_rules,
                report.grid_cells,
                report.threshold,
                report.error_ga1,
                report.error_rating,
                report.error_ga2,
                report.error_ga3,
                if config.model == Model::Sugeno { format!("{:.4}", report.error_bp) } else { "n/a".to_string() },
                report.error_engine,
                a.seed
            ),
        )
    }
}

fn qfi(a: QfiArgs) -> Result<(), CliError> {
    let plant = a.plant.clone();
    super::plant::dispatch(&plant, None, a)
}

impl PlantCommand for QfiArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        use qfi::gate::{Correlation, MAX_GAIN_FILTER_S};
        use qfi::sco::qfi::{ALL_DECODINGS, CORRELATIONS, PAPER_DECODINGS, QfiDesign, QfiTuning};
        let a = self;
        let design = DesignArgs {
            plant: a.plant.clone(),
            situation: a
                .situations
                .clone()
                .or_else(|| a.design_family.is_none().then(|| plant.design_situations().join(","))),
            criterion: a.criterion.clone(),
            noise_seeds: a.noise_seeds,
            max_gains: Vec::new(),
            set: a.set.clone(),
            allow_test_situation: a.allow_test_situation,
            variants: a.variants.clone(),
            variant_band: a.variant_band,
            design_family: a.design_family.clone(),
            count: a.count,
            pid: Vec::new(),
        };
        let Design { scenario, situations, criterion, noise, family, .. } =
            design.load(plant, scenario, true, PID_MAX_GAINS)?;
        let names: Vec<String> = situations.iter().map(|s| S::situation_name(s).to_string()).collect();
        let situations = design.expand::<S>(situations)?;
        let correlation = a
            .correlation
            .as_deref()
            .map(str::parse::<Correlation>)
            .transpose()
            .map_err(|e| CliError::bad(format!("--correlation: {e}")))?;
        if a.max_lag < 1 {
            return Err(CliError::bad("--max-lag: expected at least 1"));
        }
        let drives = S::drives(&situations[0]);
        let (kbs, fc_core) = match drives {
            qfi::control::Drives::Loop => {
                let (kbs, cores) = qfi::control::spec::read_fcs_with_cores(&a.kbs)?;
                let core =
                    qfi::control::spec::fcs_core(&a.kbs, &cores).map_err(|e| CliError::bad(format!("--kbs: {e}")))?;
                (kbs, core)
            }
            joints => {
                let kbs = qfi::control::read_fcs(&a.kbs, joints)?;
                let core = match a.kbs.as_slice() {
                    [one] => qfi::control::manipulator::read_fc(one)?.1,
                    _ => Default::default(),
                };
                (kbs, core)
            }
        };
        let core = core_over(fc_core, &a.pid)?;
        let refs: Vec<&qfi::fuzzy::Engine> = kbs.iter().collect();
        let config = a.ga.config()?;
        let ts = S::sample_period(&situations[0]);
        if let Some(bad) = a.gain_filters.iter().find(|t| !(t.is_finite() && (0.0..=MAX_GAIN_FILTER_S).contains(*t))) {
            return Err(CliError::bad(format!(
                "--gain-filters: expected time constants in [0, {MAX_GAIN_FILTER_S}] s, found {bad}"
            )));
        }
        let mut problem = QfiTuning::new(
            scenario,
            refs,
            situations,
            criterion.clone(),
            noise.clone(),
            correlation,
            a.max_lag,
            if a.extensions { &ALL_DECODINGS } else { &PAPER_DECODINGS },
        )
        .with_gain_filters(a.gain_filters.clone())
        .with_core(core);
        let anchor = match &a.anchor {
            None => None,
            Some(path) => {
                if !(a.delta_max.is_finite() && (0.0..=qfi::gate::MAX_ANCHOR_DELTA).contains(&a.delta_max)) {
                    return Err(CliError::bad(format!(
                        "--delta-max: expected a fraction in [0, {}], found {}",
                        qfi::gate::MAX_ANCHOR_DELTA,
                        a.delta_max
                    )));
                }
                let spec = qfi::control::ControllerSpec::load(&format!("pid:{}", path.display()), drives)
                    .map_err(|e| CliError::bad(format!("--anchor: {e}")))?;
                let qfi::control::ControllerSpec::Pid { gains, core: pid_core, .. } = spec else { unreachable!() };
                if pid_core != core {
                    return Err(CliError::bad(format!(
                        "--anchor {}: its PID runs the core `{pid_core}`, the QFI controller `{core}`: at δ = 0 the QFI would not be that PID (state the same core: --pid, or the gains file's)",
                        path.display()
                    )));
                }
                problem = problem.with_anchor(gains.clone(), a.delta_max);
                Some((path.display().to_string(), gains))
            }
        };
        // Every correlation the GA may pick must fit the KBs.
        for (i, _) in CORRELATIONS.iter().enumerate().filter(|(_, c)| correlation.is_none_or(|f| f == **c)) {
            let mut x = vec![0.0, i as f64, 1.0, 0.0, 1.0, 1.0, 1.0];
            x.resize(qfi::sco::Fitness::genes(&problem).len(), 0.0);
            let probe = problem.config(&x);
            S::check_qfi(&probe, kbs.len(), ts).map_err(|e| {
                let fix = if correlation.is_none() { " (a --correlation that fits them fixes it)" } else { "" };
                CliError::bad(format!("--kbs: {e}{fix}"))
            })?;
        }
        config.check_for(qfi::sco::Fitness::genes(&problem)).map_err(|e| CliError::bad(e.to_string()))?;
        let control = a.ga.control("sco-qfi");
        let mut progress = Progress::new("sco qfi", config.generations, a.ga.quiet || a.json, a.ga.log.as_deref())
            .map_err(CliError::bad)?;
        // Start from the default settings with each correlation.
        let starts = problem.starts();
        let result = ga::run(&problem, &config, &starts, &control, &mut progress).map_err(CliError::bad)?;
        if result.reason == StopReason::Interrupted {
            return Err(interrupted(Some(result.state.generation), &a.ga.checkpoint));
        }
        let best = problem.config(&result.best);
        let doc = serde_json::to_value(&best).unwrap_or_default();
        if let Some(out) = &a.out {
            let kbs: Vec<String> = a.kbs.iter().map(|p| p.display().to_string()).collect();
            let about = QfiDesign {
                kbs: &kbs,
                situations: &names,
                extensions: a.extensions,
                seed: config.seed,
                variants: &a.variants,
                variant_band: a.variant_band,
                gain_filters: problem.gain_filters(),
                design_family: family.as_ref(),
                anchor: anchor.as_ref().map(|(file, gains)| (file.as_str(), gains.as_slice(), a.delta_max)),
            };
            let (file, beside) = S::qfi_file(&best, about.provenance(&criterion, &noise, &result));
            emit(Some(out), &file)?;
            if let Some(prov) = beside {
                let prov_path = out.with_extension("provenance.json");
                emit(Some(&prov_path), &(serde_json::to_string_pretty(&prov).unwrap_or_default() + "\n"))?;
            }
        }
        if a.json {
            emit(
                None,
                &format!("{}\n", json!({"config": doc, "fitness": result.state.best_fitness, "seed": config.seed})),
            )
        } else {
            emit(
                None,
                &format!(
                    "QFI settings on {}: {doc}; fitness {:.6e} (seed {})\n",
                    names.join(","),
                    result.state.best_fitness,
                    config.seed
                ),
            )
        }
    }
}

fn pid(a: PidArgs) -> Result<(), CliError> {
    let plant = a.design.plant.clone();
    super::plant::dispatch(&plant, None, a)
}

impl PlantCommand for PidArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let a = self;
        let Design { scenario, situations, criterion, max, noise, family } =
            a.design.load(plant, scenario, true, PID_MAX_GAINS)?;
        let names: Vec<String> = situations.iter().map(|s| S::situation_name(s).to_string()).collect();
        let situations = a.design.expand::<S>(situations)?;
        let config = a.ga.config()?;
        let core = core_over(Default::default(), &a.design.pid)?;
        let problem = PidTuning::new(scenario, situations, criterion, noise, max, GainCoding::Linear).with_core(core);
        config.check_for(&problem.genes).map_err(|e| CliError::bad(e.to_string()))?;
        let control = a.ga.control("sco-pid");
        let mut progress = Progress::new("sco pid", config.generations, a.ga.quiet || a.json, a.ga.log.as_deref())
            .map_err(CliError::bad)?;
        let result = ga::run(&problem, &config, &[], &control, &mut progress).map_err(CliError::bad)?;
        if result.reason == StopReason::Interrupted {
            return Err(interrupted(Some(result.state.generation), &a.ga.checkpoint));
        }
        let gains = problem.gains(&result.best);
        let about = PidDesign {
            plant: &a.design.plant,
            situations: &names,
            max_gains: max,
            config: &config,
            variants: &a.design.variants,
            variant_band: a.design.variant_band,
            design_family: family.as_ref(),
        };
        let doc = S::gains_document(&gains, &core, about.provenance(&problem.criterion, &problem.seeds, &result));
        if let Some(out) = &a.out {
            emit(Some(out), &(serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"))?;
        }
        if a.json {
            return emit(None, &format!("{doc}\n"));
        }
        let of = |g: &Gains| format!("kp {:.4} kd {:.4} ki {:.4}", g.kp, g.kd, g.ki);
        let found = match gains.as_slice() {
            [g] => of(g),
            joints => joints
                .iter()
                .enumerate()
                .map(|(i, g)| format!("joint {}: {}", i + 1, of(g)))
                .collect::<Vec<_>>()
                .join("; "),
        };
        emit(
            None,
            &format!(
                "GA-PID on {} / {} / {}: {found}, fitness {:.6e} ({:?} after {} generations, {} evaluations, seed {})\n",
                a.design.plant,
                names.join(","),
                problem.criterion,
                result.state.best_fitness,
                result.reason,
                result.state.generation,
                result.state.evaluations,
                config.seed
            ),
        )
    }
}
