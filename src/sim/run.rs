//! The closed loop (DESIGN §4 timing): RK4 at `dt`; the controller samples every `Ts` and its
//! output is held (zero-order hold) and saturated to `±u_max`; the disturbance ξ is drawn once
//! per sample; the angle sensor adds noise; the control error reaches the controller `N`
//! samples late (`y_k` is the measurement of sample `k − N`, the first measurement before
//! that). A run stops when `|θ|` exceeds the failure angle (`pole_fell`) or the state is not
//! finite (`diverged`); its metrics then cover what ran, and say so.

use super::metrics::BalanceMetrics;
use super::rig::Rig;
use super::situation::BalanceSituation;
use crate::control::{Controller, ControllerError, ControllerSpec, Drives, Gains, SampleProbe};
use crate::plant::cartpole::{DTHETA, DZ, THETA, Z};
use crate::plant::{AnyPlant, CartPoleModel, Integrator, Rk4, Rk45};

/// Accumulates the per-sample diagnostics of a run (DESIGN §3.1) in one pass, allocating
/// nothing after the first sample. The cart-pole's loop and the arm's share it: one PID or one
/// per joint, one actuator or one per joint.
#[derive(Debug, Clone, Default)]
pub struct DiagnosticsRecorder {
    probe: SampleProbe,
    samples: usize,
    no_rule: Vec<usize>,
    actuator_samples: usize,
    saturated: usize,
    /// Per PID: Welford's running mean and sum of squared deviations of each gain.
    gains: Vec<[(f64, f64); 3]>,
    gain_samples: usize,
    /// Per PID: each gain at the last sample, and the sum of its changes' sizes.
    last_gains: Vec<[f64; 3]>,
    variation: Vec<[f64; 3]>,
    qubits: usize,
    qubits_at_bound: usize,
}

/// What [`DiagnosticsRecorder`] found over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    pub no_rule_fraction: Vec<f64>,
    pub saturation_fraction: f64,
    /// Per PID (empty without one).
    pub gain_mean: Vec<Gains>,
    pub gain_sd: Vec<Gains>,
    /// Per PID: each applied gain's total variation over the run, Σ|g(k) − g(k−1)|.
    pub gain_variation: Vec<Gains>,
    pub qubit_bound_fraction: Option<f64>,
}

impl DiagnosticsRecorder {
    /// Records one sample: the gains each PID applied (none without a PID), what the
    /// controller's probe says, and the applied commands against their limits.
    #[inline]
    pub fn record(
        &mut self,
        controller: &dyn Controller,
        gains: impl IntoIterator<Item = Gains>,
        applied: &[f64],
        limits: &[f64],
    ) {
        self.samples += 1;
        self.actuator_samples += applied.len();
        self.saturated += applied.iter().zip(limits).filter(|(u, l)| u.abs() >= **l).count();
        let mut pids = 0;
        let n = (self.gain_samples + 1) as f64;
        for (k, g) in gains.into_iter().enumerate() {
            let new = [g.kp, g.kd, g.ki];
            if self.gains.len() <= k {
                self.gains.push([(0.0, 0.0); 3]);
                self.last_gains.push(new);
                self.variation.push([0.0; 3]);
            }
            for ((sum, last), x) in self.variation[k].iter_mut().zip(self.last_gains[k].iter_mut()).zip(new) {
                *sum += (x - *last).abs();
                *last = x;
            }
            for (acc, x) in self.gains[k].iter_mut().zip([g.kp, g.kd, g.ki]) {
                // Exact for constant gains: the mean of a fixed PID's gains is its gains.
                let d = x - acc.0;
                acc.0 += d / n;
                acc.1 += d * (x - acc.0);
            }
            pids += 1;
        }
        if pids > 0 {
            self.gain_samples += 1;
        }
        self.probe.clear();
        controller.probe(&mut self.probe);
        if self.no_rule.len() < self.probe.fired.len() {
            self.no_rule.resize(self.probe.fired.len(), 0);
        }
        for (count, fired) in self.no_rule.iter_mut().zip(&self.probe.fired) {
            *count += usize::from(!fired);
        }
        self.qubits += self.probe.qubits;
        self.qubits_at_bound += self.probe.qubits_at_bound;
    }

    /// What the controller said at the last recorded sample.
    pub fn probe(&self) -> &SampleProbe {
        &self.probe
    }

    /// The fractions and gain statistics.
    pub fn finish(&self) -> Diagnostics {
        let n = self.samples.max(1) as f64;
        let sd = |a: (f64, f64)| {
            if self.gain_samples > 1 { (a.1 / (self.gain_samples - 1) as f64).max(0.0).sqrt() } else { 0.0 }
        };
        Diagnostics {
            no_rule_fraction: self.no_rule.iter().map(|&c| c as f64 / n).collect(),
            saturation_fraction: self.saturated as f64 / self.actuator_samples.max(1) as f64,
            gain_mean: self.gains.iter().map(|[p, d, i]| Gains { kp: p.0, kd: d.0, ki: i.0 }).collect(),
            gain_sd: self.gains.iter().map(|&[p, d, i]| Gains { kp: sd(p), kd: sd(d), ki: sd(i) }).collect(),
            gain_variation: self.variation.iter().map(|&[kp, kd, ki]| Gains { kp, kd, ki }).collect(),
            qubit_bound_fraction: (self.qubits > 0).then(|| self.qubits_at_bound as f64 / self.qubits as f64),
        }
    }
}

impl BalanceMetrics {
    /// Takes a run's diagnostics (one PID).
    fn set_diagnostics(&mut self, d: Diagnostics) {
        self.no_rule_fraction = d.no_rule_fraction;
        self.saturation_fraction = d.saturation_fraction;
        self.gain_mean = d.gain_mean.first().copied();
        self.gain_sd = d.gain_sd.first().copied();
        self.gain_tv = d.gain_variation.first().map(|v| per_second(*v, self.t_end));
        self.qubit_bound_fraction = d.qubit_bound_fraction;
    }
}

/// A total variation over a run of `t_end` seconds, per second.
pub fn per_second(v: Gains, t_end: f64) -> Gains {
    let t = if t_end > 0.0 { t_end } else { 1.0 };
    Gains { kp: v.kp / t, kd: v.kd / t, ki: v.ki / t }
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

/// A run's result: its metrics (the cart-pole's by default) and, when asked, its trace.
#[derive(Debug, Clone)]
pub struct RunOutput<M = BalanceMetrics> {
    pub metrics: M,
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

impl IntegratorKind {
    /// The tolerances of `rk45` by name.
    pub const RK45: IntegratorKind = IntegratorKind::Rk45 { rtol: 1e-9, atol: 1e-12 };
}

impl std::str::FromStr for IntegratorKind {
    type Err = crate::choice::UnknownName;

    /// `rk4`, or `rk45` at [`IntegratorKind::RK45`]'s tolerances.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::choice::pick(s, &[("rk4", IntegratorKind::Rk4), ("rk45", IntegratorKind::RK45)])
    }
}

/// Runs the controller `spec` describes (a fresh instance) in `situation` with RK4. For
/// `mean-gains:SPEC` it first runs SPEC with the same seed and then a fixed PID at the time
/// means of the gains SPEC applied.
pub fn simulate_spec(
    situation: &BalanceSituation,
    model: CartPoleModel,
    spec: &ControllerSpec,
    seed: u64,
    record: bool,
) -> Result<RunOutput, ControllerError> {
    simulate_spec_with(situation, model, spec, seed, record, IntegratorKind::Rk4)
}

/// [`simulate_spec`] with a choice of integrator (used for both runs of `mean-gains:`).
pub fn simulate_spec_with(
    situation: &BalanceSituation,
    model: CartPoleModel,
    spec: &ControllerSpec,
    seed: u64,
    record: bool,
    integrator: IntegratorKind,
) -> Result<RunOutput, ControllerError> {
    let (ts, u_max) = (situation.ts, situation.plant.u_max());
    if let ControllerSpec::Lqr { weights, .. } = spec {
        let design = balance_lqr(situation, model, weights)?;
        let mut controller = crate::control::lqr::LqrController::new(design, 0.0, u_max);
        return Ok(simulate_balance_with(situation, model, &mut controller, seed, record, integrator));
    }
    if let ControllerSpec::MeanGains { inner } = spec {
        let first = simulate_spec_with(situation, model, inner, seed, false, integrator)?;
        let pid = spec.at_mean_gains(inner, first.metrics.gain_mean.into_iter().collect(), Drives::Loop)?;
        return simulate_spec_with(situation, model, &pid, seed, record, integrator);
    }
    let mut controller = spec.instantiate(ts, u_max)?;
    Ok(simulate_balance_with(situation, model, controller.as_mut(), seed, record, integrator))
}

/// The balancing plant's LQR for `situation` (DESIGN §3.5): its model at the nominal parameters
/// (the defaults of the situation's plant, not the situation's own: an uncertainty a design did
/// not see stays unseen), linearised upright at rest, sampled every `situation.ts`. It feeds back
/// the measured `θ, θ̇, z, ż`.
pub fn balance_lqr(
    situation: &BalanceSituation,
    model: CartPoleModel,
    weights: &crate::control::lqr::LqrWeights,
) -> Result<crate::control::lqr::LqrDesign, ControllerError> {
    use crate::plant::PlantParams;
    let nominal = match situation.plant {
        PlantParams::CartPole(_) => PlantParams::CartPole(Default::default()),
        PlantParams::Wip(_) => PlantParams::Wip(Default::default()),
    };
    let plant = BalanceLinear(AnyPlant::new(&nominal, model));
    check_weights(weights, &BALANCE_STATES)?;
    Ok(crate::control::lqr::LqrDesign::new(&plant, 0.0, &[0.0; 4], situation.ts, weights)?)
}

/// The states the balancing plants' LQR feeds back.
pub const BALANCE_STATES: [&str; 4] = ["theta", "dtheta", "z", "dz"];

/// Refuses weights that are not one per state.
pub fn check_weights(weights: &crate::control::lqr::LqrWeights, states: &[&str]) -> Result<(), ControllerError> {
    if weights.q.len() != states.len() {
        let (found, names) = (weights.q.len(), states.join(", "));
        return Err(crate::control::lqr::LqrError::Weights { found, states: states.len(), names }.into());
    }
    Ok(())
}

/// A balancing plant as the LQR linearises it: `θ, θ̇, z, ż` (the entropy states left at 0),
/// the force, and `θ`.
struct BalanceLinear(AnyPlant);

impl crate::control::lqr::Linearisable for BalanceLinear {
    fn states(&self) -> usize {
        4
    }

    fn f(&self, x: &[f64], u: f64, dx: &mut [f64]) {
        use crate::plant::Plant;
        let full = [x[0], x[1], x[2], x[3], 0.0, 0.0];
        let mut d = [0.0; 6];
        self.0.derivative(0.0, &full, &[u], &mut d);
        dx.copy_from_slice(&d[..4]);
    }

    fn output(&self, x: &[f64]) -> f64 {
        x[0]
    }
}

/// Simulates the cart-pole in `situation` under `controller` with RK4; records the trace when
/// asked. The situation must have passed [`BalanceSituation::check`].
pub fn simulate_balance(
    situation: &BalanceSituation,
    model: CartPoleModel,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
) -> RunOutput {
    simulate_balance_with(situation, model, controller, seed, record, IntegratorKind::Rk4)
}

/// [`simulate_balance`] with a choice of integrator.
pub fn simulate_balance_with(
    situation: &BalanceSituation,
    model: CartPoleModel,
    controller: &mut dyn Controller,
    seed: u64,
    record: bool,
    integrator: IntegratorKind,
) -> RunOutput {
    let detail = if record { Detail::Trace } else { Detail::Diagnostics };
    run_with(situation, model, controller, seed, detail, integrator)
}

/// The metrics of one RK4 run without the diagnostics or a trace: what a GA's fitness needs
/// (the diagnostics cost about 2 % of a run, and a fitness never reads them). The metrics are
/// those [`simulate_balance`] gives, bit for bit; the diagnostic fields stay empty.
pub fn simulate_balance_metrics(
    situation: &BalanceSituation,
    model: CartPoleModel,
    controller: &mut dyn Controller,
    seed: u64,
) -> BalanceMetrics {
    run_with(situation, model, controller, seed, Detail::Metrics, IntegratorKind::Rk4).metrics
}

/// How much a run records besides its metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Detail {
    Metrics,
    Diagnostics,
    Trace,
}

fn run_with(
    situation: &BalanceSituation,
    model: CartPoleModel,
    controller: &mut dyn Controller,
    seed: u64,
    detail: Detail,
    integrator: IntegratorKind,
) -> RunOutput {
    let plant = AnyPlant::new(&situation.plant, model);
    match integrator {
        IntegratorKind::Rk4 => run(&plant, &mut Rk4::new(6), situation, controller, seed, detail),
        IntegratorKind::Rk45 { rtol, atol } => {
            run(&plant, &mut Rk45::new(6, rtol, atol), situation, controller, seed, detail)
        }
    }
}

fn run<I: Integrator>(
    plant: &AnyPlant,
    integrator: &mut I,
    s: &BalanceSituation,
    controller: &mut dyn Controller,
    seed: u64,
    detail: Detail,
) -> RunOutput {
    let mut rig = Rig::new(plant, integrator, s, seed);
    controller.reset();
    let mut trace = (detail == Detail::Trace).then(|| {
        let mut columns: Vec<String> = ["t", "theta", "dtheta", "z", "dz", "u"].map(String::from).to_vec();
        columns.extend(controller.signal_names());
        // The per-sample diagnostics: 1 where the applied command was at the force limit, and
        // per FC 1 where none of its rules fired.
        columns.push("saturated".into());
        let mut probe = SampleProbe::default();
        controller.probe(&mut probe);
        columns.extend((1..=probe.fired.len()).map(|i| format!("no_rule{i}")));
        Trace { columns, rows: Vec::with_capacity(s.samples() + 1) }
    });
    let mut signals = Vec::new();
    let mut u = [0.0f64];
    let mut diagnostics = (detail != Detail::Metrics).then(DiagnosticsRecorder::default);
    let u_max = s.plant.u_max();
    for _ in 0..s.samples() {
        let t = rig.time();
        let y = rig.measure();
        controller.control(t, &y, &mut u);
        let applied = rig.saturate(u[0]);
        if let Some(d) = diagnostics.as_mut() {
            d.record(controller, controller.pid_state().map(|(g, _)| g), &[applied], &[u_max]);
        }
        if let Some((kd, de)) = controller.kd_and_de() {
            rig.add_controller_entropy(kd * de * de);
        }
        if let Some(tr) = trace.as_mut() {
            controller.signals(&mut signals);
            let x = rig.state();
            let mut row = vec![t, x[THETA], x[DTHETA], x[Z], x[DZ], applied];
            row.extend_from_slice(&signals);
            row.push(f64::from(u8::from(applied.abs() >= u_max)));
            // A trace implies the diagnostics.
            let fired = diagnostics.as_ref().map_or(&[][..], |d| &d.probe().fired[..]);
            row.extend(fired.iter().map(|&f| f64::from(u8::from(!f))));
            tr.rows.push(row);
        }
        if rig.step(applied).is_some() {
            break;
        }
    }
    let (mut m, x, last_u) = rig.finish();
    if let Some(d) = &diagnostics {
        m.set_diagnostics(d.finish());
    }
    if let Some(tr) = trace.as_mut()
        && !m.failed
    {
        // The final state, with the last command.
        controller.signals(&mut signals);
        let mut row = vec![m.t_end, x[THETA], x[DTHETA], x[Z], x[DZ], last_u];
        row.extend_from_slice(&signals);
        row.push(f64::from(u8::from(last_u.abs() >= u_max)));
        let fired = diagnostics.as_ref().map_or(&[][..], |d| &d.probe().fired[..]);
        row.extend(fired.iter().map(|&f| f64::from(u8::from(!f))));
        tr.rows.push(row);
    }
    RunOutput { metrics: m, trace }
}
