//! The soft computing optimizer (paper §2 D, §4 I): one GA engine ([`ga`]) and the problems it
//! solves — the GA-tuned PID baseline ([`pid`]) and the teaching signal ([`teach`]); the KB
//! chain (GA1 terms, rule rating, GA2 rules, GA3 refinement, BP) builds on the same engine.

pub mod criterion;
pub mod ga;
pub mod pid;
pub mod teach;

pub use criterion::Criterion;
pub use ga::{Crossover, Fitness, GaConfig, GaResult, Gene, Mutation, Observer, RunControl, StopReason};
