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

/// The settings of the manipulator's whole design ([`design`]).
#[derive(Debug, Clone)]
pub struct DesignSettings {
    /// The design situation (never a test situation: the caller checks its role).
    pub situation: ArmSituation,
    pub criterion: Criterion<ArmMetrics>,
    /// Every candidate is judged on noise seeds 1..=`noise_seeds`.
    pub noise_seeds: u64,
    /// Upper bounds of every joint's kp, kd, ki.
    pub max_gains: [f64; 3],
    /// Time segments of the teaching schedule.
    pub segments: usize,
    /// Generations of the GA-PID, teaching and QFI GAs, and their population.
    pub generations: [usize; 3],
    pub population: usize,
    /// Generations of GA1, GA2, GA3 of each joint's KB chain.
    pub stage_generations: [usize; 3],
    /// Largest Δt of temporal correlations, in control samples.
    pub max_lag: i64,
    /// The GAs' seeds derive from it.
    pub seed: u64,
}

/// Why [`design`] stopped short.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// A GA's settings, or a checkpoint of another problem, were refused.
    #[error("{0}")]
    Ga(String),
    /// A teaching signal did not read back.
    #[error(transparent)]
    Format(#[from] crate::fuzzy::format::FormatError),
    #[error("{}: cannot create: {message}", path.display())]
    Create { path: std::path::PathBuf, message: String },
    #[error("{}: cannot write: {message}", path.display())]
    Write { path: std::path::PathBuf, message: String },
    /// A joint's KB chain failed, or its KB did not validate.
    #[error("joint {joint}: {message}")]
    Joint { joint: usize, message: String },
    /// Ctrl-C: after this generation of the running GA (none inside a KB chain).
    #[error("interrupted")]
    Interrupted { generation: Option<usize> },
}

/// What [`design`] found (its files are written by then).
#[derive(Debug)]
pub struct DesignOutcome {
    pub pid: super::GaResult,
    pub teach: super::GaResult,
    pub qfi: super::GaResult,
    pub pid_gains: Vec<Gains>,
    /// Per joint: `{joint, kept_rules, grid_cells, error}` of its KB chain.
    pub chains: Vec<serde_json::Value>,
    pub config: ArmQfiConfig,
}

/// The manipulator's whole design on its design situation, into `out`: per-joint GA-PID →
/// `arm-pid.json`; the teaching schedule's per-joint signals → `ts/joint<i>.csv`; one KB per
/// joint from its signal as written → `arm-fc.json`; the QFI gate over neighbouring links →
/// `arm-qfi.json`. `stages` names each GA's checkpoint (`arm-pid`, `arm-teach`,
/// `arm-joint<i>-<stage>`, `arm-qfi`) and watches it (labels `arm GA-PID`, `joint <i> <stage>`,
/// …). Every file is written atomically.
pub fn design(
    settings: &DesignSettings,
    out: &std::path::Path,
    stages: super::train::StageControl<'_>,
) -> Result<DesignOutcome, DesignError> {
    use super::train::{StageControl, TrainConfig, document, fnv1a64};
    use super::{GaConfig, GaResult, StopReason};
    use serde_json::{Value, json};

    let StageControl { control, observer } = stages;
    let ga_config = |generations: usize, k: u64| GaConfig {
        population: settings.population,
        generations,
        seed: settings.seed.wrapping_add(k),
        elitism: 2.min(settings.population.saturating_sub(1)),
        ..GaConfig::default()
    };
    let train_config = |joint: usize| TrainConfig {
        generations: settings.stage_generations,
        ga: GaConfig {
            population: 30,
            seed: settings.seed.wrapping_add(100 + 10 * joint as u64),
            elitism: 2,
            ..GaConfig::default()
        },
        ..TrainConfig::default()
    };
    let [g_pid, g_teach, g_qfi] = settings.generations;
    ga_config(g_pid, 0).check().map_err(|e| DesignError::Ga(e.to_string()))?;
    train_config(0).check().map_err(|e| DesignError::Ga(e.to_string()))?;
    let write = |file: &std::path::Path, text: &str| {
        crate::fuzzy::format::write_atomic(file, text.as_bytes())
            .map_err(|e| DesignError::Write { path: file.to_path_buf(), message: e.to_string() })
    };
    std::fs::create_dir_all(out.join("ts"))
        .map_err(|e| DesignError::Create { path: out.to_path_buf(), message: e.to_string() })?;

    let design = ArmDesign {
        situation: settings.situation.clone(),
        criterion: settings.criterion.clone(),
        seeds: (1..=settings.noise_seeds).collect(),
    };
    let run_ga = |observer: &mut dyn FnMut(&str, usize) -> Box<dyn super::Observer>,
                  name: &str,
                  label: &str,
                  problem: &dyn DynFitness,
                  config: &GaConfig,
                  starts: &[Vec<f64>]|
     -> Result<GaResult, DesignError> {
        let mut watch = observer(label, config.generations);
        let r = problem.run(config, starts, &control(name), watch.as_mut()).map_err(DesignError::Ga)?;
        if r.reason == StopReason::Interrupted {
            return Err(DesignError::Interrupted { generation: Some(r.state.generation) });
        }
        Ok(r)
    };
    let common = json!({
        "tool": format!("qfi {}", env!("CARGO_PKG_VERSION")),
        "plant": "manipulator",
        "situation": design.situation.name,
        "criterion": design.criterion.to_string(),
        "noise_seeds": design.seeds,
        "seed": settings.seed,
    });
    let with = |extra: Value| {
        let mut p = common.clone();
        if let (Some(o), Some(e)) = (p.as_object_mut(), extra.as_object()) {
            o.extend(e.clone());
        }
        p
    };
    let history = |r: &GaResult| -> Vec<[f64; 2]> { r.state.history.iter().map(|g| [g.best, g.mean]).collect() };

    // 1. Per-joint GA-PID.
    let pid = pid_tuning(&design, settings.max_gains);
    let starts: Vec<Vec<f64>> = design.model_starts().iter().map(|g| GAIN_CODING.encode(g)).collect();
    let r_pid = run_ga(observer, "arm-pid", "arm GA-PID", &pid, &ga_config(g_pid, 0), &starts)?;
    let pid_gains = pid.gains(&r_pid.best);
    write(
        &out.join("arm-pid.json"),
        &crate::control::arm::gains_to_string(
            &pid_gains,
            with(json!({
                "method": "GA-tuned fixed-gain PID per joint (qfi sco arm, stage 1)",
                "fitness": r_pid.state.best_fitness,
                "generations": r_pid.state.generation,
                "history": history(&r_pid),
            })),
        ),
    )?;

    // 2. The teaching signals, from the GA-PID in every segment.
    let teach = ArmTeaching::new(design.clone(), settings.segments, settings.max_gains);
    let r_teach =
        run_ga(observer, "arm-teach", "arm teaching", &teach, &ga_config(g_teach, 1), &[teach.constant(&pid_gains)])?;
    let mut written = Vec::new();
    for (i, mut ts) in teach.signals(&r_teach.best, r_teach.state.best_fitness).into_iter().enumerate() {
        ts.meta.push(("seed".into(), settings.seed.to_string()));
        let path = out.join("ts").join(format!("joint{}.csv", i + 1));
        let csv = ts.to_csv();
        write(&path, &csv)?;
        written.push((path, csv));
    }

    // 3. One KB per joint, each trained on its TS as written (parsed from the file's text, so
    //    that `qfi sco train --ts ts/joint<i>.csv` with these settings rebuilds the same KB, and
    //    the KB's provenance hashes the file's bytes).
    let mut docs = Vec::new();
    let mut chains = Vec::new();
    for (i, (path, csv)) in written.iter().enumerate() {
        let ts = TeachingSignal::parse(csv, path, 10)?;
        let config = train_config(i);
        let stage_control = |stage: &str| control(&format!("arm-joint{}-{stage}", i + 1));
        let mut joint_observer =
            |stage: &str, generations: usize| observer(&format!("joint {} {stage}", i + 1), generations);
        let outcome =
            super::train::train(&ts, &config, StageControl { control: &stage_control, observer: &mut joint_observer })
                .map_err(|message| DesignError::Joint { joint: i + 1, message })?;
        let Some((mut engine, report)) = outcome else {
            return Err(DesignError::Interrupted { generation: None });
        };
        engine.name = format!("joint{}", i + 1);
        engine
            .validate()
            .map_err(|e| DesignError::Joint { joint: i + 1, message: format!("the trained KB is invalid: {e}") })?;
        chains.push(json!({"joint": i + 1, "kept_rules": report.kept_rules, "grid_cells": report.grid_cells, "error": report.error_engine}));
        docs.push(document(engine, &report, &ts, &fnv1a64(csv.as_bytes()), &config));
    }
    write(
        &out.join("arm-fc.json"),
        &crate::control::arm::fc_to_string(
            &docs,
            with(json!({
                "method": "SCO per joint: GA teaching schedule from the GA-PID, then GA1, rule rating, GA2, GA3, BP (qfi sco arm, stages 2-3)",
                "segments": settings.segments,
                "teaching_fitness": r_teach.state.best_fitness,
                "teaching_history": history(&r_teach),
                "joints": chains,
            })),
        ),
    )?;

    // 4. The QFI gate over neighbouring links.
    let kbs: Vec<Engine> = docs.into_iter().map(|d| d.engine).collect();
    let refs: Vec<&Engine> = kbs.iter().collect();
    let qfi = ArmQfiTuning::new(design.clone(), refs, settings.max_lag);
    let r_qfi = run_ga(observer, "arm-qfi", "arm QFI", &qfi, &ga_config(g_qfi, 2), &qfi.starts())?;
    let config = qfi.config(&r_qfi.best);
    write(
        &out.join("arm-qfi.json"),
        &config.to_file(with(json!({
            "method": "GA over the QFI gate settings of every link: encoding, correlation, dt, decoding, Q multipliers (qfi sco arm, stage 4)",
            "fitness": r_qfi.state.best_fitness,
            "multipliers": &r_qfi.best[4..7],
            "generations": r_qfi.state.generation,
            "history": history(&r_qfi),
        }))),
    )?;
    Ok(DesignOutcome { pid: r_pid, teach: r_teach, qfi: r_qfi, pid_gains, chains, config })
}

/// Any of the design's GA problems behind one object-safe call.
trait DynFitness {
    fn run(
        &self,
        config: &super::GaConfig,
        starts: &[Vec<f64>],
        control: &super::RunControl,
        observer: &mut dyn super::Observer,
    ) -> Result<super::GaResult, String>;
}

impl<F: Fitness> DynFitness for F {
    fn run(
        &self,
        config: &super::GaConfig,
        starts: &[Vec<f64>],
        control: &super::RunControl,
        observer: &mut dyn super::Observer,
    ) -> Result<super::GaResult, String> {
        super::ga::run(self, config, starts, control, observer)
    }
}
