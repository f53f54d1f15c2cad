//! SCO for the manipulator (paper §6; DESIGN §10): decomposition into one fuzzy PID per joint.
//! Every stage is the cart-pole's problem in the manipulator's loop ([`ManipulatorLoop`]):
//!
//! 1. **Per-joint GA-PID** ([`PidTuning`] with [`GAIN_CODING`]): a GA finds each joint's fixed
//!    (kp, kd, ki) together (3n genes) on the design situation, from [`model_starts`]. This is
//!    also the baseline the fuzzy controllers are compared with.
//! 2. **Teaching signal** ([`Teaching`]): a GA finds a step-coded schedule K_i(t) for every
//!    joint together (3n genes per time segment), started from the GA-PID in every segment; the
//!    TS of joint i is what its PID saw and did, `(e_i, ė_i, ∫e_i) → (kp_i, kd_i, ki_i)`.
//! 3. **The KB chain** ([`super::train`]) turns each joint's TS into its KB.
//! 4. **The QFI gate** ([`QfiTuning`], the manipulator's [`crate::sim::scenario::QfiScenario`]): its settings on the
//!    same design situation.
//!
//! [`design`] runs the four stages and writes their files.

use super::criterion::Criterion;
use super::ga::Fitness;
use super::pid::{GainCoding, PidTuning};
use super::qfi::QfiTuning;
use super::teach::{Coding, SignalProvenance, Teaching};
use crate::control::Gains;
use crate::control::manipulator::ManipulatorQfiConfig;
use crate::control::teaching::TeachingSignal;
use crate::fuzzy::Engine;
use crate::gate::Decoding;
use crate::sim::manipulator::{ManipulatorLoop, ManipulatorMetrics, ManipulatorSituation};

/// The gains of a 7-link arm span orders of magnitude (joint 1 moves ~100 kg·m², joint 7
/// ~0.3), so the GAs search their logarithms: a gene is `log₁₀ k` within
/// `[log₁₀(max·10⁻⁴), log₁₀ max]`.
pub const GAIN_CODING: GainCoding = GainCoding::Log10 { decades: 4.0 };

/// The design's criterion unless told otherwise (`qfi sco arm --criterion`).
pub const DEFAULT_CRITERION: &str = "joint_ise+position_error_m+0.1*settling_time_s+1e-7*control_effort";

/// The decodings the arm's QFI GA chooses among (in this gene order).
pub const DECODINGS: [Decoding; 3] = [Decoding::Pmax, Decoding::Amplified, Decoding::Classical];

/// Starting points from the model, as an engineer would tune each joint alone at the target
/// pose: `kp = Hᵢᵢω²` and `ki = kp·ω/10` for the inertia `Hᵢᵢ` joint i moves with the others
/// locked (the mass matrix's diagonal), and `kd = min(2ωHᵢᵢ, α·Mᵢ/Ts)`, where `Mᵢ = 1/(H⁻¹)ᵢᵢ`
/// is the inertia it moves with the others free: for this chain up to 500 times smaller, it
/// bounds the derivative gain a sampled loop can use. A few bandwidths ω and margins α.
pub fn model_starts(situation: &ManipulatorSituation) -> Vec<Vec<Gains>> {
    let arm = crate::plant::manipulator::Manipulator::new(situation.arm.clone());
    let h = arm.mass_matrix(&situation.target_q);
    let Some(inv) = h.clone().try_inverse() else { return Vec::new() };
    let ts = situation.ts;
    let mut out = Vec::new();
    for alpha in [0.3, 0.5] {
        for w in [2.0, 3.0, 4.0f64] {
            out.push(
                (0..situation.arm.links.len())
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

/// The settings of the manipulator's whole design ([`design`]).
#[derive(Debug, Clone)]
pub struct DesignSettings {
    /// The design situation (never a test situation: the caller checks its role).
    pub situation: ManipulatorSituation,
    /// More design situations every stage judges on beside it (a design family's draws).
    pub more: Vec<ManipulatorSituation>,
    /// The design family `more` was drawn from, recorded in every file's provenance.
    pub design_family: Option<crate::control::spec::DesignDraws>,
    pub criterion: Criterion<ManipulatorMetrics>,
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
    /// The PID core of every joint in every stage (DESIGN §4.2), written into the files when
    /// it is not the default.
    pub core: crate::control::PidCore,
    /// Hold each link's fused gains near stage 1's GA-PID of its joint, within a band δ the QFI
    /// GA chooses in `[0, this]` (qfi's anchor, DESIGN §7 step 9); `None`: the paper's gate.
    pub anchor: Option<f64>,
}

/// Why [`design`] stopped short.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// A GA's settings, or a checkpoint of another problem, were refused.
    #[error(transparent)]
    Ga(#[from] super::GaError),
    #[error(transparent)]
    Train(#[from] super::train::TrainConfigError),
    /// The teaching schedule's coding was refused.
    #[error(transparent)]
    Coding(#[from] crate::control::ControllerError),
    /// The teaching runs gave no signal.
    #[error(transparent)]
    Signal(#[from] super::teach::SignalError),
    /// A teaching signal did not read back.
    #[error(transparent)]
    Format(#[from] crate::control::DocError),
    #[error("{}: cannot create: {message}", path.display())]
    Create { path: std::path::PathBuf, message: String },
    #[error("{}: cannot write: {message}", path.display())]
    Write { path: std::path::PathBuf, message: String },
    /// A joint's KB chain failed, or its KB did not validate.
    #[error("joint {joint}: {source}")]
    Joint { joint: usize, source: super::train::TrainError },
    #[error("joint {joint}: the trained KB is invalid: {source}")]
    InvalidKb { joint: usize, source: crate::fuzzy::engine::InvalidEngine },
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
    pub config: ManipulatorQfiConfig,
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
    ga_config(g_pid, 0).check()?;
    train_config(0).check()?;
    let write = |file: &std::path::Path, text: &str| {
        crate::fuzzy::format::write_atomic(file, text.as_bytes())
            .map_err(|e| DesignError::Write { path: file.to_path_buf(), message: e.to_string() })
    };
    std::fs::create_dir_all(out.join("ts"))
        .map_err(|e| DesignError::Create { path: out.to_path_buf(), message: e.to_string() })?;

    let (situation, criterion) = (&settings.situation, &settings.criterion);
    let situations: Vec<ManipulatorSituation> = std::iter::once(situation).chain(&settings.more).cloned().collect();
    let seeds: Vec<u64> = (1..=settings.noise_seeds).collect();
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
        "situation": situation.name,
        "criterion": criterion.to_string(),
        "noise_seeds": seeds,
        "seed": settings.seed,
    });
    let mut common = common;
    if !settings.more.is_empty() {
        common["situations"] = json!(situations.iter().map(|s| s.name.as_str()).collect::<Vec<_>>());
    }
    super::pid::with_family(&mut common, settings.design_family.as_ref());
    let with = |extra: Value| {
        let mut p = common.clone();
        if let (Some(o), Some(e)) = (p.as_object_mut(), extra.as_object()) {
            o.extend(e.clone());
        }
        p
    };
    let history = |r: &GaResult| -> Vec<[f64; 2]> { r.state.history.iter().map(|g| [g.best, g.mean]).collect() };

    // 1. Per-joint GA-PID.
    let pid = PidTuning::new(
        ManipulatorLoop::default(),
        situations.clone(),
        criterion.clone(),
        seeds.clone(),
        settings.max_gains,
        GAIN_CODING,
    )
    .with_core(settings.core);
    let starts: Vec<Vec<f64>> = model_starts(situation).iter().map(|g| GAIN_CODING.encode(g)).collect();
    let r_pid = run_ga(observer, "arm-pid", "arm GA-PID", &pid, &ga_config(g_pid, 0), &starts)?;
    let pid_gains = pid.gains(&r_pid.best);
    write(
        &out.join("arm-pid.json"),
        &crate::control::manipulator::gains_to_string(
            &pid_gains,
            &settings.core,
            with(json!({
                "method": "GA-tuned fixed-gain PID per joint (qfi sco arm, stage 1)",
                "fitness": r_pid.state.best_fitness,
                "generations": r_pid.state.generation,
                "history": history(&r_pid),
            })),
        ),
    )?;

    // 2. The teaching signals, from the GA-PID in every segment.
    let teach = Teaching::new(
        ManipulatorLoop::default(),
        situations.clone(),
        criterion.clone(),
        seeds.clone(),
        Coding::Time { segments: settings.segments },
        settings.max_gains,
        GAIN_CODING,
    )?
    .with_core(settings.core);
    let r_teach =
        run_ga(observer, "arm-teach", "arm teaching", &teach, &ga_config(g_teach, 1), &[teach.constant(&pid_gains)])?;
    let mut written = Vec::new();
    let about = SignalProvenance {
        design_family: settings.design_family.as_ref(),
        plant: "manipulator",
        start_from: None,
        seed: settings.seed,
        generations: r_teach.state.generation,
        variant_keys: &[],
    };
    for (i, signal) in teach.signals(&r_teach.best, r_teach.state.best_fitness, &about)?.into_iter().enumerate() {
        let path = out.join("ts").join(format!("joint{}.csv", i + 1));
        let csv = signal.to_csv();
        write(&path, &csv)?;
        written.push((path, csv));
    }

    // 3. One KB per joint, each trained on its TS as written (parsed from the file's text, so
    //    that `qfi sco train --signal ts/joint<i>.csv` with these settings rebuilds the same KB, and
    //    the KB's provenance hashes the file's bytes).
    let mut docs = Vec::new();
    let mut chains = Vec::new();
    for (i, (path, csv)) in written.iter().enumerate() {
        let signal = TeachingSignal::parse(csv, path, 10)?;
        let config = train_config(i);
        let stage_control = |stage: &str| control(&format!("arm-joint{}-{stage}", i + 1));
        let mut joint_observer =
            |stage: &str, generations: usize| observer(&format!("joint {} {stage}", i + 1), generations);
        let outcome = super::train::train(
            &signal,
            &config,
            StageControl { control: &stage_control, observer: &mut joint_observer },
        )
        .map_err(|source| DesignError::Joint { joint: i + 1, source })?;
        let Some((mut engine, report)) = outcome else {
            return Err(DesignError::Interrupted { generation: None });
        };
        engine.name = format!("joint{}", i + 1);
        engine.validate().map_err(|source| DesignError::InvalidKb { joint: i + 1, source })?;
        chains.push(json!({"joint": i + 1, "kept_rules": report.kept_rules, "grid_cells": report.grid_cells, "error": report.error_engine}));
        docs.push(document(engine, &report, &signal, &fnv1a64(csv.as_bytes()), &config));
    }
    write(
        &out.join("arm-fc.json"),
        &crate::control::manipulator::fc_to_string(
            &docs,
            &settings.core,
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
    let qfi = QfiTuning::new(
        ManipulatorLoop::default(),
        refs,
        situations.clone(),
        criterion.clone(),
        seeds.clone(),
        None,
        settings.max_lag,
        &DECODINGS,
    )
    .with_core(settings.core);
    let qfi = match settings.anchor {
        Some(max) => qfi.with_anchor(pid_gains.clone(), max),
        None => qfi,
    };
    let r_qfi = run_ga(observer, "arm-qfi", "arm QFI", &qfi, &ga_config(g_qfi, 2), &qfi.starts())?;
    let config = qfi.config(&r_qfi.best);
    let mut extra = json!({});
    if let Some(max) = settings.anchor {
        extra["anchor"] = json!({"to": "arm-pid.json", "max_delta": max});
    }
    let with_anchor = |v: Value| {
        let mut p = with(v);
        if let (Some(o), Some(e)) = (p.as_object_mut(), extra.as_object()) {
            o.extend(e.clone());
        }
        p
    };
    write(
        &out.join("arm-qfi.json"),
        &config.to_file(with_anchor(json!({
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
    ) -> Result<super::GaResult, super::GaError>;
}

impl<F: Fitness> DynFitness for F {
    fn run(
        &self,
        config: &super::GaConfig,
        starts: &[Vec<f64>],
        control: &super::RunControl,
        observer: &mut dyn super::Observer,
    ) -> Result<super::GaResult, super::GaError> {
        super::ga::run(self, config, starts, control, observer)
    }
}
