//! Plants and integrators.
//!
//! A [`Plant`] writes its state derivative into the caller's buffer (no allocation in the hot
//! loop); an [`Integrator`] advances a state by one step and says whether it could. Plants are
//! generic parameters of the simulation loop, so each one is compiled into its own loop.

pub mod cartpole;
pub mod integrator;
pub mod trig;

pub use cartpole::{CartPole, CartPoleModel, CartPoleParams};
pub use integrator::{Integrator, Rk4, Rk45, StepOutcome};

/// A continuous-time plant `ẋ = f(t, x, u)`.
pub trait Plant {
    /// Length of the state vector.
    fn state_len(&self) -> usize;
    /// Number of inputs.
    fn input_len(&self) -> usize;
    /// Writes `f(t, x, u)` into `dx`.
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);
}
