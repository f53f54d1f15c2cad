//! The plants a command line names (`--plant`), as one closed set.

use crate::plant::CartPoleModel;

/// A plant by name: the cart-pole in the paper's form or the physical one, the wheeled
/// robot, the manipulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantName {
    CartPole,
    CartPolePhysical,
    Wip,
    Manipulator,
}

/// A name that is none of [`PlantName::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown plant `{0}` (expected cartpole, cartpole-physical, wip or manipulator)")]
pub struct UnknownPlant(pub String);

impl PlantName {
    pub const ALL: [PlantName; 4] =
        [PlantName::CartPole, PlantName::CartPolePhysical, PlantName::Wip, PlantName::Manipulator];

    pub fn as_str(self) -> &'static str {
        match self {
            PlantName::CartPole => "cartpole",
            PlantName::CartPolePhysical => "cartpole-physical",
            PlantName::Wip => "wip",
            PlantName::Manipulator => "manipulator",
        }
    }

    /// The model the cart-pole's loop runs its situations with (the wheeled robot's
    /// situations carry their own plant); `None` for the manipulator.
    pub fn model(self) -> Option<CartPoleModel> {
        match self {
            PlantName::CartPole | PlantName::Wip => Some(CartPoleModel::Paper),
            PlantName::CartPolePhysical => Some(CartPoleModel::Physical),
            PlantName::Manipulator => None,
        }
    }

    /// The kind of plant its situations hold ([`crate::plant::PlantParams::kind`]).
    pub fn situation_kind(self) -> &'static str {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => "cartpole",
            PlantName::Wip => "wip",
            PlantName::Manipulator => "manipulator",
        }
    }

    /// The built-in situations of the plant.
    pub fn presets(self) -> &'static [&'static str] {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => &super::Situation::PRESETS,
            PlantName::Wip => &super::Situation::ROBOT_PRESETS,
            PlantName::Manipulator => &super::arm::ArmSituation::PRESETS,
        }
    }

    /// The situation a single run uses by default.
    pub fn default_situation(self) -> &'static str {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => "S0",
            PlantName::Wip => "R1",
            PlantName::Manipulator => "nominal",
        }
    }

    /// The situations a report covers by default.
    pub fn report_situations(self) -> &'static [&'static str] {
        match self {
            PlantName::CartPole | PlantName::CartPolePhysical => &["S1", "S2", "S3", "S4"],
            PlantName::Wip => &["R1", "R2", "R3"],
            PlantName::Manipulator => &super::arm::ArmSituation::PRESETS,
        }
    }
}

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
