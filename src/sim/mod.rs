//! Simulation: situations (what the world does), the closed-loop runners (plant, sensors,
//! delays, controller, actuator limits) and their metrics, the seam every plant family's loop
//! implements ([`scenario::Scenario`]: the cart-pole's and the robot's in [`balance`], the
//! manipulator's in [`manipulator`]), Monte Carlo reports, statistics and plots; [`PlantName`] is the
//! closed set of plants a command line names.

pub mod balance;
pub mod family;
pub mod file_plant;
pub mod manipulator;
pub mod margins;
pub mod metrics;
pub mod pendulum;
pub mod plant_name;
pub mod plot;
pub mod record;
pub mod report;
pub mod rig;
pub mod run;
pub mod scenario;
pub mod situation;
pub mod stats;
pub mod table;

pub use metrics::{BalanceMetrics, Failure};
pub use plant_name::PlantName;
pub use rig::Rig;
pub use run::{
    DiagnosticsRecorder, IntegratorKind, RunOutput, Trace, simulate_balance, simulate_balance_metrics,
    simulate_balance_with, simulate_spec, simulate_spec_with,
};
pub use situation::{BalanceSituation, Disturbance, Init, Role};
