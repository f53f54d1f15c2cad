//! The fuzzy PID: a knowledge base maps `(e, ė, ∫e)` to the gain schedule `(kp, kd, ki)`
//! (paper §4: the FC controls the variation of the PID's gains). Input and output scaling live
//! in the KB (its ranges, with `lock-range`).

use super::SampleProbe;
use super::pid::{GainSchedule, Gains};
use crate::fuzzy::{Engine, Evaluator};

/// A knowledge base as a gain schedule.
#[derive(Debug, Clone)]
pub struct FuzzyGains<'e> {
    ev: Evaluator<'e>,
    inputs: [usize; 3],
    outputs: [usize; 3],
    x: Vec<f64>,
}

impl<'e> FuzzyGains<'e> {
    /// Uses `kb`'s variables named `e`, `de`, `ie` and `kp`, `kd`, `ki` (else its first three
    /// inputs and outputs, in order).
    pub fn new(kb: &'e Engine) -> Result<Self, super::ControllerError> {
        if kb.inputs.len() < 3 || kb.outputs.len() < 3 {
            return Err(super::ControllerError::NotAFuzzyPid {
                kb: kb.name.clone(),
                inputs: kb.inputs.len(),
                outputs: kb.outputs.len(),
            });
        }
        let (inputs, outputs) = wiring(kb);
        Ok(FuzzyGains { ev: kb.evaluator(), inputs, outputs, x: vec![f64::NAN; kb.inputs.len()] })
    }
}

/// How a KB is wired as a fuzzy PID: the indices of its inputs `e, de, ie` and outputs
/// `kp, kd, ki` — the variables of those names, else the first three of each, in order. (The KB
/// must have at least three of each.) What every FC of qfi and the C it is exported to use.
pub fn wiring(kb: &Engine) -> ([usize; 3], [usize; 3]) {
    let pick = |names: [&str; 3], find: &dyn Fn(&str) -> Option<usize>| -> [usize; 3] {
        match (find(names[0]), find(names[1]), find(names[2])) {
            (Some(a), Some(b), Some(c)) => [a, b, c],
            _ => [0, 1, 2],
        }
    };
    (pick(["e", "de", "ie"], &|n| kb.input_index(n)), pick(["kp", "kd", "ki"], &|n| kb.output_index(n)))
}

impl GainSchedule for FuzzyGains<'_> {
    #[inline]
    fn gains(&mut self, _t: f64, e: f64, de: f64, ie: f64) -> Gains {
        self.x[self.inputs[0]] = e;
        self.x[self.inputs[1]] = de;
        self.x[self.inputs[2]] = ie;
        let y = self.ev.evaluate(&self.x);
        Gains { kp: y[self.outputs[0]], kd: y[self.outputs[1]], ki: y[self.outputs[2]] }
    }

    fn reset(&mut self) {
        self.ev.reset();
    }

    fn probe(&self, p: &mut SampleProbe) {
        p.fired.push(self.ev.rule_fired());
    }
}
