//! Simulation: situations (what the world does), the closed-loop runner (plant, sensors,
//! delays, controller, actuator limits) and its metrics, and Monte Carlo reports.

pub mod plot;
pub mod report;
pub mod run;
pub mod situation;

pub use run::{Failure, Metrics, RunOutput, Trace, simulate_cartpole};
pub use situation::{Disturbance, Init, Situation};
