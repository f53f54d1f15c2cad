//! The cart-pole's (and the wheeled robot's) metrics of one run (DESIGN §3 keys) and why a
//! run failed.

use serde::Serialize;

use crate::control::Gains;

/// Why a run failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// `|θ|` exceeded the failure angle.
    PoleFell,
    /// A state became non-finite.
    Diverged,
}

/// The metrics of one run (DESIGN §3 keys).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Metrics {
    /// ∫θ² dt (rad²·s).
    pub ise: f64,
    /// ∫|θ| dt (rad·s).
    pub iae: f64,
    /// ∫θ̇² dt.
    pub ise_dtheta: f64,
    /// ∫|θ̇| dt.
    pub iae_dtheta: f64,
    pub max_abs_theta_deg: f64,
    pub final_abs_theta_deg: f64,
    /// ∫u² dt (N²·s), of the saturated command.
    pub control_effort: f64,
    /// S_θ + S_z: the plant's entropy production (eq. 5), integrated.
    pub entropy_plant: f64,
    /// S_u = ∫kd·ė² dt: the controller's.
    pub entropy_controller: f64,
    pub failed: bool,
    pub failure: Option<Failure>,
    /// Time of failure, or the run's end (s): the metrics cover [0, t_end].
    pub t_end: f64,
    /// |θ| ≤ 1° over the last 20 % of the run.
    pub settled: bool,
    /// Samples at which the controller produced no finite command (applied as 0 N).
    pub nan_commands: usize,
    /// Per fuzzy controller: the fraction of samples at which none of its rules fired (it
    /// then gave its no-rule-fired value). Empty for a controller without FCs.
    pub no_rule_fraction: Vec<f64>,
    /// The fraction of samples whose applied command was at the force limit.
    pub saturation_fraction: f64,
    /// The time means of the applied gains over the samples run (`None` without a PID): the
    /// gains of the `mean-gains:` baseline.
    pub gain_mean: Option<Gains>,
    /// The within-run standard deviations of the applied gains (`None` without a PID).
    pub gain_sd: Option<Gains>,
    /// For QFI: the fraction of the gate's qubits whose probability was exactly 0 or 1 (no
    /// superposition); `None` without a gate.
    pub qubit_bound_fraction: Option<f64>,
}
