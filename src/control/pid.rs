//! The PID inside every controller (DESIGN §4.2): `e = r − y` with the reference `r` (0 for the
//! balancing plants), `ė` through a first-order derivative filter with time constant `Tf`
//! (0.05 s unless the controller's [`PidCore`] states another) on the error or on the
//! measurement, `∫e` by the rectangle rule including the current sample, `u = kp·e + kd·ė +
//! ki·∫e` limited to `±u_max`, with the core's anti-windup. The recurrences, sample by sample,
//! are those of [`ErrorSignals::update_measured`] and [`ErrorSignals::command`].

use serde::{Deserialize, Serialize};

use super::{Controller, SampleProbe};
pub use crate::pid_core::{AntiWindup, Derivative, PidCore};

/// The derivative filter's time constant when a controller states none (s).
pub const DERIVATIVE_FILTER_TF: f64 = crate::pid_core::DEFAULT_TF;

/// PID gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    pub kp: f64,
    pub kd: f64,
    pub ki: f64,
}

/// Error, filtered derivative and integral from the sampled error, and the command they make
/// (the PID core of one loop).
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorSignals {
    ts: f64,
    tf: f64,
    derivative: Derivative,
    anti_windup: AntiWindup,
    prev_e: Option<f64>,
    prev_y: f64,
    /// The integral before this sample's increment (conditional integration may go back to it).
    ie_before: f64,
    pub e: f64,
    pub de: f64,
    pub ie: f64,
}

impl ErrorSignals {
    /// A chain sampled every `ts` seconds (the default core).
    pub fn new(ts: f64) -> Self {
        ErrorSignals::with_filter(ts, DERIVATIVE_FILTER_TF)
    }

    /// A chain whose derivative filter has time constant `tf` (s), otherwise the default core.
    pub fn with_filter(ts: f64, tf: f64) -> Self {
        ErrorSignals {
            ts,
            tf,
            derivative: Derivative::Error,
            anti_windup: AntiWindup::None,
            prev_e: None,
            prev_y: 0.0,
            ie_before: 0.0,
            e: 0.0,
            de: 0.0,
            ie: 0.0,
        }
    }

    /// A chain with `core`, its filter `default_tf` when the core states none.
    pub fn with_core(ts: f64, core: &PidCore, default_tf: f64) -> Self {
        ErrorSignals {
            derivative: core.derivative,
            anti_windup: core.anti_windup,
            ..ErrorSignals::with_filter(ts, core.tf_or(default_tf))
        }
    }

    /// The derivative filter's time constant (s).
    pub fn tf(&self) -> f64 {
        self.tf
    }

    /// Takes the next error sample with the derivative of the error. The derivative is
    /// `s/(Tf·s + 1)` discretised by backward Euler, `ė_k = (Tf·ė_{k−1} + e_k − e_{k−1}) /
    /// (Tf + Ts)`, starting at rest (`e_{−1} = e_0`: no kick on the first sample); the integral
    /// is `∫e_k = ∫e_{k−1} + Ts·e_k`.
    #[inline]
    pub fn update(&mut self, e: f64) {
        let prev = self.prev_e.unwrap_or(e);
        self.de = (self.tf * self.de + (e - prev)) / (self.tf + self.ts);
        self.ie_before = self.ie;
        self.ie += self.ts * e;
        self.e = e;
        self.prev_e = Some(e);
    }

    /// Takes the next sample of the reference `r` and the measurement `y`: `e = r − y`; the
    /// derivative as [`ErrorSignals::update`] on the error, or on the measurement,
    /// `ė_k = (Tf·ė_{k−1} − (y_k − y_{k−1})) / (Tf + Ts)` (`y_{−1} = y_0`), which with a
    /// constant `r` is the same number.
    #[inline]
    pub fn update_measured(&mut self, r: f64, y: f64) {
        let e = r - y;
        match self.derivative {
            Derivative::Error => self.update(e),
            Derivative::Measurement => {
                let prev = if self.prev_e.is_some() { self.prev_y } else { y };
                self.de = (self.tf * self.de - (y - prev)) / (self.tf + self.ts);
                self.ie_before = self.ie;
                self.ie += self.ts * e;
                self.e = e;
                self.prev_e = Some(e);
            }
        }
        self.prev_y = y;
    }

    /// The command of `g` at this sample limited to `±u_max` (a NaN command applies no force),
    /// with the core's anti-windup acting on the integral: `v = kp·e + kd·ė + ki·∫e`;
    /// conditional integration takes this sample's increment back when `|v| > u_max` and
    /// `v·ki·e > 0` and recomputes `v`; back-calculation adds `(Ts/Tt)·(u − v)/ki` to `∫e`
    /// after the sample (when `ki` is non-zero and `v` finite).
    #[inline]
    pub fn command(&mut self, g: Gains, u_max: f64) -> f64 {
        let mut raw = g.kp * self.e + g.kd * self.de + g.ki * self.ie;
        match self.anti_windup {
            AntiWindup::None => {}
            AntiWindup::Conditional => {
                if raw.abs() > u_max && raw * (g.ki * self.e) > 0.0 {
                    self.ie = self.ie_before;
                    raw = g.kp * self.e + g.kd * self.de + g.ki * self.ie;
                }
            }
            AntiWindup::BackCalculation { tt } => {
                let u = raw.clamp(-u_max, u_max);
                if g.ki != 0.0 && g.ki.is_finite() && raw.is_finite() {
                    let corrected = self.ie + (self.ts / tt) * (u - raw) / g.ki;
                    if corrected.is_finite() {
                        self.ie = corrected;
                    }
                }
            }
        }
        // A NaN command (e.g. a KB with no rule firing) applies no force rather than poisoning
        // the plant.
        if raw.is_nan() { 0.0 } else { raw.clamp(-u_max, u_max) }
    }

    pub fn reset(&mut self) {
        *self = ErrorSignals {
            derivative: self.derivative,
            anti_windup: self.anti_windup,
            ..ErrorSignals::with_filter(self.ts, self.tf)
        };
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

    /// A PID with `core` (its filter [`DERIVATIVE_FILTER_TF`] when the core states none).
    pub fn with_core(schedule: G, ts: f64, u_max: f64, core: &PidCore) -> Self {
        PidController {
            error: ErrorSignals::with_core(ts, core, DERIVATIVE_FILTER_TF),
            ..Self::new(schedule, ts, u_max)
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
        self.error.update_measured(self.reference, y[0]);
        let c = &self.error;
        let g = self.schedule.gains(t, c.e, c.de, c.ie);
        self.gains = g;
        u[0] = self.error.command(g, self.u_max);
    }

    fn set_reference(&mut self, r: &[f64]) {
        if let Some(&r) = r.first() {
            self.reference = r;
        }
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
/// sample period, the derivative filter's time constant (the situation's) and the PID core
/// (the controller's: a filter it states overrides the situation's).
#[derive(Debug, Clone, PartialEq)]
pub struct JointLoop {
    pub targets: Vec<f64>,
    pub limits: Vec<f64>,
    pub ts: f64,
    pub tf: f64,
    pub core: PidCore,
}

impl JointLoop {
    /// The same loop with the controller's `core`.
    pub fn with_core(&self, core: PidCore) -> JointLoop {
        JointLoop { core, ..self.clone() }
    }

    /// A joint's chain.
    pub fn chain(&self) -> ErrorSignals {
        ErrorSignals::with_core(self.ts, &self.core, self.tf)
    }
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
                p.error = lp.chain();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic wobble with steps: errors that saturate a PID now and then.
    fn errors() -> Vec<f64> {
        (0..400).map(|k| (k as f64 * 0.37).sin() * 0.3 + if k % 97 < 20 { 0.8 } else { 0.0 }).collect()
    }

    #[test]
    fn the_default_core_is_the_chain_every_file_was_made_with() {
        // The recurrences as DESIGN §4.2 writes them, by hand.
        let (ts, tf, g, u_max) = (0.005, DERIVATIVE_FILTER_TF, Gains { kp: 30.0, kd: 4.0, ki: 20.0 }, 5.0);
        let mut c = ErrorSignals::with_core(ts, &PidCore::default(), DERIVATIVE_FILTER_TF);
        let (mut de, mut ie, mut prev) = (0.0f64, 0.0f64, None::<f64>);
        for e in errors() {
            de = (tf * de + (e - prev.unwrap_or(e))) / (tf + ts);
            ie += ts * e;
            prev = Some(e);
            let raw = g.kp * e + g.kd * de + g.ki * ie;
            c.update_measured(0.0, -e);
            let u = c.command(g, u_max);
            assert_eq!((c.e, c.de, c.ie), (e, de, ie));
            assert_eq!(u, raw.clamp(-u_max, u_max));
        }
    }

    #[test]
    fn conditional_integration_stops_only_what_pushes_past_the_limit() {
        let g = Gains { kp: 10.0, kd: 0.0, ki: 5.0 };
        let core = PidCore { anti_windup: AntiWindup::Conditional, ..PidCore::default() };
        let mut c = ErrorSignals::with_core(0.01, &core, 0.05);
        // e = 1: v = 10 + 5·0.01 > 1, and ki·e pushes further: no integration.
        c.update(1.0);
        assert_eq!(c.command(g, 1.0), 1.0);
        assert_eq!(c.ie, 0.0);
        // e = -1 with a saturated negative command: still pushing past, still none.
        c.update(-1.0);
        assert_eq!(c.command(g, 1.0), -1.0);
        assert_eq!(c.ie, 0.0);
        // Inside the limit it integrates as the default core does.
        c.update(0.05);
        assert_eq!(c.command(g, 1.0), 10.0 * 0.05 + 5.0 * (0.01 * 0.05));
        assert_eq!(c.ie, 0.01 * 0.05);
        // Saturated, but the integral's increment pulls back: it integrates.
        let mut d = ErrorSignals::with_core(0.01, &core, 0.05);
        d.ie = 1.0;
        d.update(-0.001);
        let g2 = Gains { kp: 0.0, kd: 0.0, ki: 5.0 };
        assert_eq!(d.command(g2, 1.0), 1.0);
        assert_eq!(d.ie, 1.0 - 0.01 * 0.001);
    }

    #[test]
    fn back_calculation_corrects_the_integral_by_the_excess_over_tt() {
        let (ts, tt) = (0.01, 0.1);
        let core = PidCore { anti_windup: AntiWindup::BackCalculation { tt }, ..PidCore::default() };
        let g = Gains { kp: 10.0, kd: 0.0, ki: 4.0 };
        let mut c = ErrorSignals::with_core(ts, &core, 0.05);
        c.update(0.5);
        let v = 10.0 * 0.5 + 4.0 * (ts * 0.5);
        assert_eq!(c.command(g, 2.0), 2.0);
        assert_eq!(c.ie, ts * 0.5 + (ts / tt) * (2.0 - v) / 4.0);
        // Within the limit nothing is corrected; with ki = 0 there is no integral term to track.
        let mut d = ErrorSignals::with_core(ts, &core, 0.05);
        d.update(0.01);
        d.command(g, 2.0);
        assert_eq!(d.ie, ts * 0.01);
        let mut z = ErrorSignals::with_core(ts, &core, 0.05);
        z.update(0.5);
        z.command(Gains { ki: 0.0, ..g }, 2.0);
        assert_eq!(z.ie, ts * 0.5);
    }

    #[test]
    fn the_derivative_of_the_measurement_ignores_the_set_point_and_equals_the_errors_without_one() {
        let core = PidCore { derivative: Derivative::Measurement, ..PidCore::default() };
        let (mut on_y, mut on_e) = (ErrorSignals::with_core(0.005, &core, 0.05), ErrorSignals::new(0.005));
        for e in errors() {
            on_y.update_measured(0.0, -e);
            on_e.update_measured(0.0, -e);
            assert_eq!((on_y.e, on_y.de, on_y.ie), (on_e.e, on_e.de, on_e.ie));
        }
        // A set-point step at a constant measurement: the error's derivative jumps, the
        // measurement's stays.
        let (mut on_y, mut on_e) = (ErrorSignals::with_core(0.005, &core, 0.05), ErrorSignals::new(0.005));
        for r in [0.0, 0.0, 1.0] {
            on_y.update_measured(r, 0.2);
            on_e.update_measured(r, 0.2);
        }
        assert_eq!(on_y.de, 0.0);
        assert_eq!(on_e.de, 1.0 / (0.05 + 0.005));
        assert_eq!(on_y.e, on_e.e);
    }
}
