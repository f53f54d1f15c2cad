//! The PID inside every controller (DESIGN §4): `e = θ_ref − θ_meas` with `θ_ref = 0`, `ė`
//! through a first-order derivative filter with time constant `Tf = 0.05 s`, `∫e` by the
//! rectangle rule, `u = kp·e + kd·ė + ki·∫e` clipped to `±u_max`. The filter is part of the
//! fixed measurement chain, not a design parameter.

use serde::{Deserialize, Serialize};

use super::{Controller, SampleProbe};

/// The derivative filter's time constant (s).
pub const DERIVATIVE_FILTER_TF: f64 = 0.05;

/// PID gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    pub kp: f64,
    pub kd: f64,
    pub ki: f64,
}

/// Error, filtered derivative and integral from the sampled error.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorSignals {
    ts: f64,
    tf: f64,
    prev_e: Option<f64>,
    pub e: f64,
    pub de: f64,
    pub ie: f64,
}

impl ErrorSignals {
    /// A chain sampled every `ts` seconds.
    pub fn new(ts: f64) -> Self {
        ErrorSignals::with_filter(ts, DERIVATIVE_FILTER_TF)
    }

    /// A chain whose derivative filter has time constant `tf` (s).
    pub fn with_filter(ts: f64, tf: f64) -> Self {
        ErrorSignals { ts, tf, prev_e: None, e: 0.0, de: 0.0, ie: 0.0 }
    }

    /// Takes the next error sample. The derivative is `s/(Tf·s + 1)` discretised by backward
    /// Euler, `ė_k = (Tf·ė_{k−1} + e_k − e_{k−1}) / (Tf + Ts)`, starting at rest (no kick on the
    /// first sample); the integral is `∫e_k = ∫e_{k−1} + Ts·e_k`.
    #[inline]
    pub fn update(&mut self, e: f64) {
        let prev = self.prev_e.unwrap_or(e);
        self.de = (self.tf * self.de + (e - prev)) / (self.tf + self.ts);
        self.ie += self.ts * e;
        self.e = e;
        self.prev_e = Some(e);
    }

    pub fn reset(&mut self) {
        *self = ErrorSignals::with_filter(self.ts, self.tf);
    }
}

/// Where a PID's gains come from at each sample.
pub trait GainSchedule {
    /// The gains at time `t` (s) for the current `(e, ė, ∫e)`.
    fn gains(&mut self, t: f64, e: f64, de: f64, ie: f64) -> Gains;
    fn reset(&mut self) {}
    /// Names of extra signals (beyond kp, kd, ki) the schedule records, e.g. per-FC gains.
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Appends the values of [`GainSchedule::signal_names`] to `out`.
    fn signals(&self, _out: &mut Vec<f64>) {}
    /// Appends what the last call did inside (see [`SampleProbe`]).
    fn probe(&self, _p: &mut SampleProbe) {}
}

/// Fixed gains: the classical PID.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedGains(pub Gains);

impl GainSchedule for FixedGains {
    #[inline]
    fn gains(&mut self, _t: f64, _e: f64, _de: f64, _ie: f64) -> Gains {
        self.0
    }
}

/// A PID acting on the first measured output (θ) with a gain schedule.
#[derive(Debug, Clone)]
pub struct PidController<G: GainSchedule> {
    pub schedule: G,
    pub error: ErrorSignals,
    pub u_max: f64,
    pub reference: f64,
    gains: Gains,
}

impl<G: GainSchedule> PidController<G> {
    pub fn new(schedule: G, ts: f64, u_max: f64) -> Self {
        PidController {
            schedule,
            error: ErrorSignals::new(ts),
            u_max,
            reference: 0.0,
            gains: Gains { kp: 0.0, kd: 0.0, ki: 0.0 },
        }
    }

    /// The gains used at the last sample.
    pub fn gains(&self) -> Gains {
        self.gains
    }
}

impl<G: GainSchedule> Controller for PidController<G> {
    #[inline]
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]) {
        self.error.update(self.reference - y[0]);
        let c = &self.error;
        let g = self.schedule.gains(t, c.e, c.de, c.ie);
        self.gains = g;
        let raw = g.kp * c.e + g.kd * c.de + g.ki * c.ie;
        // A NaN command (e.g. a KB with no rule firing) applies no force rather than poisoning
        // the plant.
        u[0] = if raw.is_nan() { 0.0 } else { raw.clamp(-self.u_max, self.u_max) };
    }

    fn reset(&mut self) {
        self.error.reset();
        self.schedule.reset();
        self.gains = Gains { kp: 0.0, kd: 0.0, ki: 0.0 };
    }

    fn signal_names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["kp", "kd", "ki"].map(String::from).to_vec();
        v.extend(self.schedule.signal_names());
        v
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend([self.gains.kp, self.gains.kd, self.gains.ki]);
        self.schedule.signals(out);
    }

    fn kd_and_de(&self) -> Option<(f64, f64)> {
        Some((self.gains.kd, self.error.de))
    }

    fn pid_state(&self) -> Option<(Gains, [f64; 3])> {
        Some((self.gains, [self.error.e, self.error.de, self.error.ie]))
    }

    fn probe(&self, p: &mut SampleProbe) {
        self.schedule.probe(p);
    }
}

/// What every joint's loop needs besides its gains: the target angles, the torque limits, the
/// sample period and the derivative filter's time constant.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLoop {
    pub targets: Vec<f64>,
    pub limits: Vec<f64>,
    pub ts: f64,
    pub tf: f64,
}

/// One PID per joint (the manipulator's decomposition): input `i` is joint `i`'s measured
/// angle, output `i` its torque; each PID's reference is the joint's target.
pub struct JointPids<G: GainSchedule> {
    pub joints: Vec<PidController<G>>,
}

impl<G: GainSchedule> JointPids<G> {
    /// `schedules[i]` drives joint `i` of `lp`.
    pub fn new(schedules: Vec<G>, lp: &JointLoop) -> Self {
        let joints = schedules
            .into_iter()
            .zip(lp.targets.iter().zip(&lp.limits))
            .map(|(g, (&target, &limit))| {
                let mut p = PidController::new(g, lp.ts, limit);
                p.error = ErrorSignals::with_filter(lp.ts, lp.tf);
                p.reference = target;
                p
            })
            .collect();
        JointPids { joints }
    }
}

impl<G: GainSchedule> Controller for JointPids<G> {
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]) {
        for (i, p) in self.joints.iter_mut().enumerate() {
            p.control(t, &y[i..=i], &mut u[i..=i]);
        }
    }

    fn reset(&mut self) {
        self.joints.iter_mut().for_each(|p| p.reset());
    }

    fn signal_names(&self) -> Vec<String> {
        joint_signal_names(self.joints.len())
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
        for p in &self.joints {
            let (g, c) = (p.gains(), &p.error);
            out.extend([c.e, c.de, c.ie, g.kp, g.kd, g.ki]);
        }
    }

    fn probe(&self, p: &mut SampleProbe) {
        self.joints.iter().for_each(|j| j.probe(p));
    }
}

/// The signals of a per-joint controller: `e1, de1, ie1, kp1, kd1, ki1, e2, …`.
pub fn joint_signal_names(joints: usize) -> Vec<String> {
    (1..=joints).flat_map(|i| ["e", "de", "ie", "kp", "kd", "ki"].map(|v| format!("{v}{i}"))).collect()
}
