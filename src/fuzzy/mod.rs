//! The fuzzy inference engine.
//!
//! An [`Engine`] is plain data: [`InputVariable`]s and [`OutputVariable`]s with their
//! [`Term`]s, and [`RuleBlock`]s of [`Rule`]s with the operators ([`TNorm`], [`SNorm`]),
//! [`Hedge`]s, [`Activation`] method and, per output, [`Defuzzifier`]. The formats in
//! [`format`](mod@format) read and write it. An [`Evaluator`] holds the mutable state of inference and runs
//! it: the general path scans every rule; for grid knowledge bases (what SCO builds) the
//! [`grid`] fast path visits only the rules that can fire.
//!
//! The numerics follow fuzzylite 6 wherever it defines them (tolerant comparisons in [`op`],
//! the midpoint centroid, the 1e-6 firing threshold, hedges that accumulate across the
//! conclusions of one rule), so that fuzzylite's reference data reproduces to 1e-9; an engine
//! read from MATLAB's `.fis` is evaluated by MATLAB's conventions instead ([`semantics`]).
//!
//! A piece of KB text that does not parse is a [`SyntaxError`] (with the text found, nested
//! in where it stood); the readers put it, or another [`format::FormatProblem`] (a section or
//! column out of place, text that is not JSON), at its file and line in a
//! [`format::FormatError`].
//!
//! Adding a term shape: a variant in [`ShapeKind`] and [`Shape`] (name, arity, parameter
//! order), its membership in `Shape::membership` (at height `h`), and its `.fis` name in
//! [`format::fis`]; the `.fll` and JSON formats pick it up by name.

pub mod activation;
pub mod batch;
pub mod defuzz;
pub mod engine;
pub mod format;
pub mod function;
pub mod gallery;
pub mod grid;
pub mod hedge;
pub mod names;
pub mod norm;
pub mod op;
pub mod reach;
pub mod rule;
pub mod semantics;
pub mod syntax;
pub mod term;
pub mod variable;

pub use activation::{Activation, Comparison};
pub use defuzz::{Defuzzifier, WeightedKind};
pub use engine::{Engine, EngineKind, Evaluator};
pub use hedge::Hedge;
pub use norm::{SNorm, TNorm};
pub use rule::{Antecedent, Conclusion, Proposition, Rule, RuleBlock, VarRef};
pub use semantics::Semantics;
pub use syntax::SyntaxError;
pub use term::{Shape, ShapeKind, Term};
pub use variable::{InputVariable, NoRuleFired, OutputVariable};
