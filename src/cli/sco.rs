//! `qfi sco …`: the soft computing optimizer's commands.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, Subcommand};
use serde_json::json;

use super::{CliError, emit};
use crate::sco::ga::{self, Progress};
use crate::sco::pid::PidTuning;
use crate::sco::{Criterion, GaConfig, RunControl, StopReason};

#[derive(Debug, Subcommand)]
pub enum ScoCommand {
    /// The GA-tuned fixed-gain PID baseline for a design situation and criterion.
    Pid(PidArgs),
}

/// GA settings shared by the SCO commands.
#[derive(Debug, Args)]
pub struct GaArgs {
    /// Population size.
    #[arg(long, default_value_t = 40)]
    pub population: usize,
    /// Generations.
    #[arg(long, default_value_t = 40)]
    pub generations: usize,
    /// Stop after this many generations without improvement.
    #[arg(long)]
    pub stall: Option<usize>,
    /// Stop after this many seconds (checked between generations).
    #[arg(long)]
    pub time_budget: Option<f64>,
    /// Seed of the GA (noise seeds are listed separately).
    #[arg(long, default_value_t = super::simulate::DEFAULT_SEED)]
    pub seed: u64,
    /// Checkpoint directory: the run resumes from it and saves to it after every generation.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Append each generation (best, mean fitness) to this CSV.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl GaArgs {
    fn config(&self) -> Result<GaConfig, CliError> {
        if let Some(t) = self.time_budget
            && !(t.is_finite() && t > 0.0)
        {
            return Err(CliError::bad("--time-budget: expected a positive number of seconds"));
        }
        Ok(GaConfig {
            population: self.population,
            generations: self.generations,
            stall: self.stall,
            time_budget: self.time_budget.map(std::time::Duration::from_secs_f64),
            seed: self.seed,
            elitism: 2.min(self.population.saturating_sub(1)),
            ..GaConfig::default()
        })
    }

    fn control(&self, name: &str) -> RunControl {
        let interrupt = Arc::new(AtomicBool::new(false));
        let flag = interrupt.clone();
        // A second Ctrl-C kills as usual; the first stops after the current generation.
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        RunControl {
            checkpoint: self.checkpoint.as_ref().map(|d| d.join(format!("{name}.json"))),
            interrupt: Some(interrupt),
            stop_after: None,
        }
    }
}

#[derive(Debug, Args)]
pub struct PidArgs {
    /// Plant: cartpole or cartpole-physical.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Design situation (S1 or S2, or a file whose role is not `contingency`).
    #[arg(long, default_value = "S1")]
    pub situation: String,
    /// Criterion to minimise: a sum of ise, iae, ise_dtheta, iae_dtheta, control_effort,
    /// entropy_plant, entropy_controller, with optional weights (`ise+0.01*control_effort`).
    #[arg(long, default_value = "ise")]
    pub criterion: String,
    /// Noise seeds each candidate is judged on.
    #[arg(long, default_value_t = 3)]
    pub noise_seeds: u64,
    /// Upper bounds of kp, kd, ki.
    #[arg(long, value_delimiter = ',', default_value = "500,100,100")]
    pub max_gains: Vec<f64>,
    /// Override situation fields (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Let a design step see a test-only situation (for experiments; never for shipped results).
    #[arg(long)]
    pub allow_test_situation: bool,
    #[command(flatten)]
    pub ga: GaArgs,
    /// Write the gains file here (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: ScoCommand) -> Result<(), CliError> {
    match cmd {
        ScoCommand::Pid(a) => pid(a),
    }
}

fn pid(a: PidArgs) -> Result<(), CliError> {
    let model = super::simulate::plant_model(&a.plant)?;
    let situation = super::simulate::situation(&a.situation, &a.set, None)?;
    if situation.role == "contingency" && !a.allow_test_situation {
        return Err(CliError::bad(format!(
            "--situation {}: a test-only (contingency) situation; design steps may not see it (--allow-test-situation overrides, for experiments only)",
            situation.name
        )));
    }
    let criterion: Criterion = a.criterion.parse().map_err(CliError::bad)?;
    let max: [f64; 3] = match a.max_gains.as_slice() {
        [p, d, i] if [p, d, i].iter().all(|v| v.is_finite() && **v > 0.0) => [*p, *d, *i],
        _ => return Err(CliError::bad("--max-gains: expected three positive numbers KP,KD,KI")),
    };
    if a.noise_seeds == 0 {
        return Err(CliError::bad("--noise-seeds: expected at least 1"));
    }
    let config = a.ga.config()?;
    let noise: Vec<u64> = (1..=a.noise_seeds).collect();
    let problem = PidTuning::new(situation.clone(), model, criterion.clone(), noise.clone(), max);
    config.check(&problem.genes).map_err(CliError::bad)?;
    let control = a.ga.control("sco-pid");
    let mut progress = Progress::new("sco pid", config.generations, a.ga.quiet || a.json, a.ga.log.as_deref())
        .map_err(CliError::bad)?;
    let result = ga::run(&problem, &config, &[], &control, &mut progress).map_err(CliError::bad)?;
    let (kp, kd, ki) = (result.best[0], result.best[1], result.best[2]);
    let doc = json!({
        "format": "qfi-gains",
        "version": 1,
        "kp": kp,
        "kd": kd,
        "ki": ki,
        "provenance": {
            "tool": format!("qfi {}", env!("CARGO_PKG_VERSION")),
            "method": "GA-tuned fixed-gain PID (qfi sco pid)",
            "plant": a.plant,
            "situation": situation.name,
            "criterion": criterion.to_string(),
            "noise_seeds": noise,
            "seed": config.seed,
            "fitness": result.state.best_fitness,
            "stop": result.reason,
            "generations": result.state.generation,
            "evaluations": result.state.evaluations,
            "ga": config,
            "history": result.state.history.iter().map(|g| json!([g.generation, g.best, g.mean])).collect::<Vec<_>>(),
        }
    });
    if result.reason == StopReason::Interrupted {
        return Err(CliError::failed(format!(
            "interrupted after generation {}; {}",
            result.state.generation,
            match &a.ga.checkpoint {
                Some(d) => format!("run the same command to resume from {}", d.display()),
                None => "nothing was written (use --checkpoint DIR to make runs resumable)".into(),
            }
        )));
    }
    if let Some(out) = &a.out {
        emit(Some(out), &(serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"))?;
    }
    if a.json {
        emit(None, &format!("{doc}\n"))
    } else {
        emit(
            None,
            &format!(
                "GA-PID on {} / {} / {}: kp {kp:.4} kd {kd:.4} ki {ki:.4}, fitness {:.6e} ({:?} after {} generations, {} evaluations, seed {})\n",
                a.plant,
                situation.name,
                criterion,
                result.state.best_fitness,
                result.reason,
                result.state.generation,
                result.state.evaluations,
                config.seed
            ),
        )
    }
}
