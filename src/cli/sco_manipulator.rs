//! `qfi sco arm`: the manipulator's whole design in one command (DESIGN §10): per-joint GA-PID,
//! the per-joint teaching signals, the seven KBs, the QFI gate over neighbouring links — all
//! on the design situation (nominal), each GA checkpointed.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::progress::Progress;
use super::runs::{design_only, interrupt_flag, interrupted};
use super::{CliError, emit};
use qfi::sco::manipulator::{DesignError, DesignOutcome, DesignSettings, design};
use qfi::sco::train::StageControl;
use qfi::sco::{Criterion, RunControl, ga};
use qfi::sim::manipulator::{ManipulatorLoop, ManipulatorMetrics, ManipulatorSituation};

#[derive(Debug, Args)]
pub struct ManipulatorArgs {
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
    #[arg(long, default_value = qfi::sco::manipulator::DEFAULT_CRITERION)]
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
    #[arg(long, default_value_t = super::plant::DEFAULT_SEED)]
    pub seed: u64,
    /// Checkpoint directory (one file per GA); the same command resumes.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Let the design see a test-only situation (for experiments; never for shipped results).
    #[arg(long)]
    pub allow_test_situation: bool,
    /// Design on a family's first --count draws beside --situation (a `qfi-family` file of
    /// the manipulator stating "role": "design"; a test family is refused), recorded in every
    /// file's provenance.
    #[arg(long, value_name = "FAMILY.json")]
    pub design_family: Option<PathBuf>,
    /// With --design-family: how many of its draws (the first N) [default: 20].
    #[arg(long, requires = "design_family")]
    pub count: Option<usize>,
    /// Every joint's PID core in every stage, written into the files (DESIGN §4.2): KEY=VALUE,…
    /// of tf (s; default the situation's derivative_filter), anti_windup (none, conditional or
    /// back-calculation), tt (s) and derivative (error or measurement).
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',')]
    pub pid: Vec<String>,
    /// Hold each link's fused gains near its joint's GA-PID of stage 1, within a band δ the
    /// QFI GA chooses in [0, D] per gain (qfi's anchor; δ = 0 is that PID, and the GA starts
    /// from it too).
    #[arg(long, value_name = "D")]
    pub anchor_delta_max: Option<f64>,
    #[arg(long)]
    pub quiet: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ManipulatorArgs) -> Result<(), CliError> {
    let mut situation =
        ManipulatorSituation::load(&a.situation).map_err(|e| CliError::bad(format!("--situation: {e}")))?;
    if let Some(c) = &a.chain {
        situation.use_chain(c).map_err(|e| CliError::bad(format!("--chain: {e}")))?;
    }
    design_only("--situation", &situation.name, situation.role, Some(a.allow_test_situation))?;
    let criterion: Criterion<ManipulatorMetrics> = a.criterion.parse().map_err(CliError::bad)?;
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
    let (more, design_family) = match &a.design_family {
        None => (Vec::new(), None),
        Some(path) => {
            let scenario = match &a.chain {
                Some(c) => ManipulatorLoop::with_chain(c).map_err(|e| CliError::bad(format!("--chain: {e}")))?,
                None => ManipulatorLoop::default(),
            };
            let plant = qfi::sim::plant_name::PlantId::from(qfi::sim::PlantName::Manipulator);
            let (drawn, family) = super::sco::design_draws(&plant, &scenario, path, a.count)?;
            (drawn, Some(family))
        }
    };
    if let Some(s) = more.iter().find(|s| s.ts != situation.ts || s.target_q.len() != situation.target_q.len()) {
        return Err(CliError::bad(format!(
            "--design-family: {} has another sample period or chain than {}; one design has one",
            s.name, situation.name
        )));
    }
    let settings = DesignSettings {
        situation: situation.clone(),
        more,
        design_family,
        criterion: criterion.clone(),
        noise_seeds: a.noise_seeds,
        max_gains: max,
        segments: a.segments,
        generations: [g_pid, g_teach, g_qfi],
        population: a.population,
        stage_generations,
        max_lag: a.max_lag,
        seed: a.seed,
        core: super::sco::core_over(Default::default(), &a.pid)?,
        anchor: match a.anchor_delta_max {
            Some(d) if !(d.is_finite() && (0.0..=qfi::gate::MAX_ANCHOR_DELTA).contains(&d)) => {
                return Err(CliError::bad(format!(
                    "--anchor-delta-max: expected a fraction in [0, {}], found {d}",
                    qfi::gate::MAX_ANCHOR_DELTA
                )));
            }
            d => d,
        },
    };
    let interrupt = interrupt_flag();
    let control = |name: &str| RunControl {
        checkpoint: a.checkpoint.as_ref().map(|d| d.join(format!("{name}.json"))),
        interrupt: Some(interrupt.clone()),
        stop_after: None,
    };
    let quiet = a.quiet || a.json;
    let mut observer = |label: &str, generations: usize| -> Box<dyn qfi::sco::Observer> {
        match Progress::new(label, generations, quiet, None) {
            Ok(p) => Box::new(p),
            Err(_) => Box::new(ga::Silent),
        }
    };
    let outcome = design(&settings, &a.out, StageControl { control: &control, observer: &mut observer }).map_err(
        |e| match e {
            e @ (DesignError::Ga(_) | DesignError::Train(_) | DesignError::Coding(_) | DesignError::Signal(_)) => {
                CliError::bad(e)
            }
            DesignError::Format(f) => CliError::from(f),
            DesignError::Interrupted { generation } => interrupted(generation, &a.checkpoint),
            e @ (DesignError::Create { .. }
            | DesignError::Write { .. }
            | DesignError::Joint { .. }
            | DesignError::InvalidKb { .. }) => CliError::failed(e),
        },
    )?;
    let DesignOutcome { pid: r_pid, teach: r_teach, qfi: r_qfi, pid_gains, chains, config } = outcome;
    let n = chains.len();
    let summary = json!({
        "out": a.out.display().to_string(),
        "seed": a.seed,
        "fitness": {"pid": r_pid.state.best_fitness, "teach": r_teach.state.best_fitness, "qfi": r_qfi.state.best_fitness},
        "pid": pid_gains,
        "joints": chains,
        "qfi": {"correlation": config.links[0].correlation, "decoding": config.links[0].decoding, "encoding": config.links[0].encoding, "dt": config.links[0].dt, "multipliers": &r_qfi.best[4..7]},
    });
    if a.json {
        return emit(None, &format!("{summary}\n"));
    }
    let path = |f: &str| a.out.join(f).display().to_string();
    emit(
        None,
        &format!(
            "manipulator design on {} / {} (seed {}):\n  GA-PID per joint   fitness {:.6e} → {}\n  teaching schedule  fitness {:.6e} → {}\n  {n} KBs ({} rules) → {}\n  QFI {:?}/{:?}/{:?}, Q × {:.3?}  fitness {:.6e} → {}\n",
            situation.name,
            criterion,
            a.seed,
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
