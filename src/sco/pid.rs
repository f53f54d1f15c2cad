//! The GA-tuned fixed-gain PID: the baseline every fuzzy controller is compared with. Its
//! fitness is the criterion of closed-loop runs of the plant model in a design situation,
//! averaged over noise seeds.

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use crate::control::{FixedGains, Gains, PidController};
use crate::plant::CartPoleModel;
use crate::sim::{Situation, simulate_cartpole};

/// Tuning a PID's (kp, kd, ki) on a situation.
pub struct PidTuning {
    pub situation: Situation,
    pub model: CartPoleModel,
    pub criterion: Criterion,
    /// Noise seeds every candidate is run with (the same for all: common random numbers).
    pub seeds: Vec<u64>,
    pub genes: Vec<Gene>,
}

impl PidTuning {
    /// Gains bounded by `kp ≤ kp_max`, `kd ≤ kd_max`, `ki ≤ ki_max` (all ≥ 0).
    pub fn new(
        situation: Situation,
        model: CartPoleModel,
        criterion: Criterion,
        seeds: Vec<u64>,
        max: [f64; 3],
    ) -> Self {
        let genes = max.iter().map(|&hi| Gene::Real { lo: 0.0, hi }).collect();
        PidTuning { situation, model, criterion, seeds, genes }
    }

    /// The criterion of gains `g` averaged over the seeds (failures penalised).
    pub fn score(&self, g: Gains) -> f64 {
        let s = &self.situation;
        self.seeds
            .iter()
            .map(|&seed| {
                let mut c = PidController::new(FixedGains(g), s.ts, s.plant.u_max());
                let m = simulate_cartpole(s, self.model, &mut c, seed, false).metrics;
                self.criterion.penalised(&m, s.duration)
            })
            .sum::<f64>()
            / self.seeds.len() as f64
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
        format!(
            "pid-tuning model={:?} situation={} criterion={} seeds={:?} genes={:?} {}",
            self.model,
            self.situation.name,
            self.criterion,
            self.seeds,
            self.genes,
            serde_json::to_string(&self.situation).unwrap_or_default()
        )
    }
}
