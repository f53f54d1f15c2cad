//! Choosing the QFI gate's settings by GA (DESIGN §7: the published descriptions leave the
//! encoding and decoding open; the GA picks among the options and the scaling factors), on the
//! design situations S1 and S2 only.

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use super::pid::mean_score;
use crate::control::{Controller, PidController, QfiGains};
use crate::fuzzy::Engine;
use crate::gate::{Correlation, Decoding, Encoding, GateConfig, Measurement};
use crate::plant::CartPoleModel;
use crate::sim::Situation;
use crate::sim::report::CartPoleLoop;

/// The decodings of the published record; with extensions, also qfi's `amplified`.
const PAPER_DECODINGS: [Decoding; 2] = [Decoding::Pmax, Decoding::Classical];
const ALL_DECODINGS: [Decoding; 3] = [Decoding::Pmax, Decoding::Classical, Decoding::Amplified];

/// The correlations the option genes choose among.
pub const CORRELATIONS: [Correlation; 4] =
    [Correlation::Spatial, Correlation::Temporal, Correlation::SpaceTime, Correlation::SpaceTime4];

/// The four genes every QFI design starts with: the encoding (direct or histogram), the
/// correlation, Δt in samples (1 to `max_lag`), and the decoding (an index into `decodings`).
pub fn option_genes(max_lag: i64, decodings: &[Decoding]) -> [Gene; 4] {
    [
        Gene::Int { lo: 0, hi: 1 },
        Gene::Int { lo: 0, hi: CORRELATIONS.len() as i64 - 1 },
        Gene::Int { lo: 1, hi: max_lag.max(1) },
        Gene::Int { lo: 0, hi: decodings.len() as i64 - 1 },
    ]
}

/// The gate settings the option genes `x[..4]` choose (see [`option_genes`]), sampled every
/// `ts`; a fixed `correlation` overrides the gene. Ranges and scaling factors are left at
/// `(0, 1)` and 1 for the caller to set; measurement is argmax, the window 40 samples.
pub fn gate_options(x: &[f64], ts: f64, correlation: Option<Correlation>, decodings: &[Decoding]) -> GateConfig {
    GateConfig {
        encoding: if x[0] as usize == 0 { Encoding::Direct } else { Encoding::Histogram },
        window: 40,
        correlation: correlation.unwrap_or(CORRELATIONS[x[1] as usize]),
        dt: x[2] * ts,
        measurement: Measurement::Argmax,
        decoding: decodings[x[3] as usize],
        ranges: [(0.0, 1.0); 3],
        q: [1.0; 3],
        seed: 1,
    }
}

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
        let mut genes = option_genes(max_lag, decodings).to_vec();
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
            ranges: self.ranges,
            q: [x[4], x[5], x[6]],
            ..gate_options(x, ts, self.correlation, self.decodings)
        }
    }

    /// Mean criterion over situations × seeds (failures penalised).
    pub fn score(&self, cfg: &GateConfig) -> f64 {
        let make = |s: &Situation| -> Option<Box<dyn Controller + '_>> {
            let gains = QfiGains::new(&self.kbs, cfg.clone(), s.ts).ok()?;
            Some(Box::new(PidController::new(gains, s.ts, s.plant.u_max())))
        };
        mean_score(&CartPoleLoop { model: self.model }, &self.situations, &self.criterion, &self.seeds, &make)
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
