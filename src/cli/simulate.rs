//! `qfi simulate`: one closed-loop run.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::{CliError, emit};
use qfi::control::{ControllerSpec, Drives};
use qfi::plant::CartPoleModel;
use qfi::sim::{IntegratorKind, PlantName, Situation};

/// The default seed of every random routine (recorded in every output).
pub const DEFAULT_SEED: u64 = 1;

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
    /// `schedule:TS.csv`, `qfi:KB1,KB2[:corr][@CONFIG]`; for the manipulator `pid:KP,KD,KI`,
    /// `pid:ARM-GAINS.json`, `fc:ARM-FC.json`, `qfi:ARM-FC.json@ARM-QFI.json`.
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

/// Parses `--plant`.
pub fn plant_name(name: &str) -> Result<PlantName, CliError> {
    name.parse().map_err(|e| CliError::bad(format!("--plant: {e}")))
}

/// Parses `--plant` for a command of the cart-pole's loop (the cart-pole in either form, or
/// the wheeled robot, whose situations carry their own plant): its model.
pub fn plant_model(name: &str) -> Result<(PlantName, CartPoleModel), CliError> {
    let plant = plant_name(name)?;
    let model = plant.model().ok_or_else(|| {
        CliError::bad(format!("--plant {plant}: not for this command (expected cartpole, cartpole-physical or wip)"))
    })?;
    Ok((plant, model))
}

/// Refuses a situation made for another plant than `--plant`.
pub fn check_plant(plant: PlantName, s: &Situation) -> Result<(), CliError> {
    if s.plant.kind() == plant.situation_kind() {
        return Ok(());
    }
    Err(CliError::bad(format!(
        "--situation {}: a situation of the {} plant, not of --plant {plant} (its situations: {}, or a file)",
        s.name,
        s.plant.kind(),
        plant.presets().join(", ")
    )))
}

/// Parses `--integrator`.
pub fn integrator(name: &str) -> Result<IntegratorKind, CliError> {
    name.parse().map_err(|e| CliError::bad(format!("--integrator: {e}")))
}

/// The situation with `--set` overrides (and a duration) applied.
pub fn situation(name: &str, sets: &[String], duration: Option<f64>) -> Result<Situation, CliError> {
    let mut s = Situation::load(name).map_err(|e| CliError::bad(format!("--situation: {e}")))?;
    if let Some(d) = duration {
        s.set(&format!("duration={d}")).map_err(|e| CliError::bad(e.flagged("--set")))?;
    }
    for kv in sets {
        s.set(kv).map_err(|e| CliError::bad(e.flagged("--set")))?;
    }
    Ok(s)
}

pub fn run(a: SimulateArgs) -> Result<(), CliError> {
    if plant_name(&a.plant)? == PlantName::Manipulator {
        return run_arm(a);
    }
    if a.chain.is_some() {
        return Err(CliError::bad("--chain: only for --plant manipulator"));
    }
    let (plant, model) = plant_model(&a.plant)?;
    let name = a.situation.clone().unwrap_or_else(|| plant.default_situation().into());
    let s = situation(&name, &a.set, a.duration)?;
    check_plant(plant, &s)?;
    let spec = ControllerSpec::load(&a.controller, Drives::Loop)?;
    if let Some(p) = &a.plot {
        super::plot::check_extension(p)?;
    }
    let record = a.out.is_some() || a.plot.is_some();
    let integrator = integrator(&a.integrator)?;
    let out = qfi::sim::simulate_spec_with(&s, model, &spec, a.seed, record, integrator).map_err(CliError::bad)?;
    if let (Some(path), Some(trace)) = (&a.out, &out.trace) {
        emit(Some(path), &trace.to_csv())?;
    }
    if let (Some(path), Some(trace)) = (&a.plot, &out.trace) {
        let title = format!("{} · {} · {} · seed {}", a.plant, s.name, spec.label(), a.seed);
        super::plot::run_plot(path, &title, trace).map_err(CliError::failed)?;
    }
    let m = &out.metrics;
    if a.json {
        let v = json!({
            "plant": a.plant,
            "situation": s.name,
            "controller": spec.label(),
            "seed": a.seed,
            "integrator": a.integrator,
            "metrics": m,
        });
        emit(None, &format!("{v}\n"))
    } else {
        let status = match m.failure {
            Some(f) => format!(
                "FAILED ({}) at t = {:.3} s; metrics cover the run up to then",
                serde_json::to_value(f).unwrap_or_default().as_str().unwrap_or("?"),
                m.t_end
            ),
            None => format!("ran {:.3} s{}", m.t_end, if m.settled { ", settled" } else { ", not settled" }),
        };
        emit(
            None,
            &format!(
                "{} / {} / {} / seed {}: {status}\n  ISE {:.6} rad²·s  IAE {:.6} rad·s  ISE(θ̇) {:.6}  IAE(θ̇) {:.6}\n  max |θ| {:.3}°  final |θ| {:.3}°  effort {:.4} {}  entropy plant {:.6}  controller {:.6}\n",
                a.plant,
                s.name,
                spec.label(),
                a.seed,
                m.ise,
                m.iae,
                m.ise_dtheta,
                m.iae_dtheta,
                m.max_abs_theta_deg,
                m.final_abs_theta_deg,
                m.control_effort,
                s.plant.effort_unit(),
                m.entropy_plant,
                m.entropy_controller
            ),
        )
    }
}

/// `--plant manipulator`: the 7-link arm under one controller per joint.
fn run_arm(a: SimulateArgs) -> Result<(), CliError> {
    use qfi::sim::arm::ArmSituation;
    if !a.set.is_empty() || integrator(&a.integrator)? != IntegratorKind::Rk4 {
        return Err(CliError::bad("--plant manipulator: --set and --integrator are not available for the arm"));
    }
    let name = a.situation.clone().unwrap_or_else(|| PlantName::Manipulator.default_situation().into());
    let mut s = ArmSituation::load(&name).map_err(|e| CliError::bad(format!("--situation: {e}")))?;
    if let Some(c) = &a.chain {
        s.use_chain(c).map_err(|e| CliError::bad(format!("--chain: {e}")))?;
    }
    if let Some(d) = a.duration {
        s.duration = d;
        s.check().map_err(|e| CliError::bad(format!("--duration: {e}")))?;
    }
    if let Some(p) = &a.plot {
        super::plot::check_extension(p)?;
    }
    let spec = ControllerSpec::load(&a.controller, Drives::Chain(s.arm.links.len()))?;
    let out = qfi::sim::arm::simulate_arm_spec(&s, &spec, a.seed, a.out.is_some() || a.plot.is_some())
        .map_err(CliError::bad)?;
    if let (Some(path), Some(trace)) = (&a.out, &out.trace) {
        emit(Some(path), &trace.to_csv())?;
    }
    if let (Some(path), Some(trace)) = (&a.plot, &out.trace) {
        let title = format!("manipulator · {} · {} · seed {}", s.name, spec.label(), a.seed);
        qfi::sim::plot::arm_figure(path, &title, &s, &[(spec.label().to_string(), trace)]).map_err(CliError::failed)?;
    }
    let m = &out.metrics;
    if a.json {
        let v = json!({
            "plant": "manipulator",
            "situation": s.name,
            "controller": spec.label(),
            "seed": a.seed,
            "metrics": m,
        });
        emit(None, &format!("{v}\n"))
    } else {
        emit(
            None,
            &format!(
                "manipulator / {} / {} / seed {}: {}\n  position error {:.4} m  joint ISE {:.5} rad²·s  overshoot {:.1} %  settling {:.3} s  effort {:.1} N²·m²·s\n",
                s.name,
                spec.label(),
                a.seed,
                if m.failed {
                    format!("FAILED (diverged) at t = {:.3} s", m.t_end)
                } else {
                    format!("ran {:.3} s", m.t_end)
                },
                m.position_error_m,
                m.joint_ise,
                100.0 * m.overshoot,
                m.settling_time_s,
                m.control_effort
            ),
        )
    }
}
