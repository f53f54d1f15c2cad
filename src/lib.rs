//! # qfi — robust intelligent control with quantum fuzzy inference
//!
//! A toolkit for designing fuzzy controllers whose knowledge bases are built by the soft
//! computing optimizer and fused on line by quantum fuzzy inference.
//!
//! - [`fuzzy`]: the fuzzy inference engine (Mamdani, Larsen, Takagi–Sugeno, Tsukamoto), its
//!   file formats (`.fll`, `.fis`, native JSON, `.fld` datasets) and the grid fast path.
//!
//! The binary `qfi` is a thin layer over this library (see `src/cli/`).

pub mod cli;
pub mod fuzzy;
