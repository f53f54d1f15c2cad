//! The plants a command line names (`--plant`), as one closed set.

use std::path::Path;

use super::balance::BalanceLoop;
use super::manipulator::ManipulatorLoop;
use super::pendulum::PendulumLoop;
use super::scenario::{Catalogue, SituationKind};
use super::situation::SituationError;
use crate::plant::CartPoleModel;

/// A command written once over every plant family: [`PlantName::visit`] calls it with the
/// scenario of a plant — the one place a plant's name becomes its scenario.
pub trait PlantVisitor {
    type Output;
    fn visit<S: Catalogue>(self, plant: PlantName, scenario: S) -> Self::Output;
}

/// A kinematic chain file given where it cannot be used, or that cannot be read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ChainFileError {
    #[error("only for the manipulator, not {0}")]
    NotForPlant(PlantName),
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
    pub fn visit<V: PlantVisitor>(self, chain: Option<&Path>, visitor: V) -> Result<V::Output, ChainFileError> {
        match (self, chain) {
            (PlantName::Manipulator, None) => Ok(visitor.visit(self, ManipulatorLoop::default())),
            (PlantName::Manipulator, Some(path)) => Ok(visitor.visit(self, ManipulatorLoop::with_chain(path)?)),
            (_, Some(_)) => Err(ChainFileError::NotForPlant(self)),
            (PlantName::CartPole | PlantName::Wip, None) => {
                Ok(visitor.visit(self, BalanceLoop { model: CartPoleModel::Paper }))
            }
            (PlantName::CartPolePhysical, None) => {
                Ok(visitor.visit(self, BalanceLoop { model: CartPoleModel::Physical }))
            }
            (PlantName::Pendulum, None) => Ok(visitor.visit(self, PendulumLoop)),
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
