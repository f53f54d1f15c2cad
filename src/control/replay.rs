//! Force replay: `replay:FORCES.csv` applies force `u` from time `t` on, held until the next
//! row (columns `t,u`).

use std::path::Path;

use super::Controller;
use super::DocError;
use crate::fuzzy::format::FormatProblem;
use crate::fuzzy::format::dataset::read_dataset;

/// A piecewise-constant force schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    times: Vec<f64>,
    forces: Vec<f64>,
    next: usize,
}

impl Replay {
    /// From `(t, u)` rows with strictly increasing, finite times and finite forces.
    pub fn new(rows: Vec<(f64, f64)>) -> Result<Self, super::ControllerError> {
        use super::ControllerError;
        if rows.is_empty() {
            return Err(ControllerError::NoRows);
        }
        for (k, &(t, u)) in rows.iter().enumerate() {
            if !t.is_finite() || !u.is_finite() {
                return Err(ControllerError::ReplayNotFinite { row: k + 1, t, u });
            }
            if k > 0 && t <= rows[k - 1].0 {
                return Err(ControllerError::ReplayOrder { row: k + 1, t, previous: rows[k - 1].0 });
            }
        }
        Ok(Replay { times: rows.iter().map(|r| r.0).collect(), forces: rows.iter().map(|r| r.1).collect(), next: 0 })
    }

    /// Reads a CSV with columns `t` and `u`.
    pub fn read(path: &Path) -> Result<Self, DocError> {
        let ds = read_dataset(path)?;
        let col = |name: &'static str| {
            ds.columns.iter().position(|c| c == name).ok_or_else(|| {
                DocError::at(1, FormatProblem::NoColumn { name, columns: ds.columns.clone() }).in_file(path)
            })
        };
        let (ti, ui) = (col("t")?, col("u")?);
        let rows = ds.rows.iter().map(|r| (r[ti], r[ui])).collect();
        Replay::new(rows).map_err(|e| DocError::whole(e).in_file(path))
    }

    /// The force at time `t` (0 before the first row).
    pub fn force_at(&mut self, t: f64) -> f64 {
        // Samples arrive in order; step forward (and back if reset).
        if self.next > 0 && t < self.times[self.next - 1] {
            self.next = 0;
        }
        while self.next < self.times.len() && self.times[self.next] <= t + 1e-12 {
            self.next += 1;
        }
        if self.next == 0 { 0.0 } else { self.forces[self.next - 1] }
    }
}

impl Controller for Replay {
    fn control(&mut self, t: f64, _y: &[f64], u: &mut [f64]) {
        u[0] = self.force_at(t);
    }

    fn reset(&mut self) {
        self.next = 0;
    }
}
