//! Why a controller could not be built from its parts.

use crate::gate::GateError;

/// A controller refused at construction (the loop never meets a bad one).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    #[error(
        "knowledge base `{kb}` has {inputs} inputs and {outputs} outputs; a fuzzy PID needs (e, de, ie) → (kp, kd, ki)"
    )]
    NotAFuzzyPid { kb: String, inputs: usize, outputs: usize },
    #[error(transparent)]
    Gate(#[from] GateError),
    /// Link `link`'s gate of a chain's QFI.
    #[error("links[{link}]: {source}")]
    Link { link: usize, source: GateError },
    #[error("links: expected {joints} gate configs (one per joint), found {found}")]
    Links { joints: usize, found: usize },
    #[error("neighbours: expected 1..={joints}, found {found}")]
    Neighbours { joints: usize, found: usize },
    #[error("{kbs} KBs for a chain of {joints} joints")]
    Chain { kbs: usize, joints: usize },
    #[error("no rows (expected columns t,u)")]
    NoRows,
    #[error("row {row}: t and u must be finite numbers, found t={t}, u={u}")]
    ReplayNotFinite { row: usize, t: f64, u: f64 },
    #[error("row {row}: times must increase, found {t} after {previous}")]
    ReplayOrder { row: usize, t: f64, previous: f64 },
    #[error("state schedule: {0} nodes must be at least two finite, increasing numbers")]
    Nodes(&'static str),
    #[error("state schedule: {found} gain triples for {e} × {de} nodes")]
    GainCount { found: usize, e: usize, de: usize },
    #[error("state schedule: gains must be finite")]
    GainsNotFinite,
    /// A chain's controller asked for one loop.
    #[error("controller `{0}`: a chain's controller, not one loop's")]
    NotOneLoop(String),
    /// One loop's controller asked for a chain.
    #[error("controller `{0}`: one loop's controller, not a chain's")]
    NotAChain(String),
    /// `mean-gains:` is defined by a run and cannot be instantiated on its own.
    #[error(
        "controller `{0}`: a baseline defined by a simulated run of its SPEC; it runs in `qfi simulate` and `qfi report`, not on a robot"
    )]
    MeanGains(String),
    #[error("controller `{0}`: a baseline defined by a simulated run of its SPEC")]
    MeanGainsInChain(String),
    /// The run `mean-gains:` averages applied no PID gains.
    #[error("controller `{spec}`: {inner} applied no PID gains")]
    NoGains { spec: String, inner: String },
    #[error("controller `{spec}`: {inner} applied no per-joint PID gains")]
    NoJointGains { spec: String, inner: String },
}
