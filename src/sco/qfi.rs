//! Choosing the QFI gate's settings by GA (DESIGN §7: the published descriptions leave the
//! encoding and decoding open; the GA picks among the options and the scaling factors), on the
//! design situations S1 and S2 only.

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use super::pid::mean_score;
use crate::fuzzy::Engine;
use crate::gate::{Correlation, Decoding, Encoding, GateConfig, Measurement};
use crate::sim::balance::BalanceLoop;
use crate::sim::scenario::QfiScenario;

/// The decodings of the published record.
pub const PAPER_DECODINGS: [Decoding; 2] = [Decoding::Pmax, Decoding::Classical];
/// With qfi's extensions: also `amplified`.
pub const ALL_DECODINGS: [Decoding; 3] = [Decoding::Pmax, Decoding::Classical, Decoding::Amplified];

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
        gain_filter_s: 0.0,
        pid: None,
        anchor: None,
    }
}

/// Whether `filters` is the paper's gate: no low-pass (`[0]`, or none listed). Only another
/// choice is recorded, so the designs made without one keep their bytes.
fn paper_gate_filter(filters: &[f64]) -> bool {
    filters.is_empty() || filters == [0.0]
}

/// What a QFI-settings design records of its making beside the settings it found (the
/// `.provenance.json` written next to them).
#[derive(Debug, Clone, Copy)]
pub struct QfiDesign<'a> {
    /// The KB files fused, as given.
    pub kbs: &'a [String],
    /// The design situations' names.
    pub situations: &'a [String],
    /// Whether the GA could choose qfi's extensions (the `amplified` decoding).
    pub extensions: bool,
    pub seed: u64,
    /// The `--variants` each design situation was judged with, and the band a plant
    /// parameter's variants kept to (recorded only with variants).
    pub variants: &'a [String],
    pub variant_band: f64,
    /// The low-pass time constants the GA chose among (recorded when not the paper's `[0]`).
    pub gain_filters: &'a [f64],
    /// The design family whose first draws were among the design situations.
    pub design_family: Option<&'a crate::control::spec::DesignDraws>,
    /// The fixed PID the fused gains were held near (its file and gains) and the widest band
    /// the GA could choose.
    pub anchor: Option<(&'a str, &'a [crate::control::Gains], f64)>,
}

impl QfiDesign<'_> {
    /// The provenance: the design, the noise seeds its candidates were judged on
    /// (`design_seeds`, which a report checks its test seeds against) and the GA's history.
    pub fn provenance<M: crate::sim::scenario::RunMetrics>(
        &self,
        criterion: &Criterion<M>,
        seeds: &[u64],
        result: &super::GaResult,
    ) -> serde_json::Value {
        let mut p = serde_json::json!({
            "tool": format!("qfi {}", env!("CARGO_PKG_VERSION")),
            "method": "GA over the QFI gate settings (qfi sco qfi)",
            "kbs": self.kbs,
            "situations": self.situations,
            "criterion": criterion.to_string(),
            "noise_seeds": seeds,
            "design_seeds": seeds,
            "extensions": self.extensions,
            "seed": self.seed,
            "fitness": result.state.best_fitness,
            "generations": result.state.generation,
            "history": result.state.history.iter().map(|g| [g.best, g.mean]).collect::<Vec<_>>(),
        });
        super::pid::with_variants(&mut p, self.variants, self.variant_band);
        if !paper_gate_filter(self.gain_filters) {
            p["gain_filters_s"] = serde_json::json!(self.gain_filters);
        }
        super::pid::with_family(&mut p, self.design_family);
        if let Some((file, gains, max)) = self.anchor {
            p["anchor"] = serde_json::json!({"file": file, "gains": gains, "max_delta": max});
        }
        p
    }
}

/// The GA's problem: encoding, correlation (unless fixed), Δt, decoding, and the three scaling
/// genes of the [`QfiScenario`], on the design situations.
pub struct QfiTuning<'e, S: QfiScenario = BalanceLoop> {
    pub scenario: S,
    pub kbs: Vec<&'e Engine>,
    pub situations: Vec<S::Situation>,
    pub criterion: Criterion<S::Metrics>,
    pub seeds: Vec<u64>,
    /// A correlation the GA may not change.
    pub correlation: Option<Correlation>,
    /// The decodings the GA chooses among.
    pub decodings: &'static [Decoding],
    /// The time constants of the fused gains' low-pass the GA chooses among
    /// ([`GateConfig::gain_filter_s`]; `[0]`, the paper's gate: none, and no gene).
    gain_filters: Vec<f64>,
    /// The PID core the QFI controller runs with (DESIGN §4.2), written into its settings
    /// (`pid`) when it is not the default.
    pub core: crate::control::PidCore,
    /// The fixed PID (per joint) the fused gains are held near, and the largest δ the GA may
    /// choose for each gain (qfi's extension; `None`: the paper's gate).
    anchor: Option<(Vec<crate::control::Gains>, f64)>,
    genes: Vec<Gene>,
}

impl<'e, S: QfiScenario> QfiTuning<'e, S> {
    /// Δt up to `max_lag` samples; `situations` must not be empty.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scenario: S,
        kbs: Vec<&'e Engine>,
        situations: Vec<S::Situation>,
        criterion: Criterion<S::Metrics>,
        seeds: Vec<u64>,
        correlation: Option<Correlation>,
        max_lag: i64,
        decodings: &'static [Decoding],
    ) -> Self {
        let mut genes = option_genes(max_lag, decodings).to_vec();
        genes.extend(S::scaling(&kbs).bounds.map(|(lo, hi)| Gene::Real { lo, hi }));
        QfiTuning {
            scenario,
            kbs,
            situations,
            criterion,
            seeds,
            correlation,
            decodings,
            gain_filters: vec![0.0],
            core: crate::control::PidCore::default(),
            anchor: None,
            genes,
        }
    }

    /// Holds the fused gains near the fixed PID `gains` (one per joint): three more genes, the
    /// relative bands δ of kp, kd, ki in `[0, max_delta]` (qfi's extension). δ = 0 is exactly
    /// that PID, and [`QfiTuning::starts`] includes it, so the design is never worse than the
    /// PID on its own criterion.
    pub fn with_anchor(mut self, gains: Vec<crate::control::Gains>, max_delta: f64) -> Self {
        if self.anchor.is_none() {
            self.genes.extend([Gene::Real { lo: 0.0, hi: max_delta }; 3]);
        } else {
            let n = self.genes.len();
            self.genes[n - 3..].fill(Gene::Real { lo: 0.0, hi: max_delta });
        }
        self.anchor = Some((gains, max_delta));
        self
    }

    /// The anchor's genes' place in a genome (after the options, the scaling and the filter's).
    fn anchor_genes(&self) -> Option<usize> {
        self.anchor.as_ref().map(|_| self.genes.len() - 3)
    }

    /// The controller runs with `core`.
    pub fn with_core(mut self, core: crate::control::PidCore) -> Self {
        self.core = core;
        self
    }

    /// Lets the GA choose the fused gains' low-pass among `filters` (time constants in s, 0:
    /// none; qfi's extension): one more gene when there are several. Empty keeps the paper's.
    pub fn with_gain_filters(mut self, filters: Vec<f64>) -> Self {
        if filters.is_empty() {
            return self;
        }
        // The filter's gene is the eighth, after the options and the scaling (before an
        // anchor's).
        if self.gain_filters.len() > 1 {
            self.genes.remove(7);
        }
        if filters.len() > 1 {
            self.genes.insert(7, Gene::Int { lo: 0, hi: filters.len() as i64 - 1 });
        }
        self.gain_filters = filters;
        self
    }

    /// The low-pass time constants the GA chooses among.
    pub fn gain_filters(&self) -> &[f64] {
        &self.gain_filters
    }

    /// The genomes of the default settings with each correlation: direct encoding, Δt = 10
    /// samples, the first decoding, the default scaling.
    pub fn starts(&self) -> Vec<Vec<f64>> {
        let q = S::scaling(&self.kbs).defaults;
        let filter = self.gain_filters.len() > 1;
        let mut starts: Vec<Vec<f64>> = (0..CORRELATIONS.len())
            .map(|c| {
                let mut x = vec![0.0, c as f64, 10.0, 0.0, q[0], q[1], q[2]];
                x.extend(filter.then_some(0.0));
                x
            })
            .collect();
        if let Some((_, max)) = &self.anchor {
            // Each default with the widest band, and one at δ = 0: the anchor's PID itself.
            for x in &mut starts {
                x.extend([*max; 3]);
            }
            let mut pid = starts[0].clone();
            let n = pid.len();
            pid[n - 3..].fill(0.0);
            starts.push(pid);
        }
        starts
    }

    /// The settings a genome encodes.
    pub fn config(&self, x: &[f64]) -> S::Config {
        let ts = self.situations.first().map_or(0.005, S::sample_period);
        let mut options = gate_options(x, ts, self.correlation, self.decodings);
        options.gain_filter_s = match self.gain_filters.as_slice() {
            [one] => *one,
            many => many[(x[7] as usize).min(many.len() - 1)],
        };
        options.pid = (!self.core.is_default()).then_some(self.core);
        let config = S::qfi_config(&self.kbs, options, [x[4], x[5], x[6]]);
        match (&self.anchor, self.anchor_genes()) {
            (Some((gains, _)), Some(at)) => S::anchored(config, gains, [x[at], x[at + 1], x[at + 2]]),
            _ => config,
        }
    }

    /// Mean criterion over situations × seeds (failures penalised).
    pub fn score(&self, config: &S::Config) -> f64 {
        let make = |s: &S::Situation| S::qfi(s, &self.kbs, config).ok();
        mean_score(&self.scenario, &self.situations, &self.criterion, &self.seeds, &make)
    }
}

impl<S: QfiScenario + std::fmt::Debug> Fitness for QfiTuning<'_, S>
where
    S::Situation: serde::Serialize,
{
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        self.score(&self.config(x))
    }

    fn fingerprint(&self) -> String {
        let mut filters = if paper_gate_filter(&self.gain_filters) {
            String::new()
        } else {
            format!(" gain_filters={:?}", self.gain_filters)
        };
        if let Some((gains, max)) = &self.anchor {
            filters += &format!(" anchor={gains:?} max_delta={max}");
        }
        format!(
            "qfi-tuning {:?} kbs={} situations={:?} criterion={} seeds={:?} correlation={:?} decodings={:?} genes={:?}{filters}",
            self.scenario,
            self.kbs.iter().map(|k| k.name.as_str()).collect::<Vec<_>>().join(","),
            self.situations.iter().map(|s| serde_json::to_string(s).unwrap_or_default()).collect::<Vec<_>>(),
            self.criterion,
            self.seeds,
            self.correlation,
            self.decodings,
            self.genes
        ) + &super::pid::core_fingerprint(&self.core)
    }
}
