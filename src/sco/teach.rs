//! The teaching signal (DESIGN §6.1): a GA finds a step-coded gain schedule K(t) — one
//! (kp, kd, ki) per time segment — that minimises the criterion on the plant model, averaged
//! over noise seeds. The teaching signal is what that schedule's PID sees and does: the samples
//! (e, ė, ∫e) → (kp, kd, ki) of its runs. A TS can also be measured elsewhere (same columns).

use std::fmt::Write as _;
use std::path::Path;

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use crate::control::{Gains, PidController, StateSchedule, TeachSchedule, TimeSchedule};
use crate::fuzzy::format::FormatError;
use crate::fuzzy::format::dataset::read_dataset;
use crate::fuzzy::op::fmt_scalar;
use crate::plant::CartPoleModel;
use crate::sim::{Situation, simulate_cartpole, simulate_cartpole_metrics};

/// How the teaching GA's genome codes the gains.
#[derive(Debug, Clone, PartialEq)]
pub enum Coding {
    /// The paper's step-coded K(t): one gain triple per time segment. K is a function of time
    /// only, the same in every run, so a KB trained on it can learn only an average.
    Time { segments: usize },
    /// A state schedule: one gain triple per node of a grid over |e| × |ė|, interpolated
    /// ([`StateSchedule`]), so K depends on the state the loop is in, not on the clock.
    State { e: Vec<f64>, de: Vec<f64> },
}

impl Coding {
    /// Gain triples in the genome.
    pub fn triples(&self) -> usize {
        match self {
            Coding::Time { segments } => *segments,
            Coding::State { e, de } => e.len() * de.len(),
        }
    }
}

/// Finding the schedule.
pub struct Teaching {
    /// The design situation and its variants (initial states, …): every candidate runs in
    /// each, with every noise seed, so the teaching signal covers the states they reach.
    pub situations: Vec<Situation>,
    pub model: CartPoleModel,
    pub criterion: Criterion,
    pub seeds: Vec<u64>,
    pub coding: Coding,
    genes: Vec<Gene>,
}

impl Teaching {
    /// Gains within `[0, max]`, coded as `coding` says; `situations` must not be empty.
    pub fn new(
        situations: Vec<Situation>,
        model: CartPoleModel,
        criterion: Criterion,
        seeds: Vec<u64>,
        coding: Coding,
        max: [f64; 3],
    ) -> Self {
        let genes = (0..coding.triples()).flat_map(|_| max.map(|hi| Gene::Real { lo: 0.0, hi })).collect();
        Teaching { situations, model, criterion, seeds, coding, genes }
    }

    /// Segment length (s) of a time coding (the first situation's duration over the segments).
    pub fn segment(&self) -> f64 {
        match self.coding {
            Coding::Time { segments } => self.situations[0].duration / segments as f64,
            Coding::State { .. } => f64::NAN,
        }
    }

    /// The gain triples a genome encodes (per segment, or per node in row-major order).
    pub fn schedule(&self, x: &[f64]) -> Vec<Gains> {
        x.chunks_exact(3).map(|g| Gains { kp: g[0], kd: g[1], ki: g[2] }).collect()
    }

    /// The gain schedule a genome encodes.
    pub fn gain_schedule(&self, x: &[f64]) -> TeachSchedule {
        match &self.coding {
            Coding::Time { .. } => TeachSchedule::Time { segments: self.schedule(x), segment: self.segment() },
            Coding::State { e, de } => TeachSchedule::State(
                StateSchedule::new(e.clone(), de.clone(), self.schedule(x))
                    .unwrap_or_else(|m| unreachable!("nodes checked when the coding was made: {m}")),
            ),
        }
    }

    /// The schedule's metadata lines (`schedule` + `segment_s`, or `state_schedule`), which
    /// `schedule:TS.csv` replays.
    pub fn schedule_meta(&self, x: &[f64]) -> Vec<(String, String)> {
        match self.gain_schedule(x) {
            TeachSchedule::Time { segments, segment } => vec![
                ("segment_s".into(), fmt_scalar(segment)),
                ("schedule".into(), serde_json::to_string(&segments).unwrap_or_default()),
            ],
            TeachSchedule::State(s) => {
                vec![("state_schedule".into(), serde_json::to_string(&s).unwrap_or_default())]
            }
        }
    }

    /// The PID of the schedule `x` in situation `s`.
    fn controller(&self, x: &[f64], s: &Situation) -> Box<dyn crate::control::Controller> {
        let (ts, u_max) = (s.ts, s.plant.u_max());
        match self.gain_schedule(x) {
            TeachSchedule::Time { segments, segment } => {
                Box::new(PidController::new(TimeSchedule::new(segments, segment), ts, u_max))
            }
            TeachSchedule::State(sched) => Box::new(PidController::new(sched, ts, u_max)),
        }
    }

    /// The teaching signal of a schedule: every sample of its runs in every situation variant
    /// with every seed.
    pub fn signal(&self, x: &[f64], fitness: f64) -> TeachingSignal {
        let mut rows = Vec::new();
        for s in &self.situations {
            for &seed in &self.seeds {
                let out = simulate_cartpole(s, self.model, self.controller(x, s).as_mut(), seed, true);
                if let Some(tr) = out.trace {
                    let col = |n: &str| tr.columns.iter().position(|c| c == n).unwrap_or(0);
                    let idx = ["t", "e", "de", "ie", "kp", "kd", "ki"].map(col);
                    // The last row repeats the final state without a new sample.
                    let n = tr.rows.len().saturating_sub(usize::from(!out.metrics.failed));
                    rows.extend(tr.rows[..n].iter().map(|r| idx.map(|i| r[i])));
                }
            }
        }
        let mut meta = vec![
            ("plant".into(), format!("{:?}", self.model)),
            ("situation".into(), self.situations[0].name.clone()),
            ("criterion".into(), self.criterion.to_string()),
            ("noise_seeds".into(), format!("{:?}", self.seeds)),
        ];
        match &self.coding {
            Coding::Time { segments } => meta.push(("segments".into(), segments.to_string())),
            Coding::State { e, de } => {
                meta.push(("coding".into(), "state".into()));
                meta.push(("nodes".into(), format!("e {e:?} × de {de:?}")));
            }
        }
        if self.situations.len() > 1 {
            meta.push(("variants".into(), self.situations.len().to_string()));
        }
        meta.push(("fitness".into(), fmt_scalar(fitness)));
        TeachingSignal { rows, meta }
    }
}

impl Fitness for Teaching {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        let mut total = 0.0;
        for s in &self.situations {
            for &seed in &self.seeds {
                let m = simulate_cartpole_metrics(s, self.model, self.controller(x, s).as_mut(), seed);
                total += self.criterion.penalised(&m, s.duration);
            }
        }
        total / (self.situations.len() * self.seeds.len()) as f64
    }

    fn fingerprint(&self) -> String {
        let coding = match &self.coding {
            Coding::Time { segments } => format!("segments={segments}"),
            Coding::State { e, de } => format!("state e={e:?} de={de:?}"),
        };
        let defs: Vec<String> = self.situations.iter().map(|s| serde_json::to_string(s).unwrap_or_default()).collect();
        format!(
            "teaching model={:?} criterion={} seeds={:?} {coding} genes={:?} situation={}",
            self.model,
            self.criterion,
            self.seeds,
            self.genes,
            defs.join(" ")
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
