//! The integration tests, one binary: each module is one area (the CLI, the formats, the
//! link, …) on the helpers in `common`. `cargo test --release` runs them all;
//! `cargo test --release --test it -- link::` runs one module.

mod common;

mod anchored_gate;
mod cli;
mod cli_manipulator;
mod cli_sco;
mod cli_sim;
mod closed_sets;
mod codec;
mod design_family;
mod design_refs;
mod export_c;
mod families;
mod firmware;
mod fmi;
mod fmi_plant;
mod ga;
mod grover;
#[cfg(feature = "hardware-tests")]
mod hardware;
mod hostile;
mod hostile2;
mod hostile_files;
mod link;
mod link_faults;
mod lqr;
mod malformed;
mod manipulator_control;
mod manipulator_dynamics;
mod margins;
mod matlab;
mod pendulum_plant;
mod pendulum_scenario;
mod pid_core;
mod plant_file;
mod properties;
mod quantum;
mod quantum_checks;
mod real_fis;
mod robustness;
mod shard;
mod sim;
mod state_teaching;
mod stats;
mod teach;
mod train;
