//! `qfi situation show | list`.

use clap::{Args, Subcommand};

use super::{CliError, emit};
use crate::sim::Situation;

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
    /// Plant: cartpole (S0–S4) or wip (the robot: R1–R3).
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: SituationCommand) -> Result<(), CliError> {
    match cmd {
        SituationCommand::Show(a) => {
            let s = super::simulate::situation(&a.situation, &a.set, None)?;
            let text = serde_json::to_string_pretty(&s).unwrap_or_default();
            if a.json {
                emit(None, &format!("{text}\n"))
            } else {
                emit(None, &format!("{} ({}): {}\n{text}\n", s.name, s.role, s.description))
            }
        }
        SituationCommand::List(a) => {
            super::simulate::plant_model(&a.plant)?;
            let names: &[&str] = if a.plant == "wip" { &Situation::ROBOT_PRESETS } else { &Situation::PRESETS };
            let all: Vec<Situation> = names.iter().filter_map(|n| Situation::preset(n)).collect();
            if a.json {
                let v: Vec<serde_json::Value> = all
                    .iter()
                    .map(|s| serde_json::json!({"name": s.name, "role": s.role, "description": s.description}))
                    .collect();
                emit(None, &format!("{}\n", serde_json::Value::from(v)))
            } else {
                let lines: String =
                    all.iter().map(|s| format!("{:<4} {:<12} {}\n", s.name, s.role, s.description)).collect();
                emit(None, &lines)
            }
        }
    }
}
