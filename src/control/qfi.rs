//! The QFI controller: n fuzzy controllers compute their gain schedules from the same
//! (e, ė, ∫e); the QFI gate fuses them, gain by gain, into the PID's gains.

use super::SampleProbe;
use super::fuzzy_pid::FuzzyGains;
use super::pid::{GainSchedule, Gains, PidController};
use crate::fuzzy::Engine;
use crate::gate::{Gate, GateConfig};

/// The gain ranges of a set of FCs (the union of their kp, kd, ki output ranges).
pub fn output_ranges(kbs: &[&Engine]) -> [(f64, f64); 3] {
    let mut r = [(f64::INFINITY, f64::NEG_INFINITY); 3];
    for kb in kbs {
        for (j, name) in ["kp", "kd", "ki"].iter().enumerate() {
            let v = kb.output_index(name).map_or(&kb.outputs[j.min(kb.outputs.len() - 1)], |i| &kb.outputs[i]);
            r[j] = (r[j].0.min(v.min), r[j].1.max(v.max));
        }
    }
    r
}

/// The fused gain schedule: every FC's gains for the same `(e, ė, ∫e)`, fused by the gate.
pub struct QfiGains<'e> {
    fcs: Vec<FuzzyGains<'e>>,
    gate: Gate,
    per_fc: Vec<[f64; 3]>,
}

/// The fused controller: the PID with the fused gain schedule.
pub type QfiController<'e> = PidController<QfiGains<'e>>;

impl<'e> QfiGains<'e> {
    /// The config must pass [`GateConfig::check`] for `kbs.len()` FCs and `ts`.
    pub fn new(kbs: &[&'e Engine], config: GateConfig, ts: f64) -> Result<Self, super::ControllerError> {
        let fcs = kbs.iter().map(|kb| FuzzyGains::new(kb)).collect::<Result<Vec<_>, _>>()?;
        config.check(kbs.len(), ts)?;
        let n = fcs.len();
        Ok(QfiGains { fcs, gate: Gate::new(config, n, ts), per_fc: vec![[0.0; 3]; n] })
    }
}

impl GainSchedule for QfiGains<'_> {
    fn gains(&mut self, t: f64, e: f64, de: f64, ie: f64) -> Gains {
        for (fc, out) in self.fcs.iter_mut().zip(self.per_fc.iter_mut()) {
            let g = fc.gains(t, e, de, ie);
            *out = [g.kp, g.kd, g.ki];
        }
        let [kp, kd, ki] = self.gate.fuse(&self.per_fc);
        Gains { kp, kd, ki }
    }

    fn reset(&mut self) {
        self.gate.reset();
        self.fcs.iter_mut().for_each(|f| f.reset());
    }

    /// Each FC's own gains: `kp1, kd1, ki1, kp2, …`.
    fn signal_names(&self) -> Vec<String> {
        (1..=self.fcs.len()).flat_map(|i| ["kp", "kd", "ki"].map(|g| format!("{g}{i}"))).collect()
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.extend(self.per_fc.iter().flatten());
    }

    fn probe(&self, p: &mut SampleProbe) {
        self.fcs.iter().for_each(|fc| fc.probe(p));
        let (qubits, at_bound) = self.gate.last_qubits();
        p.qubits += qubits;
        p.qubits_at_bound += at_bound;
    }
}
