//! The soft computing optimizer (paper §2 D, §4 I): one GA engine ([`ga`]) and the problems it
//! solves — the GA-tuned PID baseline ([`pid`]), the teaching signal ([`teach`]) and the KB
//! chain ([`train`]: GA1 terms, rule rating, GA2 rules, GA3 refinement, BP).

pub mod arm;
pub mod criterion;
pub mod ga;
pub mod pid;
pub mod qfi;
pub mod teach;
pub mod train;

pub use criterion::Criterion;
pub use ga::{Crossover, Fitness, GaConfig, GaError, GaResult, Gene, Mutation, Observer, RunControl, StopReason};
