//! The soft computing optimizer (paper §2 D, §4 I): one GA engine ([`ga`]) and the problems it
//! solves — so far the GA-tuned PID baseline ([`pid`]); the teaching signal and the KB chain
//! (GA1 terms, rule rating, GA2 rules, GA3 refinement, BP) build on the same engine.

pub mod criterion;
pub mod ga;
pub mod pid;

pub use criterion::Criterion;
pub use ga::{Crossover, Fitness, GaConfig, GaResult, Gene, Mutation, Observer, RunControl, StopReason};
