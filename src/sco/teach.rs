//! The teaching signal (DESIGN §6.1): a GA finds a step-coded gain schedule K(t) — one
//! (kp, kd, ki) per time segment — that minimises the criterion on the plant model, averaged
//! over noise seeds. The teaching signal is what that schedule's PID sees and does: the samples
//! (e, ė, ∫e) → (kp, kd, ki) of its runs. A TS can also be measured elsewhere (same columns).

use std::fmt::Write as _;
use std::path::Path;

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use crate::control::{Gains, PidController, ScheduledPid, TimeSchedule};
use crate::fuzzy::format::FormatError;
use crate::fuzzy::format::dataset::read_dataset;
use crate::fuzzy::op::fmt_scalar;
use crate::plant::CartPoleModel;
use crate::sim::{Situation, simulate_cartpole};

/// Finding the schedule.
pub struct Teaching {
    pub situation: Situation,
    pub model: CartPoleModel,
    pub criterion: Criterion,
    pub seeds: Vec<u64>,
    pub segments: usize,
    genes: Vec<Gene>,
}

impl Teaching {
    /// `segments` equal segments over the run; gains within `[0, max]`.
    pub fn new(
        situation: Situation,
        model: CartPoleModel,
        criterion: Criterion,
        seeds: Vec<u64>,
        segments: usize,
        max: [f64; 3],
    ) -> Self {
        let genes = (0..segments).flat_map(|_| max.map(|hi| Gene::Real { lo: 0.0, hi })).collect();
        Teaching { situation, model, criterion, seeds, segments, genes }
    }

    /// Segment length (s).
    pub fn segment(&self) -> f64 {
        self.situation.duration / self.segments as f64
    }

    /// The schedule a genome encodes.
    pub fn schedule(&self, x: &[f64]) -> Vec<Gains> {
        x.chunks_exact(3).map(|g| Gains { kp: g[0], kd: g[1], ki: g[2] }).collect()
    }

    fn controller(&self, x: &[f64]) -> ScheduledPid {
        PidController::new(
            TimeSchedule::new(self.schedule(x), self.segment()),
            self.situation.ts,
            self.situation.plant.u_max(),
        )
    }

    /// The teaching signal of a schedule: every sample of its runs on every seed.
    pub fn signal(&self, x: &[f64], fitness: f64) -> TeachingSignal {
        let mut rows = Vec::new();
        for &seed in &self.seeds {
            let mut c = self.controller(x);
            let out = simulate_cartpole(&self.situation, self.model, &mut c, seed, true);
            if let Some(tr) = out.trace {
                let col = |n: &str| tr.columns.iter().position(|c| c == n).unwrap_or(0);
                let idx = ["t", "e", "de", "ie", "kp", "kd", "ki"].map(col);
                // The last row repeats the final state without a new sample.
                let n = tr.rows.len().saturating_sub(usize::from(!out.metrics.failed));
                rows.extend(tr.rows[..n].iter().map(|r| idx.map(|i| r[i])));
            }
        }
        TeachingSignal {
            rows,
            meta: vec![
                ("plant".into(), format!("{:?}", self.model)),
                ("situation".into(), self.situation.name.clone()),
                ("criterion".into(), self.criterion.to_string()),
                ("noise_seeds".into(), format!("{:?}", self.seeds)),
                ("segments".into(), self.segments.to_string()),
                ("fitness".into(), fmt_scalar(fitness)),
            ],
        }
    }
}

impl Fitness for Teaching {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        let s = &self.situation;
        self.seeds
            .iter()
            .map(|&seed| {
                let mut c = self.controller(x);
                let m = simulate_cartpole(s, self.model, &mut c, seed, false).metrics;
                self.criterion.penalised(&m, s.duration)
            })
            .sum::<f64>()
            / self.seeds.len() as f64
    }

    fn fingerprint(&self) -> String {
        format!(
            "teaching model={:?} criterion={} seeds={:?} segments={} genes={:?} situation={}",
            self.model,
            self.criterion,
            self.seeds,
            self.segments,
            self.genes,
            serde_json::to_string(&self.situation).unwrap_or_default()
        )
    }
}

/// Samples `(t, e, ė, ∫e) → (kp, kd, ki)`, with `key: value` metadata.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TeachingSignal {
    pub rows: Vec<[f64; 7]>,
    pub meta: Vec<(String, String)>,
}

/// The columns of a teaching-signal CSV.
pub const TS_COLUMNS: [&str; 7] = ["t", "e", "de", "ie", "kp", "kd", "ki"];

impl TeachingSignal {
    /// CSV: `# key: value` header comments, then `t,e,de,ie,kp,kd,ki` rows.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        for (k, v) in &self.meta {
            let _ = writeln!(s, "# {k}: {v}");
        }
        s.push_str(&TS_COLUMNS.join(","));
        s.push('\n');
        for r in &self.rows {
            let fields: Vec<String> = r.iter().map(|v| fmt_scalar(*v)).collect();
            s.push_str(&fields.join(","));
            s.push('\n');
        }
        s
    }

    /// Reads a TS CSV (ours, or measured elsewhere with the same columns): every column
    /// present, every value finite, at least `min_rows` rows.
    pub fn read(path: &Path, min_rows: usize) -> Result<Self, FormatError> {
        let ds = read_dataset(path)?;
        let mut idx = [0usize; 7];
        for (k, name) in TS_COLUMNS.iter().enumerate() {
            idx[k] = ds.columns.iter().position(|c| c == name).ok_or_else(|| {
                FormatError::at(1, format!("teaching signal needs columns {} (missing `{name}`)", TS_COLUMNS.join(",")))
                    .in_file(path)
            })?;
        }
        let mut rows = Vec::with_capacity(ds.rows.len());
        for (r, row) in ds.rows.iter().enumerate() {
            let v = idx.map(|i| row[i]);
            if let Some(bad) = v.iter().position(|x| !x.is_finite()) {
                return Err(FormatError::whole(format!(
                    "{}: data row {}: `{}` is {} (a teaching signal must be finite)",
                    path.display(),
                    r + 1,
                    TS_COLUMNS[bad],
                    v[bad]
                )));
            }
            rows.push(v);
        }
        if rows.len() < min_rows {
            return Err(FormatError::whole(format!(
                "{}: {} rows, a teaching signal needs at least {min_rows}",
                path.display(),
                rows.len()
            )));
        }
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let meta = text
            .lines()
            .take_while(|l| l.starts_with('#'))
            .filter_map(|l| {
                l.trim_start_matches('#').split_once(':').map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
            })
            .collect();
        Ok(TeachingSignal { rows, meta })
    }
}
