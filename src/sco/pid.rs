//! The GA-tuned fixed-gain PID: the baseline every fuzzy controller is compared with. Its
//! fitness is the criterion of closed-loop runs of the plant model in one or several design
//! situations, averaged over situations and noise seeds (so one PID can be designed on the
//! same situations and criterion as a QFI controller).

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use crate::control::{FixedGains, Gains, PidController};
use crate::plant::CartPoleModel;
use crate::sim::{Situation, simulate_cartpole_metrics};

/// Tuning a PID's (kp, kd, ki) on design situations.
pub struct PidTuning {
    pub situations: Vec<Situation>,
    pub model: CartPoleModel,
    pub criterion: Criterion,
    /// Noise seeds every candidate is run with (the same for all: common random numbers).
    pub seeds: Vec<u64>,
    pub genes: Vec<Gene>,
}

impl PidTuning {
    /// Gains bounded by `kp ≤ kp_max`, `kd ≤ kd_max`, `ki ≤ ki_max` (all ≥ 0).
    pub fn new(
        situations: Vec<Situation>,
        model: CartPoleModel,
        criterion: Criterion,
        seeds: Vec<u64>,
        max: [f64; 3],
    ) -> Self {
        let genes = max.iter().map(|&hi| Gene::Real { lo: 0.0, hi }).collect();
        PidTuning { situations, model, criterion, seeds, genes }
    }

    /// The criterion of gains `g` averaged over situations × seeds (failures penalised).
    pub fn score(&self, g: Gains) -> f64 {
        let mut total = 0.0;
        for s in &self.situations {
            for &seed in &self.seeds {
                let mut c = PidController::new(FixedGains(g), s.ts, s.plant.u_max());
                let m = simulate_cartpole_metrics(s, self.model, &mut c, seed);
                total += self.criterion.penalised(&m, s.duration);
            }
        }
        total / (self.situations.len() * self.seeds.len()) as f64
    }
}

impl Fitness for PidTuning {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        self.score(Gains { kp: x[0], kd: x[1], ki: x[2] })
    }

    fn fingerprint(&self) -> String {
        let names: Vec<&str> = self.situations.iter().map(|s| s.name.as_str()).collect();
        let defs: Vec<String> = self.situations.iter().map(|s| serde_json::to_string(s).unwrap_or_default()).collect();
        format!(
            "pid-tuning model={:?} situation={} criterion={} seeds={:?} genes={:?} {}",
            self.model,
            names.join(","),
            self.criterion,
            self.seeds,
            self.genes,
            defs.join(" ")
        )
    }
}
