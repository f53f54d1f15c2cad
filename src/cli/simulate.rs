//! `qfi simulate`: one closed-loop run.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::plant::{DEFAULT_SEED, PlantCommand, dispatch, integrator, load_situation};
use super::{CliError, emit};
use qfi::control::ControllerSpec;
use qfi::sim::plant_name::PlantId;
use qfi::sim::scenario::{Catalogue, SimulateError};

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Plant: cartpole (the paper's equations, default), cartpole-physical, wip (the
    /// inverted-pendulum robot of Benchmarks 2–3) or manipulator (the 7-DoF arm).
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Situation: S0..S4 (cart-pole), R1..R3 (robot), nominal / control-noise /
    /// measurement-noise (manipulator) or a FILE.json [default: S0, R1 for wip, nominal].
    #[arg(long)]
    pub situation: Option<String>,
    /// Manipulator only: the chain (links, masses, lengths, friction, torque limits) from this
    /// JSON file instead of the situation's.
    #[arg(long)]
    pub chain: Option<std::path::PathBuf>,
    /// Controller: `pid:KP,KD,KI`, `pid:GAINS.json`, `fc:KB.json`, `replay:FORCES.csv`,
    /// `schedule:TS.csv`, `qfi:KB1,KB2[:corr][@CONFIG]`, `mean-gains:SPEC`; for the manipulator
    /// `pid:KP,KD,KI`, `pid:ARM-GAINS.json`, `fc:ARM-FC.json`, `qfi:ARM-FC.json@ARM-QFI.json`. A
    /// `pid:` takes the PID core's settings after its gains: `pid:30,5,1,tf=0.02,
    /// anti_windup=conditional` (tf, anti_windup none|conditional|back-calculation, tt,
    /// derivative error|measurement; DESIGN §4.2).
    #[arg(long)]
    pub controller: String,
    /// Override the situation's duration (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override one situation field (repeatable): plant.m=0.2, init.theta0_deg=5, delay=0.01, …
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seed of the disturbance and sensor noise.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Write the per-sample record (t,theta,dtheta,z,dz,u, controller signals) as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Plot θ, z, u and the gains to an .svg or .png file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Integrator: rk4 (fixed 1-ms steps, the default) or rk45 (adaptive, rtol 1e-9).
    #[arg(long, default_value = "rk4")]
    pub integrator: String,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SimulateArgs) -> Result<(), CliError> {
    let (plant, chain) = (a.plant.clone(), a.chain.clone());
    dispatch(&plant, chain.as_deref(), a)
}

impl PlantCommand for SimulateArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let a = self;
        let name = a.situation.clone().unwrap_or_else(|| plant.default_situation());
        let s = load_situation(plant, &scenario, "--situation", &name, &a.set, a.duration)?;
        let spec = ControllerSpec::load(&a.controller, S::drives(&s))?;
        if let Some(p) = &a.plot {
            super::plot::check_extension(p)?;
        }
        let record = a.out.is_some() || a.plot.is_some();
        let integrator = integrator(&a.integrator)?;
        let out = scenario.simulate(&s, &spec, a.seed, record, integrator).map_err(|e| match e {
            SimulateError::OnlyRk4(_) => CliError::bad(format!("--integrator: {e}")),
            SimulateError::Controller(e) => CliError::bad(e),
        })?;
        if let (Some(path), Some(trace)) = (&a.out, &out.trace) {
            emit(Some(path), &trace.to_csv())?;
        }
        let (situation, label) = (S::situation_name(&s), spec.label());
        if let (Some(path), Some(trace)) = (&a.plot, &out.trace) {
            let title = format!("{} · {situation} · {label} · seed {}", a.plant, a.seed);
            S::plot_run(path, &title, &s, &label, trace).map_err(CliError::failed)?;
        }
        let m = &out.metrics;
        if a.json {
            let v = json!({
                "plant": a.plant,
                "situation": situation,
                "controller": label,
                "seed": a.seed,
                "integrator": a.integrator,
                "metrics": m,
            });
            emit(None, &format!("{v}\n"))
        } else {
            emit(None, &S::summary(&format!("{} / {situation} / {label} / seed {}", a.plant, a.seed), &s, m))
        }
    }
}
