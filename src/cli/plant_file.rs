//! `qfi plant show|check FILE`: a plant defined in a file, printed, or checked with every
//! problem reported at once.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde_json::json;

use super::CliError;
use qfi::sim::file_plant::FileLoop;

#[derive(Debug, Subcommand)]
pub enum PlantCommand {
    /// Print a plant file: parameters, states, input, definitions, equations, output,
    /// failure, entropy terms, situations, and what one derivative costs compiled.
    Show(PlantArgs),
    /// Check a plant file: every problem with its line and field, or a summary when there is
    /// none (exit 2 on problems).
    Check(PlantArgs),
}

#[derive(Debug, Clone, Args)]
pub struct PlantArgs {
    /// The plant file (`qfi-plant`, version 1), or an FMU (`NAME.fmu[:me|:cs|:cs-sample]`)
    /// with the mapping it carries or the one qfi makes for it.
    pub file: PathBuf,
    /// JSON instead of text (`show` only).
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: PlantCommand) -> Result<(), CliError> {
    let (a, show) = match cmd {
        PlantCommand::Show(a) => (a, true),
        PlantCommand::Check(a) => (a, false),
    };
    let name = a.file.to_string_lossy();
    let plant = match qfi::sim::plant_name::fmu_plant(&name) {
        Some((path, kind, step)) => FileLoop::from_fmu(std::path::Path::new(path), kind, step),
        None => FileLoop::read(&a.file),
    }
    .map_err(CliError::problems)?;
    let text = if !show {
        summary(&plant)
    } else if a.json {
        serde_json::to_string_pretty(&document(&plant)).unwrap_or_default() + "\n"
    } else {
        text(&plant)
    };
    super::emit(None, &text)
}

/// `check`'s line: what the file declares and what a derivative costs.
fn summary(plant: &FileLoop) -> String {
    let m = plant.model();
    let (per_call, per_run) = m.cost();
    format!(
        "{}: plant `{}`: {} parameters, {} states, {} definitions, {} entropy terms, {} situations; no problem. One derivative is {per_call} operations ({per_run} once per run).\n",
        m.file,
        m.name,
        m.parameters.len(),
        m.states.len(),
        m.definitions.len(),
        m.entropy.len(),
        plant.situations().len()
    )
}

/// ` (UNIT)` when there is one.
fn unit(u: &str) -> String {
    if u.is_empty() { String::new() } else { format!(" ({u})") }
}

fn text(plant: &FileLoop) -> String {
    let m = plant.model();
    let mut s = format!("plant {} ({})\n", m.name, m.file);
    if !m.description.is_empty() {
        s += &format!("  {}\n", m.description);
    }
    if let Some(f) = &m.fmu {
        s += &format!("fmu: {}\n", fmu_line(f));
    }
    s += "parameters:\n";
    for p in &m.parameters {
        let range = match (p.min, p.max) {
            (None, None) => String::new(),
            (lo, hi) => format!(
                "  in [{}, {}]",
                lo.map_or("-inf".into(), |v| v.to_string()),
                hi.map_or("inf".into(), |v| v.to_string())
            ),
        };
        s += &format!("  {} = {}{}{range}{}\n", p.name, p.value, unit(&p.unit), described(&p.description));
    }
    s += "states:\n";
    for st in &m.states {
        s += &format!("  {}(0) = {}{}{}\n", st.name, st.initial, unit(&st.unit), described(&st.description));
    }
    s += &format!("input: {}{}, |{}| <= {}\n", m.input.name, unit(&m.input.unit), m.input.name, m.limit);
    if let Some(d) = &m.disturbance {
        s += &format!("disturbance: {}{}\n", d.name, unit(&d.unit));
    }
    if !m.definitions.is_empty() {
        s += "definitions:\n";
        for d in &m.definitions {
            s += &format!("  {} = {}{}{}\n", d.name, d.text, unit(&d.unit), described(&d.description));
        }
    }
    s += "derivatives:\n";
    for (st, d) in m.states.iter().zip(&m.derivatives) {
        s += &format!("  d{}/dt = {d}\n", st.name);
    }
    let o = &m.output;
    s += &format!("output: {}{}, set-point {}", o.signal, unit(&o.unit), o.set_point);
    if let Some(b) = o.settle_band {
        s += &format!(", settled within {b}");
    }
    s += "\n";
    s += &format!("failure: {}\n", m.failure.as_deref().unwrap_or("none (only a non-finite state ends a run)"));
    if !m.entropy.is_empty() {
        s += "entropy production:\n";
        for (name, e) in &m.entropy {
            s += &format!("  {name}: {e}\n");
        }
    }
    s += "situations:\n";
    let width = plant.situations().iter().map(|x| x.name.len()).max().unwrap_or(4);
    for x in plant.situations() {
        s += &format!("  {:<width$} {:<12} {}\n", x.name, x.role.as_str(), x.description);
    }
    let (per_call, per_run) = m.cost();
    s += &format!("compiled: {per_call} operations per derivative, {per_run} once per run; {}\n", runs_as(m));
    s
}

/// How the model's programs run.
fn runs_as(m: &qfi::plant::file::PlantModel) -> String {
    match m.native() {
        Ok(_) => "runs as native code (built with the host's C compiler)".into(),
        Err(why) => format!("interpreted ({why})"),
    }
}

fn described(d: &str) -> String {
    if d.is_empty() { String::new() } else { format!("  — {d}") }
}

/// The FMU a plant's equations come from: file, model, interface and how it is stepped.
fn fmu_line(f: &qfi::plant::file::fmu::FmuSource) -> String {
    use qfi::fmi::import::Kind;
    use qfi::plant::file::fmu::CsStep;
    let how = match (f.fmu.kind, f.step) {
        (Kind::ModelExchange, _) => "Model Exchange: qfi's RK4 on its derivatives",
        (Kind::CoSimulation, CsStep::Dt) => "Co-Simulation: its own solver, stepped at dt",
        (Kind::CoSimulation, CsStep::Sample) => "Co-Simulation: its own solver, stepped once per sample",
    };
    format!("{} (model `{}`, guid {}), {how}", f.fmu.file, f.fmu.description.model_name, f.fmu.description.guid)
}

fn document(plant: &FileLoop) -> serde_json::Value {
    let m = plant.model();
    let (per_call, per_run) = m.cost();
    json!({
        "file": m.file,
        "fmu": m.fmu.as_ref().map(|f| fmu_line(f)),
        "name": m.name,
        "description": m.description,
        "parameters": m.parameters.iter().map(|p| json!({"name": p.name, "value": p.value, "unit": p.unit, "description": p.description, "min": p.min, "max": p.max})).collect::<Vec<_>>(),
        "states": m.states.iter().map(|st| json!({"name": st.name, "initial": st.initial, "unit": st.unit, "description": st.description})).collect::<Vec<_>>(),
        "input": {"name": m.input.name, "unit": m.input.unit, "limit": m.limit},
        "disturbance": m.disturbance.as_ref().map(|d| json!({"name": d.name, "unit": d.unit})),
        "definitions": m.definitions.iter().map(|d| json!({"name": d.name, "value": d.text, "unit": d.unit, "description": d.description})).collect::<Vec<_>>(),
        "derivatives": m.states.iter().zip(&m.derivatives).map(|(st, d)| json!({"state": st.name, "value": d})).collect::<Vec<_>>(),
        "output": {"signal": m.output.signal, "set_point": m.output.set_point, "unit": m.output.unit, "settle_band": m.output.settle_band},
        "failure": m.failure,
        "entropy": m.entropy.iter().map(|(n, e)| json!({"name": n, "value": e})).collect::<Vec<_>>(),
        "situations": plant.situations(),
        "compiled": {"per_derivative": per_call, "per_run": per_run, "native": m.native().is_ok(), "runs_as": runs_as(m)},
    })
}
