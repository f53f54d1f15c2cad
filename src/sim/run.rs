//! The closed loop (DESIGN §4 timing): RK4 at `dt`; the controller samples every `Ts` and its
//! output is held (zero-order hold) and saturated to `±u_max`; the disturbance ξ is drawn once
//! per sample; the angle sensor adds noise; the control error reaches the controller `N`
//! samples late (`y_k` is the measurement of sample `k − N`, the first measurement before
//! that). A run stops when `|θ|` exceeds the failure angle (`pole_fell`) or the state is not
//! finite (`diverged`); its metrics then cover what ran, and say so.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use super::situation::Situation;
use crate::control::Controller;
use crate::plant::cartpole::{DTHETA, DZ, S_THETA, S_Z, THETA, Z};
use crate::plant::{CartPole, CartPoleModel, Integrator, Rk4, Rk45, StepOutcome};

/// Why a run failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// `|θ|` exceeded the failure angle.
    PoleFell,
    /// A state became non-finite.
    Diverged,
}

/// The metrics of one run (DESIGN §3 keys).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// ∫θ² dt (rad²·s).
    pub ise: f64,
    /// ∫|θ| dt (rad·s).
    pub iae: f64,
    /// ∫θ̇² dt.
    pub ise_dtheta: f64,
    /// ∫|θ̇| dt.
    pub iae_dtheta: f64,
    pub max_abs_theta_deg: f64,
    pub final_abs_theta_deg: f64,
    /// ∫u² dt (N²·s), of the saturated command.
    pub control_effort: f64,
    /// S_θ + S_z: the plant's entropy production (eq. 5), integrated.
    pub entropy_plant: f64,
    /// S_u = ∫kd·ė² dt: the controller's.
    pub entropy_controller: f64,
    pub failed: bool,
    pub failure: Option<Failure>,
    /// Time of failure, or the run's end (s): the metrics cover [0, t_end].
    pub t_end: f64,
    /// |θ| ≤ 1° over the last 20 % of the run.
    pub settled: bool,
    /// Samples at which the controller produced no finite command (applied as 0 N).
    pub nan_commands: usize,
}

/// The per-sample record of a run (the `--out` CSV).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Trace {
    /// CSV text, numbers in shortest round-trip form (the same run gives the same bytes).
    pub fn to_csv(&self) -> String {
        crate::fuzzy::format::dataset::to_csv(&self.columns, &self.rows)
    }
}

/// A run's result.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub metrics: Metrics,
    pub trace: Option<Trace>,
}

/// The seed of the sensor-noise stream, derived from the run's seed (the disturbance stream
/// uses the seed itself), so that noise in one does not shift the other.
fn sensor_seed(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

/// Which integrator advances the plant over each `dt`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum IntegratorKind {
    /// Classical RK4 at `dt` (DESIGN §4; the default).
    #[default]
    Rk4,
    /// Dormand–Prince RK45 with adaptive sub-steps inside each `dt`, to these tolerances.
    Rk45 { rtol: f64, atol: f64 },
}

/// Simulates the cart-pole in `situation` under `controller` with RK4; records the trace when
/// asked. The situation must have passed [`Situation::check`].
pub fn simulate_cartpole(
    situation: &Situation,
    model: CartPoleModel,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
) -> RunOutput {
    simulate_cartpole_with(situation, model, controller, seed, record, IntegratorKind::Rk4)
}

/// [`simulate_cartpole`] with a choice of integrator.
pub fn simulate_cartpole_with(
    situation: &Situation,
    model: CartPoleModel,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
    integrator: IntegratorKind,
) -> RunOutput {
    let plant = CartPole::new(situation.plant, model);
    match integrator {
        IntegratorKind::Rk4 => run(&plant, &mut Rk4::new(6), situation, controller, seed, record),
        IntegratorKind::Rk45 { rtol, atol } => {
            run(&plant, &mut Rk45::new(6, rtol, atol), situation, controller, seed, record)
        }
    }
}

fn run<I: Integrator>(
    plant: &CartPole,
    integrator: &mut I,
    s: &Situation,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
) -> RunOutput {
    let mut dist_rng = StdRng::seed_from_u64(seed);
    let mut sensor_rng = StdRng::seed_from_u64(sensor_seed(seed));
    let (dt, ts) = (s.dt, s.ts);
    let (n_sub, n_samples, n_delay) = (s.substeps(), s.samples(), s.delay_samples());
    let u_max = s.plant.u_max;
    let fail = s.fail_theta_deg.to_radians();
    let settle_from = 0.8 * s.duration;

    let mut x = [s.init.theta0_deg.to_radians(), s.init.dtheta0, s.init.z0, s.init.dz0, 0.0, 0.0];
    controller.reset();
    let mut trace = record.then(|| {
        let mut columns: Vec<String> = ["t", "theta", "dtheta", "z", "dz", "u"].map(String::from).to_vec();
        columns.extend(controller.signal_names());
        Trace { columns, rows: Vec::with_capacity(n_samples + 1) }
    });
    let mut signals = Vec::new();
    // Ring buffer of the last N+1 measurements.
    let mut delay_line = vec![[0.0f64; 4]; n_delay + 1];
    let mut m = Metrics {
        ise: 0.0,
        iae: 0.0,
        ise_dtheta: 0.0,
        iae_dtheta: 0.0,
        max_abs_theta_deg: x[THETA].abs().to_degrees(),
        final_abs_theta_deg: 0.0,
        control_effort: 0.0,
        entropy_plant: 0.0,
        entropy_controller: 0.0,
        failed: false,
        failure: None,
        t_end: 0.0,
        settled: false,
        nan_commands: 0,
    };
    let mut settle_max = 0.0f64;
    let mut t = 0.0;
    let mut u = [0.0f64];
    let mut input = [0.0f64];
    'samples: for k in 0..n_samples {
        t = k as f64 * ts;
        let noise: f64 = if s.sensor_noise > 0.0 {
            s.sensor_noise * Distribution::<f64>::sample(&StandardNormal, &mut sensor_rng)
        } else {
            0.0
        };
        let measured = [x[THETA] + noise, x[DTHETA], x[Z], x[DZ]];
        if k == 0 {
            delay_line.iter_mut().for_each(|slot| *slot = measured);
        }
        delay_line[k % (n_delay + 1)] = measured;
        // Written N samples ago (or the first measurement, before that).
        let y = delay_line[(k + 1) % (n_delay + 1)];
        controller.control(t, &y, &mut u);
        if !u[0].is_finite() {
            m.nan_commands += 1;
            u[0] = 0.0;
        }
        u[0] = u[0].clamp(-u_max, u_max);
        if let Some((kd, de)) = controller.kd_and_de() {
            let rate = kd * de * de;
            if rate.is_finite() {
                m.entropy_controller += rate * ts;
            }
        }
        if let Some(tr) = trace.as_mut() {
            controller.signals(&mut signals);
            let mut row = vec![t, x[THETA], x[DTHETA], x[Z], x[DZ], u[0]];
            row.extend_from_slice(&signals);
            tr.rows.push(row);
        }
        input[0] = u[0] + s.disturbance.sample(&mut dist_rng);
        for j in 0..n_sub {
            let t0 = t + j as f64 * dt;
            let (th0, dth0) = (x[THETA], x[DTHETA]);
            let outcome = integrator.step(plant, t0, &mut x, &input, dt);
            let t1 = t0 + dt;
            if outcome != StepOutcome::Ok {
                m.failed = true;
                m.failure = Some(Failure::Diverged);
                m.t_end = t0;
                break 'samples;
            }
            let (th1, dth1) = (x[THETA], x[DTHETA]);
            // Trapezoid rule on the integration grid.
            m.ise += 0.5 * dt * (th0 * th0 + th1 * th1);
            m.iae += 0.5 * dt * (th0.abs() + th1.abs());
            m.ise_dtheta += 0.5 * dt * (dth0 * dth0 + dth1 * dth1);
            m.iae_dtheta += 0.5 * dt * (dth0.abs() + dth1.abs());
            m.control_effort += dt * u[0] * u[0];
            m.max_abs_theta_deg = m.max_abs_theta_deg.max(th1.abs().to_degrees());
            if t1 >= settle_from - 1e-12 {
                settle_max = settle_max.max(th1.abs().to_degrees());
            }
            if th1.abs() > fail {
                m.failed = true;
                m.failure = Some(Failure::PoleFell);
                m.t_end = t1;
                break 'samples;
            }
        }
        t += ts;
    }
    if !m.failed {
        m.t_end = t;
    }
    m.final_abs_theta_deg = x[THETA].abs().to_degrees();
    m.entropy_plant = x[S_THETA] + x[S_Z];
    m.settled = !m.failed && settle_max <= 1.0;
    if let Some(tr) = trace.as_mut()
        && !m.failed
    {
        // The final state, with the last command.
        controller.signals(&mut signals);
        let mut row = vec![m.t_end, x[THETA], x[DTHETA], x[Z], x[DZ], u[0]];
        row.extend_from_slice(&signals);
        tr.rows.push(row);
    }
    RunOutput { metrics: m, trace }
}
