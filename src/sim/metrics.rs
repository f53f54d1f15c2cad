//! The cart-pole's (and the wheeled robot's) metrics of one run (DESIGN §3 keys) and why a
//! run failed.

use serde::Serialize;

use super::record::{Fields, Record};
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

impl Failure {
    /// The name the JSON uses (`pole_fell`, `diverged`).
    pub fn as_str(self) -> &'static str {
        match self {
            Failure::PoleFell => "pole_fell",
            Failure::Diverged => "diverged",
        }
    }
}

/// The metrics of one run (DESIGN §3 keys).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct BalanceMetrics {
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
    /// Each applied gain's total variation per second, Σ|g(k) − g(k−1)| / t_end: how fast the
    /// gains move (0 for a fixed PID); `None` without a PID.
    pub gain_tv: Option<Gains>,
    /// For QFI: the fraction of the gate's qubits whose probability was exactly 0 or 1 (no
    /// superposition); `None` without a gate.
    pub qubit_bound_fraction: Option<f64>,
}

impl BalanceMetrics {
    /// The run as a flat list of numbers, every field exactly ([`super::record`]):
    /// what a sharded report's part file keeps per run ([`from_record`](Self::from_record)
    /// reads it back). The failure is coded 0 (none), 1 (`pole_fell`) or 2 (`diverged`).
    pub fn to_record(&self) -> Vec<f64> {
        let failure = match self.failure {
            None => 0.0,
            Some(Failure::PoleFell) => 1.0,
            Some(Failure::Diverged) => 2.0,
        };
        Record::new()
            .nums(&[
                self.ise,
                self.iae,
                self.ise_dtheta,
                self.iae_dtheta,
                self.max_abs_theta_deg,
                self.final_abs_theta_deg,
                self.control_effort,
                self.entropy_plant,
                self.entropy_controller,
            ])
            .flag(self.failed)
            .num(failure)
            .num(self.t_end)
            .flag(self.settled)
            .count(self.nan_commands)
            .num(self.saturation_fraction)
            .opt_gains(self.gain_mean)
            .opt_gains(self.gain_sd)
            .opt_num(self.qubit_bound_fraction)
            .list(&self.no_rule_fraction)
            .opt_gains(self.gain_tv)
            .into_vec()
    }

    /// What no run of `spec` can give ([`crate::sim::scenario::Catalogue::record_problem`]).
    pub fn problem(&self, spec: &crate::control::ControllerSpec) -> Option<String> {
        let mut c = super::record::Checks::new()
            .nonneg("ise", self.ise)
            .nonneg("iae", self.iae)
            .nonneg("ise_dtheta", self.ise_dtheta)
            .nonneg("iae_dtheta", self.iae_dtheta)
            .nonneg("max_abs_theta_deg", self.max_abs_theta_deg)
            .nonneg("final_abs_theta_deg", self.final_abs_theta_deg)
            .nonneg("control_effort", self.control_effort)
            .finite("entropy_plant", self.entropy_plant)
            .finite("entropy_controller", self.entropy_controller)
            .nonneg("t_end", self.t_end)
            .fraction("saturation_fraction", self.saturation_fraction)
            .holds(self.failed == self.failure.is_some(), || {
                "a failure flag without its kind (or a kind without it)".into()
            })
            .holds(!(self.failed && self.settled), || "a run both failed and settled".into())
            .holds(
                self.gain_sd.is_some() == self.gain_mean.is_some()
                    && self.gain_tv.is_some() == self.gain_mean.is_some(),
                || "gain means without their spreads or variations".into(),
            )
            .controller(spec, &self.no_rule_fraction, self.qubit_bound_fraction, self.gain_mean.is_some());
        if let Some(g) = &self.gain_mean {
            c = c.gains("gain_mean", g, false);
        }
        for g in self.gain_sd.iter().chain(&self.gain_tv) {
            c = c.gains("gain_sd/gain_tv", g, true);
        }
        c.problem()
    }

    /// Reads [`to_record`](Self::to_record)'s list; `None` when it is not one.
    pub fn from_record(r: &[f64]) -> Option<BalanceMetrics> {
        let mut f = Fields::new(r);
        let m = BalanceMetrics {
            ise: f.num()?,
            iae: f.num()?,
            ise_dtheta: f.num()?,
            iae_dtheta: f.num()?,
            max_abs_theta_deg: f.num()?,
            final_abs_theta_deg: f.num()?,
            control_effort: f.num()?,
            entropy_plant: f.num()?,
            entropy_controller: f.num()?,
            failed: f.flag()?,
            failure: match f.num()? {
                0.0 => None,
                1.0 => Some(Failure::PoleFell),
                2.0 => Some(Failure::Diverged),
                _ => return None,
            },
            t_end: f.num()?,
            settled: f.flag()?,
            nan_commands: f.count()?,
            saturation_fraction: f.num()?,
            gain_mean: f.opt_gains()?,
            gain_sd: f.opt_gains()?,
            qubit_bound_fraction: f.opt_num()?,
            no_rule_fraction: f.list()?,
            gain_tv: f.opt_gains()?,
        };
        f.end(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_the_same_run_to_the_bit() {
        let full = BalanceMetrics {
            ise: 0.1 + 0.2,
            iae: f64::NAN,
            ise_dtheta: f64::INFINITY,
            iae_dtheta: -0.0,
            max_abs_theta_deg: 1e-300,
            final_abs_theta_deg: f64::NEG_INFINITY,
            control_effort: 123.456,
            entropy_plant: 5e-324,
            entropy_controller: 1.0 / 3.0,
            failed: true,
            failure: Some(Failure::Diverged),
            t_end: 7.25,
            settled: false,
            nan_commands: 3,
            no_rule_fraction: vec![0.5, f64::NAN],
            saturation_fraction: 0.01,
            gain_mean: Some(Gains { kp: 1.0, kd: 2.0, ki: 3.0 }),
            gain_sd: None,
            gain_tv: Some(Gains { kp: 2838.5, kd: -0.0, ki: f64::NAN }),
            qubit_bound_fraction: Some(0.0),
        };
        for m in [full, BalanceMetrics::default()] {
            let text: Vec<String> = m.to_record().iter().map(|x| format!("{x:?}")).collect();
            let back: Vec<f64> = text.iter().map(|t| t.parse().unwrap()).collect();
            let r = BalanceMetrics::from_record(&back).unwrap();
            assert_eq!(format!("{r:?}"), format!("{m:?}"));
            assert_eq!(
                r.to_record().iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                m.to_record().iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
        }
        let r = BalanceMetrics::default().to_record();
        assert!(BalanceMetrics::from_record(&r[..r.len() - 1]).is_none());
        assert!(BalanceMetrics::from_record(&[r.clone(), vec![1.0]].concat()).is_none());
        let mut bad = r.clone();
        bad[9] = 0.5;
        assert!(BalanceMetrics::from_record(&bad).is_none());
    }
}
