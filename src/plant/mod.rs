//! Plants and integrators.
//!
//! A [`Plant`] writes its state derivative into the caller's buffer (no allocation in the hot
//! loop); an [`Integrator`] advances a state by one step and says whether it could. Plants are
//! generic parameters of the simulation loop, so each one is compiled into its own loop.

pub mod cartpole;
pub mod expr;
pub mod file;
pub mod integrator;
pub mod manipulator;
pub mod native;
pub mod tape;
pub mod trig;
pub mod wip;

use serde::{Deserialize, Serialize};

pub use cartpole::{CartPole, CartPoleModel, CartPoleParams};
pub use integrator::{Integrator, Rk4, Rk45, StepOutcome};
pub use wip::{Wip, WipParams};

/// A continuous-time plant `ẋ = f(t, x, u)`.
pub trait Plant {
    /// Length of the state vector.
    fn state_len(&self) -> usize;
    /// Number of inputs.
    fn input_len(&self) -> usize;
    /// Writes `f(t, x, u)` into `dx`.
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);
}

/// A plant parameter out of its range, naming the field and the value found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("{field}: expected a positive number, found {found}")]
    NotPositive { field: String, found: f64 },
    #[error("{field}: expected a non-negative number, found {found}")]
    Negative { field: String, found: f64 },
    #[error("{field}: expected a finite angle, found {found}")]
    NotFinite { field: String, found: f64 },
    #[error("links: expected 1 to {max} links, found {found}")]
    Links { max: usize, found: usize },
}

/// Checks named parameters: the first list must be positive, the second non-negative (all
/// finite); the error names the first that is not.
pub(crate) fn check_params(positive: &[(&str, f64)], non_negative: &[(&str, f64)]) -> Result<(), ParamError> {
    for &(name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(ParamError::NotPositive { field: name.to_string(), found: v });
        }
    }
    for &(name, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ParamError::Negative { field: name.to_string(), found: v });
        }
    }
    Ok(())
}

/// A plant's parameters, as a situation file holds them: the cart-pole's (`m_c`, `m`, `l`, …)
/// or the inverted-pendulum robot's (`m_b`, `m_w`, `r`, …), told apart by their fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PlantParams {
    CartPole(CartPoleParams),
    Wip(WipParams),
}

impl<'de> Deserialize<'de> for PlantParams {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = serde_json::Value::deserialize(d)?;
        let has = |k: &str| v.get(k).is_some();
        if has("m_c") {
            serde_json::from_value(v).map(PlantParams::CartPole).map_err(|e| D::Error::custom(format!("plant: {e}")))
        } else if has("m_b") {
            serde_json::from_value(v).map(PlantParams::Wip).map_err(|e| D::Error::custom(format!("plant: {e}")))
        } else {
            Err(D::Error::custom(
                "plant: expected the cart-pole's parameters (m_c, m, l, k, a1, a2, g, u_max) or the robot's (m_b, m_w, r, l, i_b, i_w, b, g, u_max)",
            ))
        }
    }
}

impl PlantParams {
    /// The actuator limit (N for the cart-pole, N·m for the robot).
    pub fn u_max(&self) -> f64 {
        match self {
            PlantParams::CartPole(p) => p.u_max,
            PlantParams::Wip(p) => p.u_max,
        }
    }

    pub fn check(&self) -> Result<(), ParamError> {
        match self {
            PlantParams::CartPole(p) => p.check(),
            PlantParams::Wip(p) => p.check(),
        }
    }

    /// The cart-pole's parameters, if these are.
    pub fn cart_pole(&self) -> Option<&CartPoleParams> {
        match self {
            PlantParams::CartPole(p) => Some(p),
            PlantParams::Wip(_) => None,
        }
    }

    /// The unit of the control effort ∫u² dt: the cart-pole's force in N, the wheeled robot's
    /// torque in N·m.
    /// The command's unit: a force on the cart, a torque on the wheels.
    pub fn input_unit(&self) -> &'static str {
        match self {
            PlantParams::CartPole(_) => "N",
            PlantParams::Wip(_) => "N·m",
        }
    }

    pub fn effort_unit(&self) -> &'static str {
        match self {
            PlantParams::CartPole(_) => "N²·s",
            PlantParams::Wip(_) => "(N·m)²·s",
        }
    }
}

/// Any of the plants a situation can hold, as one type (the simulation loop and the robot
/// emulator are written once for it; the match costs one predictable branch per derivative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyPlant {
    CartPole(CartPole),
    Wip(Wip),
}

impl AnyPlant {
    /// The plant of these parameters; `model` picks the cart-pole's equations.
    pub fn new(params: &PlantParams, model: CartPoleModel) -> Self {
        match *params {
            PlantParams::CartPole(p) => AnyPlant::CartPole(CartPole::new(p, model)),
            PlantParams::Wip(p) => AnyPlant::Wip(Wip::new(p)),
        }
    }
}

impl Plant for AnyPlant {
    fn state_len(&self) -> usize {
        6
    }

    fn input_len(&self) -> usize {
        1
    }

    #[inline]
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        match self {
            AnyPlant::CartPole(p) => p.derivative(t, x, u, dx),
            AnyPlant::Wip(p) => p.derivative(t, x, u, dx),
        }
    }
}
