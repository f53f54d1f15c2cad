//! The manipulator in its situations (DESIGN §10, paper §6): the arm moves from a start pose to
//! a target pose under one PID per joint (decomposition), with random noise in the control
//! channel s(t) or in the measurement d(t). The noise amplitudes were fixed here, before any
//! controller was run in them: s(t) Gaussian with σ = 30 N·m on every joint's torque (the motors
//! give 500 N·m), d(t) Gaussian with σ = 0.05 rad on every measured joint angle, both drawn once
//! per control sample on their own seeded streams.
//!
//! The joint loops run at 1 kHz with a 5 ms derivative filter, as a real arm's do. At 200 Hz
//! with the cart-pole's 50 ms filter no set of decentralised PID gains we or the GA found held
//! the nominal pose: joint i moves an inertia `Hᵢᵢ` with the other joints locked but only
//! `1/(H⁻¹)ᵢᵢ` — up to 500 times less for this chain — with them free, and the fast coupled
//! modes that leaves were beyond a 5 ms loop. (Found on the nominal situation, before any
//! noisy run.)

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use std::path::Path;

use super::plot::PlotError;
use super::record::{Fields, Record};
use super::run::{DiagnosticsRecorder, IntegratorKind, RunOutput, Trace};
use super::scenario::{Catalogue, Cell, Design, Reporting, RunMetrics, Scenario, SimulateError};
use super::scenario::{QfiScenario, Scaling, SituationKind};
use super::situation::{Role, SetError, SituationError};
use super::stats::{Comparison, Z95, mean_ci95, mean_sd, wilson};
use super::table::{ci, num, p_value, percent};
use crate::control::manipulator::{ManipulatorQfi, ManipulatorQfiConfig};
use crate::control::{Controller, ControllerError, ControllerSpec, Drives, GainSchedule, Gains, PidCore};
use crate::fuzzy::Engine;
use crate::gate::GateConfig;
use crate::plant::manipulator::{Manipulator, ManipulatorParams};
use crate::plant::{Integrator, Rk4, StepOutcome};

/// A manipulator situation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipulatorSituation {
    pub name: String,
    /// `nominal` (design), or `contingency` (test only).
    pub role: Role,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub arm: ManipulatorParams,
    /// Start pose (rad), at rest.
    pub init_q: Vec<f64>,
    /// Target pose (rad).
    pub target_q: Vec<f64>,
    /// s(t): σ of the Gaussian torque noise added to every joint's command (N·m).
    pub control_noise: f64,
    /// d(t): σ of the Gaussian noise on every measured joint angle (rad).
    pub measurement_noise: f64,
    pub duration: f64,
    pub dt: f64,
    pub ts: f64,
    /// Time constant of every joint's derivative filter (s).
    pub derivative_filter: f64,
}

impl ManipulatorSituation {
    fn base(name: &str, role: Role, description: &str) -> ManipulatorSituation {
        let half_pi = std::f64::consts::FRAC_PI_2;
        ManipulatorSituation {
            name: name.into(),
            role,
            description: description.into(),
            arm: ManipulatorParams::default(),
            // Hanging straight down, then a raised, curled pose.
            init_q: [-half_pi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0].to_vec(),
            target_q: [-half_pi + 0.6, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3].to_vec(),
            control_noise: 0.0,
            measurement_noise: 0.0,
            duration: 10.0,
            dt: 0.001,
            ts: 0.001,
            derivative_filter: 0.005,
        }
    }

    /// The built-in situations.
    pub fn preset(name: &str) -> Option<ManipulatorSituation> {
        Some(match name {
            "nominal" => {
                ManipulatorSituation::base("nominal", Role::Nominal, "7-link arm, no noise (the design situation)")
            }
            "control-noise" => ManipulatorSituation {
                control_noise: 30.0,
                ..ManipulatorSituation::base(
                    "control-noise",
                    Role::Contingency,
                    "test only: Gaussian noise sigma 30 N m on every joint's torque, s(t)",
                )
            },
            "measurement-noise" => ManipulatorSituation {
                measurement_noise: 0.05,
                ..ManipulatorSituation::base(
                    "measurement-noise",
                    Role::Contingency,
                    "test only: Gaussian noise sigma 0.05 rad on every measured joint angle, d(t)",
                )
            },
            _ => return None,
        })
    }

    pub const PRESETS: [&'static str; 3] = ["nominal", "control-noise", "measurement-noise"];

    /// A preset or a JSON file.
    pub fn load(spec: &str) -> Result<ManipulatorSituation, SituationError> {
        if let Some(s) = ManipulatorSituation::preset(spec) {
            return Ok(s);
        }
        super::situation::load_file(
            spec,
            "the manipulator's nominal, control-noise, measurement-noise",
            ManipulatorSituation::check,
        )
    }

    /// Every joint's control loop in this situation.
    pub fn joint_loop(&self) -> crate::control::JointLoop {
        crate::control::JointLoop {
            targets: self.target_q.clone(),
            limits: self.arm.links.iter().map(|l| l.torque_max).collect(),
            ts: self.ts,
            tf: self.derivative_filter,
            core: crate::control::PidCore::default(),
        }
    }

    /// Puts the chain of a chain file in place of this situation's; its joint count must
    /// match the situation's poses.
    pub fn use_chain(&mut self, path: &std::path::Path) -> Result<(), SituationError> {
        self.put_chain(path, ManipulatorParams::load(path)?)
    }

    /// Puts `arm` (read from `path`) in place of this situation's chain, as [`use_chain`](Self::use_chain).
    pub fn put_chain(&mut self, path: &std::path::Path, arm: ManipulatorParams) -> Result<(), SituationError> {
        if arm.links.len() != self.init_q.len() {
            return Err(SituationError::ChainMismatch {
                file: path.to_path_buf(),
                links: arm.links.len(),
                situation: self.name.clone(),
                joints: self.init_q.len(),
            });
        }
        self.arm = arm;
        self.check()
    }

    /// Applies `KEY=VALUE` to one field (`control_noise=10`, `duration=5`, `target_q.2=0.5`,
    /// `arm.links.3.mass=2`: list entries by their number from 1), then checks the result.
    pub fn set(&mut self, assignment: &str) -> Result<(), SetError> {
        *self = super::situation::set_field(self, assignment, ManipulatorSituation::check, |_, _, _| Ok(()))?;
        Ok(())
    }

    /// The number at `KEY`, as [`set`](Self::set) names fields; `None` when there is none.
    pub fn get(&self, key: &str) -> Option<f64> {
        super::situation::get_field(self, key)
    }

    pub fn substeps(&self) -> usize {
        (self.ts / self.dt).round() as usize
    }

    pub fn samples(&self) -> usize {
        (self.duration / self.ts).round() as usize
    }

    pub fn check(&self) -> Result<(), SituationError> {
        self.arm.check()?;
        let n = self.arm.links.len();
        for (field, v) in [("init_q", &self.init_q), ("target_q", &self.target_q)] {
            if v.len() != n {
                return Err(SituationError::Pose { field, joints: n, found: v.len() });
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(SituationError::PoseNotFinite { field });
            }
        }
        crate::plant::check_params(
            &[
                ("duration", self.duration),
                ("dt", self.dt),
                ("ts", self.ts),
                ("derivative_filter", self.derivative_filter),
            ],
            &[("control_noise", self.control_noise), ("measurement_noise", self.measurement_noise)],
        )?;
        let k = self.ts / self.dt;
        if (k - k.round()).abs() > 1e-9 * k.max(1.0) || self.substeps() == 0 {
            return Err(SituationError::Substeps { ts: self.ts, dt: self.dt });
        }
        crate::sim::situation::check_length(self.duration, self.ts, self.dt)
    }
}

/// The criteria of a manipulator run (paper §6).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ManipulatorMetrics {
    /// |end effector − target end effector| at the end (m).
    pub position_error_m: f64,
    /// Σ over joints of ∫(q*ᵢ − qᵢ)² dt (rad²·s).
    pub joint_ise: f64,
    /// Largest overshoot past the target of any joint, as a fraction of its step.
    pub overshoot: f64,
    /// After this time every joint stays within 2 % of its step (0.01 rad at least) of its
    /// target (s); the run's length if never.
    pub settling_time_s: f64,
    /// ∫Σuᵢ² dt of the applied (limited) torques (N²·m²·s).
    pub control_effort: f64,
    pub failed: bool,
    /// null, or `diverged`.
    pub failure: Option<String>,
    pub t_end: f64,
    /// Diagnostics (as the cart-pole's): per FC the fraction of samples where none of its rules
    /// fired (empty without FCs); the fraction of joint-samples whose torque was at its limit;
    /// per joint the applied gains' time means and within-run standard deviations; for QFI the
    /// fraction of the gates' qubits at p = 0 or 1.
    pub no_rule_fraction: Vec<f64>,
    pub saturation_fraction: f64,
    pub gain_mean: Vec<Gains>,
    pub gain_sd: Vec<Gains>,
    /// Per joint, each applied gain's total variation per second (Σ|Δg| / t_end).
    pub gain_tv: Vec<Gains>,
    pub qubit_bound_fraction: Option<f64>,
}

impl ManipulatorMetrics {
    /// The run as a flat list of numbers, every field exactly ([`super::record`]): what a
    /// sharded report's part file keeps per run ([`from_record`](Self::from_record) reads it
    /// back). The failure is a flag: none, or `diverged`.
    pub fn to_record(&self) -> Vec<f64> {
        Record::new()
            .nums(&[self.position_error_m, self.joint_ise, self.overshoot, self.settling_time_s, self.control_effort])
            .flag(self.failed)
            .flag(self.failure.is_some())
            .num(self.t_end)
            .num(self.saturation_fraction)
            .gains_list(&self.gain_mean)
            .gains_list(&self.gain_sd)
            .opt_num(self.qubit_bound_fraction)
            .list(&self.no_rule_fraction)
            .gains_list(&self.gain_tv)
            .into_vec()
    }

    /// What no run of `spec` can give ([`Catalogue::record_problem`]).
    pub fn problem(&self, spec: &ControllerSpec) -> Option<String> {
        let joints = self.gain_mean.len();
        let mut c = super::record::Checks::new()
            .nonneg("position_error_m", self.position_error_m)
            .nonneg("joint_ise", self.joint_ise)
            .nonneg("overshoot", self.overshoot)
            .nonneg("settling_time_s", self.settling_time_s)
            .nonneg("control_effort", self.control_effort)
            .nonneg("t_end", self.t_end)
            .fraction("saturation_fraction", self.saturation_fraction)
            .holds(self.failed == self.failure.is_some(), || {
                "a failure flag without its kind (or a kind without it)".into()
            })
            .holds(self.gain_sd.len() == joints && self.gain_tv.len() == joints, || {
                "gain means, spreads and variations for different numbers of joints".into()
            })
            .controller(spec, &self.no_rule_fraction, self.qubit_bound_fraction, joints > 0);
        for g in &self.gain_mean {
            c = c.gains("gain_mean", g, false);
        }
        for g in self.gain_sd.iter().chain(&self.gain_tv) {
            c = c.gains("gain_sd/gain_tv", g, true);
        }
        c.problem()
    }

    /// Reads [`to_record`](Self::to_record)'s list; `None` when it is not one.
    pub fn from_record(r: &[f64]) -> Option<ManipulatorMetrics> {
        let mut f = Fields::new(r);
        let m = ManipulatorMetrics {
            position_error_m: f.num()?,
            joint_ise: f.num()?,
            overshoot: f.num()?,
            settling_time_s: f.num()?,
            control_effort: f.num()?,
            failed: f.flag()?,
            failure: f.flag()?.then(|| "diverged".to_string()),
            t_end: f.num()?,
            saturation_fraction: f.num()?,
            gain_mean: f.gains_list()?,
            gain_sd: f.gains_list()?,
            qubit_bound_fraction: f.opt_num()?,
            no_rule_fraction: f.list()?,
            gain_tv: f.gains_list()?,
        };
        f.end(m)
    }
}

/// Runs the controller `spec` describes in `s` (see [`simulate_arm`]). For `mean-gains:SPEC`
/// it first runs SPEC with the same seed, then one fixed PID per joint at the time means of
/// the gains SPEC applied to that joint.
pub fn simulate_arm_spec(
    s: &ManipulatorSituation,
    spec: &ControllerSpec,
    seed: u64,
    record: bool,
) -> Result<RunOutput<ManipulatorMetrics>, ControllerError> {
    if let ControllerSpec::MeanGains { inner } = spec {
        let first = simulate_arm_spec(s, inner, seed, false)?;
        let pid = spec.at_mean_gains(inner, first.metrics.gain_mean, Drives::Joints(s.arm.links.len()))?;
        return simulate_arm_spec(s, &pid, seed, record);
    }
    let mut controller = spec.instantiate_joints(&s.joint_loop())?;
    Ok(simulate_arm(s, controller.as_mut(), seed, record))
}

/// Runs the arm in `s` under `controller` (n inputs: the measured joint angles; n outputs: the
/// joint torques). `seed` drives s(t); d(t) has its own stream derived from it.
pub fn simulate_arm(
    s: &ManipulatorSituation,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
) -> RunOutput<ManipulatorMetrics> {
    let arm = Manipulator::new(s.arm.clone());
    let n = arm.joints();
    let mut rk4 = Rk4::new(2 * n);
    let mut ctl_rng = StdRng::seed_from_u64(seed);
    let mut meas_rng = StdRng::seed_from_u64(seed ^ 0x5851_F42D_4C95_7F2D);
    let mut x = vec![0.0; 2 * n];
    x[..n].copy_from_slice(&s.init_q);
    let step: Vec<f64> = s.target_q.iter().zip(&s.init_q).map(|(t, i)| t - i).collect();
    let band: Vec<f64> = step.iter().map(|d| (0.02 * d.abs()).max(0.01)).collect();
    let (mut y, mut u, mut input) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut m = ManipulatorMetrics::default();
    controller.reset();
    let mut trace = record.then(|| {
        let mut columns = vec!["t".to_string()];
        columns.extend((1..=n).map(|i| format!("q{i}")));
        columns.extend((1..=n).map(|i| format!("u{i}")));
        columns.extend(controller.signal_names());
        Trace { columns, rows: Vec::with_capacity(s.samples() + 1) }
    });
    let mut signals = Vec::new();
    let mut t = 0.0;
    let mut last_outside = 0.0;
    let mut diagnostics = DiagnosticsRecorder::default();
    let limits: Vec<f64> = s.arm.links.iter().map(|l| l.torque_max).collect();
    'samples: for k in 0..s.samples() {
        t = k as f64 * s.ts;
        for i in 0..n {
            let noise: f64 = if s.measurement_noise > 0.0 {
                s.measurement_noise * Distribution::<f64>::sample(&StandardNormal, &mut meas_rng)
            } else {
                0.0
            };
            y[i] = x[i] + noise;
        }
        controller.control(t, &y, &mut u);
        for (i, link) in s.arm.links.iter().enumerate() {
            let ui = if u[i].is_finite() { u[i] } else { 0.0 };
            u[i] = ui.clamp(-link.torque_max, link.torque_max);
            let noise: f64 = if s.control_noise > 0.0 {
                s.control_noise * Distribution::<f64>::sample(&StandardNormal, &mut ctl_rng)
            } else {
                0.0
            };
            input[i] = u[i] + noise;
        }
        controller.signals(&mut signals);
        // The signals are `e, de, ie, kp, kd, ki` per joint.
        let gains = signals.chunks_exact(6).map(|c| Gains { kp: c[3], kd: c[4], ki: c[5] });
        diagnostics.record(controller, gains, &u, &limits);
        if let Some(tr) = trace.as_mut() {
            let mut row = vec![t];
            row.extend_from_slice(&x[..n]);
            row.extend_from_slice(&u);
            row.extend_from_slice(&signals);
            tr.rows.push(row);
        }
        // Σ(q* − q)² at the start of the first substep; each substep's end is the next's start.
        let mut e0: f64 = (0..n).map(|i| (s.target_q[i] - x[i]).powi(2)).sum();
        // The held command's Σu², once per sample.
        let u_sq: f64 = u.iter().map(|v| v * v).sum();
        for j in 0..s.substeps() {
            let t0 = t + j as f64 * s.dt;
            // The plant limits the torque it is given (noise included) to what the motors give.
            if rk4.step(&arm, t0, &mut x, &input, s.dt) != StepOutcome::Ok {
                m.failed = true;
                m.failure = Some("diverged".into());
                m.t_end = t0;
                break 'samples;
            }
            let e1: f64 = (0..n).map(|i| (s.target_q[i] - x[i]).powi(2)).sum();
            m.joint_ise += 0.5 * s.dt * (e0 + e1);
            e0 = e1;
            m.control_effort += s.dt * u_sq;
            let t1 = t0 + s.dt;
            for i in 0..n {
                let e = s.target_q[i] - x[i];
                if e.abs() > band[i] {
                    last_outside = t1;
                }
                if step[i].abs() > 1e-12 {
                    m.overshoot = m.overshoot.max(-e * step[i].signum() / step[i].abs());
                }
            }
        }
        t += s.ts;
    }
    if !m.failed {
        m.t_end = t;
    }
    m.settling_time_s = last_outside;
    let d = diagnostics.finish();
    (m.no_rule_fraction, m.saturation_fraction, m.gain_mean, m.gain_sd, m.qubit_bound_fraction) =
        (d.no_rule_fraction, d.saturation_fraction, d.gain_mean, d.gain_sd, d.qubit_bound_fraction);
    m.gain_tv = d.gain_variation.iter().map(|v| super::run::per_second(*v, m.t_end)).collect();
    let target = arm.end_effector(&s.target_q);
    m.position_error_m =
        if x.iter().all(|v| v.is_finite()) { (arm.end_effector(&x[..n]) - target).norm() } else { f64::NAN };
    if let Some(tr) = trace.as_mut()
        && !m.failed
    {
        let mut row = vec![m.t_end];
        row.extend_from_slice(&x[..n]);
        row.extend_from_slice(&u);
        controller.signals(&mut signals);
        row.extend_from_slice(&signals);
        tr.rows.push(row);
    }
    RunOutput { metrics: m, trace }
}

/// One (situation, controller[, sweep value]) cell of the manipulator's Monte Carlo report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ManipulatorRow {
    pub situation: String,
    pub controller: String,
    /// The swept field and its value, when sweeping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<(String, f64)>,
    pub seeds: usize,
    pub failures: usize,
    /// Mean and standard deviation over the runs that did not fail (NaN when all failed).
    pub position_error_m_mean: f64,
    pub position_error_m_sd: f64,
    /// Median and worst positioning error of the runs that did not fail.
    pub position_error_m_median: f64,
    pub position_error_m_max: f64,
    pub joint_ise_mean: f64,
    pub joint_ise_sd: f64,
    pub overshoot_mean: f64,
    pub settling_time_s_mean: f64,
    pub control_effort_mean: f64,
    /// The failure rate's 95 % Wilson interval; the 95 % intervals (Student's t) of the mean
    /// positioning error and joint ISE over the runs that did not fail.
    pub failure_ci95: [f64; 2],
    pub position_error_m_ci95: [f64; 2],
    pub joint_ise_ci95: [f64; 2],
    /// Diagnostics, means over all runs (see [`ManipulatorMetrics`]).
    pub no_rule_fraction_mean: Vec<f64>,
    pub saturation_fraction_mean: f64,
    pub qubit_bound_fraction_mean: Option<f64>,
    /// Per joint: the mean of the applied kp's within-run sd over its time mean.
    pub kp_sd_over_mean: Vec<f64>,
    /// Against `--reference` on the same seeds (absent on the reference's own rows): Fisher's
    /// exact test on failures, Mann–Whitney U on the positioning error of the seeds both
    /// finished.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Comparison>,
}

/// The manipulator in its situations, one controller per joint (`joints` of them, from the
/// situations' chain). With a chain, every situation it loads by name
/// ([`Catalogue::situation`]) has that chain in place of its own (`--chain`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ManipulatorLoop {
    pub chain: Option<(std::path::PathBuf, ManipulatorParams)>,
}

impl ManipulatorLoop {
    /// The loop whose situations all have the chain of this file.
    pub fn with_chain(path: &Path) -> Result<ManipulatorLoop, SituationError> {
        Ok(ManipulatorLoop { chain: Some((path.to_path_buf(), ManipulatorParams::load(path)?)) })
    }
}

impl Scenario for ManipulatorLoop {
    type Situation = ManipulatorSituation;
    type Spec = ControllerSpec;
    type Metrics = ManipulatorMetrics;

    fn situation_name(s: &ManipulatorSituation) -> &str {
        &s.name
    }

    fn label(spec: &ControllerSpec) -> String {
        spec.label()
    }

    fn run(
        &self,
        s: &ManipulatorSituation,
        spec: &ControllerSpec,
        seed: u64,
    ) -> Result<ManipulatorMetrics, ControllerError> {
        Ok(simulate_arm_spec(s, spec, seed, false)?.metrics)
    }

    fn duration(s: &ManipulatorSituation) -> f64 {
        s.duration
    }
}

impl Reporting for ManipulatorLoop {
    type Row = ManipulatorRow;
    const COMPARED: &'static str = "position_error_m";

    fn compared(m: &ManipulatorMetrics) -> f64 {
        m.position_error_m
    }

    fn summarise(cell: Cell<'_, Self>, runs: &[ManipulatorMetrics], reference: Option<Comparison>) -> ManipulatorRow {
        let ok: Vec<&ManipulatorMetrics> = runs.iter().filter(|m| !m.failed).collect();
        let col = |f: fn(&ManipulatorMetrics) -> f64| -> Vec<f64> { ok.iter().map(|m| f(m)).collect() };
        let (pe_mean, pe_sd) = mean_sd(&col(|m| m.position_error_m));
        let (ise_mean, ise_sd) = mean_sd(&col(|m| m.joint_ise));
        let mut pe = col(|m| m.position_error_m);
        pe.sort_by(f64::total_cmp);
        let median = match pe.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => pe[n / 2],
            n => 0.5 * (pe[n / 2 - 1] + pe[n / 2]),
        };
        let pair = |(a, b): (f64, f64)| [a, b];
        let all =
            |f: &dyn Fn(&ManipulatorMetrics) -> f64| -> f64 { mean_sd(&runs.iter().map(f).collect::<Vec<_>>()).0 };
        let fcs = runs.iter().map(|m| m.no_rule_fraction.len()).min().unwrap_or(0);
        let joints = runs.iter().map(|m| m.gain_mean.len()).min().unwrap_or(0);
        let qubits: Vec<f64> = runs.iter().filter_map(|m| m.qubit_bound_fraction).collect();
        ManipulatorRow {
            situation: cell.situation.name.clone(),
            controller: cell.spec.label(),
            sweep: cell.sweep.cloned(),
            seeds: runs.len(),
            failures: runs.len() - ok.len(),
            position_error_m_mean: pe_mean,
            position_error_m_sd: pe_sd,
            position_error_m_median: median,
            position_error_m_max: pe.last().copied().unwrap_or(f64::NAN),
            joint_ise_mean: ise_mean,
            joint_ise_sd: ise_sd,
            overshoot_mean: mean_sd(&col(|m| m.overshoot)).0,
            settling_time_s_mean: mean_sd(&col(|m| m.settling_time_s)).0,
            control_effort_mean: mean_sd(&col(|m| m.control_effort)).0,
            failure_ci95: pair(wilson(runs.len() - ok.len(), runs.len(), Z95)),
            position_error_m_ci95: pair(mean_ci95(&col(|m| m.position_error_m))),
            joint_ise_ci95: pair(mean_ci95(&col(|m| m.joint_ise))),
            no_rule_fraction_mean: (0..fcs).map(|i| all(&|m: &ManipulatorMetrics| m.no_rule_fraction[i])).collect(),
            saturation_fraction_mean: all(&|m: &ManipulatorMetrics| m.saturation_fraction),
            qubit_bound_fraction_mean: (!qubits.is_empty()).then(|| mean_sd(&qubits).0),
            kp_sd_over_mean: (0..joints)
                .map(|j| {
                    all(&|m: &ManipulatorMetrics| {
                        m.gain_sd.get(j).zip(m.gain_mean.get(j)).map_or(f64::NAN, |(sd, mean)| sd.kp / mean.kp.abs())
                    })
                })
                .collect(),
            reference,
        }
    }

    fn markdown(rows: &[ManipulatorRow]) -> String {
        let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        let sweep = rows.iter().find_map(|r| r.sweep.as_ref().map(|(k, _)| k.clone()));
        let reference = rows.iter().find_map(|r| r.reference.as_ref().map(|c| c.controller.clone()));
        let mut s = String::new();
        if let Some(k) = &sweep {
            s.push_str(&format!("| {k} "));
        }
        s.push_str(
            "| situation | controller | failures | position error (m) [95 % CI] | median / worst (m) | joint ISE (rad²·s) [95 % CI] | overshoot (%) | settling (s) | effort (N²·m²·s) | no rule fired | saturated | kp sd / mean | qubits at 0 or 1 |",
        );
        if let Some(r) = &reference {
            s.push_str(&format!(" vs {} |", super::table::cell(r)));
        }
        s.push('\n');
        if sweep.is_some() {
            s.push_str("|---");
        }
        s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        if reference.is_some() {
            s.push_str("---|");
        }
        s.push('\n');
        for r in rows {
            if let Some((_, v)) = &r.sweep {
                s.push_str(&format!("| {v} "));
            }
            s.push_str(&format!(
                "| {} | {} | {}/{} | {} | {} / {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                super::table::cell(&r.situation),
                super::table::cell(&r.controller),
                r.failures,
                r.seeds,
                ci(r.position_error_m_mean, r.position_error_m_ci95, 4),
                num(r.position_error_m_median, 4),
                num(r.position_error_m_max, 4),
                ci(r.joint_ise_mean, r.joint_ise_ci95, 4),
                num(100.0 * r.overshoot_mean, 1),
                num(r.settling_time_s_mean, 2),
                num(r.control_effort_mean, 0),
                if r.no_rule_fraction_mean.is_empty() {
                    "—".to_string()
                } else {
                    percent(mean(&r.no_rule_fraction_mean))
                },
                percent(r.saturation_fraction_mean),
                percent(mean(&r.kp_sd_over_mean)),
                r.qubit_bound_fraction_mean.map_or("—".to_string(), percent),
            ));
            if reference.is_some() {
                match &r.reference {
                    None => s.push_str(" reference |"),
                    Some(c) => {
                        let e = c.on_metric.as_ref().map_or("no seed both finished".to_string(), |t| {
                            format!("{} ({})", t.verdict.as_str(), p_value(t.p))
                        });
                        s.push_str(&format!(
                            " failures: {} ({}); position error: {e} |",
                            c.failures.verdict.as_str(),
                            p_value(c.failures.p)
                        ));
                    }
                }
            }
            s.push('\n');
        }
        s.push_str("\nMeans over the runs that did not fail, with the mean's 95 % interval (Student's t). Position error: end effector to the target's end effector at the end of the run. Diagnostics (means over all runs and over the FCs or joints): the fraction of samples at which an FC fired no rule, the fraction of joint-samples with the torque at its limit, the applied kp's within-run standard deviation over its mean, the QFI gates' qubits at probability 0 or 1. The time per control iteration is measured by `cargo bench --bench arm`, not here: a report holds results, the same bytes for the same seeds.");
        if reference.is_some() {
            s.push_str(" Against the reference, on the same seeds: Fisher's exact test on failures, Mann–Whitney U on the positioning error of the seeds both finished, two-sided; `better` or `worse` only where p < 0.05.");
        }
        s.push('\n');
        s
    }
}

impl Design for ManipulatorLoop {
    fn joints(s: &ManipulatorSituation) -> usize {
        s.arm.links.len()
    }

    fn sample_period(s: &ManipulatorSituation) -> f64 {
        s.ts
    }

    fn run_controller(
        &self,
        s: &ManipulatorSituation,
        controller: &mut dyn Controller,
        seed: u64,
    ) -> ManipulatorMetrics {
        simulate_arm(s, controller, seed, false).metrics
    }

    fn run_recorded(
        &self,
        s: &ManipulatorSituation,
        controller: &mut dyn Controller,
        seed: u64,
    ) -> RunOutput<ManipulatorMetrics> {
        simulate_arm(s, controller, seed, true)
    }

    /// Always numbered: a one-link chain's PIDs are `JointPids` too.
    fn signal_columns(_: &ManipulatorSituation, joint: usize) -> [String; 7] {
        super::scenario::joint_columns(Some(joint))
    }

    fn pid<'c, G: GainSchedule + 'c>(
        s: &ManipulatorSituation,
        schedules: Vec<G>,
        core: &PidCore,
    ) -> Box<dyn Controller + 'c> {
        Box::new(crate::control::JointPids::new(schedules, &s.joint_loop().with_core(*core)))
    }
}

/// The manipulator's QFI: link i's gate fuses the FCs of joints `i, i+1, i+2` (mod n); the
/// scaling genes multiply, for every link, the top of its own FC's range of each gain, within
/// `[0, 3]` from 1. The settings file carries its provenance inside.
impl QfiScenario for ManipulatorLoop {
    type Config = ManipulatorQfiConfig;

    fn scaling(_: &[&Engine]) -> Scaling {
        Scaling { bounds: [(0.0, 3.0); 3], defaults: [1.0; 3] }
    }

    fn qfi_config(kbs: &[&Engine], base: GateConfig, q: [f64; 3]) -> ManipulatorQfiConfig {
        // The arm's core is the file's, not a link's.
        let pid = base.pid;
        let mut config = ManipulatorQfiConfig::neighbours(kbs, &GateConfig { pid: None, ..base }, q);
        config.pid = pid;
        config
    }

    fn anchored(mut config: ManipulatorQfiConfig, gains: &[Gains], delta: [f64; 3]) -> ManipulatorQfiConfig {
        // Link i's gate drives joint i: its anchor is joint i's PID.
        for (link, g) in config.links.iter_mut().zip(gains) {
            link.anchor = Some(crate::gate::Anchor { gains: [g.kp, g.kd, g.ki], delta_max: delta });
        }
        config
    }

    fn check_qfi(config: &ManipulatorQfiConfig, kbs: usize, ts: f64) -> Result<(), ControllerError> {
        config.check(kbs, ts)
    }

    fn qfi<'e>(
        s: &ManipulatorSituation,
        kbs: &[&'e Engine],
        config: &ManipulatorQfiConfig,
    ) -> Result<Box<dyn Controller + 'e>, ControllerError> {
        let lp = s.joint_loop().with_core(config.pid.unwrap_or_default());
        Ok(Box::new(ManipulatorQfi::new(kbs, config, &lp)?))
    }

    fn qfi_file(config: &ManipulatorQfiConfig, provenance: serde_json::Value) -> (String, Option<serde_json::Value>) {
        (config.to_file(provenance), None)
    }
}

impl Catalogue for ManipulatorLoop {
    const COMPARED_HEADING: (&'static str, &'static str) = ("position error", "m");

    fn situation(&self, name: &str) -> Result<ManipulatorSituation, SituationError> {
        let mut s = ManipulatorSituation::load(name)?;
        if let Some((path, arm)) = &self.chain {
            s.put_chain(path, arm.clone())?;
        }
        Ok(s)
    }

    fn situation_kind(_: &ManipulatorSituation) -> SituationKind {
        SituationKind::Manipulator
    }

    fn description(s: &ManipulatorSituation) -> &str {
        &s.description
    }

    fn role(s: &ManipulatorSituation) -> Role {
        s.role
    }

    fn set(s: &mut ManipulatorSituation, assignment: &str) -> Result<(), SetError> {
        s.set(assignment)
    }

    fn get(s: &ManipulatorSituation, key: &str) -> Option<f64> {
        s.get(key)
    }

    fn drives(s: &ManipulatorSituation) -> Drives {
        Drives::Joints(s.arm.links.len())
    }

    fn simulate(
        &self,
        s: &ManipulatorSituation,
        spec: &ControllerSpec,
        seed: u64,
        record: bool,
        integrator: IntegratorKind,
    ) -> Result<RunOutput<ManipulatorMetrics>, SimulateError> {
        if integrator != IntegratorKind::Rk4 {
            return Err(SimulateError::OnlyRk4("manipulator"));
        }
        Ok(simulate_arm_spec(s, spec, seed, record)?)
    }

    fn to_record(m: &ManipulatorMetrics) -> Vec<f64> {
        m.to_record()
    }

    fn from_record(record: &[f64]) -> Option<ManipulatorMetrics> {
        ManipulatorMetrics::from_record(record)
    }

    fn record_problem(m: &ManipulatorMetrics, spec: &ControllerSpec) -> Option<String> {
        m.problem(spec)
    }

    fn gains_document(gains: &[Gains], core: &PidCore, provenance: serde_json::Value) -> serde_json::Value {
        crate::control::manipulator::gains_document(gains, core, provenance)
    }

    fn summary(title: &str, _: &ManipulatorSituation, m: &ManipulatorMetrics) -> String {
        format!(
            "{title}: {}\n  position error {:.4} m  joint ISE {:.5} rad²·s  overshoot {:.1} %  settling {:.3} s  effort {:.1} N²·m²·s\n",
            if m.failed {
                format!("FAILED (diverged) at t = {:.3} s", m.t_end)
            } else {
                format!("ran {:.3} s", m.t_end)
            },
            m.position_error_m,
            m.joint_ise,
            100.0 * m.overshoot,
            m.settling_time_s,
            m.control_effort
        )
    }

    fn figure_note(m: &ManipulatorMetrics) -> String {
        format!(" — error {:.3} m", m.position_error_m)
    }

    fn plot_run(
        path: &Path,
        title: &str,
        s: &ManipulatorSituation,
        label: &str,
        trace: &Trace,
    ) -> Result<(), PlotError> {
        super::plot::manipulator_figure(path, title, &s.arm, &s.target_q, &[(label.to_string(), trace)])
    }

    /// The arm's motion and every run's end-effector distance to the target (the paper's
    /// Fig. 21).
    fn figure(path: &Path, title: &str, s: &ManipulatorSituation, runs: &[(String, Trace)]) -> Result<(), PlotError> {
        let runs: Vec<(String, &Trace)> = runs.iter().map(|(l, t)| (l.clone(), t)).collect();
        super::plot::manipulator_figure(path, title, &s.arm, &s.target_q, &runs)
    }
}

impl RunMetrics for ManipulatorMetrics {
    const TERMS: &'static [&'static str] =
        &["position_error_m", "joint_ise", "overshoot", "settling_time_s", "control_effort"];

    #[inline]
    fn term(&self, i: usize) -> f64 {
        match i {
            0 => self.position_error_m,
            1 => self.joint_ise,
            2 => self.overshoot,
            3 => self.settling_time_s,
            4 => self.control_effort,
            _ => unreachable!("metric {i} is not one of the manipulator's {} terms", Self::TERMS.len()),
        }
    }

    fn failed(&self) -> bool {
        self.failed
    }

    fn t_end(&self) -> f64 {
        self.t_end
    }

    fn kp_variation(&self) -> Option<f64> {
        (!self.gain_tv.is_empty()).then(|| self.gain_tv.iter().map(|g| g.kp).sum::<f64>() / self.gain_tv.len() as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_the_same_run_to_the_bit() {
        let g = |k: f64| Gains { kp: k, kd: -0.0, ki: f64::NAN };
        let full = ManipulatorMetrics {
            position_error_m: 0.1 + 0.2,
            joint_ise: f64::INFINITY,
            overshoot: 5e-324,
            settling_time_s: 10.0,
            control_effort: 2.5e6,
            failed: true,
            failure: Some("diverged".into()),
            t_end: 3.25,
            no_rule_fraction: vec![0.5, f64::NAN, 0.0],
            saturation_fraction: 0.01,
            gain_mean: vec![g(1.0), g(2.0)],
            gain_sd: vec![g(0.5)],
            gain_tv: vec![g(0.25), g(4.0), g(1e300)],
            qubit_bound_fraction: Some(0.0),
        };
        for m in [full, ManipulatorMetrics::default()] {
            let text: Vec<String> = m.to_record().iter().map(|x| format!("{x:?}")).collect();
            let back: Vec<f64> = text.iter().map(|t| t.parse().unwrap()).collect();
            let r = ManipulatorMetrics::from_record(&back).unwrap();
            assert_eq!(format!("{r:?}"), format!("{m:?}"));
            let record = m.to_record();
            assert!(ManipulatorMetrics::from_record(&record[..record.len() - 1]).is_none());
            assert!(ManipulatorMetrics::from_record(&[record.clone(), vec![0.0]].concat()).is_none());
        }
    }

    #[test]
    fn set_reaches_list_entries_by_their_number_from_one() {
        let mut s = ManipulatorSituation::preset("nominal").unwrap();
        s.set("target_q.2=0.5").unwrap();
        s.set("arm.links.7.mass=2.5").unwrap();
        s.set("control_noise=12").unwrap();
        assert_eq!((s.target_q[1], s.arm.links[6].mass, s.control_noise), (0.5, 2.5, 12.0));
        assert_eq!((s.get("target_q.2"), s.get("arm.links.7.mass"), s.get("target_q.0")), (Some(0.5), Some(2.5), None));
        let err = |kv: &str| s.clone().set(kv).unwrap_err().to_string();
        assert!(err("target_q.0=1").contains("known here: target_q.1,"), "{}", err("target_q.0=1"));
        assert!(err("target_q=1").contains("is a group"));
        assert!(err("arm.links.1.mass=-1").contains("mass"));
        assert!(err("duration=0").contains("duration"));
    }
}
