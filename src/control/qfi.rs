//! The QFI controller: n fuzzy controllers compute their gain schedules from the same
//! (e, ė, ∫e); the QFI gate fuses them, gain by gain, into the PID's gains.

use super::Controller;
use super::fuzzy_pid::FuzzyGains;
use super::pid::{GainSchedule, Gains, PidChain};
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

/// The fused controller.
pub struct QfiController<'e> {
    fcs: Vec<FuzzyGains<'e>>,
    gate: Gate,
    chain: PidChain,
    u_max: f64,
    gains: Gains,
    per_fc: Vec<[f64; 3]>,
}

impl<'e> QfiController<'e> {
    /// The config must have passed [`GateConfig::check`] for `kbs.len()` FCs and `ts`.
    pub fn new(kbs: &[&'e Engine], config: GateConfig, ts: f64, u_max: f64) -> Result<Self, String> {
        let fcs = kbs.iter().map(|kb| FuzzyGains::new(kb)).collect::<Result<Vec<_>, _>>()?;
        config.check(kbs.len(), ts)?;
        let n = fcs.len();
        Ok(QfiController {
            fcs,
            gate: Gate::new(config, n, ts),
            chain: PidChain::new(ts),
            u_max,
            gains: Gains { kp: 0.0, kd: 0.0, ki: 0.0 },
            per_fc: vec![[0.0; 3]; n],
        })
    }
}

impl Controller for QfiController<'_> {
    fn control(&mut self, _t: f64, y: &[f64], u: &mut [f64]) {
        self.chain.update(-y[0]);
        let c = &self.chain;
        for (fc, out) in self.fcs.iter_mut().zip(self.per_fc.iter_mut()) {
            let g = fc.gains(c.e, c.de, c.ie);
            *out = [g.kp, g.kd, g.ki];
        }
        let [kp, kd, ki] = self.gate.fuse(&self.per_fc);
        self.gains = Gains { kp, kd, ki };
        let raw = kp * c.e + kd * c.de + ki * c.ie;
        u[0] = if raw.is_nan() { 0.0 } else { raw.clamp(-self.u_max, self.u_max) };
    }

    fn reset(&mut self) {
        self.chain.reset();
        self.gate.reset();
        self.fcs.iter_mut().for_each(|f| f.reset());
    }

    fn signal_names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["kp", "kd", "ki"].map(String::from).to_vec();
        for i in 1..=self.fcs.len() {
            v.extend(["kp", "kd", "ki"].map(|g| format!("{g}{i}")));
        }
        v
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend([self.gains.kp, self.gains.kd, self.gains.ki]);
        for g in &self.per_fc {
            out.extend(g);
        }
    }

    fn kd_and_de(&self) -> Option<(f64, f64)> {
        Some((self.gains.kd, self.chain.de))
    }
}
