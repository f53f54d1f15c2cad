//! The balancing plants — the cart-pole (in the paper's form or the physical one) and the
//! wheeled inverted-pendulum robot: a body kept upright over a moving base, state θ, θ̇, z, ż,
//! one force or torque — in their loop: one plant model for every run ([`BalanceLoop`]), and
//! the report's row of their runs ([`BalanceRow`], [`markdown`]).

use std::path::Path;

use serde::Serialize;

use super::metrics::BalanceMetrics;
use super::plot::PlotError;
use super::run::{
    IntegratorKind, RunOutput, Trace, simulate_balance, simulate_balance_metrics, simulate_spec, simulate_spec_with,
};
use super::scenario::{Catalogue, Cell, Design, Reporting, Scenario, SimulateError};
use super::scenario::{OneGate, SituationKind};
use super::situation::{BalanceSituation, Role, SetError, SituationError};
use super::stats::{Comparison, Z95, mean_ci95, mean_sd, wilson};
use super::table::{ci, num, percent};
use crate::control::{
    Controller, ControllerError, ControllerSpec, Drives, GainSchedule, Gains, PidController, PidCore,
};
use crate::plant::{CartPoleModel, PlantParams};

/// One (situation, controller[, sweep value]) row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BalanceRow {
    pub situation: String,
    pub controller: String,
    /// The swept field and its value, when sweeping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<(String, f64)>,
    pub seeds: usize,
    pub failures: usize,
    /// The failure rate's 95 % Wilson score interval.
    pub failure_ci95: [f64; 2],
    pub settled: usize,
    /// Means and standard deviations over the runs that did not fail (NaN when all failed),
    /// with the 95 % interval of each mean (Student's t; NaN below two runs).
    pub ise_mean: f64,
    pub ise_sd: f64,
    pub ise_ci95: [f64; 2],
    pub iae_mean: f64,
    pub iae_sd: f64,
    pub iae_ci95: [f64; 2],
    pub max_abs_theta_deg_mean: f64,
    pub entropy_plant_mean: f64,
    pub entropy_controller_mean: f64,
    pub control_effort_mean: f64,
    /// Diagnostics, means over all runs: per FC the fraction of samples where no rule fired;
    /// the fraction with the command at its limit; the applied gains' time means and
    /// within-run standard deviations; for QFI the fraction of qubits at p = 0 or 1.
    pub no_rule_fraction_mean: Vec<f64>,
    pub saturation_fraction_mean: f64,
    pub gain_mean: Option<Gains>,
    pub gain_sd_mean: Option<Gains>,
    /// The applied gains' total variation per second, mean over all runs.
    pub gain_tv_mean: Option<Gains>,
    pub qubit_bound_fraction_mean: Option<f64>,
    /// The comparison with `--reference` (absent on the reference's own rows).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Comparison>,
}

/// Summarises the runs of one cell.
pub fn summarise(
    situation: &str,
    controller: &str,
    sweep: Option<(String, f64)>,
    runs: &[BalanceMetrics],
) -> BalanceRow {
    let ok: Vec<&BalanceMetrics> = runs.iter().filter(|m| !m.failed).collect();
    let col = |f: fn(&BalanceMetrics) -> f64| -> Vec<f64> { ok.iter().map(|m| f(m)).collect() };
    let (ise, iae) = (col(|m| m.ise), col(|m| m.iae));
    let (ise_mean, ise_sd) = mean_sd(&ise);
    let (iae_mean, iae_sd) = mean_sd(&iae);
    let failures = runs.len() - ok.len();
    let pair = |(a, b): (f64, f64)| [a, b];
    let all = |f: &dyn Fn(&BalanceMetrics) -> f64| -> f64 { mean_sd(&runs.iter().map(f).collect::<Vec<_>>()).0 };
    let fcs = runs.iter().map(|m| m.no_rule_fraction.len()).max().unwrap_or(0);
    let gains = |f: fn(&BalanceMetrics) -> Option<Gains>| -> Option<Gains> {
        let v: Vec<Gains> = runs.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| {
            let m = |g: fn(&Gains) -> f64| mean_sd(&v.iter().map(g).collect::<Vec<_>>()).0;
            Gains { kp: m(|g| g.kp), kd: m(|g| g.kd), ki: m(|g| g.ki) }
        })
    };
    let qubits: Vec<f64> = runs.iter().filter_map(|m| m.qubit_bound_fraction).collect();
    BalanceRow {
        situation: situation.to_string(),
        controller: controller.to_string(),
        sweep,
        seeds: runs.len(),
        failures,
        failure_ci95: pair(wilson(failures, runs.len(), Z95)),
        settled: runs.iter().filter(|m| m.settled).count(),
        ise_mean,
        ise_sd,
        ise_ci95: pair(mean_ci95(&ise)),
        iae_mean,
        iae_sd,
        iae_ci95: pair(mean_ci95(&iae)),
        max_abs_theta_deg_mean: mean_sd(&col(|m| m.max_abs_theta_deg)).0,
        entropy_plant_mean: mean_sd(&col(|m| m.entropy_plant)).0,
        entropy_controller_mean: mean_sd(&col(|m| m.entropy_controller)).0,
        control_effort_mean: mean_sd(&col(|m| m.control_effort)).0,
        no_rule_fraction_mean: (0..fcs)
            .map(|i| all(&|m: &BalanceMetrics| m.no_rule_fraction.get(i).copied().unwrap_or(f64::NAN)))
            .collect(),
        saturation_fraction_mean: all(&|m: &BalanceMetrics| m.saturation_fraction),
        gain_mean: gains(|m| m.gain_mean),
        gain_sd_mean: gains(|m| m.gain_sd),
        gain_tv_mean: gains(|m| m.gain_tv),
        qubit_bound_fraction_mean: (!qubits.is_empty()).then(|| mean_sd(&qubits).0),
        reference: None,
    }
}

/// The cart-pole (in either form) and the wheeled robot: every run with one plant model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceLoop {
    pub model: CartPoleModel,
}

impl Scenario for BalanceLoop {
    type Situation = BalanceSituation;
    type Spec = ControllerSpec;
    type Metrics = BalanceMetrics;

    fn situation_name(s: &BalanceSituation) -> &str {
        &s.name
    }

    fn label(spec: &ControllerSpec) -> String {
        spec.label()
    }

    fn run(&self, s: &BalanceSituation, spec: &ControllerSpec, seed: u64) -> Result<BalanceMetrics, ControllerError> {
        Ok(simulate_spec(s, self.model, spec, seed, false)?.metrics)
    }

    fn duration(s: &BalanceSituation) -> f64 {
        s.duration
    }
}

impl Design for BalanceLoop {
    fn joints(_: &BalanceSituation) -> usize {
        1
    }

    fn sample_period(s: &BalanceSituation) -> f64 {
        s.ts
    }

    fn run_controller(&self, s: &BalanceSituation, controller: &mut dyn Controller, seed: u64) -> BalanceMetrics {
        simulate_balance_metrics(s, self.model, controller, seed)
    }

    fn run_recorded(&self, s: &BalanceSituation, controller: &mut dyn Controller, seed: u64) -> RunOutput {
        simulate_balance(s, self.model, controller, seed, true)
    }

    fn pid<'c, G: GainSchedule + 'c>(
        s: &BalanceSituation,
        schedules: Vec<G>,
        core: &PidCore,
    ) -> Box<dyn Controller + 'c> {
        let Some(g) = schedules.into_iter().next() else { unreachable!("the cart-pole has one PID") };
        Box::new(PidController::with_core(g, s.ts, s.plant.u_max(), core))
    }
}

/// Its QFI: one gate over every FC.
impl OneGate for BalanceLoop {}

impl Reporting for BalanceLoop {
    type Row = BalanceRow;
    const COMPARED: &'static str = "ise";

    fn compared(m: &BalanceMetrics) -> f64 {
        m.ise
    }

    fn summarise(cell: Cell<'_, Self>, runs: &[BalanceMetrics], reference: Option<Comparison>) -> BalanceRow {
        let mut row = summarise(&cell.situation.name, &cell.spec.label(), cell.sweep.cloned(), runs);
        row.reference = reference;
        row
    }

    fn markdown(rows: &[BalanceRow]) -> String {
        markdown(rows)
    }
}

impl Catalogue for BalanceLoop {
    const COMPARED_HEADING: (&'static str, &'static str) = ("ISE", "rad²·s");

    fn situation(&self, name: &str) -> Result<BalanceSituation, SituationError> {
        BalanceSituation::load(name)
    }

    fn situation_kind(s: &BalanceSituation) -> SituationKind {
        match s.plant {
            PlantParams::CartPole(_) => SituationKind::CartPole,
            PlantParams::Wip(_) => SituationKind::Wip,
        }
    }

    fn description(s: &BalanceSituation) -> &str {
        &s.description
    }

    fn role(s: &BalanceSituation) -> Role {
        s.role
    }

    fn set(s: &mut BalanceSituation, assignment: &str) -> Result<(), SetError> {
        s.set(assignment)
    }

    fn get(s: &BalanceSituation, key: &str) -> Option<f64> {
        s.get(key)
    }

    fn drives(_: &BalanceSituation) -> Drives {
        Drives::Loop
    }

    fn simulate(
        &self,
        s: &BalanceSituation,
        spec: &ControllerSpec,
        seed: u64,
        record: bool,
        integrator: IntegratorKind,
    ) -> Result<RunOutput, SimulateError> {
        Ok(simulate_spec_with(s, self.model, spec, seed, record, integrator)?)
    }

    fn lqr(
        &self,
        s: &BalanceSituation,
        weights: &crate::control::lqr::LqrWeights,
    ) -> Result<(crate::control::lqr::LqrDesign, Vec<String>), ControllerError> {
        let design = super::run::balance_lqr(s, self.model, weights)?;
        Ok((design, super::run::BALANCE_STATES.map(String::from).to_vec()))
    }

    fn to_record(m: &BalanceMetrics) -> Vec<f64> {
        m.to_record()
    }

    fn from_record(record: &[f64]) -> Option<BalanceMetrics> {
        BalanceMetrics::from_record(record)
    }

    fn record_problem(m: &BalanceMetrics, spec: &ControllerSpec) -> Option<String> {
        m.problem(spec)
    }

    fn gains_document(gains: &[Gains], core: &PidCore, provenance: serde_json::Value) -> serde_json::Value {
        let Some(g) = gains.first() else { unreachable!("the balancing plants have one PID") };
        serde_json::to_value(crate::control::GainsFile::new(*g, core, provenance)).unwrap_or_default()
    }

    fn summary(title: &str, s: &BalanceSituation, m: &BalanceMetrics) -> String {
        let status = match m.failure {
            Some(f) => format!("FAILED ({}) at t = {:.3} s; metrics cover the run up to then", f.as_str(), m.t_end),
            None => format!("ran {:.3} s{}", m.t_end, if m.settled { ", settled" } else { ", not settled" }),
        };
        format!(
            "{title}: {status}\n  ISE {:.6} rad²·s  IAE {:.6} rad·s  ISE(θ̇) {:.6}  IAE(θ̇) {:.6}\n  max |θ| {:.3}°  final |θ| {:.3}°  effort {:.4} {}  entropy plant {:.6}  controller {:.6}\n",
            m.ise,
            m.iae,
            m.ise_dtheta,
            m.iae_dtheta,
            m.max_abs_theta_deg,
            m.final_abs_theta_deg,
            m.control_effort,
            s.plant.effort_unit(),
            m.entropy_plant,
            m.entropy_controller
        )
    }

    fn figure_note(m: &BalanceMetrics) -> String {
        match m.failure {
            Some(_) => format!(" (fell at {:.1} s)", m.t_end),
            None => String::new(),
        }
    }

    fn plot_run(path: &Path, title: &str, s: &BalanceSituation, _: &str, trace: &Trace) -> Result<(), PlotError> {
        super::plot::plot_run(path, title, trace, s.plant.input_unit())
    }

    /// θ, z and kp of every run (the paper's Fig. 12).
    fn figure(path: &Path, title: &str, _: &BalanceSituation, runs: &[(String, Trace)]) -> Result<(), PlotError> {
        super::plot::plot_overlay(path, title, runs, &[("theta", "θ (deg)"), ("z", "z (m)"), ("kp", "kp")])
    }
}

/// The comparison column: each test's verdict with its p-value.
fn versus(r: &BalanceRow, has_reference: bool) -> String {
    match &r.reference {
        Some(c) => super::table::versus(c, "ISE"),
        None if has_reference => "reference".into(),
        None => String::new(),
    }
}

/// The report as a Markdown table.
pub fn markdown(rows: &[BalanceRow]) -> String {
    let sweep = rows.iter().find_map(|r| r.sweep.as_ref().map(|(k, _)| k.clone()));
    let reference = rows.iter().find_map(|r| r.reference.as_ref().map(|c| c.controller.clone()));
    let mut s = String::new();
    if let Some(k) = &sweep {
        s.push_str(&format!("| {k} "));
    }
    s.push_str("| situation | controller | failures | failure rate [95 % CI] | settled | ISE (rad²·s) [95 % CI] | IAE (rad·s) [95 % CI] | max \\|θ\\| (°) | entropy plant | entropy controller | effort (N²·s) | no rule fired | saturated | kp sd / mean | kp TV (1/s) | qubits at 0 or 1 |");
    if let Some(r) = &reference {
        s.push_str(&format!(" vs {} |", super::table::cell(r)));
    }
    s.push('\n');
    if sweep.is_some() {
        s.push_str("|---");
    }
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    if reference.is_some() {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        if let Some((_, v)) = &r.sweep {
            s.push_str(&format!("| {v} "));
        }
        let no_rule = if r.no_rule_fraction_mean.is_empty() {
            "—".to_string()
        } else {
            r.no_rule_fraction_mean.iter().map(|&f| percent(f)).collect::<Vec<_>>().join(", ")
        };
        let kp_cv = match (r.gain_mean, r.gain_sd_mean) {
            (Some(m), Some(sd)) if m.kp != 0.0 => percent(sd.kp / m.kp.abs()),
            _ => "—".into(),
        };
        s.push_str(&format!(
            "| {} | {} | {}/{} | {}–{} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            super::table::cell(&r.situation),
            super::table::cell(&r.controller),
            r.failures,
            r.seeds,
            percent(r.failure_ci95[0]),
            percent(r.failure_ci95[1]),
            r.settled,
            r.seeds,
            ci(r.ise_mean, r.ise_ci95, 5),
            ci(r.iae_mean, r.iae_ci95, 5),
            num(r.max_abs_theta_deg_mean, 2),
            num(r.entropy_plant_mean, 4),
            num(r.entropy_controller_mean, 4),
            num(r.control_effort_mean, 3),
            no_rule,
            percent(r.saturation_fraction_mean),
            kp_cv,
            r.gain_tv_mean.map_or("—".into(), |g| num(g.kp, 1)),
            r.qubit_bound_fraction_mean.map_or("—".into(), percent),
        ));
        if reference.is_some() {
            s.push_str(&format!(" {} |", versus(r, true)));
        }
        s.push('\n');
    }
    s.push_str("\nISE and IAE: means over the runs that did not fail, with the mean's 95 % interval (Student's t); failure rate: the 95 % Wilson interval; settled: |θ| ≤ 1° over the last 20 % of the run. Diagnostics (means over all runs): the fraction of samples at which each FC fired no rule, the fraction with |u| at its limit, the applied kp's within-run standard deviation over its mean and its total variation per second (Σ|Δkp| / t: how fast the gain moves; 0 for a fixed PID), and the QFI gate's qubits with probability 0 or 1.");
    if reference.is_some() {
        s.push_str(" Against the reference, on the same seeds: Fisher's exact test on failures, Mann–Whitney U on the ISE of the seeds both kept up, two-sided; `better` or `worse` only where p < 0.05.");
    }
    s.push('\n');
    s
}
