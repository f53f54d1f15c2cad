//! The closed-loop seam: what every plant family's runs share, so that one criterion, one
//! Monte Carlo report, one set of commands and one set of tests serve the cart-pole, the
//! wheeled robot and the manipulator alike.
//!
//! The seam is a set of traits, not an enum of plant families: a plant family brings its own
//! situation (what the world does), controller description, metrics and report row as
//! associated types, so each keeps the fields its engineers read (the cart-pole's ISE and θ,
//! the manipulator's positioning error per joint) while everything that only counts, runs in
//! parallel, tests and penalises is written once, generic over them. An enum would put every
//! family's fields behind one `match` in every one of those places, and a plant added outside
//! this crate could not join.
//!
//! The parts, each as small as what uses it (in the spirit of argmin's problem / solver /
//! observer):
//! - [`RunMetrics`]: one run's metrics as a design criterion and a report read them: the
//!   names a criterion may combine, failure, and how long the run lasted.
//! - [`Scenario`] (running): one closed-loop run of a (situation, controller, seed) — what
//!   [`super::report::run_cells`] and [`super::report::run_jobs`] need.
//! - [`Design`] (designing and recording): a run of any controller, with its trace, and the
//!   plant's PIDs — what [`crate::sco`]'s GA problems need.
//! - [`Reporting`]: a cell's row and the table — what [`super::report::summarise_cells`]
//!   needs.
//! - [`Catalogue`]: situations by name and field, a run with its trace, a run as a part file
//!   keeps it, the figures — what the commands need, so each is written once.
//!
//! The implementations: [`super::balance::BalanceLoop`] (the cart-pole in its two forms and
//! the wheeled robot, one plant model for every run) and [`super::manipulator::ManipulatorLoop`].

use std::path::Path;

use super::metrics::BalanceMetrics;
use super::plot::PlotError;
use super::run::{IntegratorKind, RunOutput, Trace};
use super::situation::{Role, SetError, SituationError};
use super::stats::Comparison;
use crate::control::teaching::SIGNAL_COLUMNS;
use crate::control::{
    Controller, ControllerError, ControllerSpec, Drives, FixedGains, GainSchedule, Gains, PidCore, QfiGains,
};
use crate::fuzzy::Engine;
use crate::gate::GateConfig;

/// One run's metrics, as a criterion ([`crate::sco::Criterion`]) and a report read them.
pub trait RunMetrics {
    /// The metric names a criterion may combine, in the order [`RunMetrics::term`] indexes.
    const TERMS: &'static [&'static str];
    /// Metric `i` of [`RunMetrics::TERMS`].
    fn term(&self, i: usize) -> f64;
    /// Whether the run failed (the pole fell, the state diverged).
    fn failed(&self) -> bool;
    /// Time of failure, or the run's end (s).
    fn t_end(&self) -> f64;
    /// The applied kp's total variation per second (the mean over joints for several), or
    /// `None` when the run had no PID or its plant does not record it.
    fn kp_variation(&self) -> Option<f64> {
        None
    }
}

/// Running: a plant family's closed loop, one run of a (situation, controller, seed).
pub trait Scenario: Sync {
    /// What the world does in one run (plant, initial state, disturbances, timing).
    type Situation: Sync + Clone + std::fmt::Debug + serde::Serialize;
    /// A controller, as a report names it (fresh instances are made from it per run).
    type Spec: Sync + std::fmt::Debug;
    /// One run's metrics.
    type Metrics: RunMetrics + Send + serde::Serialize;

    /// The situation's name.
    fn situation_name(situation: &Self::Situation) -> &str;

    /// The controller's label.
    fn label(spec: &Self::Spec) -> String;

    /// One run of a fresh controller from `spec` in `situation`, noise drawn from `seed`.
    fn run(&self, situation: &Self::Situation, spec: &Self::Spec, seed: u64) -> Result<Self::Metrics, ControllerError>;

    /// The run's length (s): a criterion's failure penalty counts the seconds a run lost.
    fn duration(situation: &Self::Situation) -> f64;
}

/// Designing: what the design steps (GA-PID, teaching signals, QFI tuning) need beyond a run
/// of a named controller — a run of any controller, recorded, and the PIDs the plant's loop
/// closes.
pub trait Design: Scenario {
    /// The PIDs (one per joint) a controller drives in `situation`.
    fn joints(situation: &Self::Situation) -> usize;

    /// The control sample period (s).
    fn sample_period(situation: &Self::Situation) -> f64;

    /// One run of `controller` (reset first) in `situation`: the metrics a design step's
    /// fitness needs (diagnostics may be left empty).
    fn run_controller(&self, situation: &Self::Situation, controller: &mut dyn Controller, seed: u64) -> Self::Metrics;

    /// One run of `controller` (reset first) with its trace: every control sample of the
    /// plant's state, the commands and the controller's signals. A teaching signal is read
    /// from it ([`Design::signal_columns`]). Without an override the trace is `None`, and a
    /// teaching GA on the plant is refused ([`crate::sco::teach::SignalError`]).
    fn run_recorded(
        &self,
        situation: &Self::Situation,
        controller: &mut dyn Controller,
        seed: u64,
    ) -> RunOutput<Self::Metrics> {
        RunOutput { metrics: self.run_controller(situation, controller, seed), trace: None }
    }

    /// The trace columns `t, e, ė, ∫e, kp, kd, ki` of joint `joint` (from 0): the names a
    /// PID's signals have in [`Design::run_recorded`]'s trace — `e`, … with one joint, `e3`,
    /// … for joint 3 of several ([`crate::control::pid::joint_signal_names`]).
    fn signal_columns(situation: &Self::Situation, joint: usize) -> [String; 7] {
        joint_columns((Self::joints(situation) > 1).then_some(joint))
    }

    /// A PID per joint (`schedules.len() == joints`), joint i's gains from `schedules[i]`, at
    /// the situation's sample rate, references and limits, each with the PID core `core`
    /// (its filter the loop's when the core states none).
    fn pid<'c, G: GainSchedule + 'c>(
        situation: &Self::Situation,
        schedules: Vec<G>,
        core: &PidCore,
    ) -> Box<dyn Controller + 'c>;

    /// A fixed-gain PID per joint (`gains.len() == joints`): [`Design::pid`] with
    /// [`FixedGains`].
    fn fixed_pid(situation: &Self::Situation, gains: &[Gains], core: &PidCore) -> Box<dyn Controller> {
        Self::pid(situation, gains.iter().map(|g| FixedGains(*g)).collect(), core)
    }
}

/// A QFI gate over the plant's FCs (`sco qfi`'s problem, [`crate::sco::qfi::QfiTuning`]): what
/// its three scaling genes are, what settings a genome becomes and the controller they make,
/// and the file that keeps them. The balancing plants and the pendulum fuse every FC in one
/// gate ([`OneGate`]); the manipulator's gate per link fuses
/// neighbouring joints' FCs.
pub trait QfiScenario: Design {
    /// The QFI controller's settings (one gate's config, or one per link).
    type Config: Clone + std::fmt::Debug + serde::Serialize;

    /// The three scaling genes' bounds (for kp, kd, ki) and the values the default settings
    /// have.
    fn scaling(kbs: &[&Engine]) -> Scaling;

    /// The settings of the options `base` with the scaling genes `q`.
    fn qfi_config(kbs: &[&Engine], base: GateConfig, q: [f64; 3]) -> Self::Config;

    /// The settings with their fused gains held within `delta` (relative, per gain) of the
    /// fixed PID `gains` (one per joint; [`crate::gate::Anchor`]).
    fn anchored(config: Self::Config, gains: &[Gains], delta: [f64; 3]) -> Self::Config;

    /// Whether `config` fits `kbs` FCs sampled every `ts` (the correlation's FC count, the
    /// qubits, Δt), checked before a design runs.
    fn check_qfi(config: &Self::Config, kbs: usize, ts: f64) -> Result<(), ControllerError>;

    /// A fresh QFI controller of `kbs` with `config` in `situation`.
    fn qfi<'e>(
        situation: &Self::Situation,
        kbs: &[&'e Engine],
        config: &Self::Config,
    ) -> Result<Box<dyn Controller + 'e>, ControllerError>;

    /// The settings as the file `qfi:KBS@FILE` reads, and what goes beside it: with
    /// `provenance` inside (`None` returned) or as its own document (returned).
    fn qfi_file(config: &Self::Config, provenance: serde_json::Value) -> (String, Option<serde_json::Value>);
}

/// The scaling genes' bounds `[lo, hi]` for kp, kd, ki and their default values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    pub bounds: [(f64, f64); 3],
    pub defaults: [f64; 3],
}

/// A plant of one PID whose QFI is one gate over every FC: an empty `impl OneGate for YourLoop
/// {}` makes it a [`QfiScenario`] (Q_g within `[0, 2·top of gain g's range]`, from the top; the
/// gate normalises each gain by the FCs' output ranges and drives [`Design::pid`]; the config
/// file is the config alone, with its provenance beside it).
pub trait OneGate: Design {}

impl<S: OneGate> QfiScenario for S {
    type Config = GateConfig;

    fn scaling(kbs: &[&Engine]) -> Scaling {
        let ranges = crate::control::qfi::output_ranges(kbs);
        Scaling { bounds: ranges.map(|(_, hi)| (0.0, 2.0 * hi.max(1e-9))), defaults: ranges.map(|(_, hi)| hi) }
    }

    fn qfi_config(kbs: &[&Engine], base: GateConfig, q: [f64; 3]) -> GateConfig {
        GateConfig { ranges: crate::control::qfi::output_ranges(kbs), q, ..base }
    }

    fn anchored(config: GateConfig, gains: &[Gains], delta: [f64; 3]) -> GateConfig {
        let Some(g) = gains.first() else { return config };
        GateConfig { anchor: Some(crate::gate::Anchor { gains: [g.kp, g.kd, g.ki], delta_max: delta }), ..config }
    }

    fn check_qfi(config: &GateConfig, kbs: usize, ts: f64) -> Result<(), ControllerError> {
        Ok(config.check(kbs, ts)?)
    }

    fn qfi<'e>(
        situation: &S::Situation,
        kbs: &[&'e Engine],
        config: &GateConfig,
    ) -> Result<Box<dyn Controller + 'e>, ControllerError> {
        let gains = QfiGains::new(kbs, config.clone(), S::sample_period(situation))?;
        Ok(S::pid(situation, vec![gains], &config.pid.unwrap_or_default()))
    }

    fn qfi_file(config: &GateConfig, provenance: serde_json::Value) -> (String, Option<serde_json::Value>) {
        // Through a `Value`, whose keys are in order.
        let doc = serde_json::to_value(config).unwrap_or_default();
        (serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n", Some(provenance))
    }
}

/// Reporting: what a Monte Carlo report makes of a cell's runs.
pub trait Reporting: Scenario {
    /// One (situation, controller[, sweep value]) row of a report.
    type Row: serde::Serialize;

    /// The metric a comparison with the reference tests on the seeds both finished (lower is
    /// better), as the report's JSON names it.
    const COMPARED: &'static str;

    /// The value of [`Reporting::COMPARED`] in a run.
    fn compared(metrics: &Self::Metrics) -> f64;

    /// A cell's row from its runs (in seed order), with the comparison against the reference
    /// (none on the reference's own rows or without one).
    fn summarise(cell: Cell<'_, Self>, runs: &[Self::Metrics], reference: Option<Comparison>) -> Self::Row;

    /// The rows as a Markdown table with its notes.
    fn markdown(rows: &[Self::Row]) -> String;
}

/// What the commands (`simulate`, `report` and its shards, `map`) read about a plant family
/// beyond its runs: situations by name and field, what a controller drives there, a run with
/// its trace, how a part file keeps a run, and the figures. The command line maps a plant to
/// its catalogue once ([`crate::sim::PlantName`]) and every command is written once over it.
pub trait Catalogue: Reporting<Spec = ControllerSpec> + QfiScenario + std::fmt::Debug {
    /// The compared metric as a table heads it: its name and unit (`ISE`, `rad²·s`).
    const COMPARED_HEADING: (&'static str, &'static str);

    /// The unit of the compared metric for this plant (a file plant's depends on its output).
    fn compared_unit(&self) -> String {
        Self::COMPARED_HEADING.1.to_string()
    }

    /// A situation by name: a preset, or a `FILE.json`, checked.
    fn situation(&self, name: &str) -> Result<Self::Situation, SituationError>;

    /// Which plant the situation is of ([`crate::sim::PlantName::situation_kind`] is the kind
    /// `--plant` expects).
    fn situation_kind(situation: &Self::Situation) -> SituationKind;

    /// What the situation is, in a line (`situation list`).
    fn description(situation: &Self::Situation) -> &str;

    /// Whether the situation is one a design may use or one kept for tests.
    fn role(situation: &Self::Situation) -> Role;

    /// `KEY=VALUE` on one field of the situation, checked (`--set`, a sweep, a map's axes).
    fn set(situation: &mut Self::Situation, assignment: &str) -> Result<(), SetError>;

    /// The number at `KEY`, as [`Catalogue::set`] names fields; `None` when there is none.
    fn get(situation: &Self::Situation, key: &str) -> Option<f64>;

    /// What a controller drives in `situation`: one loop, or a chain of joints.
    fn drives(situation: &Self::Situation) -> Drives;

    /// One run of a fresh controller from `spec`, with its trace when `record`, integrated
    /// with `integrator`; a plant that has only one integrator refuses the other.
    fn simulate(
        &self,
        situation: &Self::Situation,
        spec: &ControllerSpec,
        seed: u64,
        record: bool,
        integrator: IntegratorKind,
    ) -> Result<RunOutput<Self::Metrics>, SimulateError>;

    /// The LQR of `weights` that `lqr:` runs in `situation` (DESIGN §3.5): designed on the
    /// plant's nominal parameters at the situation's sample period, with the names of the states
    /// it feeds back. Without an override the plant has no linearisation.
    fn lqr(
        &self,
        situation: &Self::Situation,
        weights: &crate::control::lqr::LqrWeights,
    ) -> Result<(crate::control::lqr::LqrDesign, Vec<String>), ControllerError> {
        let _ = (situation, weights);
        Err(ControllerError::NoLinearisation(format!("lqr:… on {}", Self::situation_name(situation))))
    }

    /// One run's metrics as a flat list of numbers, every field exactly: what a sharded
    /// command's part file keeps per run.
    fn to_record(metrics: &Self::Metrics) -> Vec<f64>;

    /// Reads [`Catalogue::to_record`]'s list; `None` when it is not one.
    fn from_record(record: &[f64]) -> Option<Self::Metrics>;

    /// What makes `metrics` impossible for a run of `spec` (a part file's record read back):
    /// a negative or non-finite integral, a fraction outside [0, 1], a failure flag without its
    /// kind, a count of FCs or a gate that `spec` does not have. `None` when it could be real.
    fn record_problem(metrics: &Self::Metrics, spec: &ControllerSpec) -> Option<String>;

    /// A gains file of one fixed PID per joint (`gains.len() == joints`), their PID core and
    /// the provenance: what `sco pid` writes and `pid:FILE.json` reads back.
    fn gains_document(gains: &[Gains], core: &PidCore, provenance: serde_json::Value) -> serde_json::Value;

    /// `simulate`'s summary of one run.
    fn summary(title: &str, situation: &Self::Situation, metrics: &Self::Metrics) -> String;

    /// What a figure's legend adds to a run's label (`(fell at 3.1 s)`, `— error 0.022 m`).
    fn figure_note(metrics: &Self::Metrics) -> String;

    /// One run drawn on its own (`simulate --plot`).
    fn plot_run(
        path: &Path,
        title: &str,
        situation: &Self::Situation,
        label: &str,
        trace: &Trace,
    ) -> Result<(), PlotError>;

    /// Several controllers' runs in one situation, overlaid (`report --figure`).
    fn figure(path: &Path, title: &str, situation: &Self::Situation, runs: &[(String, Trace)])
    -> Result<(), PlotError>;
}

/// The plant a situation is of: the cart-pole (either form), the wheeled robot, the
/// manipulator, the pendulum. Its name is the one a situation file's `plant` holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SituationKind {
    CartPole,
    Wip,
    Manipulator,
    Pendulum,
    /// A plant read from a file.
    File,
}

impl std::fmt::Display for SituationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SituationKind::CartPole => "cartpole",
            SituationKind::Wip => "wip",
            SituationKind::Manipulator => "manipulator",
            SituationKind::Pendulum => "pendulum",
            SituationKind::File => "file",
        })
    }
}

/// A run `simulate` could not make.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The plant runs with the fixed-step RK4 only (its name).
    #[error("the {0} runs with the rk4 integrator only")]
    OnlyRk4(&'static str),
}

/// The teaching-signal columns `t, e, ė, ∫e, kp, kd, ki` as a trace names them: bare for one
/// PID (`None`), with the joint's number (from 1) for joint `j` of several.
pub fn joint_columns(joint: Option<usize>) -> [String; 7] {
    std::array::from_fn(|k| match joint {
        Some(j) if k > 0 => format!("{}{}", SIGNAL_COLUMNS[k], j + 1),
        _ => SIGNAL_COLUMNS[k].to_string(),
    })
}

/// A situation and, when sweeping, the swept field with its value in it.
pub type Swept<T> = (T, Option<(String, f64)>);

/// One cell of a report: a situation (with the swept field's value when sweeping) and a
/// controller.
pub struct Cell<'a, S: Scenario + ?Sized> {
    pub situation: &'a S::Situation,
    pub sweep: Option<&'a (String, f64)>,
    pub spec: &'a S::Spec,
}

/// The cart-pole's (and the wheeled robot's) metrics as a criterion reads them (here, beside
/// the trait, so that `metrics` stays a leaf).
impl RunMetrics for BalanceMetrics {
    const TERMS: &'static [&'static str] =
        &["ise", "iae", "ise_dtheta", "iae_dtheta", "control_effort", "entropy_plant", "entropy_controller"];

    #[inline]
    fn term(&self, i: usize) -> f64 {
        match i {
            0 => self.ise,
            1 => self.iae,
            2 => self.ise_dtheta,
            3 => self.iae_dtheta,
            4 => self.control_effort,
            5 => self.entropy_plant,
            6 => self.entropy_controller,
            _ => unreachable!("metric {i} is not one of the cart-pole's {} terms", Self::TERMS.len()),
        }
    }

    fn kp_variation(&self) -> Option<f64> {
        self.gain_tv.map(|g| g.kp)
    }

    fn failed(&self) -> bool {
        self.failed
    }

    fn t_end(&self) -> f64 {
        self.t_end
    }
}
