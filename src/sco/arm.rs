//! SCO for the manipulator (paper §6; DESIGN §10): decomposition into one fuzzy PID per joint.
//!
//! 1. **Per-joint GA-PID** ([`pid_tuning`]): a GA finds each joint's fixed (kp, kd, ki)
//!    together (3n genes) on the design situation. This is also the baseline the fuzzy controllers are compared with.
//! 2. **Teaching signal**: a GA finds a step-coded schedule K_i(t) for every joint together
//!    (3n genes per time segment), started from the GA-PID in every segment; the TS of joint i
//!    is what its PID saw and did, `(e_i, ė_i, ∫e_i) → (kp_i, kd_i, ki_i)`.
//! 3. **The KB chain** ([`super::train`]) turns each joint's TS into its KB.
//!
//! The QFI gate's settings are found afterwards on the same design situation by
//! [`ArmQfiTuning`].

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use super::pid::{GainCoding, PidTuning, mean_score};
use super::qfi::{CORRELATIONS, gate_options, option_genes};
use crate::control::arm::{ArmQfi, ArmQfiConfig};
use crate::control::teaching::{TeachingSignal, samples_of};
use crate::control::{Gains, JointPids, TimeSchedule};
use crate::fuzzy::Engine;
use crate::fuzzy::op::fmt_scalar;
use crate::gate::Decoding;
use crate::sim::arm::{ArmMetrics, ArmSituation, ManipulatorLoop, simulate_arm};

/// What every arm design problem shares: the situation, the criterion, the noise seeds.
#[derive(Debug, Clone)]
pub struct ArmDesign {
    pub situation: ArmSituation,
    pub criterion: Criterion<ArmMetrics>,
    pub seeds: Vec<u64>,
}

impl ArmDesign {
    /// Every joint's loop in the design situation.
    pub fn joint_loop(&self) -> crate::control::JointLoop {
        self.situation.joint_loop()
    }

    pub fn joints(&self) -> usize {
        self.situation.arm.links.len()
    }

    /// Mean penalised criterion of the controllers `make` builds, over the seeds.
    pub fn score<'c>(&self, make: &dyn Fn() -> Option<Box<dyn crate::control::Controller + 'c>>) -> f64 {
        mean_score(&ManipulatorLoop, std::slice::from_ref(&self.situation), &self.criterion, &self.seeds, &|_| make())
    }

    fn fingerprint(&self, what: &str) -> String {
        format!(
            "{what} criterion={} seeds={:?} situation={}",
            self.criterion,
            self.seeds,
            serde_json::to_string(&self.situation).unwrap_or_default()
        )
    }
}

/// The gains of a 7-link arm span orders of magnitude (joint 1 moves ~100 kg·m², joint 7
/// ~0.3), so the GAs search their logarithms: a gene is `log₁₀ k` within
/// `[log₁₀(max·10⁻⁴), log₁₀ max]`.
pub const GAIN_CODING: GainCoding = GainCoding::Log10 { decades: 4.0 };

impl ArmDesign {
    /// Starting points from the model, as an engineer would tune each joint alone at the
    /// target pose: `kp = Hᵢᵢω²` and `ki = kp·ω/10` for the inertia `Hᵢᵢ` joint i moves with
    /// the others locked (the mass matrix's diagonal), and `kd = min(2ωHᵢᵢ, α·Mᵢ/Ts)`, where
    /// `Mᵢ = 1/(H⁻¹)ᵢᵢ` is the inertia it moves with the others free: for this chain up to
    /// 500 times smaller, it bounds the derivative gain a sampled loop can use. A few
    /// bandwidths ω and margins α.
    pub fn model_starts(&self) -> Vec<Vec<Gains>> {
        let arm = crate::plant::arm::Arm::new(self.situation.arm.clone());
        let h = arm.mass_matrix(&self.situation.target_q);
        let Some(inv) = h.clone().try_inverse() else { return Vec::new() };
        let ts = self.situation.ts;
        let mut out = Vec::new();
        for alpha in [0.3, 0.5] {
            for w in [2.0, 3.0, 4.0f64] {
                out.push(
                    (0..self.joints())
                        .map(|i| {
                            let kp = h[(i, i)] * w * w;
                            let kd = (2.0 * w * h[(i, i)]).min(alpha / (inv[(i, i)] * ts));
                            Gains { kp, kd, ki: kp * w / 10.0 }
                        })
                        .collect(),
                );
            }
        }
        out
    }
}

/// Stage 1: every joint's fixed gains, within `[max·10⁻⁴, max]`, on the design situation:
/// [`PidTuning`] in the manipulator's loop.
pub fn pid_tuning(design: &ArmDesign, max: [f64; 3]) -> PidTuning<ManipulatorLoop> {
    PidTuning::new(
        ManipulatorLoop,
        vec![design.situation.clone()],
        design.criterion.clone(),
        design.seeds.clone(),
        max,
        GAIN_CODING,
    )
}

/// Stage 2: a step-coded schedule per joint; genome = segment-major, `[seg 0: joint 1 (kp,
/// kd, ki), joint 2, …], [seg 1: …]`.
pub struct ArmTeaching {
    pub design: ArmDesign,
    pub segments: usize,
    genes: Vec<Gene>,
}

impl ArmTeaching {
    pub fn new(design: ArmDesign, segments: usize, max: [f64; 3]) -> Self {
        let n = design.joints();
        let genes = (0..segments * n).flat_map(|_| GAIN_CODING.genes(max)).collect();
        ArmTeaching { design, segments, genes }
    }

    /// Segment length (s).
    pub fn segment(&self) -> f64 {
        self.design.situation.duration / self.segments as f64
    }

    /// The genome that holds `gains` in every segment.
    pub fn constant(&self, gains: &[Gains]) -> Vec<f64> {
        (0..self.segments).flat_map(|_| GAIN_CODING.encode(gains)).collect()
    }

    /// Joint `i`'s schedule.
    pub fn schedule(&self, x: &[f64], joint: usize) -> Vec<Gains> {
        let n = self.design.joints();
        (0..self.segments).map(|k| GAIN_CODING.decode(&x[3 * (k * n + joint)..3 * (k * n + joint) + 3])[0]).collect()
    }

    pub fn controller(&self, x: &[f64]) -> JointPids<TimeSchedule> {
        let schedules =
            (0..self.design.joints()).map(|i| TimeSchedule::new(self.schedule(x, i), self.segment())).collect();
        JointPids::new(schedules, &self.design.joint_loop())
    }

    /// One teaching signal per joint: every control sample of the schedule's runs.
    pub fn signals(&self, x: &[f64], fitness: f64) -> Vec<TeachingSignal> {
        let n = self.design.joints();
        let mut out: Vec<TeachingSignal> = (0..n)
            .map(|i| TeachingSignal {
                rows: Vec::new(),
                meta: vec![
                    ("plant".into(), "manipulator".into()),
                    ("joint".into(), (i + 1).to_string()),
                    ("situation".into(), self.design.situation.name.clone()),
                    ("criterion".into(), self.design.criterion.to_string()),
                    ("noise_seeds".into(), format!("{:?}", self.design.seeds)),
                    ("segments".into(), self.segments.to_string()),
                    ("segment_s".into(), fmt_scalar(self.segment())),
                    ("schedule".into(), serde_json::to_string(&self.schedule(x, i)).unwrap_or_default()),
                    ("fitness".into(), fmt_scalar(fitness)),
                ],
            })
            .collect();
        for &seed in &self.design.seeds {
            let mut c = self.controller(x);
            let run = simulate_arm(&self.design.situation, &mut c, seed, true);
            let Some(tr) = run.trace else { continue };
            for (i, ts) in out.iter_mut().enumerate() {
                let names = ["e", "de", "ie", "kp", "kd", "ki"].map(|v| format!("{v}{}", i + 1));
                let columns = ["t", &names[0], &names[1], &names[2], &names[3], &names[4], &names[5]];
                ts.rows.extend(samples_of(&tr.columns, &tr.rows, columns, run.metrics.failed).unwrap_or_default());
            }
        }
        out
    }
}

impl Fitness for ArmTeaching {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        self.design.score(&|| Some(Box::new(self.controller(x))))
    }

    fn fingerprint(&self) -> String {
        format!("arm-teaching segments={} genes={:?} {}", self.segments, self.genes, self.design.fingerprint(""))
    }
}

const DECODINGS: [Decoding; 3] = [Decoding::Pmax, Decoding::Amplified, Decoding::Classical];

/// Stage 4: the QFI gate over neighbouring links. Genes: encoding, correlation, Δt (samples),
/// decoding, and one multiplier per gain type on every link's scaling factor (link i's Q_g is
/// the multiplier times the top of FC i's own range of gain g).
pub struct ArmQfiTuning<'e> {
    pub design: ArmDesign,
    pub kbs: Vec<&'e Engine>,
    genes: Vec<Gene>,
}

impl<'e> ArmQfiTuning<'e> {
    pub fn new(design: ArmDesign, kbs: Vec<&'e Engine>, max_lag: i64) -> Self {
        let mut genes = option_genes(max_lag, &DECODINGS).to_vec();
        genes.extend([Gene::Real { lo: 0.0, hi: 3.0 }; 3]);
        ArmQfiTuning { design, kbs, genes }
    }

    /// The genomes of the default settings with each correlation (multipliers 1).
    pub fn starts(&self) -> Vec<Vec<f64>> {
        (0..CORRELATIONS.len()).map(|c| vec![0.0, c as f64, 10.0, 0.0, 1.0, 1.0, 1.0]).collect()
    }

    /// The config a genome encodes.
    pub fn config(&self, x: &[f64]) -> ArmQfiConfig {
        let base = gate_options(x, self.design.situation.ts, None, &DECODINGS);
        ArmQfiConfig::neighbours(&self.kbs, &base, [x[4], x[5], x[6]])
    }
}

impl Fitness for ArmQfiTuning<'_> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        let cfg = self.config(x);
        let lp = self.design.joint_loop();
        self.design.score(&|| {
            ArmQfi::new(&self.kbs, &cfg, &lp).ok().map(|c| Box::new(c) as Box<dyn crate::control::Controller>)
        })
    }

    fn fingerprint(&self) -> String {
        format!(
            "arm-qfi kbs={} genes={:?} {}",
            self.kbs.iter().map(|k| k.name.as_str()).collect::<Vec<_>>().join(","),
            self.genes,
            self.design.fingerprint("")
        )
    }
}
