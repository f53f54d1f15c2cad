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

use super::report::mean_sd;
use super::run::Trace;
use crate::control::Controller;
use crate::plant::arm::{Arm, ArmParams};
use crate::plant::{Integrator, Rk4, StepOutcome};

/// A manipulator situation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSituation {
    pub name: String,
    /// `nominal` (design), or `contingency` (test only).
    pub role: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub arm: ArmParams,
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

impl ArmSituation {
    fn base(name: &str, role: &str, description: &str) -> ArmSituation {
        let half_pi = std::f64::consts::FRAC_PI_2;
        ArmSituation {
            name: name.into(),
            role: role.into(),
            description: description.into(),
            arm: ArmParams::default(),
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
    pub fn preset(name: &str) -> Option<ArmSituation> {
        Some(match name {
            "nominal" => ArmSituation::base("nominal", "nominal", "7-link arm, no noise (the design situation)"),
            "control-noise" => ArmSituation {
                control_noise: 30.0,
                ..ArmSituation::base(
                    "control-noise",
                    "contingency",
                    "test only: Gaussian noise sigma 30 N m on every joint's torque, s(t)",
                )
            },
            "measurement-noise" => ArmSituation {
                measurement_noise: 0.05,
                ..ArmSituation::base(
                    "measurement-noise",
                    "contingency",
                    "test only: Gaussian noise sigma 0.05 rad on every measured joint angle, d(t)",
                )
            },
            _ => return None,
        })
    }

    pub const PRESETS: [&'static str; 3] = ["nominal", "control-noise", "measurement-noise"];

    /// A preset or a JSON file.
    pub fn load(spec: &str) -> Result<ArmSituation, String> {
        if let Some(s) = ArmSituation::preset(spec) {
            return Ok(s);
        }
        super::situation::load_file(
            spec,
            "the manipulator's nominal, control-noise, measurement-noise",
            ArmSituation::check,
        )
    }

    /// Every joint's control loop in this situation.
    pub fn joint_loop(&self) -> crate::control::JointLoop {
        crate::control::JointLoop {
            targets: self.target_q.clone(),
            limits: self.arm.links.iter().map(|l| l.torque_max).collect(),
            ts: self.ts,
            tf: self.derivative_filter,
        }
    }

    /// Puts the chain of a chain file in place of this situation's; its joint count must
    /// match the situation's poses.
    pub fn use_chain(&mut self, path: &std::path::Path) -> Result<(), String> {
        let arm = ArmParams::load(path)?;
        if arm.links.len() != self.init_q.len() {
            return Err(format!(
                "{}: {} links, but situation {} poses {} joints (give a situation file for this chain)",
                path.display(),
                arm.links.len(),
                self.name,
                self.init_q.len()
            ));
        }
        self.arm = arm;
        self.check()
    }

    pub fn substeps(&self) -> usize {
        (self.ts / self.dt).round() as usize
    }

    pub fn samples(&self) -> usize {
        (self.duration / self.ts).round() as usize
    }

    pub fn check(&self) -> Result<(), String> {
        self.arm.check()?;
        let n = self.arm.links.len();
        for (name, v) in [("init_q", &self.init_q), ("target_q", &self.target_q)] {
            if v.len() != n {
                return Err(format!("{name}: expected {n} joint angles (one per link), found {}", v.len()));
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(format!("{name}: expected finite angles"));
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
            return Err(format!("ts: {} s is not a whole number of integration steps dt = {} s", self.ts, self.dt));
        }
        if self.samples() == 0 {
            return Err(format!("duration: {} s is shorter than one control sample", self.duration));
        }
        Ok(())
    }
}

/// The criteria of a manipulator run (paper §6).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ArmMetrics {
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
}

/// A run's result.
#[derive(Debug, Clone)]
pub struct ArmRun {
    pub metrics: ArmMetrics,
    pub trace: Option<Trace>,
    /// Control samples taken, and the wall time spent in the controller over them (s): the
    /// paper's "time per control iteration" (machine-dependent, so not a metric).
    pub samples: usize,
    pub control_seconds: f64,
}

/// Runs the arm in `s` under `controller` (n inputs: the measured joint angles; n outputs: the
/// joint torques). `seed` drives s(t); d(t) has its own stream derived from it.
pub fn simulate_arm(s: &ArmSituation, controller: &mut dyn Controller, seed: u64, record: bool) -> ArmRun {
    let arm = Arm::new(s.arm.clone());
    let n = arm.joints();
    let mut rk4 = Rk4::new(2 * n);
    let mut ctl_rng = StdRng::seed_from_u64(seed);
    let mut meas_rng = StdRng::seed_from_u64(seed ^ 0x5851_F42D_4C95_7F2D);
    let mut x = vec![0.0; 2 * n];
    x[..n].copy_from_slice(&s.init_q);
    let step: Vec<f64> = s.target_q.iter().zip(&s.init_q).map(|(t, i)| t - i).collect();
    let band: Vec<f64> = step.iter().map(|d| (0.02 * d.abs()).max(0.01)).collect();
    let (mut y, mut u, mut input) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut m = ArmMetrics::default();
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
    let (mut samples, mut control_seconds) = (0, 0.0);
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
        let started = std::time::Instant::now();
        controller.control(t, &y, &mut u);
        control_seconds += started.elapsed().as_secs_f64();
        samples += 1;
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
        if let Some(tr) = trace.as_mut() {
            let mut row = vec![t];
            row.extend_from_slice(&x[..n]);
            row.extend_from_slice(&u);
            controller.signals(&mut signals);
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
    ArmRun { metrics: m, trace, samples, control_seconds }
}

/// One (situation, controller) cell of the manipulator's Monte Carlo report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmRow {
    pub situation: String,
    pub controller: String,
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
    /// Mean wall time of one control iteration (every joint's controller, µs) over all runs:
    /// machine-dependent, measured while the report ran.
    pub control_us_per_iteration: f64,
}

/// Summarises the runs of one cell.
pub fn summarise_arm(situation: &str, controller: &str, runs: &[ArmRun]) -> ArmRow {
    let ok: Vec<&ArmMetrics> = runs.iter().map(|r| &r.metrics).filter(|m| !m.failed).collect();
    let col = |f: fn(&ArmMetrics) -> f64| -> Vec<f64> { ok.iter().map(|m| f(m)).collect() };
    let (pe_mean, pe_sd) = mean_sd(&col(|m| m.position_error_m));
    let (ise_mean, ise_sd) = mean_sd(&col(|m| m.joint_ise));
    let mut pe = col(|m| m.position_error_m);
    pe.sort_by(f64::total_cmp);
    let median = match pe.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => pe[n / 2],
        n => 0.5 * (pe[n / 2 - 1] + pe[n / 2]),
    };
    let samples: usize = runs.iter().map(|r| r.samples).sum();
    let seconds: f64 = runs.iter().map(|r| r.control_seconds).sum();
    ArmRow {
        situation: situation.to_string(),
        controller: controller.to_string(),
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
        control_us_per_iteration: 1e6 * seconds / samples.max(1) as f64,
    }
}

/// Runs every situation × controller × seed (in parallel, each run seeded on its own) and
/// summarises each cell.
pub fn run_arm_report(
    situations: &[ArmSituation],
    controllers: &[crate::control::arm::ArmSpec],
    seeds: &[u64],
) -> Result<Vec<ArmRow>, String> {
    use rayon::prelude::*;
    let cells: Vec<(&ArmSituation, &crate::control::arm::ArmSpec)> =
        situations.iter().flat_map(|s| controllers.iter().map(move |c| (s, c))).collect();
    let jobs: Vec<(usize, u64)> = (0..cells.len()).flat_map(|i| seeds.iter().map(move |&seed| (i, seed))).collect();
    let runs: Vec<ArmRun> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let (s, c) = cells[i];
            let mut controller = c.instantiate(&s.joint_loop())?;
            Ok(simulate_arm(s, controller.as_mut(), seed, false))
        })
        .collect::<Result<_, String>>()?;
    Ok(cells
        .iter()
        .enumerate()
        .map(|(i, (s, c))| summarise_arm(&s.name, c.label(), &runs[i * seeds.len()..(i + 1) * seeds.len()]))
        .collect())
}

/// The manipulator report as a Markdown table.
pub fn arm_markdown(rows: &[ArmRow]) -> String {
    let num = |x: f64, d: usize| if x.is_nan() { "—".to_string() } else { format!("{x:.d$}") };
    let pm = |m: f64, sd: f64, d: usize| if m.is_nan() { "—".to_string() } else { format!("{m:.d$} ± {sd:.d$}") };
    let mut s = String::from(
        "| situation | controller | failures | position error (m) | median / worst (m) | joint ISE (rad²·s) | overshoot (%) | settling (s) | effort (N²·m²·s) | µs / iteration |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {}/{} | {} | {} / {} | {} | {} | {} | {} | {} |\n",
            r.situation,
            r.controller,
            r.failures,
            r.seeds,
            pm(r.position_error_m_mean, r.position_error_m_sd, 4),
            num(r.position_error_m_median, 4),
            num(r.position_error_m_max, 4),
            pm(r.joint_ise_mean, r.joint_ise_sd, 4),
            num(100.0 * r.overshoot_mean, 1),
            num(r.settling_time_s_mean, 2),
            num(r.control_effort_mean, 0),
            num(r.control_us_per_iteration, 2),
        ));
    }
    s.push_str("\nMeans ± standard deviations over the runs that did not fail. Position error: end effector to the target's end effector at the end of the run. µs / iteration: wall time of one control iteration of every joint's controller, measured on this machine while the report ran.\n");
    s
}
