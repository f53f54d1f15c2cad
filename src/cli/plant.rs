//! `--plant`, `--chain`, `--situation`, `--set` and `--seed`, as every command that runs a
//! plant reads them, and the one place a plant's name becomes its scenario: a command written
//! once over [`Catalogue`] ([`PlantCommand`]) is called with the scenario `--plant` names
//! ([`dispatch`]).

use std::path::Path;

use super::CliError;
use qfi::plant::CartPoleModel;
use qfi::sim::balance::BalanceLoop;
use qfi::sim::plant_name::PlantId;
use qfi::sim::plant_name::{ChainFileError, PlantIdError, PlantVisitor};
use qfi::sim::scenario::Catalogue;
use qfi::sim::{BalanceSituation, IntegratorKind, PlantName};

/// The default seed of every random routine (recorded in every output).
pub const DEFAULT_SEED: u64 = 1;

/// A command written once for every plant family.
pub trait PlantCommand {
    /// Runs the command on `plant`, whose runs `scenario` makes.
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError>;
}

/// Runs `command` with the scenario of `--plant` (and `--chain`, the manipulator's chain file,
/// refused for the other plants).
pub fn dispatch(plant: &str, chain: Option<&Path>, command: impl PlantCommand) -> Result<(), CliError> {
    struct Visit<C>(C);
    impl<C: PlantCommand> PlantVisitor for Visit<C> {
        type Output = Result<(), CliError>;
        fn visit<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Self::Output {
            self.0.run(plant, scenario)
        }
    }
    let plant = plant_id(plant)?;
    plant.visit(chain, Visit(command)).map_err(|e| match e {
        ChainFileError::NotForPlant(_) | ChainFileError::NotForFile => {
            CliError::bad("--chain: only for --plant manipulator")
        }
        e => CliError::bad(format!("--chain: {e}")),
    })?
}

/// Parses `--plant` naming a built-in plant.
pub fn plant_name(name: &str) -> Result<PlantName, CliError> {
    name.parse().map_err(|e| CliError::bad(format!("--plant: {e}")))
}

/// Parses `--plant`: a built-in plant's name or a plant file (its problems one per line).
pub fn plant_id(name: &str) -> Result<PlantId, CliError> {
    PlantId::parse(name).map_err(|e| match e {
        PlantIdError::Unknown(e) => {
            CliError::bad(format!("--plant: {e}, a plant FILE.json or an FMU NAME.fmu[:me|:cs|:cs-sample]"))
        }
        PlantIdError::File(problems) => CliError::problems(problems),
    })
}

/// Parses `--plant` for a command of the cart-pole's loop only (the cart-pole in either form,
/// or the wheeled robot, whose situations carry their own plant): its model.
pub fn plant_model(name: &str) -> Result<(PlantName, CartPoleModel), CliError> {
    let plant = plant_name(name)?;
    let model = plant.model().ok_or_else(|| {
        CliError::bad(format!("--plant {plant}: not for this command (expected cartpole, cartpole-physical or wip)"))
    })?;
    Ok((plant, model))
}

/// Refuses a situation made for another plant than `--plant`.
pub fn check_plant<S: Catalogue>(plant: &PlantId, s: &S::Situation) -> Result<(), CliError> {
    if S::situation_kind(s) == plant.situation_kind() {
        return Ok(());
    }
    Err(CliError::bad(format!(
        "--situation {}: a situation of the {} plant, not of --plant {plant} (its situations: {}, or a file)",
        S::situation_name(s),
        S::situation_kind(s),
        plant.presets().join(", ")
    )))
}

/// Parses `--integrator`.
pub fn integrator(name: &str) -> Result<IntegratorKind, CliError> {
    name.parse().map_err(|e| CliError::bad(format!("--integrator: {e}")))
}

/// The situation `name` of `--plant`'s scenario (a preset or a file; `flag` names it in an
/// error), with a duration and the `--set` overrides applied, checked against the plant.
pub fn load_situation<S: Catalogue>(
    plant: &PlantId,
    scenario: &S,
    flag: &str,
    name: &str,
    sets: &[String],
    duration: Option<f64>,
) -> Result<S::Situation, CliError> {
    let mut s = scenario.situation(name).map_err(|e| CliError::bad(format!("{flag}: {e}")))?;
    check_plant::<S>(plant, &s)?;
    if let Some(d) = duration {
        S::set(&mut s, &format!("duration={d}")).map_err(|e| CliError::bad(e.flagged("--duration")))?;
    }
    for kv in sets {
        S::set(&mut s, kv).map_err(|e| CliError::bad(e.flagged("--set")))?;
    }
    Ok(s)
}

/// A cart-pole situation (the cart-pole's or the robot's) with `--set` overrides applied, for
/// the commands of the cart-pole's loop only.
pub fn situation(name: &str, sets: &[String]) -> Result<BalanceSituation, CliError> {
    let mut s = BalanceSituation::load(name).map_err(|e| CliError::bad(format!("--situation: {e}")))?;
    for kv in sets {
        s.set(kv).map_err(|e| CliError::bad(e.flagged("--set")))?;
    }
    Ok(s)
}

/// [`check_plant`] for the commands of the cart-pole's loop only.
pub fn check_cartpole_plant(plant: PlantName, s: &BalanceSituation) -> Result<(), CliError> {
    check_plant::<BalanceLoop>(&plant.into(), s)
}
