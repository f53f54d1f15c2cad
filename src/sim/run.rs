//! The closed loop (DESIGN §4 timing): RK4 at `dt`; the controller samples every `Ts` and its
//! output is held (zero-order hold) and saturated to `±u_max`; the disturbance ξ is drawn once
//! per sample; the angle sensor adds noise; the control error reaches the controller `N`
//! samples late (`y_k` is the measurement of sample `k − N`, the first measurement before
//! that). A run stops when `|θ|` exceeds the failure angle (`pole_fell`) or the state is not
//! finite (`diverged`); its metrics then cover what ran, and say so.

use serde::Serialize;

use super::rig::Rig;
use super::situation::Situation;
use crate::control::Controller;
use crate::plant::cartpole::{DTHETA, DZ, THETA, Z};
use crate::plant::{AnyPlant, CartPoleModel, Integrator, Rk4, Rk45};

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
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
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
    let plant = AnyPlant::new(&situation.plant, model);
    match integrator {
        IntegratorKind::Rk4 => run(&plant, &mut Rk4::new(6), situation, controller, seed, record),
        IntegratorKind::Rk45 { rtol, atol } => {
            run(&plant, &mut Rk45::new(6, rtol, atol), situation, controller, seed, record)
        }
    }
}

fn run<I: Integrator>(
    plant: &AnyPlant,
    integrator: &mut I,
    s: &Situation,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
) -> RunOutput {
    let mut rig = Rig::new(plant, integrator, s, seed);
    controller.reset();
    let mut trace = record.then(|| {
        let mut columns: Vec<String> = ["t", "theta", "dtheta", "z", "dz", "u"].map(String::from).to_vec();
        columns.extend(controller.signal_names());
        Trace { columns, rows: Vec::with_capacity(s.samples() + 1) }
    });
    let mut signals = Vec::new();
    let mut u = [0.0f64];
    for _ in 0..s.samples() {
        let t = rig.time();
        let y = rig.measure();
        controller.control(t, &y, &mut u);
        let applied = rig.saturate(u[0]);
        if let Some((kd, de)) = controller.kd_and_de() {
            rig.add_controller_entropy(kd * de * de);
        }
        if let Some(tr) = trace.as_mut() {
            controller.signals(&mut signals);
            let x = rig.state();
            let mut row = vec![t, x[THETA], x[DTHETA], x[Z], x[DZ], applied];
            row.extend_from_slice(&signals);
            tr.rows.push(row);
        }
        if rig.step(applied).is_some() {
            break;
        }
    }
    let (m, x, last_u) = rig.finish();
    if let Some(tr) = trace.as_mut()
        && !m.failed
    {
        // The final state, with the last command.
        controller.signals(&mut signals);
        let mut row = vec![m.t_end, x[THETA], x[DTHETA], x[Z], x[DZ], last_u];
        row.extend_from_slice(&signals);
        tr.rows.push(row);
    }
    RunOutput { metrics: m, trace }
}
