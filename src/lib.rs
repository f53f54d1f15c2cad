//! # qfi — robust intelligent control with quantum fuzzy inference
//!
//! A toolkit for designing fuzzy controllers whose knowledge bases are built by the soft
//! computing optimizer and fused on line by quantum fuzzy inference.
//!
//! - [`fuzzy`]: the fuzzy inference engine (Mamdani, Larsen, Takagi–Sugeno, Tsukamoto), its
//!   file formats (`.fll`, `.fis`, native JSON, `.fld` datasets) and the grid fast path.
//! - [`plant`]: plants (the cart-pole in two forms, the wheeled inverted-pendulum robot, the
//!   n-link manipulator) and integrators (RK4, RK45).
//! - [`control`]: the controller seam; fixed PID, fuzzy PID, time and state gain schedules, the
//!   QFI controller, the per-joint arm controllers, force replay, controller specs.
//! - [`sim`]: situations, the closed-loop runners and their metrics and diagnostics, Monte
//!   Carlo reports with intervals and tests ([`sim::stats`]), plots.
//! - [`sco`]: the soft computing optimizer: the GA engine, criteria, GA-PID, teaching signals,
//!   the KB chain, the QFI gate's settings, the arm's design.
//! - [`quantum`]: a small state-vector simulator; [`gate`]: the QFI gate built on it;
//!   [`thermo`]: information-thermodynamic measures.
//! - [`link`]: the serial protocol, transports, the robot emulator, the host and remote
//!   optimisation.
//! - [`codegen`]: a knowledge base, or the whole QFI controller, as portable C99 for the
//!   robot's board.
//! - [`fsio`]: how files are read (size caps) and written (exclusive temporaries, renames,
//!   the rule for links and special files); [`shipped`]: the shipped `kb/` files, built in; [`choice`]: the error of a name outside a
//!   closed set; [`pid_core`]: the settings of the PID inside every controller (filter, derivative, anti-windup).
//!
//! The binary `qfi` (`src/main.rs`, `src/cli/`) is a thin layer over this library: it parses,
//! validates, calls the library and prints.

pub mod choice;
pub mod codegen;
pub mod control;
pub mod fmi;
pub mod fsio;
pub mod fuzzy;
pub mod gate;
pub mod hash;
pub mod limits;
pub mod link;
pub mod pid_core;
pub mod plant;
pub mod quantum;
pub mod sco;
pub mod shipped;
pub mod sim;
pub mod thermo;
