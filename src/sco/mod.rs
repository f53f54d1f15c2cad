//! The soft computing optimizer (paper §2 D, §4 I): one GA engine ([`ga`]) and the problems it
//! solves — the GA-tuned PID baseline ([`pid`]), the teaching signal ([`teach`]), the KB chain
//! ([`train`]: GA1 terms, rule rating, GA2 rules, GA3 refinement, BP) and the QFI gate's
//! settings ([`qfi`]). The PID, teaching and QFI problems are generic over the closed-loop
//! seam ([`crate::sim::scenario::Scenario`]); [`manipulator`] runs them in the manipulator's loop.

pub mod criterion;
pub mod ga;
pub mod manipulator;
pub mod pid;
pub mod qfi;
pub mod teach;
pub mod train;

pub use criterion::Criterion;
pub use ga::{Crossover, Fitness, GaConfig, GaError, GaResult, Gene, Mutation, Observer, RunControl, StopReason};
