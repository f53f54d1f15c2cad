//! The teaching signal (DESIGN §6.1): a GA finds a step-coded gain schedule K(t) — one
//! (kp, kd, ki) per time segment — that minimises the criterion on the plant model, averaged
//! over noise seeds. The teaching signal is what that schedule's PID sees and does: the samples
//! (e, ė, ∫e) → (kp, kd, ki) of its runs. A TS can also be measured elsewhere (same columns).

use std::path::Path;

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use super::pid::mean_score;
pub use crate::control::teaching::{TS_COLUMNS, TeachingSignal, samples_of};
use crate::control::{Gains, PidController, StateSchedule, TeachSchedule, TimeSchedule};
use crate::fuzzy::op::fmt_scalar;
use crate::plant::CartPoleModel;
use crate::sim::report::CartPoleLoop;
use crate::sim::{Situation, simulate_cartpole};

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
    /// with every seed, and its provenance as metadata (the schedule's own lines last, which
    /// `schedule:TS.csv` replays).
    pub fn signal(&self, x: &[f64], fitness: f64, about: &SignalProvenance<'_>) -> TeachingSignal {
        let mut rows = Vec::new();
        for s in &self.situations {
            for &seed in &self.seeds {
                let out = simulate_cartpole(s, self.model, self.controller(x, s).as_mut(), seed, true);
                if let Some(tr) = out.trace {
                    rows.extend(samples_of(&tr.columns, &tr.rows, TS_COLUMNS, out.metrics.failed).unwrap_or_default());
                }
            }
        }
        let mut meta = vec![
            ("plant".into(), about.plant.to_string()),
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
        if let Some(p) = about.start_from {
            meta.push(("start_from".into(), p.display().to_string()));
        }
        meta.push(("seed".into(), about.seed.to_string()));
        meta.push(("generations".into(), about.generations.to_string()));
        if !about.variant_keys.is_empty() {
            meta.push(("variant_keys".into(), about.variant_keys.join(" ")));
        }
        meta.extend(self.schedule_meta(x));
        TeachingSignal { rows, meta }
    }
}

/// What a teaching signal records of how it was made, besides the problem itself.
#[derive(Debug, Clone, Copy)]
pub struct SignalProvenance<'a> {
    /// The plant's name (`cartpole`, `wip`, …).
    pub plant: &'a str,
    /// The gains file the GA started from.
    pub start_from: Option<&'a Path>,
    /// The GA's seed and the generations it ran.
    pub seed: u64,
    pub generations: usize,
    /// The `--variants` specs the situations were made from.
    pub variant_keys: &'a [String],
}

impl Fitness for Teaching {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        let make = |s: &Situation| Some(self.controller(x, s));
        mean_score(&CartPoleLoop { model: self.model }, &self.situations, &self.criterion, &self.seeds, &make)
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
