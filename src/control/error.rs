//! Why a controller could not be built from its parts.

use crate::fuzzy::format::{Cause, FormatError, FormatProblem};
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
    /// A link's gate config in the arm's QFI file that states a PID core.
    #[error("links[{0}].pid: the arm's PID core is stated once, as the file's `pid`, not per link")]
    LinkCore(usize),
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
    /// An LQR asked for where its plant is not known, or on a plant without a linearisation.
    #[error(
        "controller `{0}`: the plant has no linearisation here (the LQR serves the balancing plants and plant files with equations or a Model Exchange FMU)"
    )]
    NoLinearisation(String),
    /// The LQR's design failed on the plant.
    #[error(transparent)]
    Lqr(#[from] super::lqr::LqrError),
    /// A chain's controller asked for one loop.
    #[error("controller `{0}`: a chain's controller, not one loop's")]
    NotOneLoop(String),
    /// One loop's controller asked for a chain.
    #[error("controller `{0}`: one loop's controller, not a chain's")]
    NotForJoints(String),
    /// `mean-gains:` is defined by a run and cannot be instantiated on its own.
    #[error(
        "controller `{0}`: a baseline defined by a simulated run of its SPEC; it runs in `qfi simulate` and `qfi report`, not on a robot"
    )]
    MeanGains(String),
    #[error("controller `{0}`: a baseline defined by a simulated run of its SPEC")]
    MeanGainsForJoints(String),
    /// The run `mean-gains:` averages applied no PID gains.
    #[error("controller `{spec}`: {inner} applied no PID gains")]
    NoGains { spec: String, inner: String },
    #[error("controller `{spec}`: {inner} applied no per-joint PID gains")]
    NoJointGains { spec: String, inner: String },
}

/// A control document (a gains file, the arm's FC and QFI files, a force replay, a teaching
/// signal) or a controller spec that was refused, at its file and line.
pub type DocError = FormatError<DocProblem>;

/// What is wrong with a control document or a controller spec, carrying what was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DocProblem {
    /// The file itself (unreadable, not JSON, another format's tag, a bad dataset or KB).
    #[error(transparent)]
    Format(#[from] FormatProblem),
    #[error("controller `{spec}`: {problem}")]
    Spec { spec: String, problem: SpecProblem },
    /// A KB that cannot be a gain schedule, a replay out of order, a schedule that does not
    /// hold, a gate config that does not fit.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error("joints: expected [{{\"kp\", \"kd\", \"ki\"}}, …]: {0}")]
    JointGains(Cause<serde_json::Error>),
    #[error("joints[{0}]: gains must be finite numbers")]
    NonFiniteJoint(usize),
    #[error("joints: expected an array of KB documents, one per joint")]
    NoKbArray,
    /// A teaching signal merged with one recorded under another PID core.
    #[error("recorded under the PID core `{this}`, the first signal under `{first}`: one KB learns one core's gains")]
    SignalCores { first: String, this: String },
    /// A key a document does not have.
    #[error("unknown key `{key}` (expected {expected})")]
    UnknownKey { key: String, expected: String },
    /// A joint's KB document in an arm file that states a PID core of its own.
    #[error("pid: the arm's PID core is stated once, at the file's top, not per joint")]
    JointCore,
    #[error("joints: expected at least one KB")]
    NoKb,
    /// Several FC files for a chain, whose FCs are one file.
    #[error("{found} FC files for a chain of {joints} joints: expected one qfi-arm-fc file, a KB per joint")]
    FcFiles { found: usize, joints: usize },
    /// Joint `joint`'s KB of a chain's FC file.
    #[error("joints[{joint}]: {problem}")]
    Joint { joint: usize, problem: Box<DocProblem> },
    /// A chain's QFI file for another number of joints.
    #[error("expected {joints} links and 1..={joints} neighbours, found {links} links and {neighbours} neighbours")]
    LinkCount { joints: usize, links: usize, neighbours: usize },
    #[error("`state_schedule`: expected {{\"e\", \"de\", \"gains\"}}: {0}")]
    StateSchedule(Cause<serde_json::Error>),
    #[error("no `schedule` and `segment_s` metadata (not written by `qfi sco teach`)")]
    NoSchedule,
    #[error("teaching signal needs columns {} (missing `{missing}`)", columns.join(","))]
    SignalColumn { missing: &'static str, columns: &'static [&'static str] },
    #[error("data row {row}: `{column}` is {value} (a teaching signal must be finite)")]
    SignalNotFinite { row: usize, column: &'static str, value: f64 },
    #[error("{rows} rows, a teaching signal needs at least {needs}")]
    TsShort { rows: usize, needs: usize },
}

impl From<FormatError> for DocError {
    fn from(e: FormatError) -> Self {
        e.widen()
    }
}

/// The forms a chain's controller takes.
pub const CHAIN_SPECS: &str = "for a chain of joints expected pid:KP,KD,KI, pid:ARM-GAINS.json, fc:ARM-FC.json, qfi:ARM-FC.json@ARM-QFI.json or mean-gains:SPEC";

/// Why a controller spec (`KIND:ARGUMENT`) was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecProblem {
    #[error("expected KIND:ARGUMENT with KIND one of pid, fc, replay, schedule, qfi, mean-gains, lqr")]
    NoKind,
    #[error("nothing after `{0}:`")]
    NoArgument(String),
    /// A file for another number of joints than the chain has.
    #[error("{file}: {found} joints for a chain of {joints}")]
    Joints { file: String, found: usize, joints: usize },
    #[error(
        "expected pid:KP,KD,KI (three numbers) or pid:GAINS.json, then optionally the PID core's ,KEY=VALUE (tf, anti_windup, tt, derivative), found `{0}`"
    )]
    PidArgument(String),
    /// The LQR's weights.
    #[error(transparent)]
    Lqr(#[from] super::lqr::LqrError),
    /// The PID core's settings after the gains (DESIGN §4.2).
    #[error(transparent)]
    PidCore(#[from] crate::pid_core::CoreError),
    /// FCs fused by one gate that state different PID cores, with no core in the gate config.
    #[error("the FCs state different PID cores ({0}); state the QFI controller's in the gate config's `pid`")]
    FcCores(String),
    #[error("gains must be finite numbers")]
    NonFinite,
    /// `replay:` or `schedule:` for a chain.
    #[error("`{0}:` drives one loop; {CHAIN_SPECS}", CHAIN_SPECS = CHAIN_SPECS)]
    OneLoop(String),
    #[error("expected qfi:ARM-FC.json@ARM-QFI.json")]
    JointsQfi,
    #[error("expected qfi:KB1.json,KB2.json[:correlation][@CONFIG.json]")]
    Qfi,
    /// A correlation name, or a gate config that does not fit the KBs.
    #[error(transparent)]
    Gate(#[from] GateError),
    /// `mean-gains:` of a controller that applies no PID gains (a force replay, the LQR).
    #[error("`{0}:` applies no PID gains to average")]
    NoGainsToAverage(String),
    #[error("unknown controller kind `{0}`; {CHAIN_SPECS}", CHAIN_SPECS = CHAIN_SPECS)]
    UnknownJointsKind(String),
    #[error("unknown controller kind `{0}` (expected pid, fc, replay, schedule, qfi, mean-gains or lqr)")]
    UnknownKind(String),
}
