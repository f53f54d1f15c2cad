//! # qfi — robust intelligent control with quantum fuzzy inference
//!
//! A toolkit for designing fuzzy controllers whose knowledge bases are built by the soft
//! computing optimizer and fused on line by quantum fuzzy inference.
//!
//! - [`fuzzy`]: the fuzzy inference engine (Mamdani, Larsen, Takagi–Sugeno, Tsukamoto), its
//!   file formats (`.fll`, `.fis`, native JSON, `.fld` datasets) and the grid fast path.
//! - [`plant`]: plants (the cart-pole in two forms) and integrators (RK4, RK45).
//! - [`control`]: the controller seam; PID, fuzzy PID, force replay.
//! - [`sim`]: situations S0–S4, the closed-loop runner and its metrics, reports.
//! - [`sco`]: the soft computing optimizer: the GA engine, criteria, GA-PID, teaching signals,
//!   the KB chain.
//! - [`quantum`]: a small state-vector simulator; [`gate`]: the QFI gate built on it.
//! - [`link`]: the serial protocol (so far its codec).
//!
//! The binary `qfi` is a thin layer over this library (see `src/cli/`).

pub mod cli;
pub mod control;
pub mod fuzzy;
pub mod gate;
pub mod link;
pub mod plant;
pub mod quantum;
pub mod sco;
pub mod shipped;
pub mod sim;
pub mod thermo;
