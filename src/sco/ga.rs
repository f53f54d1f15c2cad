//! The one genetic-algorithm engine of the SCO chain.
//!
//! Real-coded genomes within bounds (integer genes are reals rounded on use), tournament
//! selection, SBX or BLX-α crossover, polynomial or Gaussian mutation, elitism. Fitness is a
//! trait and is minimised; it is evaluated in parallel (rayon) and collected in population
//! order, so a seed gives the same run whatever the number of threads. Each generation draws
//! from its own generator, seeded from the run's seed and the generation number, so a run
//! resumed from a checkpoint (population, fitness, statistics) continues exactly as an
//! uninterrupted one would.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One gene's domain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Gene {
    Real {
        lo: f64,
        hi: f64,
    },
    /// An integer in `[lo, hi]`, carried as a real and rounded by [`Gene::decode`].
    Int {
        lo: i64,
        hi: i64,
    },
}

impl Gene {
    fn range(&self) -> (f64, f64) {
        match *self {
            Gene::Real { lo, hi } => (lo, hi),
            // Half a unit beyond each end so both end values are as likely as the others.
            Gene::Int { lo, hi } => (lo as f64 - 0.499_999, hi as f64 + 0.499_999),
        }
    }

    /// The gene's value as the problem sees it.
    pub fn decode(&self, x: f64) -> f64 {
        match *self {
            Gene::Real { .. } => x,
            Gene::Int { lo, hi } => x.round().clamp(lo as f64, hi as f64),
        }
    }

    pub fn clamp(&self, x: f64) -> f64 {
        let (lo, hi) = self.range();
        x.clamp(lo, hi)
    }
}

/// A problem: its genes and its fitness (lower is better).
pub trait Fitness: Sync {
    fn genes(&self) -> &[Gene];
    /// The fitness of a genome (already decoded: integer genes are whole numbers).
    fn evaluate(&self, genome: &[f64]) -> f64;
    /// Identifies the problem in checkpoints, so a checkpoint of another problem is refused.
    fn fingerprint(&self) -> String;
    /// True when evaluations could not be completed (a lost link, Ctrl-C inside a long
    /// evaluation): the run stops at once with [`GaError::Aborted`], writing no checkpoint of the
    /// half-evaluated generation.
    fn aborted(&self) -> bool {
        false
    }
    /// True when a genome always gets the same fitness (a simulation, a fit to data): a
    /// genome identical to one of the previous generation's, or to another of the same batch,
    /// then takes that fitness without being run again, and the run is the same bits. False
    /// for a physical plant, where every run is a new measurement.
    fn repeatable(&self) -> bool {
        true
    }
}

/// Crossover operators.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Crossover {
    /// Simulated binary crossover with distribution index `eta`.
    Sbx { eta: f64 },
    /// Blend crossover BLX-α.
    Blx { alpha: f64 },
}

/// Mutation operators.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Mutation {
    /// Polynomial mutation with distribution index `eta`.
    Polynomial { eta: f64 },
    /// Gaussian noise of `sigma` times the gene's range.
    Gaussian { sigma: f64 },
}

/// The engine's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaConfig {
    pub population: usize,
    pub generations: usize,
    pub tournament: usize,
    pub crossover: Crossover,
    pub crossover_rate: f64,
    pub mutation: Mutation,
    /// Per-gene mutation probability (`None`: one over the number of genes).
    pub mutation_rate: Option<f64>,
    /// Best individuals copied unchanged into the next generation.
    pub elitism: usize,
    pub seed: u64,
    /// Stop when the best fitness is at or below this.
    pub target: Option<f64>,
    /// Stop after this many generations without improvement of the best.
    pub stall: Option<usize>,
    /// Stop after this much wall time (checked between generations).
    #[serde(with = "opt_secs")]
    pub time_budget: Option<Duration>,
}

mod opt_secs {
    use serde::{Deserialize, Deserializer, Serializer};
    use std::time::Duration;

    pub fn serialize<S: Serializer>(d: &Option<Duration>, s: S) -> Result<S::Ok, S::Error> {
        match d {
            Some(d) => s.serialize_some(&d.as_secs_f64()),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Duration>, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.filter(|s| s.is_finite() && *s >= 0.0).map(Duration::from_secs_f64))
    }
}

impl Default for GaConfig {
    fn default() -> Self {
        GaConfig {
            population: 40,
            generations: 50,
            tournament: 3,
            crossover: Crossover::Sbx { eta: 15.0 },
            crossover_rate: 0.9,
            mutation: Mutation::Polynomial { eta: 20.0 },
            mutation_rate: None,
            elitism: 2,
            seed: 1,
            target: None,
            stall: None,
            time_budget: None,
        }
    }
}

/// A GA setting or a genome refused before any evaluation, with the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaError {
    #[error("population: expected 2..={max}, found {0}", max = crate::limits::MAX_POPULATION)]
    Population(usize),
    #[error(
        "population × genes: {population} × {genes} candidates' genes, at most {} in one generation",
        crate::limits::MAX_POPULATION_GENES
    )]
    PopulationGenes { population: usize, genes: usize },
    #[error("tournament: expected 1..={population}, found {found}")]
    Tournament { population: usize, found: usize },
    #[error("elitism: expected fewer than the population ({population}), found {found}")]
    Elitism { population: usize, found: usize },
    #[error("crossover rate: expected 0..1, found {0}")]
    CrossoverRate(f64),
    #[error("mutation rate: expected 0..1, found {0}")]
    MutationRate(f64),
    #[error("crossover/mutation parameters must be finite and non-negative")]
    Operators,
    #[error("the problem has no genes")]
    NoGenes,
    #[error("gene {index}: bounds {gene:?} are not an interval")]
    Gene { index: usize, gene: Gene },
    #[error("{}: cannot read checkpoint: {message}", .path.display())]
    CheckpointRead { path: PathBuf, message: String },
    #[error("{}:{line}: not a GA checkpoint: {message}", .path.display())]
    NotACheckpoint { path: PathBuf, line: usize, message: String },
    #[error("{}: not a qfi GA checkpoint (format {format} version {version})", .path.display())]
    CheckpointFormat { path: PathBuf, format: String, version: u32 },
    #[error("{}: checkpoint of another problem ({found}), not of {problem}", .path.display())]
    OtherProblem { path: PathBuf, found: String, problem: String },
    #[error("{}: checkpoint made with other GA settings ({settings:?})", .path.display())]
    OtherSettings { path: PathBuf, settings: Box<GaConfig> },
    #[error("{}: checkpoint population does not match", .0.display())]
    CheckpointPopulation(PathBuf),
    /// A checkpoint whose state this problem cannot continue from (edited or damaged).
    #[error("{}: checkpoint state: {what}", .path.display())]
    CheckpointState { path: PathBuf, what: InvalidState },
    #[error("{}: cannot write checkpoint: {message}", .path.display())]
    CheckpointWrite { path: PathBuf, message: String },
    /// The problem said its evaluations could not be completed ([`Fitness::aborted`]).
    #[error("the evaluations were aborted")]
    Aborted,
}

/// A [`GaConfig`] whose parameters passed [`GaConfig::check`].
#[derive(Debug, Clone, PartialEq)]
pub struct ValidGaConfig(GaConfig);

impl std::ops::Deref for ValidGaConfig {
    type Target = GaConfig;
    fn deref(&self) -> &GaConfig {
        &self.0
    }
}

impl GaConfig {
    /// Checks the parameters once, before any evaluation (the genome is checked by
    /// [`check_genes`], when a problem is run).
    pub fn check(&self) -> Result<ValidGaConfig, GaError> {
        if !(2..=crate::limits::MAX_POPULATION).contains(&self.population) {
            return Err(GaError::Population(self.population));
        }
        if self.tournament == 0 || self.tournament > self.population {
            return Err(GaError::Tournament { population: self.population, found: self.tournament });
        }
        if self.elitism >= self.population {
            return Err(GaError::Elitism { population: self.population, found: self.elitism });
        }
        if !(0.0..=1.0).contains(&self.crossover_rate) {
            return Err(GaError::CrossoverRate(self.crossover_rate));
        }
        if let Some(r) = self.mutation_rate
            && !(0.0..=1.0).contains(&r)
        {
            return Err(GaError::MutationRate(r));
        }
        let ok = match self.crossover {
            Crossover::Sbx { eta } => eta.is_finite() && eta >= 0.0,
            Crossover::Blx { alpha } => alpha.is_finite() && alpha >= 0.0,
        } && match self.mutation {
            Mutation::Polynomial { eta } => eta.is_finite() && eta >= 0.0,
            Mutation::Gaussian { sigma } => sigma.is_finite() && sigma > 0.0,
        };
        if !ok {
            return Err(GaError::Operators);
        }
        Ok(ValidGaConfig(self.clone()))
    }

    /// [`GaConfig::check`], then [`check_genes`].
    pub fn check_for(&self, genes: &[Gene]) -> Result<ValidGaConfig, GaError> {
        let valid = self.check()?;
        check_genes(genes)?;
        if self.population.saturating_mul(genes.len()) > crate::limits::MAX_POPULATION_GENES {
            return Err(GaError::PopulationGenes { population: self.population, genes: genes.len() });
        }
        Ok(valid)
    }
}

/// A genome's genes: at least one, each an interval.
pub fn check_genes(genes: &[Gene]) -> Result<(), GaError> {
    if genes.is_empty() {
        return Err(GaError::NoGenes);
    }
    for (index, g) in genes.iter().enumerate() {
        let sane = match *g {
            Gene::Real { lo, hi } => lo.is_finite() && hi.is_finite() && lo <= hi,
            Gene::Int { lo, hi } => lo <= hi,
        };
        if !sane {
            return Err(GaError::Gene { index, gene: *g });
        }
    }
    Ok(())
}

/// Statistics of one generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Generation {
    pub generation: usize,
    pub best: f64,
    pub mean: f64,
    pub evaluations: usize,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Generations,
    Target,
    Stall,
    TimeBudget,
    Interrupted,
}

/// The state of a run: what a checkpoint holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaState {
    /// Generations completed (the population is generation `generation`'s).
    pub generation: usize,
    pub population: Vec<Vec<f64>>,
    pub fitness: Vec<f64>,
    pub best: Vec<f64>,
    pub best_fitness: f64,
    pub stalled: usize,
    /// Individuals judged, those that took an identical genome's fitness included (see
    /// [`Fitness::repeatable`]).
    pub evaluations: usize,
    pub history: Vec<Generation>,
}

impl GaState {
    /// Whether a run over `genes` can continue from this state: every genome (and the best)
    /// has one value per gene, each finite and in the gene's range, and no fitness is NaN.
    pub fn check(&self, genes: &[Gene]) -> Result<(), InvalidState> {
        let genome = |which: Genome, x: &[f64]| -> Result<(), InvalidState> {
            if x.len() != genes.len() {
                return Err(InvalidState::Length { which, found: x.len(), expected: genes.len() });
            }
            for (gene, (g, &value)) in genes.iter().zip(x).enumerate() {
                let (lo, hi) = g.range();
                if !(value.is_finite() && (lo..=hi).contains(&value)) {
                    return Err(InvalidState::Gene { which, gene, value, lo, hi });
                }
            }
            Ok(())
        };
        for (k, x) in self.population.iter().enumerate() {
            genome(Genome::Member(k), x)?;
        }
        genome(Genome::Best, &self.best)?;
        if let Some(k) = self.fitness.iter().position(|f| f.is_nan()) {
            return Err(InvalidState::Fitness(k));
        }
        if self.best_fitness.is_nan() {
            return Err(InvalidState::BestFitness);
        }
        if let Some((k, &fitness)) = self.fitness.iter().enumerate().find(|(_, f)| **f < self.best_fitness) {
            return Err(InvalidState::BestNotLeast { best: self.best_fitness, k, fitness });
        }
        Ok(())
    }
}

/// Which genome of a [`GaState`] an [`InvalidState`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Genome {
    /// The population's `k`-th.
    Member(usize),
    /// The best so far.
    Best,
}

impl std::fmt::Display for Genome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Genome::Member(k) => write!(f, "genome {k}"),
            Genome::Best => f.write_str("the best genome"),
        }
    }
}

/// Why a run cannot continue from a [`GaState`] (an edited or damaged checkpoint).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidState {
    #[error("{which} has {found} genes, expected {expected}")]
    Length { which: Genome, found: usize, expected: usize },
    #[error("{which}, gene {gene}: {value} outside [{lo}, {hi}]")]
    Gene { which: Genome, gene: usize, value: f64, lo: f64, hi: f64 },
    #[error("fitness {0} is not a number")]
    Fitness(usize),
    #[error("the best fitness is not a number")]
    BestFitness,
    #[error("the best fitness {best} is worse than genome {k}'s {fitness} (the best is the least so far)")]
    BestNotLeast { best: f64, k: usize, fitness: f64 },
    #[error("the best fitness {claimed} is not its genome's, which evaluates to {actual}")]
    BestMismatch { claimed: f64, actual: f64 },
    #[error("its contents do not match its digest (edited or damaged since the run wrote it)")]
    Digest,
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct GaResult {
    pub state: GaState,
    pub reason: StopReason,
    /// The best genome, decoded.
    pub best: Vec<f64>,
}

/// Sees each generation (progress bars, logs).
pub trait Observer {
    fn on_generation(&mut self, _state: &GaState, _config: &GaConfig) {}
    fn on_finish(&mut self, _result: &GaResult) {}
}

/// Observes nothing.
pub struct Silent;
impl Observer for Silent {}

/// Checkpointing: where, and the interrupt flag (set by Ctrl-C).
#[derive(Debug, Clone, Default)]
pub struct RunControl {
    pub checkpoint: Option<PathBuf>,
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Stop after this many generations in this call (tests use it to simulate a kill).
    pub stop_after: Option<usize>,
}

/// A checkpoint file (version 2): the run's problem, settings and state, and a digest over
/// them (FNV-1a 64 of its JSON without the `digest` field), which finds a checkpoint edited or
/// damaged; it is no signature, so a resumed run also re-evaluates the best genome of a
/// repeatable problem and checks its fitness, and every state is checked for what a run can
/// hold ([`GaState::check`]).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Checkpoint {
    format: String,
    version: u32,
    fingerprint: String,
    config: GaConfig,
    state: GaState,
    #[serde(default)]
    digest: String,
}

const CHECKPOINT_VERSION: u32 = 2;

const CHECKPOINT_FORMAT: &str = "qfi-ga-checkpoint";

/// Reads a checkpoint, refusing one of another problem or configuration, or whose state a run
/// over `genes` cannot continue from ([`GaState::check`]).
pub fn read_checkpoint(
    path: &Path,
    problem: &str,
    config: &GaConfig,
    genes: &[Gene],
) -> Result<Option<GaState>, GaError> {
    if !path.exists() {
        return Ok(None);
    }
    let bytes = crate::fsio::read_capped(path, crate::limits::MAX_CHECKPOINT_BYTES, false)
        .map_err(|e| GaError::CheckpointRead { path: path.to_path_buf(), message: e.to_string() })?;
    let text = String::from_utf8(bytes)
        .map_err(|_| GaError::CheckpointRead { path: path.to_path_buf(), message: "not UTF-8 text".into() })?;
    let not_one = |e: serde_json::Error| GaError::NotACheckpoint {
        path: path.to_path_buf(),
        line: e.line(),
        message: e.to_string(),
    };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(not_one)?;
    let digest = crate::hash::json_digest_without(&value, "digest");
    let c: Checkpoint = serde_json::from_value(value).map_err(not_one)?;
    if c.format != CHECKPOINT_FORMAT || c.version != CHECKPOINT_VERSION {
        return Err(GaError::CheckpointFormat { path: path.to_path_buf(), format: c.format, version: c.version });
    }
    if c.digest != digest {
        return Err(GaError::CheckpointState { path: path.to_path_buf(), what: InvalidState::Digest });
    }
    if c.fingerprint != problem {
        return Err(GaError::OtherProblem {
            path: path.to_path_buf(),
            found: c.fingerprint,
            problem: problem.to_string(),
        });
    }
    let mut a = c.config.clone();
    let mut b = config.clone();
    // The stop rules may change between sessions (run longer, stall later); the operators may not.
    for x in [&mut a, &mut b] {
        x.generations = 0;
        x.target = None;
        x.stall = None;
        x.time_budget = None;
    }
    if a != b {
        return Err(GaError::OtherSettings { path: path.to_path_buf(), settings: Box::new(c.config) });
    }
    if c.state.population.len() != config.population || c.state.fitness.len() != config.population {
        return Err(GaError::CheckpointPopulation(path.to_path_buf()));
    }
    c.state.check(genes).map_err(|what| GaError::CheckpointState { path: path.to_path_buf(), what })?;
    Ok(Some(c.state))
}

fn write_checkpoint(path: &Path, problem: &str, config: &GaConfig, state: &GaState) -> Result<(), GaError> {
    let failed = |message: String| GaError::CheckpointWrite { path: path.to_path_buf(), message };
    let c = Checkpoint {
        format: CHECKPOINT_FORMAT.into(),
        version: CHECKPOINT_VERSION,
        fingerprint: problem.to_string(),
        config: config.clone(),
        state: state.clone(),
        digest: String::new(),
    };
    let mut value = serde_json::to_value(&c).map_err(|e| failed(e.to_string()))?;
    value["digest"] = crate::hash::json_digest_without(&value, "digest").into();
    let text = value.to_string();
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| failed(format!("{}: {e}", dir.display())))?;
    }
    crate::fuzzy::format::write_atomic(path, text.as_bytes()).map_err(|e| failed(e.to_string()))
}

fn generation_rng(seed: u64, generation: usize) -> StdRng {
    // SplitMix-style mixing, so neighbouring seeds and generations give unrelated streams.
    use crate::hash::{GOLDEN, splitmix64};
    StdRng::seed_from_u64(splitmix64(seed.wrapping_add(GOLDEN.wrapping_mul(generation as u64 + 1))))
}

fn decode(genes: &[Gene], x: &[f64]) -> Vec<f64> {
    genes.iter().zip(x).map(|(g, v)| g.decode(*v)).collect()
}

/// The fitness of every genome of `population`, in its order. For a
/// [`Fitness::repeatable`] problem a genome whose decoded genes are, bit for bit, those of a
/// genome in `known` (genomes judged before, with their fitness) or of an earlier one of the
/// batch takes that fitness instead of a new run: a converging population breeds many copies
/// (a parent that neither crossover nor mutation changed, two copies of one parent crossed,
/// integer genes rounding to the same values).
fn evaluate_all<F: Fitness>(problem: &F, population: &[Vec<f64>], known: (&[Vec<f64>], &[f64])) -> Vec<f64> {
    let genes = problem.genes();
    let decoded: Vec<Vec<f64>> = population.iter().map(|x| decode(genes, x)).collect();
    let judge = |x: &Vec<f64>| {
        let f = problem.evaluate(x);
        // NaN would break the ordering: treat it as the worst possible.
        if f.is_nan() { f64::INFINITY } else { f }
    };
    if !problem.repeatable() {
        return decoded.par_iter().map(judge).collect();
    }
    let bits = |x: &[f64]| -> Vec<u64> { x.iter().map(|v| v.to_bits()).collect() };
    let mut seen: HashMap<Vec<u64>, Source> =
        known.0.iter().zip(known.1).map(|(x, &f)| (bits(&decode(genes, x)), Source::Known(f))).collect();
    let (mut sources, mut todo) = (Vec::with_capacity(decoded.len()), Vec::new());
    for (i, x) in decoded.iter().enumerate() {
        let source = *seen.entry(bits(x)).or_insert_with(|| {
            todo.push(i);
            Source::Run(todo.len() - 1)
        });
        sources.push(source);
    }
    let values: Vec<f64> = todo.par_iter().map(|&i| judge(&decoded[i])).collect();
    sources
        .into_iter()
        .map(|s| match s {
            Source::Known(f) => f,
            Source::Run(k) => values[k],
        })
        .collect()
}

/// Where [`evaluate_all`] takes a genome's fitness from.
#[derive(Clone, Copy)]
enum Source {
    Known(f64),
    Run(usize),
}

fn tournament(rng: &mut StdRng, fitness: &[f64], k: usize) -> usize {
    let mut best = rng.random_range(0..fitness.len());
    for _ in 1..k {
        let c = rng.random_range(0..fitness.len());
        if fitness[c] < fitness[best] {
            best = c;
        }
    }
    best
}

fn crossover(rng: &mut StdRng, op: Crossover, genes: &[Gene], a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut c1, mut c2) = (a.to_vec(), b.to_vec());
    for (i, g) in genes.iter().enumerate() {
        let (x1, x2) = (a[i], b[i]);
        match op {
            Crossover::Sbx { eta } => {
                if rng.random_bool(0.5) && (x1 - x2).abs() > 1e-14 {
                    let u: f64 = rng.random();
                    let beta = if u <= 0.5 {
                        (2.0 * u).powf(1.0 / (eta + 1.0))
                    } else {
                        (1.0 / (2.0 * (1.0 - u))).powf(1.0 / (eta + 1.0))
                    };
                    c1[i] = g.clamp(0.5 * ((1.0 + beta) * x1 + (1.0 - beta) * x2));
                    c2[i] = g.clamp(0.5 * ((1.0 - beta) * x1 + (1.0 + beta) * x2));
                }
            }
            Crossover::Blx { alpha } => {
                let (lo, hi) = (x1.min(x2), x1.max(x2));
                let d = hi - lo;
                let (l, h) = (lo - alpha * d, hi + alpha * d);
                c1[i] = g.clamp(l + (h - l) * rng.random::<f64>());
                c2[i] = g.clamp(l + (h - l) * rng.random::<f64>());
            }
        }
    }
    (c1, c2)
}

fn mutate(rng: &mut StdRng, op: Mutation, rate: f64, genes: &[Gene], x: &mut [f64]) {
    for (i, g) in genes.iter().enumerate() {
        if !rng.random_bool(rate) {
            continue;
        }
        let (lo, hi) = g.range();
        let span = hi - lo;
        if span <= 0.0 {
            continue;
        }
        x[i] = match op {
            Mutation::Polynomial { eta } => {
                let u: f64 = rng.random();
                let d = if u < 0.5 {
                    (2.0 * u).powf(1.0 / (eta + 1.0)) - 1.0
                } else {
                    1.0 - (2.0 * (1.0 - u)).powf(1.0 / (eta + 1.0))
                };
                g.clamp(x[i] + d * span)
            }
            Mutation::Gaussian { sigma } => {
                let n: f64 = StandardNormal.sample(rng);
                g.clamp(x[i] + sigma * span * n)
            }
        };
    }
}

fn stats(generation: usize, fitness: &[f64], evaluations: usize) -> Generation {
    let best = fitness.iter().copied().fold(f64::INFINITY, f64::min);
    let finite: Vec<f64> = fitness.iter().copied().filter(|f| f.is_finite()).collect();
    let mean = if finite.is_empty() { f64::INFINITY } else { finite.iter().sum::<f64>() / finite.len() as f64 };
    Generation { generation, best, mean, evaluations }
}

/// Runs (or resumes) the GA. `seeds` are genomes placed in the initial population (e.g. a
/// known controller), clamped to the bounds.
pub fn run<F: Fitness>(
    problem: &F,
    config: &GaConfig,
    seeds: &[Vec<f64>],
    control: &RunControl,
    observer: &mut dyn Observer,
) -> Result<GaResult, GaError> {
    let genes = problem.genes();
    config.check_for(genes)?;
    let n = genes.len();
    let fingerprint = problem.fingerprint();
    let started = Instant::now();
    let resumed = match &control.checkpoint {
        Some(p) => match read_checkpoint(p, &fingerprint, config, genes)? {
            // A repeatable problem gives the best genome its fitness again, bit for bit.
            Some(s) if problem.repeatable() && s.generation > 0 => {
                let actual = problem.evaluate(&decode(genes, &s.best));
                if actual.to_bits() != s.best_fitness.to_bits() && !(actual.is_nan() && s.best_fitness.is_nan()) {
                    let what = InvalidState::BestMismatch { claimed: s.best_fitness, actual };
                    return Err(GaError::CheckpointState { path: p.clone(), what });
                }
                Some(s)
            }
            s => s,
        },
        None => None,
    };
    let mut state = match resumed {
        Some(s) => s,
        None => {
            let mut rng = generation_rng(config.seed, 0);
            let mut population: Vec<Vec<f64>> = seeds
                .iter()
                .take(config.population)
                .map(|s| genes.iter().zip(s).map(|(g, v)| g.clamp(*v)).collect())
                .collect();
            while population.len() < config.population {
                population.push(
                    genes
                        .iter()
                        .map(|g| {
                            let (lo, hi) = g.range();
                            lo + (hi - lo) * rng.random::<f64>()
                        })
                        .collect(),
                );
            }
            let fitness = evaluate_all(problem, &population, (&[], &[]));
            if problem.aborted() {
                return Err(GaError::Aborted);
            }
            let best_i = (0..fitness.len()).min_by(|&a, &b| fitness[a].total_cmp(&fitness[b])).unwrap_or(0);
            let s0 = stats(0, &fitness, config.population);
            GaState {
                generation: 0,
                best: population[best_i].clone(),
                best_fitness: fitness[best_i],
                population,
                fitness,
                stalled: 0,
                evaluations: config.population,
                history: vec![s0],
            }
        }
    };
    observer.on_generation(&state, config);
    let rate = config.mutation_rate.unwrap_or(1.0 / n as f64);
    let mut ran_here = 0usize;
    let reason = loop {
        if config.target.is_some_and(|t| state.best_fitness <= t) {
            break StopReason::Target;
        }
        if config.stall.is_some_and(|s| state.stalled >= s) {
            break StopReason::Stall;
        }
        if state.generation >= config.generations {
            break StopReason::Generations;
        }
        if config.time_budget.is_some_and(|b| started.elapsed() >= b) {
            break StopReason::TimeBudget;
        }
        if control.interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
            || control.stop_after.is_some_and(|k| ran_here >= k)
        {
            break StopReason::Interrupted;
        }
        let g = state.generation + 1;
        let mut rng = generation_rng(config.seed, g);
        // Elites first, in fitness order (ties by index: deterministic).
        let mut order: Vec<usize> = (0..config.population).collect();
        order.sort_by(|&a, &b| state.fitness[a].total_cmp(&state.fitness[b]).then(a.cmp(&b)));
        let mut next: Vec<Vec<f64>> = order.iter().take(config.elitism).map(|&i| state.population[i].clone()).collect();
        let mut next_fitness: Vec<Option<f64>> =
            order.iter().take(config.elitism).map(|&i| Some(state.fitness[i])).collect();
        while next.len() < config.population {
            let (p1, p2) = (
                tournament(&mut rng, &state.fitness, config.tournament),
                tournament(&mut rng, &state.fitness, config.tournament),
            );
            let (mut c1, mut c2) = if rng.random_bool(config.crossover_rate) {
                crossover(&mut rng, config.crossover, genes, &state.population[p1], &state.population[p2])
            } else {
                (state.population[p1].clone(), state.population[p2].clone())
            };
            mutate(&mut rng, config.mutation, rate, genes, &mut c1);
            mutate(&mut rng, config.mutation, rate, genes, &mut c2);
            next.push(c1);
            next_fitness.push(None);
            if next.len() < config.population {
                next.push(c2);
                next_fitness.push(None);
            }
        }
        // Evaluate the new individuals only (elites keep their fitness).
        let fresh: Vec<usize> = (0..config.population).filter(|&i| next_fitness[i].is_none()).collect();
        let fresh_pop: Vec<Vec<f64>> = fresh.iter().map(|&i| next[i].clone()).collect();
        let values = evaluate_all(problem, &fresh_pop, (&state.population, &state.fitness));
        if problem.aborted() {
            return Err(GaError::Aborted);
        }
        for (k, &i) in fresh.iter().enumerate() {
            next_fitness[i] = Some(values[k]);
        }
        let fitness: Vec<f64> = next_fitness.into_iter().map(|f| f.unwrap_or(f64::INFINITY)).collect();
        state.evaluations += fresh.len();
        let best_i = (0..fitness.len()).min_by(|&a, &b| fitness[a].total_cmp(&fitness[b]).then(a.cmp(&b))).unwrap_or(0);
        if fitness[best_i] < state.best_fitness {
            let improved = state.best_fitness - fitness[best_i] > 1e-12 * state.best_fitness.abs().max(1e-300);
            state.best_fitness = fitness[best_i];
            state.best = next[best_i].clone();
            state.stalled = if improved { 0 } else { state.stalled + 1 };
        } else {
            state.stalled += 1;
        }
        state.population = next;
        state.fitness = fitness;
        state.generation = g;
        state.history.push(stats(g, &state.fitness, state.evaluations));
        ran_here += 1;
        if let Some(p) = &control.checkpoint {
            write_checkpoint(p, &fingerprint, config, &state)?;
        }
        observer.on_generation(&state, config);
    };
    if let Some(p) = &control.checkpoint {
        write_checkpoint(p, &fingerprint, config, &state)?;
    }
    let result = GaResult { best: decode(genes, &state.best), state, reason };
    observer.on_finish(&result);
    Ok(result)
}
