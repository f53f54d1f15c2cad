//! The closed-loop seam: what every plant family's runs share, so that one criterion, one
//! Monte Carlo report and one set of tests serve the cart-pole, the wheeled robot and the
//! manipulator alike.
//!
//! The seam is a trait, not an enum of plant families: a plant family brings its own situation
//! (what the world does), controller description, metrics and report row as associated types,
//! so each keeps the fields its engineers read (the cart-pole's ISE and θ, the arm's
//! positioning error per chain) while everything that only counts, runs in parallel, tests
//! and penalises is written once, generic over [`Scenario`]: [`super::report::run_report`],
//! [`super::report::run_cells`], [`crate::sco::Criterion`], [`Comparison`]. An enum would put
//! every family's fields behind one `match` in every one of those places, and a plant added
//! outside this crate could not join.
//!
//! - [`RunMetrics`]: one run's metrics as a design criterion and a report read them: the
//!   names a criterion may combine, failure, and how long the run lasted.
//! - [`Scenario`]: one closed-loop run of a (situation, controller, seed), and what a Monte
//!   Carlo report makes of a cell's runs.
//!
//! The implementations: [`super::report::CartPoleLoop`] (the cart-pole in its two forms and
//! the wheeled robot, one plant model for every run) and [`super::arm::ManipulatorLoop`].

use super::metrics::Metrics;
use super::run::RunOutput;
use super::stats::Comparison;
use crate::control::teaching::TS_COLUMNS;
use crate::control::{Controller, ControllerError, FixedGains, GainSchedule, Gains};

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
}

/// A plant family's closed loop, as a Monte Carlo report runs it.
pub trait Scenario: Sync {
    /// What the world does in one run (plant, initial state, disturbances, timing).
    type Situation: Sync;
    /// A controller, as a report names it (fresh instances are made from it per run).
    type Spec: Sync;
    /// One run's metrics.
    type Metrics: RunMetrics + Send;
    /// One (situation, controller[, sweep value]) row of a report.
    type Row: serde::Serialize;

    /// The metric a comparison with the reference tests on the seeds both finished (lower is
    /// better), as the report's JSON names it.
    const COMPARED: &'static str;

    /// The value of [`Scenario::COMPARED`] in a run.
    fn compared(metrics: &Self::Metrics) -> f64;

    /// The situation's name.
    fn situation_name(situation: &Self::Situation) -> &str;

    /// The controller's label.
    fn label(spec: &Self::Spec) -> String;

    /// One run of a fresh controller from `spec` in `situation`, noise drawn from `seed`.
    fn run(&self, situation: &Self::Situation, spec: &Self::Spec, seed: u64) -> Result<Self::Metrics, ControllerError>;

    /// A cell's row from its runs (in seed order), with the comparison against the reference
    /// (none on the reference's own rows or without one).
    fn summarise(cell: Cell<'_, Self>, runs: &[Self::Metrics], reference: Option<Comparison>) -> Self::Row;

    /// The rows as a Markdown table with its notes.
    fn markdown(rows: &[Self::Row]) -> String;

    /// The PIDs (one per joint) a controller drives in `situation`.
    fn joints(situation: &Self::Situation) -> usize;

    /// The run's length (s): a criterion's failure penalty counts the seconds a run lost.
    fn duration(situation: &Self::Situation) -> f64;

    /// The control sample period (s).
    fn sample_period(situation: &Self::Situation) -> f64;

    /// One run of `controller` (reset first) in `situation`: the metrics a design step's
    /// fitness needs (diagnostics may be left empty).
    fn run_controller(&self, situation: &Self::Situation, controller: &mut dyn Controller, seed: u64) -> Self::Metrics;

    /// One run of `controller` (reset first) with its trace: every control sample of the
    /// plant's state, the commands and the controller's signals. A teaching signal is read
    /// from it ([`Scenario::signal_columns`]). Without an override the trace is `None`, and a
    /// teaching GA on the plant gets no samples.
    fn run_recorded(
        &self,
        situation: &Self::Situation,
        controller: &mut dyn Controller,
        seed: u64,
    ) -> RunOutput<Self::Metrics> {
        RunOutput { metrics: self.run_controller(situation, controller, seed), trace: None }
    }

    /// The trace columns `t, e, ė, ∫e, kp, kd, ki` of joint `joint` (from 0): the names a
    /// PID's signals have in [`Scenario::run_recorded`]'s trace — `e`, … with one joint, `e3`,
    /// … for joint 3 of several ([`crate::control::pid::joint_signal_names`]).
    fn signal_columns(situation: &Self::Situation, joint: usize) -> [String; 7] {
        joint_columns((Self::joints(situation) > 1).then_some(joint))
    }

    /// A PID per joint (`schedules.len() == joints`), joint i's gains from `schedules[i]`, at
    /// the situation's sample rate, references and limits.
    fn pid<'c, G: GainSchedule + 'c>(situation: &Self::Situation, schedules: Vec<G>) -> Box<dyn Controller + 'c>;

    /// A fixed-gain PID per joint (`gains.len() == joints`): [`Scenario::pid`] with
    /// [`FixedGains`].
    fn fixed_pid(situation: &Self::Situation, gains: &[Gains]) -> Box<dyn Controller> {
        Self::pid(situation, gains.iter().map(|g| FixedGains(*g)).collect())
    }
}

/// The teaching-signal columns `t, e, ė, ∫e, kp, kd, ki` as a trace names them: bare for one
/// PID (`None`), with the joint's number (from 1) for joint `j` of several.
pub fn joint_columns(joint: Option<usize>) -> [String; 7] {
    std::array::from_fn(|k| match joint {
        Some(j) if k > 0 => format!("{}{}", TS_COLUMNS[k], j + 1),
        _ => TS_COLUMNS[k].to_string(),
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
impl RunMetrics for Metrics {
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

    fn failed(&self) -> bool {
        self.failed
    }

    fn t_end(&self) -> f64 {
        self.t_end
    }
}
