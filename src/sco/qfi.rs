//! Choosing the QFI gate's settings by GA (DESIGN §7: the published descriptions leave the
//! encoding and decoding open; the GA picks among the options and the scaling factors), on the
//! design situations S1 and S2 only.

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use crate::control::{PidController, QfiGains};
use crate::fuzzy::Engine;
use crate::gate::{Correlation, Decoding, Encoding, GateConfig, Measurement};
use crate::plant::CartPoleModel;
use crate::sim::{Situation, simulate_cartpole_metrics};

const CORRELATIONS: [Correlation; 4] =
    [Correlation::Spatial, Correlation::Temporal, Correlation::SpaceTime, Correlation::SpaceTime4];
/// The decodings of the published record; with extensions, also qfi's `amplified`.
const PAPER_DECODINGS: [Decoding; 2] = [Decoding::Pmax, Decoding::Classical];
const ALL_DECODINGS: [Decoding; 3] = [Decoding::Pmax, Decoding::Classical, Decoding::Amplified];

/// The GA's problem: encoding, correlation (unless fixed), Δt, decoding and Q_g.
pub struct QfiTuning<'e> {
    pub kbs: Vec<&'e Engine>,
    pub situations: Vec<Situation>,
    pub model: CartPoleModel,
    pub criterion: Criterion,
    pub seeds: Vec<u64>,
    pub ranges: [(f64, f64); 3],
    /// A correlation the GA may not change.
    pub correlation: Option<Correlation>,
    /// The decodings the GA chooses among: the paper's, or with qfi's extensions.
    pub decodings: &'static [Decoding],
    genes: Vec<Gene>,
}

impl<'e> QfiTuning<'e> {
    /// Q_g within `[0, 2·top of gain g's range]`; Δt up to `max_lag` samples.
    pub fn new(
        kbs: Vec<&'e Engine>,
        situations: Vec<Situation>,
        model: CartPoleModel,
        criterion: Criterion,
        seeds: Vec<u64>,
        correlation: Option<Correlation>,
        max_lag: i64,
    ) -> Self {
        let ranges = crate::control::qfi::output_ranges(&kbs);
        let decodings: &'static [Decoding] = &PAPER_DECODINGS;
        let mut genes = vec![
            Gene::Int { lo: 0, hi: 1 },
            Gene::Int { lo: 0, hi: CORRELATIONS.len() as i64 - 1 },
            Gene::Int { lo: 1, hi: max_lag.max(1) },
            Gene::Int { lo: 0, hi: decodings.len() as i64 - 1 },
        ];
        genes.extend(ranges.map(|(_, hi)| Gene::Real { lo: 0.0, hi: 2.0 * hi.max(1e-9) }));
        QfiTuning { kbs, situations, model, criterion, seeds, ranges, correlation, decodings, genes }
    }

    /// Lets the GA choose qfi's extensions too (`amplified` decoding), not only the paper's
    /// options.
    pub fn with_extensions(mut self, on: bool) -> Self {
        self.decodings = if on { &ALL_DECODINGS } else { &PAPER_DECODINGS };
        self.genes[3] = Gene::Int { lo: 0, hi: self.decodings.len() as i64 - 1 };
        self
    }

    /// The gate config a genome encodes.
    pub fn config(&self, x: &[f64]) -> GateConfig {
        let ts = self.situations.first().map_or(0.005, |s| s.ts);
        GateConfig {
            encoding: if x[0] as usize == 0 { Encoding::Direct } else { Encoding::Histogram },
            window: 40,
            correlation: self.correlation.unwrap_or(CORRELATIONS[x[1] as usize]),
            dt: x[2] * ts,
            measurement: Measurement::Argmax,
            decoding: self.decodings[x[3] as usize],
            ranges: self.ranges,
            q: [x[4], x[5], x[6]],
            seed: 1,
        }
    }

    /// Mean criterion over situations × seeds (failures penalised).
    pub fn score(&self, cfg: &GateConfig) -> f64 {
        let mut total = 0.0;
        let mut n = 0;
        for s in &self.situations {
            for &seed in &self.seeds {
                let Ok(gains) = QfiGains::new(&self.kbs, cfg.clone(), s.ts) else {
                    return f64::INFINITY;
                };
                let mut c = PidController::new(gains, s.ts, s.plant.u_max());
                let m = simulate_cartpole_metrics(s, self.model, &mut c, seed);
                total += self.criterion.penalised(&m, s.duration);
                n += 1;
            }
        }
        total / n.max(1) as f64
    }
}

impl Fitness for QfiTuning<'_> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        self.score(&self.config(x))
    }

    fn fingerprint(&self) -> String {
        format!(
            "qfi-tuning kbs={} situations={:?} criterion={} seeds={:?} correlation={:?} decodings={:?} genes={:?}",
            self.kbs.iter().map(|k| k.name.as_str()).collect::<Vec<_>>().join(","),
            self.situations.iter().map(|s| serde_json::to_string(s).unwrap_or_default()).collect::<Vec<_>>(),
            self.criterion,
            self.seeds,
            self.correlation,
            self.decodings,
            self.genes
        )
    }
}
