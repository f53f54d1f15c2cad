//! The teaching signal (DESIGN §6.1): a GA finds a step-coded gain schedule K(t) — one
//! (kp, kd, ki) per time segment — that minimises the criterion on the plant model, averaged
//! over noise seeds. The teaching signal is what that schedule's PID sees and does: the samples
//! (e, ė, ∫e) → (kp, kd, ki) of its runs. A TS can also be measured elsewhere (same columns).

use std::path::Path;

use super::criterion::Criterion;
use super::ga::{Fitness, Gene};
use super::pid::{GainCoding, mean_score};
pub use crate::control::teaching::{MissingColumn, SIGNAL_COLUMNS, TeachingSignal, samples_of};

/// Why a schedule's runs gave no teaching signal: a plant whose scenario records no trace, or
/// whose trace lacks a column the signal reads (a scenario's own inconsistency, refused rather
/// than written as a signal without those runs' samples).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SignalError {
    #[error("{plant}: its runs record no trace, so they give no teaching signal")]
    NoTrace { plant: String },
    #[error("{plant}: {missing}")]
    Column { plant: String, missing: MissingColumn },
}
use crate::control::{Gains, StateSchedule, TeachSchedule, TimeSchedule};
use crate::fuzzy::op::fmt_scalar;
use crate::sim::balance::BalanceLoop;
use crate::sim::scenario::{Design, RunMetrics};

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

/// The two codings by name (`--coding time|state`), before their segments or nodes are known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CodingKind {
    Time,
    State,
}

impl std::str::FromStr for CodingKind {
    type Err = crate::choice::UnknownName;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::choice::pick(s, &[("time", CodingKind::Time), ("state", CodingKind::State)])
    }
}

impl Coding {
    /// Checks a state coding's nodes (at least two finite, increasing ones on each axis).
    pub fn check(&self) -> Result<(), crate::control::ControllerError> {
        match self {
            Coding::Time { .. } => Ok(()),
            Coding::State { e, de } => {
                let zero = Gains { kp: 0.0, kd: 0.0, ki: 0.0 };
                StateSchedule::new(e.clone(), de.clone(), vec![zero; e.len() * de.len()]).map(|_| ())
            }
        }
    }

    /// Gain triples in the genome.
    pub fn triples(&self) -> usize {
        match self {
            Coding::Time { segments } => *segments,
            Coding::State { e, de } => e.len() * de.len(),
        }
    }
}

/// Finding the schedule: one gain triple per time segment (or state node) for every joint of
/// the scenario's PIDs, on its design situations. Generic over the [`Design`] part of the seam: the
/// cart-pole's one PID and the manipulator's one per joint are the same problem. The genome is
/// segment-major: `[segment 0: joint 1 (kp, kd, ki), joint 2, …], [segment 1: …]`, each triple
/// in the [`GainCoding`] given.
pub struct Teaching<S: Design = BalanceLoop> {
    pub scenario: S,
    /// The design situation and its variants (initial states, …): every candidate runs in
    /// each, with every noise seed, so the teaching signal covers the states they reach. They
    /// share one chain (the first says how many joints).
    pub situations: Vec<S::Situation>,
    pub criterion: Criterion<S::Metrics>,
    pub seeds: Vec<u64>,
    pub coding: Coding,
    pub gain_coding: GainCoding,
    /// Each gain's upper bound (the schedule's gains are in `[0, max]`; the signal records it as
    /// `max_gains`, the KB chain's default bound).
    pub max: [f64; 3],
    /// The PID core the schedules run with (DESIGN §4.2), recorded in the signal's `# pid:`
    /// line when it is not the default.
    pub core: crate::control::PidCore,
    joints: usize,
    genes: Vec<Gene>,
}

impl<S: Design> Teaching<S> {
    /// Gains below `max` in `gain_coding`, scheduled as `coding` says (refused when its nodes
    /// are not [`Coding::check`]ed good); `situations` must not be empty.
    pub fn new(
        scenario: S,
        situations: Vec<S::Situation>,
        criterion: Criterion<S::Metrics>,
        seeds: Vec<u64>,
        coding: Coding,
        max: [f64; 3],
        gain_coding: GainCoding,
    ) -> Result<Self, crate::control::ControllerError> {
        coding.check()?;
        let joints = situations.first().map_or(1, S::joints);
        let genes = (0..coding.triples() * joints).flat_map(|_| gain_coding.genes(max)).collect();
        let core = crate::control::PidCore::default();
        Ok(Teaching { scenario, situations, criterion, seeds, coding, gain_coding, max, core, joints, genes })
    }

    /// The schedules run with `core`.
    pub fn with_core(mut self, core: crate::control::PidCore) -> Self {
        self.core = core;
        self
    }

    /// The PIDs the schedule drives.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Segment length (s) of a time coding (the first situation's duration over the segments).
    pub fn segment(&self) -> f64 {
        match self.coding {
            Coding::Time { segments } => S::duration(&self.situations[0]) / segments as f64,
            Coding::State { .. } => f64::NAN,
        }
    }

    /// The genome that holds `gains` (one per joint) in every segment or node.
    pub fn constant(&self, gains: &[Gains]) -> Vec<f64> {
        (0..self.coding.triples()).flat_map(|_| self.gain_coding.encode(gains)).collect()
    }

    /// Joint `joint`'s gain triples in a genome (per segment, or per node in row-major order).
    pub fn schedule(&self, x: &[f64], joint: usize) -> Vec<Gains> {
        let n = self.joints;
        (0..self.coding.triples())
            .map(|k| {
                let at = 3 * (k * n + joint);
                self.gain_coding.decode_one([x[at], x[at + 1], x[at + 2]])
            })
            .collect()
    }

    /// Joint `joint`'s gain schedule in a genome.
    pub fn gain_schedule(&self, x: &[f64], joint: usize) -> TeachSchedule {
        match &self.coding {
            Coding::Time { .. } => TeachSchedule::Time { segments: self.schedule(x, joint), segment: self.segment() },
            Coding::State { e, de } => TeachSchedule::State(self.state_schedule(e, de, x, joint)),
        }
    }

    /// Joint `joint`'s state schedule over the nodes `e` × `de` (checked by [`Teaching::new`];
    /// the genes are finite and the count is the nodes').
    fn state_schedule(&self, e: &[f64], de: &[f64], x: &[f64], joint: usize) -> StateSchedule {
        StateSchedule::new(e.to_vec(), de.to_vec(), self.schedule(x, joint))
            .unwrap_or_else(|m| unreachable!("nodes checked when the coding was made: {m}"))
    }

    /// Joint `joint`'s metadata lines of the schedule (`schedule` + `segment_s`, or
    /// `state_schedule`), which `schedule:TS.csv` replays.
    pub fn schedule_meta(&self, x: &[f64], joint: usize) -> Vec<(String, String)> {
        match self.gain_schedule(x, joint) {
            TeachSchedule::Time { segments, segment } => vec![
                ("segment_s".into(), fmt_scalar(segment)),
                ("schedule".into(), serde_json::to_string(&segments).unwrap_or_default()),
            ],
            TeachSchedule::State(s) => {
                vec![("state_schedule".into(), serde_json::to_string(&s).unwrap_or_default())]
            }
        }
    }

    /// The PIDs of the schedule `x` in situation `s`.
    pub fn controller(&self, x: &[f64], s: &S::Situation) -> Box<dyn crate::control::Controller> {
        let joints = 0..self.joints;
        match &self.coding {
            Coding::Time { .. } => {
                let segment = self.segment();
                S::pid(s, joints.map(|j| TimeSchedule::new(self.schedule(x, j), segment)).collect(), &self.core)
            }
            Coding::State { e, de } => {
                S::pid(s, joints.map(|j| self.state_schedule(e, de, x, j)).collect(), &self.core)
            }
        }
    }

    /// The teaching signals of a schedule, one per joint: every control sample of its runs in
    /// every situation variant with every seed, and its provenance as metadata (the schedule's
    /// own lines last, which `schedule:TS.csv` replays).
    pub fn signals(
        &self,
        x: &[f64],
        fitness: f64,
        about: &SignalProvenance<'_>,
    ) -> Result<Vec<TeachingSignal>, SignalError> {
        let mut out: Vec<TeachingSignal> = (0..self.joints).map(|j| self.signal_meta(x, j, fitness, about)).collect();
        for s in &self.situations {
            let columns: Vec<[String; 7]> = (0..self.joints).map(|j| S::signal_columns(s, j)).collect();
            for &seed in &self.seeds {
                let run = self.scenario.run_recorded(s, self.controller(x, s).as_mut(), seed);
                let plant = about.plant.to_string();
                let tr = run.trace.ok_or_else(|| SignalError::NoTrace { plant: plant.clone() })?;
                for (signal, names) in out.iter_mut().zip(&columns) {
                    let names = std::array::from_fn(|k| names[k].as_str());
                    let rows = samples_of(&tr.columns, &tr.rows, names, run.metrics.failed())
                        .map_err(|missing| SignalError::Column { plant: plant.clone(), missing })?;
                    signal.rows.extend(rows);
                }
            }
        }
        Ok(out)
    }

    /// The signal of a schedule with one PID (see [`Teaching::signals`]).
    pub fn signal(&self, x: &[f64], fitness: f64, about: &SignalProvenance<'_>) -> Result<TeachingSignal, SignalError> {
        Ok(self.signals(x, fitness, about)?.swap_remove(0))
    }

    fn signal_meta(&self, x: &[f64], joint: usize, fitness: f64, about: &SignalProvenance<'_>) -> TeachingSignal {
        let mut meta = vec![("plant".into(), about.plant.to_string())];
        if self.joints > 1 {
            meta.push(("joint".into(), (joint + 1).to_string()));
        }
        meta.extend([
            ("situation".into(), S::situation_name(&self.situations[0]).to_string()),
            ("criterion".into(), self.criterion.to_string()),
            ("noise_seeds".into(), format!("{:?}", self.seeds)),
        ]);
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
        if let Some(f) = about.design_family {
            meta.push((crate::control::spec::FAMILY_KEY.into(), serde_json::to_string(f).unwrap_or_default()));
        }
        meta.push(("max_gains".into(), self.max.map(fmt_scalar).join(",")));
        if !self.core.is_default() {
            meta.push((crate::control::teaching::CORE_KEY.into(), self.core.items().join(",")));
        }
        meta.extend(self.schedule_meta(x, joint));
        TeachingSignal { rows: Vec::new(), meta }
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
    /// The design family whose first draws were among the design situations.
    pub design_family: Option<&'a crate::control::spec::DesignDraws>,
}

impl<S: Design + std::fmt::Debug> Fitness for Teaching<S>
where
    S::Situation: serde::Serialize,
{
    fn genes(&self) -> &[Gene] {
        &self.genes
    }

    fn evaluate(&self, x: &[f64]) -> f64 {
        let make = |s: &S::Situation| Some(self.controller(x, s));
        mean_score(&self.scenario, &self.situations, &self.criterion, &self.seeds, &make)
    }

    fn fingerprint(&self) -> String {
        let coding = match &self.coding {
            Coding::Time { segments } => format!("segments={segments}"),
            Coding::State { e, de } => format!("state e={e:?} de={de:?}"),
        };
        let defs: Vec<String> = self.situations.iter().map(|s| serde_json::to_string(s).unwrap_or_default()).collect();
        format!(
            "teaching {:?} criterion={} seeds={:?} {coding} {:?} genes={:?} situation={}",
            self.scenario,
            self.criterion,
            self.seeds,
            self.gain_coding,
            self.genes,
            defs.join(" ")
        ) + &super::pid::core_fingerprint(&self.core)
    }
}
