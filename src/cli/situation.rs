//! `qfi situation show | list`.

use clap::{Args, Subcommand};

use super::{CliError, emit};
use qfi::sim::BalanceSituation;

#[derive(Debug, Subcommand)]
pub enum SituationCommand {
    /// The full definition of a situation (with --set overrides applied).
    Show(ShowArgs),
    /// The built-in situations.
    List(ListArgs),
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// S0..S4 (cart-pole), R1..R3 (robot) or a FILE.json.
    pub situation: String,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON (the situation file format).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ListArgs {
    /// Plant: cartpole (S0–S4), wip (the robot: R1–R3) or manipulator.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: SituationCommand) -> Result<(), CliError> {
    match cmd {
        SituationCommand::Show(a) => {
            if let Some(s) = qfi::sim::manipulator::ManipulatorSituation::preset(&a.situation) {
                let text = serde_json::to_string_pretty(&s).unwrap_or_default();
                return emit(
                    None,
                    &if a.json {
                        format!("{text}\n")
                    } else {
                        format!("{} ({}): {}\n{text}\n", s.name, s.role, s.description)
                    },
                );
            }
            let s = super::plant::situation(&a.situation, &a.set)?;
            let text = serde_json::to_string_pretty(&s).unwrap_or_default();
            if a.json {
                emit(None, &format!("{text}\n"))
            } else {
                emit(None, &format!("{} ({}): {}\n{text}\n", s.name, s.role, s.description))
            }
        }
        SituationCommand::List(a) if super::plant::plant_name(&a.plant)? == qfi::sim::PlantName::Manipulator => {
            let all: Vec<qfi::sim::manipulator::ManipulatorSituation> =
                qfi::sim::manipulator::ManipulatorSituation::PRESETS
                    .iter()
                    .filter_map(|n| qfi::sim::manipulator::ManipulatorSituation::preset(n))
                    .collect();
            let rows: Vec<(String, String, String)> =
                all.into_iter().map(|s| (s.name, s.role.to_string(), s.description)).collect();
            list(&rows, a.json)
        }
        SituationCommand::List(a) => {
            let (plant, _) = super::plant::plant_model(&a.plant)?;
            let rows: Vec<(String, String, String)> = plant
                .presets()
                .iter()
                .filter_map(|n| BalanceSituation::preset(n))
                .map(|s| (s.name, s.role.to_string(), s.description))
                .collect();
            list(&rows, a.json)
        }
    }
}

/// Name, role and description per situation, as text or JSON.
fn list(rows: &[(String, String, String)], json: bool) -> Result<(), CliError> {
    if json {
        let v: Vec<serde_json::Value> = rows
            .iter()
            .map(
                |(name, role, description)| serde_json::json!({"name": name, "role": role, "description": description}),
            )
            .collect();
        emit(None, &format!("{}\n", serde_json::Value::from(v)))
    } else {
        let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(4).max(4);
        let lines: String = rows.iter().map(|(n, r, d)| format!("{n:<width$} {r:<12} {d}\n")).collect();
        emit(None, &lines)
    }
}
