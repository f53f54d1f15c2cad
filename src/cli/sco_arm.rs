//! `qfi sco arm`: the manipulator's whole design in one command (DESIGN §10): per-joint GA-PID,
//! the per-joint teaching signals, the seven KBs, the QFI gate over neighbouring links — all
//! on the design situation (nominal), each GA checkpointed.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::{Value, json};

use super::runs::{design_only, interrupt_flag, interrupted};
use super::{CliError, emit};
use qfi::control::arm::{fc_to_string, gains_to_string};
use qfi::fuzzy::Engine;
use qfi::sco::Criterion;
use qfi::sco::arm::{ArmDesign, ArmQfiTuning, ArmTeaching, GAIN_CODING, pid_tuning};
use qfi::sco::ga;

use super::progress::Progress;
use qfi::sco::train::{StageControl, TrainConfig, document, fnv1a64};
use qfi::sco::{Fitness, GaConfig, GaResult, RunControl, StopReason};
use qfi::sim::arm::{ArmMetrics, ArmSituation};

#[derive(Debug, Args)]
pub struct ArmArgs {
    /// Write arm-pid.json, arm-fc.json, arm-qfi.json and `ts/joint<i>.csv` into this directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Design situation (a file whose role is not `contingency`, or `nominal`).
    #[arg(long, default_value = "nominal")]
    pub situation: String,
    /// The chain from this JSON file instead of the situation's.
    #[arg(long)]
    pub chain: Option<PathBuf>,
    /// Criterion to minimise: a sum of position_error_m, joint_ise, overshoot, settling_time_s,
    /// control_effort with optional weights.
    #[arg(long, default_value = "joint_ise+position_error_m+0.1*settling_time_s+1e-7*control_effort")]
    pub criterion: String,
    /// Noise seeds each candidate is judged on (the nominal situation has no noise: 1 suffices).
    #[arg(long, default_value_t = 1)]
    pub noise_seeds: u64,
    /// Upper bounds of every joint's kp, kd, ki (the GAs search four decades below them, on a
    /// log scale).
    #[arg(long, value_delimiter = ',', default_value = "10000,3000,3000")]
    pub max_gains: Vec<f64>,
    /// Time segments of the teaching schedule.
    #[arg(long, default_value_t = 4)]
    pub segments: usize,
    /// Generations of the GA-PID, teaching and QFI GAs.
    #[arg(long, value_delimiter = ',', default_value = "40,30,20")]
    pub generations: Vec<usize>,
    /// Population of those GAs.
    #[arg(long, default_value_t = 32)]
    pub population: usize,
    /// Generations of GA1, GA2, GA3 of each joint's KB chain.
    #[arg(long, value_delimiter = ',', default_value = "25,40,40")]
    pub stage_generations: Vec<usize>,
    /// Largest Δt of temporal correlations, in control samples.
    #[arg(long, default_value_t = 20)]
    pub max_lag: i64,
    #[arg(long, default_value_t = super::simulate::DEFAULT_SEED)]
    pub seed: u64,
    /// Checkpoint directory (one file per GA); the same command resumes.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Let the design see a test-only situation (for experiments; never for shipped results).
    #[arg(long)]
    pub allow_test_situation: bool,
    #[arg(long)]
    pub quiet: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ArmArgs) -> Result<(), CliError> {
    let started = Instant::now();
    let mut situation = ArmSituation::load(&a.situation).map_err(|e| CliError::bad(format!("--situation: {e}")))?;
    if let Some(c) = &a.chain {
        situation.use_chain(c).map_err(|e| CliError::bad(format!("--chain: {e}")))?;
    }
    design_only("--situation", &situation.name, &situation.role, Some(a.allow_test_situation))?;
    let criterion: Criterion<ArmMetrics> = a.criterion.parse().map_err(CliError::bad)?;
    let max: [f64; 3] = match a.max_gains.as_slice() {
        [p, d, i] if [p, d, i].iter().all(|v| v.is_finite() && **v > 0.0) => [*p, *d, *i],
        _ => return Err(CliError::bad("--max-gains: expected three positive numbers KP,KD,KI")),
    };
    let [g_pid, g_teach, g_qfi] = match a.generations.as_slice() {
        [x, y, z] => [*x, *y, *z],
        _ => return Err(CliError::bad("--generations: expected three numbers PID,TEACH,QFI")),
    };
    let stage_generations: [usize; 3] = match a.stage_generations.as_slice() {
        [x, y, z] => [*x, *y, *z],
        _ => return Err(CliError::bad("--stage-generations: expected three numbers G1,G2,G3")),
    };
    if a.noise_seeds == 0 || a.max_lag < 1 {
        return Err(CliError::bad("--noise-seeds and --max-lag: expected at least 1"));
    }
    if a.segments == 0 || a.segments > situation.samples() {
        return Err(CliError::bad(format!("--segments: expected 1..={}", situation.samples())));
    }
    let ga_config = |generations: usize, k: u64| GaConfig {
        population: a.population,
        generations,
        seed: a.seed.wrapping_add(k),
        elitism: 2.min(a.population.saturating_sub(1)),
        ..GaConfig::default()
    };
    let train_config = |joint: usize| TrainConfig {
        generations: stage_generations,
        ga: GaConfig {
            population: 30,
            seed: a.seed.wrapping_add(100 + 10 * joint as u64),
            elitism: 2,
            ..GaConfig::default()
        },
        ..TrainConfig::default()
    };
    ga_config(g_pid, 0).check(&[qfi::sco::Gene::Real { lo: 0.0, hi: 1.0 }]).map_err(CliError::bad)?;
    train_config(0).check().map_err(CliError::bad)?;
    std::fs::create_dir_all(a.out.join("ts"))
        .map_err(|e| CliError::failed(format!("{}: cannot create: {e}", a.out.display())))?;

    let design =
        ArmDesign { situation: situation.clone(), criterion: criterion.clone(), seeds: (1..=a.noise_seeds).collect() };
    let n = design.joints();
    let interrupt = interrupt_flag();
    let control = |name: &str| RunControl {
        checkpoint: a.checkpoint.as_ref().map(|d| d.join(format!("{name}.json"))),
        interrupt: Some(interrupt.clone()),
        stop_after: None,
    };
    let quiet = a.quiet || a.json;
    let run_ga = |name: &str, label: &str, problem: &dyn ProblemRef, config: &GaConfig, starts: &[Vec<f64>]| {
        let mut progress = Progress::new(label, config.generations, quiet, None).map_err(CliError::bad)?;
        let r = problem.run(config, starts, &control(name), &mut progress)?;
        if r.reason == StopReason::Interrupted {
            return Err(interrupted(Some(r.state.generation), &a.checkpoint));
        }
        Ok(r)
    };
    let common = json!({
        "tool": format!("qfi {}", env!("CARGO_PKG_VERSION")),
        "plant": "manipulator",
        "situation": situation.name,
        "criterion": criterion.to_string(),
        "noise_seeds": design.seeds,
        "seed": a.seed,
    });
    let with = |extra: Value| {
        let mut p = common.clone();
        if let (Some(o), Some(e)) = (p.as_object_mut(), extra.as_object()) {
            o.extend(e.clone());
        }
        p
    };

    // 1. Per-joint GA-PID.
    let pid = pid_tuning(&design, max);
    let starts: Vec<Vec<f64>> = design.model_starts().iter().map(|g| GAIN_CODING.encode(g)).collect();
    let r_pid = run_ga("arm-pid", "arm GA-PID", &pid, &ga_config(g_pid, 0), &starts)?;
    let pid_gains = pid.gains(&r_pid.best);
    emit(
        Some(&a.out.join("arm-pid.json")),
        &gains_to_string(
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
    let teach = ArmTeaching::new(design.clone(), a.segments, max);
    let r_teach = run_ga("arm-teach", "arm teaching", &teach, &ga_config(g_teach, 1), &[teach.constant(&pid_gains)])?;
    let signals = teach.signals(&r_teach.best, r_teach.state.best_fitness);
    let mut ts_paths = Vec::new();
    for (i, ts) in signals.iter().enumerate() {
        let mut ts = ts.clone();
        ts.meta.push(("seed".into(), a.seed.to_string()));
        let path = a.out.join("ts").join(format!("joint{}.csv", i + 1));
        let csv = ts.to_csv();
        emit(Some(&path), &csv)?;
        ts_paths.push((path, csv));
    }

    // 3. One KB per joint, each trained on its TS as written (parsed from the file's text, so
    //    that `qfi sco train --ts ts/joint<i>.csv` with these settings rebuilds the same KB, and
    //    the KB's provenance hashes the file's bytes).
    let mut docs = Vec::new();
    let mut chains = Vec::new();
    for (i, (path, csv)) in ts_paths.iter().enumerate() {
        let ts = qfi::control::TeachingSignal::parse(csv, path, 10)?;
        let hash = &fnv1a64(csv.as_bytes());
        let config = train_config(i);
        let stage_control = |stage: &str| control(&format!("arm-joint{}-{stage}", i + 1));
        let mut observer = |stage: &str, generations: usize| -> Box<dyn qfi::sco::Observer> {
            match Progress::new(&format!("joint {} {stage}", i + 1), generations, quiet, None) {
                Ok(p) => Box::new(p),
                Err(_) => Box::new(ga::Silent),
            }
        };
        let outcome =
            qfi::sco::train::train(&ts, &config, StageControl { control: &stage_control, observer: &mut observer })
                .map_err(|e| CliError::failed(format!("joint {}: {e}", i + 1)))?;
        let Some((mut engine, report)) = outcome else {
            return Err(interrupted(None, &a.checkpoint));
        };
        engine.name = format!("joint{}", i + 1);
        engine.validate().map_err(|e| CliError::failed(format!("joint {}: the trained KB is invalid: {e}", i + 1)))?;
        chains.push(json!({"joint": i + 1, "kept_rules": report.kept_rules, "grid_cells": report.grid_cells, "error": report.error_engine}));
        docs.push(document(engine, &report, &ts, hash, &config));
    }
    emit(
        Some(&a.out.join("arm-fc.json")),
        &fc_to_string(
            &docs,
            with(json!({
                "method": "SCO per joint: GA teaching schedule from the GA-PID, then GA1, rule rating, GA2, GA3, BP (qfi sco arm, stages 2-3)",
                "segments": a.segments,
                "teaching_fitness": r_teach.state.best_fitness,
                "teaching_history": history(&r_teach),
                "joints": chains,
            })),
        ),
    )?;

    // 4. The QFI gate over neighbouring links.
    let kbs: Vec<Engine> = docs.into_iter().map(|d| d.engine).collect();
    let refs: Vec<&Engine> = kbs.iter().collect();
    let qfi = ArmQfiTuning::new(design.clone(), refs, a.max_lag);
    let r_qfi = run_ga("arm-qfi", "arm QFI", &qfi, &ga_config(g_qfi, 2), &qfi.starts())?;
    let config = qfi.config(&r_qfi.best);
    emit(
        Some(&a.out.join("arm-qfi.json")),
        &config.to_file(with(json!({
            "method": "GA over the QFI gate settings of every link: encoding, correlation, dt, decoding, Q multipliers (qfi sco arm, stage 4)",
            "fitness": r_qfi.state.best_fitness,
            "multipliers": &r_qfi.best[4..7],
            "generations": r_qfi.state.generation,
            "history": history(&r_qfi),
        }))),
    )?;

    let summary = json!({
        "out": a.out.display().to_string(),
        "seed": a.seed,
        "fitness": {"pid": r_pid.state.best_fitness, "teach": r_teach.state.best_fitness, "qfi": r_qfi.state.best_fitness},
        "pid": pid_gains,
        "joints": chains,
        "qfi": {"correlation": config.links[0].correlation, "decoding": config.links[0].decoding, "encoding": config.links[0].encoding, "dt": config.links[0].dt, "multipliers": &r_qfi.best[4..7]},
        "seconds": started.elapsed().as_secs_f64(),
    });
    if a.json {
        return emit(None, &format!("{summary}\n"));
    }
    let path = |f: &str| a.out.join(f).display().to_string();
    emit(
        None,
        &format!(
            "manipulator design on {} / {} (seed {}), {:.0} s:\n  GA-PID per joint   fitness {:.6e} → {}\n  teaching schedule  fitness {:.6e} → {}\n  {n} KBs ({} rules) → {}\n  QFI {:?}/{:?}/{:?}, Q × {:.3?}  fitness {:.6e} → {}\n",
            situation.name,
            criterion,
            a.seed,
            started.elapsed().as_secs_f64(),
            r_pid.state.best_fitness,
            path("arm-pid.json"),
            r_teach.state.best_fitness,
            path("ts"),
            chains.iter().map(|c| c["kept_rules"].to_string()).collect::<Vec<_>>().join("/"),
            path("arm-fc.json"),
            config.links[0].encoding,
            config.links[0].correlation,
            config.links[0].decoding,
            &r_qfi.best[4..7],
            r_qfi.state.best_fitness,
            path("arm-qfi.json"),
        ),
    )
}

fn history(r: &GaResult) -> Vec<[f64; 2]> {
    r.state.history.iter().map(|g| [g.best, g.mean]).collect()
}

/// The GA over any of the arm's problems, behind one object-safe call.
trait ProblemRef {
    fn run(
        &self,
        config: &GaConfig,
        starts: &[Vec<f64>],
        control: &RunControl,
        observer: &mut dyn qfi::sco::Observer,
    ) -> Result<GaResult, CliError>;
}

impl<F: Fitness> ProblemRef for F {
    fn run(
        &self,
        config: &GaConfig,
        starts: &[Vec<f64>],
        control: &RunControl,
        observer: &mut dyn qfi::sco::Observer,
    ) -> Result<GaResult, CliError> {
        config.check(self.genes()).map_err(CliError::bad)?;
        ga::run(self, config, starts, control, observer).map_err(CliError::bad)
    }
}
