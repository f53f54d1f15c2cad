//! Simulation: situations (what the world does), the closed-loop runner (plant, sensors,
//! delays, controller, actuator limits) and its metrics, and Monte Carlo reports.

pub mod arm;
pub mod metrics;
pub mod plant_name;
pub mod plot;
pub mod report;
pub mod rig;
pub mod run;
pub mod scenario;
pub mod situation;
pub mod stats;

pub use metrics::{Failure, Metrics};
pub use plant_name::PlantName;
pub use rig::Rig;
pub use run::{
    Diagnostics, IntegratorKind, RunOutput, Trace, simulate_cartpole, simulate_cartpole_metrics,
    simulate_cartpole_with, simulate_spec, simulate_spec_with,
};
pub use situation::{Disturbance, Init, Role, Situation};
