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

use super::stats::Comparison;
use crate::control::{Controller, Gains};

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
    fn run(&self, situation: &Self::Situation, spec: &Self::Spec, seed: u64) -> Result<Self::Metrics, String>;

    /// A cell's row from its runs (in seed order), with the comparison against the reference
    /// (none on the reference's own rows or without one).
    fn summarise(cell: Cell<'_, Self>, runs: &[Self::Metrics], reference: Option<Comparison>) -> Self::Row;

    /// The rows as a Markdown table with its notes.
    fn markdown(rows: &[Self::Row]) -> String;

    /// The PIDs (one per joint) a controller drives in `situation`.
    fn joints(situation: &Self::Situation) -> usize;

    /// The run's length (s): a criterion's failure penalty counts the seconds a run lost.
    fn duration(situation: &Self::Situation) -> f64;

    /// One run of `controller` (reset first) in `situation`: the metrics a design step's
    /// fitness needs (diagnostics may be left empty).
    fn run_controller(&self, situation: &Self::Situation, controller: &mut dyn Controller, seed: u64) -> Self::Metrics;

    /// A fixed-gain PID per joint (`gains.len() == joints`) at the situation's sample rate and
    /// limits.
    fn fixed_pid(situation: &Self::Situation, gains: &[Gains]) -> Box<dyn Controller>;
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
