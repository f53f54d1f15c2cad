//! The GA-tuned fixed-gain PID, one per joint: the baseline every fuzzy controller is compared
//! with. Its fitness is the criterion of closed-loop runs in one or several design situations,
//! averaged over situations and noise seeds (so one PID can be designed on the same situations
//! and criterion as a QFI controller). Generic over the [`Design`] part of the seam: the cart-pole's one PID
//! and the manipulator's one per joint are the same problem.

use serde::Serialize;

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use crate::control::{Controller, Gains, PidCore};
use crate::sim::balance::BalanceLoop;
use crate::sim::scenario::Design;

/// Builds a fresh controller for a situation, or says it cannot (`None`).
pub type MakeController<'a, 'c, BalanceSituation> = dyn Fn(&BalanceSituation) -> Option<Box<dyn Controller + 'c>> + 'a;

/// The criterion (failures penalised) of the controllers `make` builds over situations × seeds,
/// combined as the criterion says (the mean unless `worst(…)` or `cvar(…)`): every candidate
/// sees the same seeds (common random numbers). Infinite when `make` cannot build one.
pub fn mean_score<'c, S: Design>(
    scenario: &S,
    situations: &[S::Situation],
    criterion: &Criterion<S::Metrics>,
    seeds: &[u64],
    make: &MakeController<'_, 'c, S::Situation>,
) -> f64 {
    let mut scores = Vec::with_capacity(situations.len() * seeds.len());
    for s in situations {
        for &seed in seeds {
            let Some(mut c) = make(s) else { return f64::INFINITY };
            let m = scenario.run_controller(s, c.as_mut(), seed);
            scores.push(criterion.penalised(&m, S::duration(s)));
        }
    }
    criterion.aggregate().combine(&mut scores)
}

/// Records a design's `--variants` and their band in its provenance `p` (nothing without
/// variants, so a design without them keeps its bytes).
pub fn with_variants(p: &mut serde_json::Value, variants: &[String], band: f64) {
    if !variants.is_empty() {
        p["variants"] = serde_json::json!(variants);
        p["variant_band"] = serde_json::json!(band);
    }
}

/// How a genome codes a gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GainCoding {
    /// The gain itself, within `[0, max]`.
    Linear,
    /// `log₁₀ k` within `[log₁₀ max − decades, log₁₀ max]`: for gains that span orders of
    /// magnitude (a 7-link arm's joint 1 moves ~100 kg·m², its joint 7 ~0.3).
    Log10 { decades: f64 },
}

impl GainCoding {
    /// The three genes of one (kp, kd, ki) below `max`.
    pub fn genes(self, max: [f64; 3]) -> [Gene; 3] {
        match self {
            GainCoding::Linear => max.map(|hi| Gene::Real { lo: 0.0, hi }),
            GainCoding::Log10 { decades } => max.map(|hi| Gene::Real { lo: hi.log10() - decades, hi: hi.log10() }),
        }
    }

    /// Gains from a genome `kp₁, kd₁, ki₁, kp₂, …`.
    pub fn decode(self, x: &[f64]) -> Vec<Gains> {
        x.chunks_exact(3).map(|g| self.decode_one([g[0], g[1], g[2]])).collect()
    }

    /// One (kp, kd, ki) from its three genes.
    pub fn decode_one(self, g: [f64; 3]) -> Gains {
        let k = |v: f64| match self {
            GainCoding::Linear => v,
            GainCoding::Log10 { .. } => 10f64.powf(v),
        };
        Gains { kp: k(g[0]), kd: k(g[1]), ki: k(g[2]) }
    }

    /// The genome of `gains` (the inverse of [`GainCoding::decode`]; under `Log10` zero gains
    /// go to the bottom of the range by clamping).
    pub fn encode(self, gains: &[Gains]) -> Vec<f64> {
        let k = |v: f64| match self {
            GainCoding::Linear => v,
            GainCoding::Log10 { .. } => v.max(1e-300).log10(),
        };
        gains.iter().flat_map(|g| [g.kp, g.kd, g.ki].map(k)).collect()
    }
}

/// What a GA-PID design records of its making beside the gains it found.
#[derive(Debug, Clone, Copy)]
pub struct PidDesign<'a> {
    /// The plant as the command line named it.
    pub plant: &'a str,
    /// The design situations' names.
    pub situations: &'a [String],
    pub max_gains: [f64; 3],
    pub config: &'a super::GaConfig,
    /// The `--variants` each design situation was judged with, and the band a plant
    /// parameter's variants kept to (recorded only with variants).
    pub variants: &'a [String],
    pub variant_band: f64,
    /// The design family whose first draws were among the design situations.
    pub design_family: Option<&'a crate::control::spec::DesignDraws>,
}

impl PidDesign<'_> {
    /// The gains file's provenance: the design, the GA's settings and its history, and the
    /// noise seeds its candidates were judged on (`design_seeds`, which a report checks its test
    /// seeds against).
    pub fn provenance<M: crate::sim::scenario::RunMetrics>(
        &self,
        criterion: &Criterion<M>,
        seeds: &[u64],
        result: &super::GaResult,
    ) -> serde_json::Value {
        let mut p = serde_json::json!({
            "tool": format!("qfi {}", env!("CARGO_PKG_VERSION")),
            "method": "GA-tuned fixed-gain PID (qfi sco pid)",
            "plant": self.plant,
            "situation": self.situations.join(","),
            "situations": self.situations,
            "criterion": criterion.to_string(),
            "noise_seeds": seeds,
            "design_seeds": seeds,
            "max_gains": self.max_gains,
            "seed": self.config.seed,
            "fitness": result.state.best_fitness,
            "stop": result.reason,
            "generations": result.state.generation,
            "evaluations": result.state.evaluations,
            "ga": self.config,
            "history": result.state.history.iter().map(|g| serde_json::json!([g.generation, g.best, g.mean])).collect::<Vec<_>>(),
        });
        with_variants(&mut p, self.variants, self.variant_band);
        with_family(&mut p, self.design_family);
        p
    }
}

/// Records the design family a design drew on in its provenance `p` (`design_family`: name,
/// seed, digest and count; nothing without one, so other designs keep their bytes).
pub fn with_family(p: &mut serde_json::Value, family: Option<&crate::control::spec::DesignDraws>) {
    if let Some(f) = family {
        p[crate::control::spec::FAMILY_KEY] = serde_json::to_value(f).unwrap_or_default();
    }
}

/// Tuning one fixed (kp, kd, ki) per joint on design situations.
pub struct PidTuning<S: Design = BalanceLoop> {
    pub scenario: S,
    pub situations: Vec<S::Situation>,
    pub criterion: Criterion<S::Metrics>,
    /// Noise seeds every candidate is run with (the same for all: common random numbers).
    pub seeds: Vec<u64>,
    pub coding: GainCoding,
    pub genes: Vec<Gene>,
    /// The PID core every candidate runs with (DESIGN §4.2; the default unless
    /// [`PidTuning::with_core`]).
    pub core: PidCore,
}

impl<S: Design> PidTuning<S> {
    /// Gains of every joint bounded by `max` (`kp ≤ max[0]`, …) in `coding`; `situations` must
    /// not be empty and share one chain (the first says how many joints).
    pub fn new(
        scenario: S,
        situations: Vec<S::Situation>,
        criterion: Criterion<S::Metrics>,
        seeds: Vec<u64>,
        max: [f64; 3],
        coding: GainCoding,
    ) -> Self {
        let joints = situations.first().map_or(1, S::joints);
        let genes = (0..joints).flat_map(|_| coding.genes(max)).collect();
        PidTuning { scenario, situations, criterion, seeds, coding, genes, core: PidCore::default() }
    }

    /// The candidates run with `core`.
    pub fn with_core(mut self, core: PidCore) -> Self {
        self.core = core;
        self
    }

    /// The gains a genome encodes, one per joint.
    pub fn gains(&self, x: &[f64]) -> Vec<Gains> {
        self.coding.decode(x)
    }

    /// The criterion of `gains` averaged over situations × seeds (failures penalised).
    pub fn score(&self, gains: &[Gains]) -> f64 {
        mean_score(&self.scenario, &self.situations, &self.criterion, &self.seeds, &|s| {
            Some(S::fixed_pid(s, gains, &self.core))
        })
    }
}

impl<S: Design + std::fmt::Debug> Fitness for PidTuning<S>
where
    S::Situation: Serialize,
{
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        self.score(&self.gains(x))
    }

    fn fingerprint(&self) -> String {
        let names: Vec<&str> = self.situations.iter().map(S::situation_name).collect();
        let defs: Vec<String> = self.situations.iter().map(|s| serde_json::to_string(s).unwrap_or_default()).collect();
        format!(
            "pid-tuning {:?} situation={} criterion={} seeds={:?} coding={:?} genes={:?} {}",
            self.scenario,
            names.join(","),
            self.criterion,
            self.seeds,
            self.coding,
            self.genes,
            defs.join(" ")
        ) + &core_fingerprint(&self.core)
    }
}

/// What a design's fingerprint adds for its PID core: nothing for the default (so that the
/// checkpoints of designs made before the core could be set still resume), else the core.
pub fn core_fingerprint(core: &PidCore) -> String {
    if core.is_default() { String::new() } else { format!(" pid={}", core.items().join(",")) }
}

/// Records a design's PID core in its provenance `p` (nothing for the default core, so a
/// design without one keeps its bytes).
pub fn with_core(p: &mut serde_json::Value, core: &PidCore) {
    if !core.is_default() {
        p["pid"] = serde_json::to_value(core).unwrap_or_default();
    }
}
