//! The pendulum: a rigid pole on a pivot, balanced upright by a torque at the pivot,
//! `m·l²·θ̈ = m·g·l·sin θ − b·θ̇ + u + w`, with θ from upright, the torque `u` limited to
//! `±u_max` and held over each control sample, `w` a Gaussian disturbance torque drawn once per
//! sample and the angle measured with Gaussian noise. The plant of the "adding a plant" recipe
//! (docs/ARCHITECTURE.md): this file, one variant of [`super::PlantName`] and one line in
//! `sim/mod.rs` give it every command — `simulate`, `report` with its shards, sweeps and
//! reference tests, `map`, `sco pid`, `situation show|list`.
//!
//! Its situations: `P1` (design) and `P2` (test only: a heavier, longer pole, a larger initial
//! angle and more sensor noise), both fixed here before any controller was run in them.

use std::path::Path;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::plot::PlotError;
use super::record::{Fields, Record};
use super::run::{IntegratorKind, RunOutput, Trace};
use super::scenario::{Catalogue, Cell, Design, Reporting, RunMetrics, Scenario, SimulateError};
use super::scenario::{OneGate, SituationKind};
use super::situation::{Role, SetError, SituationError};
use super::stats::{Comparison, Z95, mean_ci95, mean_sd, wilson};
use super::table::{ci, percent};
use crate::control::{
    Controller, ControllerError, ControllerSpec, Drives, GainSchedule, Gains, PidController, PidCore,
};
use crate::plant::{Integrator, Plant, Rk4, StepOutcome};

/// The pole and its motor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PendulumParams {
    /// Mass at the pole's end (kg).
    pub m: f64,
    /// Pivot to mass (m).
    pub l: f64,
    /// Viscous friction at the pivot (N·m·s/rad).
    pub b: f64,
    /// Gravity (m/s²).
    pub g: f64,
    /// The motor's torque limit (N·m).
    pub u_max: f64,
}

impl Default for PendulumParams {
    fn default() -> Self {
        PendulumParams { m: 1.0, l: 0.5, b: 0.05, g: 9.81, u_max: 20.0 }
    }
}

/// The pendulum's dynamics: state `θ, θ̇`, inputs the motor's torque and the disturbance.
struct Pendulum<'p>(&'p PendulumParams);

impl Plant for Pendulum<'_> {
    fn state_len(&self) -> usize {
        2
    }

    fn input_len(&self) -> usize {
        2
    }

    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let p = self.0;
        dx[0] = x[1];
        dx[1] = (p.m * p.g * p.l * x[0].sin() - p.b * x[1] + u[0] + u[1]) / (p.m * p.l * p.l);
    }
}

/// What the world does in one pendulum run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PendulumSituation {
    pub name: String,
    pub role: Role,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub plant: PendulumParams,
    /// Initial angle from upright (degrees), at rest.
    pub theta0_deg: f64,
    /// σ of the Gaussian noise on the measured angle (rad).
    pub sensor_noise: f64,
    /// σ of the Gaussian disturbance torque, drawn once per control sample (N·m).
    pub disturbance: f64,
    pub duration: f64,
    pub dt: f64,
    pub ts: f64,
    /// The run fails when |θ| exceeds this (degrees).
    pub fail_theta_deg: f64,
}

impl PendulumSituation {
    pub const PRESETS: [&'static str; 2] = ["P1", "P2"];

    /// The built-in situations.
    pub fn preset(name: &str) -> Option<PendulumSituation> {
        let base = PendulumSituation {
            name: "P1".into(),
            role: Role::Design,
            description: "design: initial angle 5 deg, torque noise sigma 0.2 N m, sensor noise 0.002 rad".into(),
            plant: PendulumParams::default(),
            theta0_deg: 5.0,
            sensor_noise: 0.002,
            disturbance: 0.2,
            duration: 5.0,
            dt: 0.001,
            ts: 0.01,
            fail_theta_deg: 60.0,
        };
        Some(match name {
            "P1" => base,
            "P2" => PendulumSituation {
                name: "P2".into(),
                role: Role::Contingency,
                description: "test only: a 1.4 kg pole of 0.6 m, initial angle 12 deg, sensor noise 0.005 rad".into(),
                plant: PendulumParams { m: 1.4, l: 0.6, ..PendulumParams::default() },
                theta0_deg: 12.0,
                sensor_noise: 0.005,
                ..base
            },
            _ => return None,
        })
    }

    /// A preset or a JSON file.
    pub fn load(spec: &str) -> Result<PendulumSituation, SituationError> {
        match PendulumSituation::preset(spec) {
            Some(s) => Ok(s),
            None => super::situation::load_file(spec, "the pendulum's P1, P2", PendulumSituation::check),
        }
    }

    /// Checks every field once, so the loop never meets a bad value.
    pub fn check(&self) -> Result<(), SituationError> {
        let p = &self.plant;
        crate::plant::check_params(
            &[
                ("plant.m", p.m),
                ("plant.l", p.l),
                ("plant.u_max", p.u_max),
                ("duration", self.duration),
                ("dt", self.dt),
                ("ts", self.ts),
                ("fail_theta_deg", self.fail_theta_deg),
            ],
            &[
                ("plant.b", p.b),
                ("plant.g", p.g),
                ("sensor_noise", self.sensor_noise),
                ("disturbance", self.disturbance),
            ],
        )?;
        if !self.theta0_deg.is_finite() {
            return Err(SituationError::NotFinite("theta0_deg"));
        }
        let k = self.ts / self.dt;
        if (k - k.round()).abs() > 1e-9 * k.max(1.0) || k.round() < 1.0 {
            return Err(SituationError::Substeps { ts: self.ts, dt: self.dt });
        }
        super::situation::check_length(self.duration, self.ts, self.dt)
    }

    fn substeps(&self) -> usize {
        (self.ts / self.dt).round() as usize
    }

    fn samples(&self) -> usize {
        (self.duration / self.ts).round() as usize
    }
}

/// One pendulum run's metrics.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PendulumMetrics {
    /// ∫θ² dt (rad²·s).
    pub ise: f64,
    /// ∫|θ| dt (rad·s).
    pub iae: f64,
    /// ∫u² dt of the limited torque (N²·m²·s).
    pub control_effort: f64,
    pub max_abs_theta_deg: f64,
    /// |θ| passed the failure angle, or the state became non-finite.
    pub failed: bool,
    /// Time of failure, or the run's end (s).
    pub t_end: f64,
    /// The fraction of samples with the torque at its limit.
    pub saturation_fraction: f64,
    /// The time means of the gains the PID applied (`None` without a PID): the gains of the
    /// `mean-gains:` baseline.
    pub gain_mean: Option<Gains>,
    /// Each applied gain's total variation per second (Σ|Δg| / t_end; `None` without a PID).
    pub gain_tv: Option<Gains>,
}

impl RunMetrics for PendulumMetrics {
    const TERMS: &'static [&'static str] = &["ise", "iae", "control_effort"];

    fn term(&self, i: usize) -> f64 {
        [self.ise, self.iae, self.control_effort][i]
    }

    fn failed(&self) -> bool {
        self.failed
    }

    fn t_end(&self) -> f64 {
        self.t_end
    }

    fn kp_variation(&self) -> Option<f64> {
        self.gain_tv.map(|g| g.kp)
    }
}

/// One run of `controller` (reset first) in `s`; the trace (`t, theta, dtheta, u` and the
/// controller's signals) when `record`. `seed` drives the disturbance; the sensor noise has its
/// own stream derived from it.
pub fn simulate_pendulum(
    s: &PendulumSituation,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
) -> RunOutput<PendulumMetrics> {
    let plant = Pendulum(&s.plant);
    let mut rk4 = Rk4::new(2);
    let mut disturbance = StdRng::seed_from_u64(seed);
    let mut sensor = StdRng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
    let gauss = |rng: &mut StdRng, sigma: f64| {
        if sigma > 0.0 { sigma * Distribution::<f64>::sample(&StandardNormal, rng) } else { 0.0 }
    };
    controller.reset();
    let mut x = [s.theta0_deg.to_radians(), 0.0];
    let mut u = [0.0];
    let mut signals = Vec::new();
    let mut trace = record.then(|| {
        let mut columns: Vec<String> = ["t", "theta", "dtheta", "u"].map(String::from).to_vec();
        columns.extend(controller.signal_names());
        Trace { columns, rows: Vec::with_capacity(s.samples() + 1) }
    });
    let mut m = PendulumMetrics { t_end: s.duration, ..PendulumMetrics::default() };
    let (fail, mut saturated) = (s.fail_theta_deg.to_radians(), 0usize);
    let (mut gain_sum, mut gain_samples) = ([0.0; 3], 0usize);
    let (mut last_gains, mut variation) = (None::<[f64; 3]>, [0.0; 3]);
    let samples = s.samples();
    'run: for k in 0..samples {
        let t = k as f64 * s.ts;
        controller.control(t, &[x[0] + gauss(&mut sensor, s.sensor_noise)], &mut u);
        let torque = if u[0].is_finite() { u[0].clamp(-s.plant.u_max, s.plant.u_max) } else { 0.0 };
        saturated += usize::from(torque.abs() >= s.plant.u_max);
        if let Some((g, _)) = controller.pid_state() {
            let now = [g.kp, g.kd, g.ki];
            for (sum, v) in gain_sum.iter_mut().zip(now) {
                *sum += v;
            }
            for ((tv, last), v) in variation.iter_mut().zip(last_gains.unwrap_or(now)).zip(now) {
                *tv += (v - last).abs();
            }
            last_gains = Some(now);
            gain_samples += 1;
        }
        let w = gauss(&mut disturbance, s.disturbance);
        if let Some(tr) = trace.as_mut() {
            controller.signals(&mut signals);
            let mut row = vec![t, x[0], x[1], torque];
            row.extend_from_slice(&signals);
            tr.rows.push(row);
        }
        for j in 0..s.substeps() {
            let t0 = t + j as f64 * s.dt;
            let e0 = x[0];
            if rk4.step(&plant, t0, &mut x, &[torque, w], s.dt) != StepOutcome::Ok || x[0].abs() > fail {
                (m.failed, m.t_end) = (true, t0 + s.dt);
                break 'run;
            }
            // Trapezoids over each step.
            m.ise += 0.5 * s.dt * (e0 * e0 + x[0] * x[0]);
            m.iae += 0.5 * s.dt * (e0.abs() + x[0].abs());
            m.control_effort += s.dt * torque * torque;
            m.max_abs_theta_deg = m.max_abs_theta_deg.max(x[0].abs().to_degrees());
        }
    }
    m.saturation_fraction = saturated as f64 / samples.max(1) as f64;
    let n = gain_samples as f64;
    m.gain_mean = (gain_samples > 0).then(|| Gains { kp: gain_sum[0] / n, kd: gain_sum[1] / n, ki: gain_sum[2] / n });
    m.gain_tv = (gain_samples > 0)
        .then(|| super::run::per_second(Gains { kp: variation[0], kd: variation[1], ki: variation[2] }, m.t_end));
    RunOutput { metrics: m, trace }
}

/// Runs the controller `spec` describes in `s` (see [`simulate_pendulum`]). For
/// `mean-gains:SPEC` it first runs SPEC with the same seed, then a fixed PID at the time means
/// of the gains SPEC applied.
pub fn simulate_spec(
    s: &PendulumSituation,
    spec: &ControllerSpec,
    seed: u64,
    record: bool,
) -> Result<RunOutput<PendulumMetrics>, ControllerError> {
    if let ControllerSpec::MeanGains { inner } = spec {
        let first = simulate_spec(s, inner, seed, false)?;
        let pid = spec.at_mean_gains(inner, first.metrics.gain_mean.into_iter().collect(), Drives::Loop)?;
        return simulate_spec(s, &pid, seed, record);
    }
    let mut c = spec.instantiate(s.ts, s.plant.u_max)?;
    Ok(simulate_pendulum(s, c.as_mut(), seed, record))
}

/// The pendulum in its situations, under one PID.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PendulumLoop;

impl Scenario for PendulumLoop {
    type Situation = PendulumSituation;
    type Spec = ControllerSpec;
    type Metrics = PendulumMetrics;

    fn situation_name(s: &PendulumSituation) -> &str {
        &s.name
    }

    fn label(spec: &ControllerSpec) -> String {
        spec.label()
    }

    fn run(&self, s: &PendulumSituation, spec: &ControllerSpec, seed: u64) -> Result<PendulumMetrics, ControllerError> {
        Ok(simulate_spec(s, spec, seed, false)?.metrics)
    }

    fn duration(s: &PendulumSituation) -> f64 {
        s.duration
    }
}

impl Design for PendulumLoop {
    fn joints(_: &PendulumSituation) -> usize {
        1
    }

    fn sample_period(s: &PendulumSituation) -> f64 {
        s.ts
    }

    fn run_controller(&self, s: &PendulumSituation, controller: &mut dyn Controller, seed: u64) -> PendulumMetrics {
        simulate_pendulum(s, controller, seed, false).metrics
    }

    fn run_recorded(
        &self,
        s: &PendulumSituation,
        controller: &mut dyn Controller,
        seed: u64,
    ) -> RunOutput<PendulumMetrics> {
        simulate_pendulum(s, controller, seed, true)
    }

    fn pid<'c, G: GainSchedule + 'c>(
        s: &PendulumSituation,
        schedules: Vec<G>,
        core: &PidCore,
    ) -> Box<dyn Controller + 'c> {
        let Some(g) = schedules.into_iter().next() else { unreachable!("the pendulum has one PID") };
        Box::new(PidController::with_core(g, s.ts, s.plant.u_max, core))
    }
}

/// Its QFI: one gate over every FC.
impl OneGate for PendulumLoop {}

/// One (situation, controller[, sweep value]) row of the pendulum's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PendulumRow {
    pub situation: String,
    pub controller: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<(String, f64)>,
    pub seeds: usize,
    pub failures: usize,
    pub failure_ci95: [f64; 2],
    /// Over the runs that did not fail (NaN when all failed).
    pub ise_mean: f64,
    pub ise_ci95: [f64; 2],
    pub control_effort_mean: f64,
    pub saturation_fraction_mean: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Comparison>,
}

impl Reporting for PendulumLoop {
    type Row = PendulumRow;
    const COMPARED: &'static str = "ise";

    fn compared(m: &PendulumMetrics) -> f64 {
        m.ise
    }

    fn summarise(cell: Cell<'_, Self>, runs: &[PendulumMetrics], reference: Option<Comparison>) -> PendulumRow {
        let kept: Vec<&PendulumMetrics> = runs.iter().filter(|m| !m.failed).collect();
        let ise: Vec<f64> = kept.iter().map(|m| m.ise).collect();
        let failures = runs.len() - kept.len();
        let (lo, hi) = wilson(failures, runs.len(), Z95);
        let (a, b) = mean_ci95(&ise);
        PendulumRow {
            situation: cell.situation.name.clone(),
            controller: cell.spec.label(),
            sweep: cell.sweep.cloned(),
            seeds: runs.len(),
            failures,
            failure_ci95: [lo, hi],
            ise_mean: mean_sd(&ise).0,
            ise_ci95: [a, b],
            control_effort_mean: mean_sd(&kept.iter().map(|m| m.control_effort).collect::<Vec<_>>()).0,
            saturation_fraction_mean: mean_sd(&runs.iter().map(|m| m.saturation_fraction).collect::<Vec<_>>()).0,
            reference,
        }
    }

    fn markdown(rows: &[PendulumRow]) -> String {
        let sweep = rows.iter().find_map(|r| r.sweep.as_ref().map(|(k, _)| k.clone()));
        let reference = rows.iter().find_map(|r| r.reference.as_ref().map(|c| c.controller.clone()));
        let mut s = String::new();
        if let Some(k) = &sweep {
            s.push_str(&format!("| {k} "));
        }
        s.push_str("| situation | controller | failures | failure rate [95 % CI] | ISE (rad²·s) [95 % CI] | effort (N²·m²·s) | saturated |");
        if let Some(r) = &reference {
            s.push_str(&format!(" vs {} |", super::table::cell(r)));
        }
        s.push('\n');
        s.push_str(if sweep.is_some() { "|---|---|---|---|---|---|---|---|" } else { "|---|---|---|---|---|---|---|" });
        s.push_str(if reference.is_some() { "---|\n" } else { "\n" });
        for r in rows {
            if let Some((_, v)) = &r.sweep {
                s.push_str(&format!("| {v} "));
            }
            s.push_str(&format!(
                "| {} | {} | {}/{} | {}–{} | {} | {} | {} |",
                super::table::cell(&r.situation),
                super::table::cell(&r.controller),
                r.failures,
                r.seeds,
                percent(r.failure_ci95[0]),
                percent(r.failure_ci95[1]),
                ci(r.ise_mean, r.ise_ci95, 5),
                super::table::num(r.control_effort_mean, 3),
                percent(r.saturation_fraction_mean),
            ));
            match (&reference, &r.reference) {
                (None, _) => {}
                (Some(_), None) => s.push_str(" reference |"),
                (Some(_), Some(c)) => s.push_str(&format!(" {} |", super::table::versus(c, "ISE"))),
            }
            s.push('\n');
        }
        s.push_str("\nISE and effort: means over the runs that did not fail (ISE with its 95 % interval, Student's t); failure rate: the 95 % Wilson interval; saturated: the fraction of samples with the torque at its limit.\n");
        s
    }
}

/// A figure's panels: the angle and the torque.
const PANELS: &[(&str, &str)] = &[("theta", "θ (deg)"), ("u", "u (N·m)")];

impl Catalogue for PendulumLoop {
    const COMPARED_HEADING: (&'static str, &'static str) = ("ISE", "rad²·s");

    fn situation(&self, name: &str) -> Result<PendulumSituation, SituationError> {
        PendulumSituation::load(name)
    }

    fn situation_kind(_: &PendulumSituation) -> SituationKind {
        SituationKind::Pendulum
    }

    fn description(s: &PendulumSituation) -> &str {
        &s.description
    }

    fn role(s: &PendulumSituation) -> Role {
        s.role
    }

    fn set(s: &mut PendulumSituation, assignment: &str) -> Result<(), SetError> {
        *s = super::situation::set_field(s, assignment, PendulumSituation::check, |_, _, _| Ok(()))?;
        Ok(())
    }

    fn get(s: &PendulumSituation, key: &str) -> Option<f64> {
        super::situation::get_field(s, key)
    }

    fn drives(_: &PendulumSituation) -> Drives {
        Drives::Loop
    }

    fn simulate(
        &self,
        s: &PendulumSituation,
        spec: &ControllerSpec,
        seed: u64,
        record: bool,
        integrator: IntegratorKind,
    ) -> Result<RunOutput<PendulumMetrics>, SimulateError> {
        if integrator != IntegratorKind::Rk4 {
            return Err(SimulateError::OnlyRk4("pendulum"));
        }
        Ok(simulate_spec(s, spec, seed, record)?)
    }

    fn to_record(m: &PendulumMetrics) -> Vec<f64> {
        Record::new()
            .nums(&[m.ise, m.iae, m.control_effort, m.max_abs_theta_deg])
            .flag(m.failed)
            .num(m.t_end)
            .num(m.saturation_fraction)
            .opt_gains(m.gain_mean)
            .opt_gains(m.gain_tv)
            .into_vec()
    }

    fn record_problem(m: &PendulumMetrics, spec: &ControllerSpec) -> Option<String> {
        let mut c = crate::sim::record::Checks::new()
            .nonneg("ise", m.ise)
            .nonneg("iae", m.iae)
            .nonneg("control_effort", m.control_effort)
            .nonneg("max_abs_theta_deg", m.max_abs_theta_deg)
            .nonneg("t_end", m.t_end)
            .fraction("saturation_fraction", m.saturation_fraction)
            .holds(
                m.gain_mean.is_some() == spec.applies_gains() && m.gain_tv.is_some() == m.gain_mean.is_some(),
                || "gains where the controller applies none (or none where it does)".into(),
            );
        if let Some(g) = &m.gain_mean {
            c = c.gains("gain_mean", g, false);
        }
        if let Some(g) = &m.gain_tv {
            c = c.gains("gain_tv", g, true);
        }
        c.problem()
    }

    fn from_record(r: &[f64]) -> Option<PendulumMetrics> {
        let mut f = Fields::new(r);
        let m = PendulumMetrics {
            ise: f.num()?,
            iae: f.num()?,
            control_effort: f.num()?,
            max_abs_theta_deg: f.num()?,
            failed: f.flag()?,
            t_end: f.num()?,
            saturation_fraction: f.num()?,
            gain_mean: f.opt_gains()?,
            gain_tv: f.opt_gains()?,
        };
        f.end(m)
    }

    fn gains_document(gains: &[Gains], core: &PidCore, provenance: serde_json::Value) -> serde_json::Value {
        let Some(g) = gains.first() else { unreachable!("the pendulum has one PID") };
        serde_json::to_value(crate::control::GainsFile::new(*g, core, provenance)).unwrap_or_default()
    }

    fn summary(title: &str, _: &PendulumSituation, m: &PendulumMetrics) -> String {
        let status = if m.failed { format!("FAILED at t = {:.3} s", m.t_end) } else { format!("ran {:.3} s", m.t_end) };
        format!(
            "{title}: {status}\n  ISE {:.6} rad²·s  IAE {:.6} rad·s  max |θ| {:.3}°  effort {:.4} N²·m²·s  saturated {:.1} %\n",
            m.ise,
            m.iae,
            m.max_abs_theta_deg,
            m.control_effort,
            100.0 * m.saturation_fraction
        )
    }

    fn figure_note(m: &PendulumMetrics) -> String {
        if m.failed { format!(" (fell at {:.1} s)", m.t_end) } else { String::new() }
    }

    fn plot_run(path: &Path, title: &str, _: &PendulumSituation, label: &str, trace: &Trace) -> Result<(), PlotError> {
        super::plot::plot_overlay(path, title, &[(label.to_string(), trace.clone())], PANELS)
    }

    fn figure(path: &Path, title: &str, _: &PendulumSituation, runs: &[(String, Trace)]) -> Result<(), PlotError> {
        super::plot::plot_overlay(path, title, runs, PANELS)
    }
}
