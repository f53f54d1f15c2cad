//! The plants a command line names (`--plant`): the built-in ones, as one closed set, and a
//! plant read from a file.

use std::path::Path;

use super::balance::BalanceLoop;
use super::file_plant::FileLoop;
use super::manipulator::ManipulatorLoop;
use super::pendulum::PendulumLoop;
use super::scenario::{Catalogue, SituationKind};
use super::situation::{Role, SituationError};
use crate::plant::CartPoleModel;

/// A command written once over every plant family: [`PlantId::visit`] calls it with the
/// scenario of a plant — the one place a plant's name becomes its scenario.
pub trait PlantVisitor {
    type Output;
    fn visit<S: Catalogue>(self, plant: &PlantId, scenario: S) -> Self::Output;
}

/// A plant as a command line gives it: one built in, by name, or one read from a file
/// (`--plant FILE.json`) with its situations.
#[derive(Debug, Clone)]
pub enum PlantId {
    Builtin(PlantName),
    File(Box<FileLoop>),
}

impl From<PlantName> for PlantId {
    fn from(p: PlantName) -> PlantId {
        PlantId::Builtin(p)
    }
}

/// A `--plant` that names no plant: an unknown name, or a plant file with problems (one line
/// each).
#[derive(Debug, Clone, thiserror::Error)]
pub enum PlantIdError {
    #[error(transparent)]
    Unknown(#[from] UnknownPlant),
    #[error("{0}")]
    File(crate::plant::file::json::Problems),
}

/// `NAME.fmu[:me|:cs|:cs-sample]`: the FMU's path, the interface chosen and how a
/// Co-Simulation FMU is stepped.
pub fn fmu_plant(s: &str) -> Option<(&str, Option<crate::fmi::import::Kind>, Option<crate::plant::file::fmu::CsStep>)> {
    use crate::fmi::import::Kind;
    use crate::plant::file::fmu::CsStep;
    if s.ends_with(".fmu") {
        return Some((s, None, None));
    }
    let (path, suffix) = s.rsplit_once(':')?;
    if !path.ends_with(".fmu") {
        return None;
    }
    match suffix {
        "me" => Some((path, Some(Kind::ModelExchange), None)),
        "cs" => Some((path, Some(Kind::CoSimulation), Some(CsStep::Dt))),
        "cs-sample" => Some((path, Some(Kind::CoSimulation), Some(CsStep::Sample))),
        _ => None,
    }
}

impl PlantId {
    /// A built-in plant's name, or a plant file (a name ending in `.json`), read and checked.
    pub fn parse(s: &str) -> Result<PlantId, PlantIdError> {
        if s.ends_with(".json") {
            return FileLoop::read(Path::new(s)).map(|l| PlantId::File(Box::new(l))).map_err(PlantIdError::File);
        }
        if let Some((path, kind, step)) = fmu_plant(s) {
            return FileLoop::from_fmu(Path::new(path), kind, step)
                .map(|l| PlantId::File(Box::new(l)))
                .map_err(PlantIdError::File);
        }
        Ok(PlantId::Builtin(s.parse()?))
    }

    /// The built-in plant, if it is one.
    pub fn builtin(&self) -> Option<PlantName> {
        match self {
            PlantId::Builtin(p) => Some(*p),
            PlantId::File(_) => None,
        }
    }

    /// Calls `visitor` with this plant's scenario; `chain`, a kinematic chain file, replaces the
    /// chain of every situation the manipulator loads (refused for the other plants and for a
    /// file plant).
    pub fn visit<V: PlantVisitor>(&self, chain: Option<&Path>, visitor: V) -> Result<V::Output, ChainFileError> {
        match self {
            PlantId::Builtin(p) => p.visit(self, chain, visitor),
            PlantId::File(_) if chain.is_some() => Err(ChainFileError::NotForFile),
            PlantId::File(l) => Ok(visitor.visit(self, (**l).clone())),
        }
    }

    /// The kind of plant its situations hold.
    pub fn situation_kind(&self) -> SituationKind {
        match self {
            PlantId::Builtin(p) => p.situation_kind(),
            PlantId::File(_) => SituationKind::File,
        }
    }

    /// A file plant's situations of `role`s, by name.
    fn file_situations(l: &FileLoop, roles: &[Role]) -> Vec<String> {
        l.situations().iter().filter(|s| roles.contains(&s.role)).map(|s| s.name.clone()).collect()
    }

    /// Its situations by name: a built-in plant's presets, a file's situations.
    pub fn presets(&self) -> Vec<String> {
        match self {
            PlantId::Builtin(p) => p.presets().iter().map(|s| s.to_string()).collect(),
            PlantId::File(l) => l.situations().iter().map(|s| s.name.clone()).collect(),
        }
    }

    /// The situation a single run uses by default (a file's first).
    pub fn default_situation(&self) -> String {
        match self {
            PlantId::Builtin(p) => p.default_situation().to_string(),
            PlantId::File(l) => l.situations()[0].name.clone(),
        }
    }

    /// The situation a design step uses by default (a file's first design situation, else its
    /// first nominal one, else its first).
    pub fn design_situation(&self) -> String {
        match self {
            PlantId::Builtin(p) => p.design_situation().to_string(),
            PlantId::File(_) => self.design_situations()[0].clone(),
        }
    }

    /// The situations a design judged on several is judged on by default (a file's design
    /// situations; without any, its nominal ones; without those, its first).
    pub fn design_situations(&self) -> Vec<String> {
        match self {
            PlantId::Builtin(p) => p.design_situations().iter().map(|s| s.to_string()).collect(),
            PlantId::File(l) => {
                let design = PlantId::file_situations(l, &[Role::Design]);
                let nominal = PlantId::file_situations(l, &[Role::Nominal]);
                [design, nominal].into_iter().find(|v| !v.is_empty()).unwrap_or_else(|| vec![self.default_situation()])
            }
        }
    }

    /// The situations a report covers by default (all of a file's).
    pub fn report_situations(&self) -> Vec<String> {
        match self {
            PlantId::Builtin(p) => p.report_situations().iter().map(|s| s.to_string()).collect(),
            PlantId::File(_) => self.presets(),
        }
    }

    /// The controllers a report compares when none are named (none for a file plant: its
    /// controllers are designed for it).
    pub fn report_controllers(&self) -> Vec<String> {
        match self {
            PlantId::Builtin(p) => p.report_controllers().iter().map(|s| s.to_string()).collect(),
            PlantId::File(_) => Vec::new(),
        }
    }

    /// See [`PlantName::report_seeds`] (200 for a file plant).
    pub fn report_seeds(&self) -> u64 {
        self.builtin().map_or(200, PlantName::report_seeds)
    }

    /// See [`PlantName::report_first_seed`] ([`super::report::TEST_SEED`] for a file plant).
    pub fn report_first_seed(&self) -> u64 {
        self.builtin().map_or(super::report::TEST_SEED, PlantName::report_first_seed)
    }

    /// The situation a report's figure draws when it is reported (a file's first test
    /// situation).
    pub fn figure_situation(&self) -> Option<String> {
        match self {
            PlantId::Builtin(p) => p.figure_situation().map(String::from),
            PlantId::File(l) => PlantId::file_situations(l, &[Role::Contingency]).into_iter().next(),
        }
    }

    /// The plant's name as a family file names it: a built-in's name, a file plant's `name`.
    pub fn family_name(&self) -> String {
        match self {
            PlantId::Builtin(p) => p.as_str().to_string(),
            PlantId::File(l) => l.model().name.clone(),
        }
    }
}

impl std::fmt::Display for PlantId {
    /// A built-in's name, or the file as given.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlantId::Builtin(p) => write!(f, "{p}"),
            PlantId::File(l) => f.write_str(&l.model().file),
        }
    }
}

/// A kinematic chain file given where it cannot be used, or that cannot be read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ChainFileError {
    #[error("only for the manipulator, not {0}")]
    NotForPlant(PlantName),
    #[error("only for the manipulator, not a plant file")]
    NotForFile,
    #[error(transparent)]
    Unreadable(#[from] SituationError),
}

/// A plant by name: the cart-pole in the paper's form or the physical one, the wheeled
/// robot, the manipulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantName {
    CartPole,
    CartPolePhysical,
    Wip,
    Manipulator,
    Pendulum,
}

/// A name that is none of [`PlantName::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown plant `{0}` (expected cartpole, cartpole-physical, wip, manipulator or pendulum)")]
pub struct UnknownPlant(pub String);

impl PlantName {
    pub const ALL: [PlantName; 5] =
        [PlantName::CartPole, PlantName::CartPolePhysical, PlantName::Wip, PlantName::Manipulator, PlantName::Pendulum];

    pub fn as_str(self) -> &'static str {
        match self {
            PlantName::CartPole => "cartpole",
            PlantName::CartPolePhysical => "cartpole-physical",
            PlantName::Wip => "wip",
            PlantName::Manipulator => "manipulator",
            PlantName::Pendulum => "pendulum",
        }
    }

    /// Calls `visitor` with this plant's scenario; `chain`, a kinematic chain file, replaces the
    /// chain of every situation the manipulator loads (refused for the other plants).
    fn visit<V: PlantVisitor>(
        self,
        id: &PlantId,
        chain: Option<&Path>,
        visitor: V,
    ) -> Result<V::Output, ChainFileError> {
        match (self, chain) {
            (PlantName::Manipulator, None) => Ok(visitor.visit(id, ManipulatorLoop::default())),
            (PlantName::Manipulator, Some(path)) => Ok(visitor.visit(id, ManipulatorLoop::with_chain(path)?)),
            (_, Some(_)) => Err(ChainFileError::NotForPlant(self)),
            (PlantName::CartPole | PlantName::Wip, None) => {
                Ok(visitor.visit(id, BalanceLoop { model: CartPoleModel::Paper }))
            }
            (PlantName::CartPolePhysical, None) => {
                Ok(visitor.visit(id, BalanceLoop { model: CartPoleModel::Physical }))
            }
            (PlantName::Pendulum, None) => Ok(visitor.visit(id, PendulumLoop)),
        }
    }

    /// The model the cart-pole's loop runs its situations with (the wheeled robot's
    /// situations carry their own plant); `None` for the manipulator.
    pub fn model(self) -> Option<CartPoleModel> {
        match self {
            PlantName::CartPole | PlantName::Wip => Some(CartPoleModel::Paper),
            PlantName::CartPolePhysical => Some(CartPoleModel::Physical),
            PlantName::Manipulator | PlantName::Pendulum => None,
        }
    }

    /// The kind of plant its situations hold.
    pub fn situation_kind(self) -> SituationKind {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => SituationKind::CartPole,
            PlantName::Wip => SituationKind::Wip,
            PlantName::Manipulator => SituationKind::Manipulator,
            PlantName::Pendulum => SituationKind::Pendulum,
        }
    }

    /// The built-in situations of the plant.
    pub fn presets(self) -> &'static [&'static str] {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => &super::BalanceSituation::PRESETS,
            PlantName::Wip => &super::BalanceSituation::ROBOT_PRESETS,
            PlantName::Manipulator => &super::manipulator::ManipulatorSituation::PRESETS,
            PlantName::Pendulum => &super::pendulum::PendulumSituation::PRESETS,
        }
    }

    /// The situation a single run uses by default.
    pub fn default_situation(self) -> &'static str {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => "S0",
            PlantName::Wip => "R1",
            PlantName::Manipulator => "nominal",
            PlantName::Pendulum => "P1",
        }
    }

    /// The controllers a report compares when none are named: for the cart-pole, the GA-PID
    /// baseline of S1, FC1, FC2, QFI over FC1 and FC2 with each correlation (default gate
    /// settings) and with the settings `qfi sco qfi` chose on S1 and S2, and the two baselines
    /// every QFI claim needs: a fixed PID at the tuned QFI's own time-mean gains (same
    /// situation and seed), and one PID designed by GA on S1 and S2 together with the
    /// criterion of the QFI design; for the manipulator, the per-joint GA-PID, the seven FCs
    /// and QFI over neighbouring links, as `qfi sco arm` built them. The wheeled robot has
    /// none (its controllers are designed for the robot at hand).
    pub fn report_controllers(self) -> &'static [&'static str] {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => &CARTPOLE_CONTROLLERS,
            PlantName::Wip | PlantName::Pendulum => &[],
            PlantName::Manipulator => &MANIPULATOR_CONTROLLERS,
        }
    }

    /// The seeds a report runs per cell by default: 200; 65 for the manipulator, as in the
    /// paper.
    pub fn report_seeds(self) -> u64 {
        match self {
            PlantName::Manipulator => 65,
            _ => 200,
        }
    }

    /// A report's first seed by default: [`super::report::TEST_SEED`], past the noise seeds
    /// every design step uses; 1 for the manipulator, whose shipped results were measured on
    /// seeds 1–65.
    pub fn report_first_seed(self) -> u64 {
        match self {
            PlantName::Manipulator => 1,
            _ => super::report::TEST_SEED,
        }
    }

    /// The situation a report's figure draws when it is reported (else the first): the test
    /// situation the paper draws (S3, Fig. 12; the manipulator's control noise, Fig. 21).
    pub fn figure_situation(self) -> Option<&'static str> {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => Some("S3"),
            PlantName::Wip | PlantName::Pendulum => None,
            PlantName::Manipulator => Some("control-noise"),
        }
    }

    /// The situation a design step uses by default: the plant's first design situation.
    pub fn design_situation(self) -> &'static str {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => "S1",
            PlantName::Wip => "R1",
            PlantName::Manipulator => "nominal",
            PlantName::Pendulum => "P1",
        }
    }

    /// The situations a design judged on several is judged on by default (`sco qfi`).
    pub fn design_situations(self) -> &'static [&'static str] {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => &["S1", "S2"],
            PlantName::Wip => &["R1"],
            PlantName::Manipulator => &["nominal"],
            PlantName::Pendulum => &["P1"],
        }
    }

    /// The situations a report covers by default.
    pub fn report_situations(self) -> &'static [&'static str] {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => &["S1", "S2", "S3", "S4"],
            PlantName::Wip => &["R1", "R2", "R3"],
            PlantName::Manipulator => &super::manipulator::ManipulatorSituation::PRESETS,
            PlantName::Pendulum => &super::pendulum::PendulumSituation::PRESETS,
        }
    }
}

/// The cart-pole's report controllers ([`PlantName::report_controllers`]).
const CARTPOLE_CONTROLLERS: [&str; 10] = [
    "pid:kb/cartpole/pid-s1.json",
    "fc:kb/cartpole/kb1.json",
    "fc:kb/cartpole/kb2.json",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json:spatial",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json:temporal",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json:spacetime",
    "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json",
    "mean-gains:qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json",
    "pid:kb/cartpole/pid-s1s2.json",
    "pid:kb/cartpole/pid-s1s2-cvar.json",
];

/// The manipulator's report controllers.
const MANIPULATOR_CONTROLLERS: [&str; 3] = [
    "pid:kb/manipulator/arm-pid.json",
    "fc:kb/manipulator/arm-fc.json",
    "qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json",
];

impl std::fmt::Display for PlantName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for PlantName {
    type Err = UnknownPlant;

    fn from_str(s: &str) -> Result<Self, UnknownPlant> {
        PlantName::ALL.into_iter().find(|p| p.as_str() == s).ok_or_else(|| UnknownPlant(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_reads_back() {
        for p in PlantName::ALL {
            assert_eq!(p.as_str().parse::<PlantName>(), Ok(p));
        }
        assert_eq!("segway".parse::<PlantName>(), Err(UnknownPlant("segway".into())));
    }
}
