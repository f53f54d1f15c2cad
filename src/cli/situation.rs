//! `qfi situation show | list`.

use clap::{Args, Subcommand};

use super::plant::PlantCommand;
use super::{CliError, emit};
use qfi::sim::PlantName;
use qfi::sim::family::Family;
use qfi::sim::plant_name::PlantId;
use qfi::sim::scenario::Catalogue;

#[derive(Debug, Subcommand)]
pub enum SituationCommand {
    /// The full definition of a situation (with --set overrides applied).
    Show(ShowArgs),
    /// The built-in situations.
    List(ListArgs),
    /// The concrete situations a family (a `qfi-family` file: a distribution over situation
    /// fields with its seed) draws: test-only, named FAMILY#k, the same from the same seed.
    Family(FamilyArgs),
}

#[derive(Debug, Args)]
pub struct FamilyArgs {
    /// The family file (e.g. kb/families/cartpole-wide.json).
    pub family: std::path::PathBuf,
    /// How many situations to draw (the first N of any larger draw).
    #[arg(long, default_value_t = 40)]
    pub count: usize,
    /// Print the situations themselves, as a JSON list of situation files.
    #[arg(long)]
    pub json: bool,
    /// Write each situation to DIR/FAMILY-k.json (a file `--situations` reads).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
}

#[derive(Debug, Clone, Args)]
pub struct ShowArgs {
    /// S0..S4 (cart-pole), R1..R3 (robot), the manipulator's nominal, control-noise,
    /// measurement-noise, or a FILE.json.
    pub situation: String,
    /// The plant whose situation it is [default: the plant of that preset; cartpole for a file].
    #[arg(long)]
    pub plant: Option<String>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON (the situation file format).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ListArgs {
    /// Plant: cartpole (S0–S4), cartpole-physical, wip (the robot: R1–R3) or manipulator.
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: SituationCommand) -> Result<(), CliError> {
    match cmd {
        SituationCommand::Show(a) => {
            // The plant named, else the one whose preset this is; a file, the first plant whose
            // situation it is (the cart-pole's error when none).
            if let Some(p) = a.plant.clone() {
                return super::plant::dispatch(&p, None, a);
            }
            if let Some(p) = PlantName::ALL.into_iter().find(|p| p.presets().contains(&a.situation.as_str())) {
                return super::plant::dispatch(p.as_str(), None, a);
            }
            let mut first = None;
            for p in PlantName::ALL {
                match super::plant::dispatch(p.as_str(), None, a.clone()) {
                    Ok(()) => return Ok(()),
                    Err(e) => {
                        first.get_or_insert(e);
                    }
                }
            }
            Err(first.unwrap_or_else(|| CliError::bad("--situation: no plant reads it")))
        }
        SituationCommand::List(a) => {
            let plant = a.plant.clone();
            super::plant::dispatch(&plant, None, a)
        }
        SituationCommand::Family(a) => {
            let family = Family::read(&a.family).map_err(CliError::bad)?;
            // A plant file, relative to the family's file.
            let plant = if family.plant.ends_with(".json") || qfi::sim::plant_name::fmu_plant(&family.plant).is_some() {
                a.family.parent().unwrap_or(std::path::Path::new("")).join(&family.plant).display().to_string()
            } else {
                family.plant.clone()
            };
            super::plant::dispatch(&plant, None, (a, family))
        }
    }
}

impl PlantCommand for ShowArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let s = super::plant::load_situation(plant, &scenario, "--situation", &self.situation, &self.set, None)?;
        let text = serde_json::to_string_pretty(&s).unwrap_or_default();
        if self.json {
            emit(None, &format!("{text}\n"))
        } else {
            emit(None, &format!("{} ({}): {}\n{text}\n", S::situation_name(&s), S::role(&s), S::description(&s)))
        }
    }
}

impl PlantCommand for ListArgs {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let mut rows = Vec::new();
        for name in plant.presets() {
            let s = scenario.situation(&name).map_err(CliError::failed)?;
            rows.push((S::situation_name(&s).to_string(), S::role(&s).to_string(), S::description(&s).to_string()));
        }
        list(&rows, self.json)
    }
}

/// The first `count` situations of `family` (read from `path`), refused when the family is of
/// another plant than `plant`.
pub(crate) fn draw_family<S: Catalogue>(
    plant: &PlantId,
    scenario: &S,
    family: &Family,
    path: &std::path::Path,
    count: usize,
) -> Result<Vec<S::Situation>, CliError> {
    let wrong = || {
        CliError::bad(format!(
            "--family {}: a family of the {} plant; add --plant {}",
            path.display(),
            family.plant,
            family.plant
        ))
    };
    if family.plant != plant.family_name() && !same_file(&family.plant, path, plant) {
        return Err(wrong());
    }
    let drawn = family.draw(scenario, count).map_err(|e| CliError::bad(format!("{}: {e}", path.display())))?;
    super::plant::check_plant::<S>(plant, &drawn[0])?;
    Ok(drawn)
}

impl PlantCommand for (FamilyArgs, Family) {
    fn run<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Result<(), CliError> {
        let (a, family) = self;
        let drawn = draw_family(plant, &scenario, &family, &a.family, a.count)?;
        if let Some(dir) = &a.out {
            for (k, s) in drawn.iter().enumerate() {
                let path = dir.join(format!("{}-{}.json", family.name, k + 1));
                emit(Some(&path), &(serde_json::to_string_pretty(s).unwrap_or_default() + "\n"))?;
            }
        }
        if a.json {
            let all = serde_json::to_value(&drawn).unwrap_or_default();
            return emit(None, &format!("{}\n", serde_json::to_string_pretty(&all).unwrap_or_default()));
        }
        let rows: Vec<(String, String, String)> = drawn
            .iter()
            .map(|s| (S::situation_name(s).to_string(), S::role(s).to_string(), S::description(s).to_string()))
            .collect();
        list(&rows, false)
    }
}

/// Whether a family's `plant`, a file relative to the family's file, is the plant file
/// `--plant` read.
fn same_file(name: &str, family: &std::path::Path, plant: &PlantId) -> bool {
    let PlantId::File(l) = plant else { return false };
    let given = family.parent().unwrap_or(std::path::Path::new("")).join(name);
    match (given.canonicalize(), std::path::Path::new(&l.model().file).canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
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
