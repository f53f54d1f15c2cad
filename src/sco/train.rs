//! The SCO chain (paper §2 D, §4 I; DESIGN §6): from a teaching signal to a fuzzy PID
//! knowledge base.
//!
//! 1. **GA1** chooses the number of terms of each input (2 … `max_mfs`) and where their peaks
//!    sit: triangular partitions of the input's range in the TS. A candidate is scored by the
//!    error of the grid KB whose consequents are the firing-weighted means of the TS outputs.
//! 2. **Rule rating** sums every grid rule's firing over the TS and drops the rules under the
//!    threshold level TL (a fraction of the best-rated rule's total; automatic: the smallest
//!    TL that keeps 99.5 % of all firing).
//! 3. **GA2** chooses each kept rule's consequents among `levels` values spanning the TS's
//!    outputs (integer genes).
//! 4. **GA3** refines the term peaks and the consequents as real numbers; its fitness is the
//!    approximation error or (`--refine mutual-information`) minus the mutual information
//!    between the KB's outputs and the TS's.
//! 5. **BP** runs gradient descent (Adam) on the Sugeno consequents.
//!
//! Errors are root-mean-square, each output's divided by its range in the TS, summed. The KB
//! evaluates with the same engine the controllers use; the final error is measured with it.

// Three inputs and three outputs, indexed together throughout.
#![allow(clippy::needless_range_loop)]

use serde::Serialize;

use super::ga::{self, Fitness, GaConfig, GaError, GaResult, Gene, Observer, RunControl};
use super::teach::TeachingSignal;
use crate::fuzzy::format::json::{KbDocument, Provenance};
use crate::fuzzy::{
    Activation, Antecedent, Conclusion, Defuzzifier, Engine, InputVariable, NoRuleFired, OutputVariable, Proposition,
    Rule, RuleBlock, SNorm, Shape, TNorm, Term, VarRef, WeightedKind,
};

const INPUTS: [&str; 3] = ["e", "de", "ie"];
const OUTPUTS: [&str; 3] = ["kp", "kd", "ki"];

/// The FIS model of the KB (the paper's Stage 1 choice).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Zero-order Takagi–Sugeno: a constant per rule and output (the default).
    Sugeno,
    /// Mamdani: triangular output terms at the consequent levels, min implication, max
    /// aggregation, centroid.
    Mamdani,
    /// Tsukamoto: monotonic (ramp) output terms from the output's TS mean to each level.
    Tsukamoto,
}

impl std::str::FromStr for Model {
    type Err = crate::choice::UnknownName;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::choice::pick(
            s,
            &[("sugeno", Model::Sugeno), ("mamdani", Model::Mamdani), ("tsukamoto", Model::Tsukamoto)],
        )
    }
}

/// How stage 4 scores a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Refine {
    Error,
    MutualInformation,
}

impl std::str::FromStr for Refine {
    type Err = crate::choice::UnknownName;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::choice::pick(s, &[("error", Refine::Error), ("mutual-information", Refine::MutualInformation)])
    }
}

/// The chain's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    pub model: Model,
    pub max_mfs: usize,
    /// TL as a fraction of the best rule's rating; `None`: automatic.
    pub threshold: Option<f64>,
    pub levels: usize,
    pub refine: Refine,
    pub bp_epochs: usize,
    /// Generations of GA1, GA2, GA3 (population and operators from `ga`).
    pub generations: [usize; 3],
    pub ga: GaConfig,
    /// At most this many TS rows (evenly strided) score GA candidates; BP and the final error
    /// use all.
    pub max_rows: usize,
    /// Widen each input's range beyond the TS's by this fraction of its width on each side
    /// (0: the TS's own min/max, the paper's chain).
    pub margin: f64,
    /// What the KB does where no rated rule covers the input: `false` keeps only the rated
    /// rules (the paper's rule reduction; elsewhere every output is the TS's mean), `true`
    /// completes the grid, giving every cell the consequents of the nearest rated rule, so
    /// that some rule fires for every input (inputs are locked to their ranges).
    pub complete: bool,
    /// Each gain's stated maximum (`None`: the bounds the teaching signal records as `max_gains`,
    /// else its own largest value of each gain). Every
    /// stage keeps every consequent, and so every gain the KB can output, in `[0, max]`: a gain
    /// schedule with a negative gain is not a physical PID.
    pub gain_max: Option<[f64; 3]>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            model: Model::Sugeno,
            max_mfs: 9,
            threshold: None,
            levels: 25,
            refine: Refine::Error,
            bp_epochs: 300,
            generations: [25, 40, 40],
            ga: GaConfig { population: 30, ..GaConfig::default() },
            max_rows: 3000,
            margin: 0.0,
            complete: false,
            gain_max: None,
        }
    }
}

/// A [`TrainConfig`] setting out of its range, with the value found. Shown as
/// `field: requirement` (`max_mfs: expected 2..=9, found 12`).
#[derive(Debug, Clone, PartialEq)]
pub enum TrainConfigError {
    MaxMfs(usize),
    Threshold(f64),
    Levels(usize),
    MaxRows(usize),
    Margin(f64),
    /// `complete` is only for the Sugeno model.
    CompleteNeedsSugeno,
    /// A stated gain maximum that is not a positive number.
    GainMax(f64),
}

impl TrainConfigError {
    /// The field of [`TrainConfig`] at fault.
    pub fn field(&self) -> &'static str {
        match self {
            TrainConfigError::MaxMfs(_) => "max_mfs",
            TrainConfigError::Threshold(_) => "threshold",
            TrainConfigError::Levels(_) => "levels",
            TrainConfigError::MaxRows(_) => "max_rows",
            TrainConfigError::Margin(_) => "margin",
            TrainConfigError::CompleteNeedsSugeno => "complete",
            TrainConfigError::GainMax(_) => "gain_max",
        }
    }

    /// What the field must be, and what it was.
    pub fn requirement(&self) -> String {
        match self {
            TrainConfigError::MaxMfs(n) => format!("expected 2..=9, found {n}"),
            TrainConfigError::Threshold(t) => format!("expected a fraction in [0, 1), found {t}"),
            TrainConfigError::Levels(n) => format!("expected 2..={}, found {n}", crate::limits::MAX_LEVELS),
            TrainConfigError::MaxRows(n) => format!("expected at least 10, found {n}"),
            TrainConfigError::Margin(m) => format!("expected a fraction in [0, 10], found {m}"),
            TrainConfigError::CompleteNeedsSugeno => "only for the sugeno model".into(),
            TrainConfigError::GainMax(v) => format!("expected three positive numbers, found {v}"),
        }
    }
}

impl std::fmt::Display for TrainConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field(), self.requirement())
    }
}

impl std::error::Error for TrainConfigError {}

impl TrainConfig {
    pub fn check(&self) -> Result<(), TrainConfigError> {
        if !(2..=9).contains(&self.max_mfs) {
            return Err(TrainConfigError::MaxMfs(self.max_mfs));
        }
        if let Some(t) = self.threshold
            && !(t.is_finite() && (0.0..1.0).contains(&t))
        {
            return Err(TrainConfigError::Threshold(t));
        }
        if !(2..=crate::limits::MAX_LEVELS).contains(&self.levels) {
            return Err(TrainConfigError::Levels(self.levels));
        }
        if self.max_rows < 10 {
            return Err(TrainConfigError::MaxRows(self.max_rows));
        }
        if !(self.margin.is_finite() && (0.0..=10.0).contains(&self.margin)) {
            return Err(TrainConfigError::Margin(self.margin));
        }
        if self.complete && self.model != Model::Sugeno {
            return Err(TrainConfigError::CompleteNeedsSugeno);
        }
        if let Some(v) = self.gain_max.into_iter().flatten().find(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(TrainConfigError::GainMax(v));
        }
        Ok(())
    }
}

/// The TS as arrays, with the ranges of its columns.
#[derive(Debug, Clone)]
pub struct Data {
    pub x: Vec<[f64; 3]>,
    pub y: Vec<[f64; 3]>,
    pub x_range: [(f64, f64); 3],
    pub y_range: [(f64, f64); 3],
    pub y_mean: [f64; 3],
    /// The interval each gain of the KB stays in: `[0, stated maximum]`, by default `[0, the
    /// TS's largest value]` ([`Data::with_gain_max`]).
    pub gain_bounds: [(f64, f64); 3],
}

/// Why the KB chain stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Config(#[from] TrainConfigError),
    #[error("the teaching signal has {0} rows; the chain needs at least 10")]
    TooFewRows(usize),
    /// Stage 2 kept no rule at the threshold (a lower threshold keeps more).
    #[error("rule rating kept no rule (lower the threshold)")]
    NoRuleKept,
    /// The signal's `# max_gains:` line is not three positive numbers.
    #[error("the teaching signal's `# max_gains: {0}`: expected three positive numbers KP,KD,KI")]
    RecordedMaxGains(String),
    #[error(transparent)]
    Ga(#[from] GaError),
}

impl Data {
    pub fn new(signal: &TeachingSignal) -> Result<Data, TrainError> {
        Data::with_margin(signal, 0.0)
    }

    /// [`Data::new`] with every input range widened by `margin` of its width on each side.
    pub fn with_margin(signal: &TeachingSignal, margin: f64) -> Result<Data, TrainError> {
        if signal.rows.len() < 10 {
            return Err(TrainError::TooFewRows(signal.rows.len()));
        }
        let x: Vec<[f64; 3]> = signal.rows.iter().map(|r| [r[1], r[2], r[3]]).collect();
        let y: Vec<[f64; 3]> = signal.rows.iter().map(|r| [r[4], r[5], r[6]]).collect();
        let range = |v: &[[f64; 3]], j: usize| {
            let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| (a.min(r[j]), b.max(r[j])));
            spread(lo, hi)
        };
        let n = y.len() as f64;
        let y_range = [0, 1, 2].map(|j| range(&y, j));
        let widen = |(lo, hi): (f64, f64)| {
            if margin > 0.0 { (lo - margin * (hi - lo), hi + margin * (hi - lo)) } else { (lo, hi) }
        };
        Ok(Data {
            x_range: [0, 1, 2].map(|j| widen(range(&x, j))),
            y_range,
            y_mean: [0, 1, 2].map(|j| y.iter().map(|r| r[j]).sum::<f64>() / n),
            gain_bounds: y_range.map(|(_, hi)| (0.0, hi.max(MIN_GAIN_SPAN))),
            x,
            y,
        })
    }

    /// The data with each gain bounded by `[0, max]` (a stated maximum) instead of the TS's
    /// largest value.
    pub fn with_gain_max(mut self, max: [f64; 3]) -> Data {
        self.gain_bounds = max.map(|m| (0.0, m.max(MIN_GAIN_SPAN)));
        self
    }

    /// The range the consequent levels and GA3's genes span for output `j`: the TS's range of
    /// it within the gain's bounds (of positive width).
    pub fn level_range(&self, j: usize) -> (f64, f64) {
        let (blo, bhi) = self.gain_bounds[j];
        let (lo, hi) = (self.y_range[j].0.clamp(blo, bhi), self.y_range[j].1.clamp(blo, bhi));
        if hi - lo < 1e-9 { ((lo - 1e-3).max(blo), (hi + 1e-3).min(bhi)) } else { (lo, hi) }
    }

    /// `v` within output `j`'s gain bounds.
    pub fn bound(&self, j: usize, v: f64) -> f64 {
        v.clamp(self.gain_bounds[j].0, self.gain_bounds[j].1)
    }

    /// FNV-1a (64-bit) of every row's values (their bits): what a checkpoint of a GA on these
    /// data is of, so that one made from another teaching signal is refused, not reused.
    pub fn digest(&self) -> String {
        let mut h = crate::hash::Fnv1a64::default();
        for v in self.x.iter().zip(&self.y).flat_map(|(a, b)| a.iter().chain(b)) {
            h.write(&v.to_bits().to_le_bytes());
        }
        h.hex()
    }

    fn strided(&self, max_rows: usize) -> Data {
        let stride = self.x.len().div_ceil(max_rows).max(1);
        let pick = |v: &Vec<[f64; 3]>| v.iter().step_by(stride).copied().collect();
        Data { x: pick(&self.x), y: pick(&self.y), ..self.clone() }
    }
}

/// The gains' upper bounds a teaching signal records (`max_gains: KP,KD,KI`, as `sco teach`
/// writes them: the bounds its schedule's gains were found in), when it records three positive
/// numbers (refused otherwise).
pub fn recorded_max_gains(signal: &TeachingSignal) -> Result<Option<[f64; 3]>, TrainError> {
    let Some((_, text)) = signal.meta.iter().find(|(k, _)| k == "max_gains") else { return Ok(None) };
    let bad = || TrainError::RecordedMaxGains(text.clone());
    let v: Vec<f64> = text.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
    match v.as_slice() {
        [p, d, i] if v.iter().all(|x| x.is_finite() && *x > 0.0) => Ok(Some([*p, *d, *i])),
        _ => Err(bad()),
    }
}

/// The narrowest bounds a gain may have: a TS whose largest gain is (about) zero still leaves
/// the KB an interval of positive width.
const MIN_GAIN_SPAN: f64 = 2e-3;

/// A grid KB under construction: term peaks per input, kept cells and their consequents.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub peaks: [Vec<f64>; 3],
    /// Kept cells (`None`: all) and, per cell of the full grid, its consequents.
    pub kept: Option<Vec<bool>>,
    pub z: Vec<[f64; 3]>,
    pub default: [f64; 3],
}

impl Grid {
    /// Uniform partitions with `n` terms per input over the data's ranges, every cell kept, the
    /// firing-weighted means of the data as consequents.
    pub fn uniform(data: &Data, n: [usize; 3]) -> Grid {
        let peaks =
            [0, 1, 2].map(|i| peaks_from(data.x_range[i].0, data.x_range[i].1, n[i].max(2), &vec![1.0; n[i].max(2)]));
        let cells = peaks.iter().map(Vec::len).product();
        Grid { peaks, kept: None, z: vec![data.y_mean; cells], default: data.y_mean }.with_mean_consequents(data)
    }

    /// Number of cells of the full grid.
    pub fn cells(&self) -> usize {
        self.peaks.iter().map(Vec::len).product()
    }

    fn cell(&self, k: [usize; 3]) -> usize {
        (k[0] * self.peaks[1].len() + k[1]) * self.peaks[2].len() + k[2]
    }

    /// The (at most two) terms covering `x`, with their memberships, as the engine computes
    /// them for a partition of triangles (x clamped to the range, as lock-range does).
    fn cover(peaks: &[f64], x: f64) -> [(usize, f64); 2] {
        let n = peaks.len();
        let x = x.clamp(peaks[0], peaks[n - 1]);
        let k = peaks.partition_point(|&p| p <= x).clamp(1, n - 1) - 1;
        let (a, b) = (peaks[k], peaks[k + 1]);
        [(k, (b - x) / (b - a)), (k + 1, (x - a) / (b - a))]
    }

    /// Calls `f(cell, weight)` for the cells that fire at `x`.
    fn fire(&self, x: &[f64; 3], mut f: impl FnMut(usize, f64)) {
        let c = [0, 1, 2].map(|i| Grid::cover(&self.peaks[i], x[i]));
        for a in c[0] {
            for b in c[1] {
                for d in c[2] {
                    let w = a.1 * b.1 * d.1;
                    // The engine's firing threshold.
                    if w >= 1e-6 {
                        f(self.cell([a.0, b.0, d.0]), w);
                    }
                }
            }
        }
    }

    /// The KB's outputs at `x`.
    pub fn predict(&self, x: &[f64; 3]) -> [f64; 3] {
        let (mut num, mut den) = ([0.0; 3], 0.0);
        self.fire(x, |cell, w| {
            if self.kept.as_ref().is_none_or(|k| k[cell]) {
                for j in 0..3 {
                    num[j] += w * self.z[cell][j];
                }
                den += w;
            }
        });
        if den > 0.0 { num.map(|n| n / den) } else { self.default }
    }

    /// Σ RMS error / range over the outputs.
    pub fn error(&self, data: &Data) -> f64 {
        let mut sq = [0.0; 3];
        for (x, y) in data.x.iter().zip(&data.y) {
            let p = self.predict(x);
            for j in 0..3 {
                sq[j] += (p[j] - y[j]).powi(2);
            }
        }
        error_of(sq, data)
    }

    /// Each grid rule's rating: its firing summed over the data.
    pub fn rating(&self, data: &Data) -> Vec<f64> {
        self.rate(data).0
    }

    /// Per-cell firing sums over the data, and the firing-weighted means of the outputs.
    fn rate(&self, data: &Data) -> (Vec<f64>, Vec<[f64; 3]>) {
        let n = self.cells();
        let (mut sum, mut zs) = (vec![0.0; n], vec![[0.0; 3]; n]);
        for (x, y) in data.x.iter().zip(&data.y) {
            self.fire(x, |cell, w| {
                sum[cell] += w;
                for j in 0..3 {
                    zs[cell][j] += w * y[j];
                }
            });
        }
        let means = (0..n).map(|c| if sum[c] > 0.0 { zs[c].map(|v| v / sum[c]) } else { self.default }).collect();
        (sum, means)
    }

    /// The grid with the firing-weighted means as consequents.
    fn with_mean_consequents(mut self, data: &Data) -> Grid {
        self.z = self.rate(data).1;
        self
    }
}

fn peaks_from(lo: f64, hi: f64, n: usize, gaps: &[f64]) -> Vec<f64> {
    let total: f64 = gaps[..n - 1].iter().sum();
    let mut p = Vec::with_capacity(n);
    let mut acc = 0.0;
    p.push(lo);
    for g in &gaps[..n - 2] {
        acc += g;
        p.push(lo + (hi - lo) * acc / total);
    }
    p.push(hi);
    p
}

/// GA1's problem: term counts and peak spacing.
struct Ga1<'a> {
    data: &'a Data,
    max_mfs: usize,
    genes: Vec<Gene>,
}

impl Ga1<'_> {
    fn grid(&self, x: &[f64]) -> Grid {
        let per = self.max_mfs;
        let peaks = [0, 1, 2].map(|i| {
            let n = x[i * per] as usize;
            let gaps = &x[i * per + 1..(i + 1) * per];
            peaks_from(self.data.x_range[i].0, self.data.x_range[i].1, n, gaps)
        });
        let g = Grid { peaks, kept: None, z: Vec::new(), default: self.data.y_mean };
        let cells = g.cells();
        Grid { z: vec![self.data.y_mean; cells], ..g }.with_mean_consequents(self.data)
    }
}

impl Fitness for Ga1<'_> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.grid(x).error(self.data)
    }
    fn fingerprint(&self) -> String {
        format!(
            "sco-ga1 rows={} data={} max_mfs={} ranges={:?}",
            self.data.x.len(),
            self.data.digest(),
            self.max_mfs,
            self.data.x_range
        )
    }
}

/// GA2's problem: consequent levels of the kept cells.
struct Ga2<'a> {
    data: &'a Data,
    base: Grid,
    cells: Vec<usize>,
    levels: Vec<[f64; 3]>,
    genes: Vec<Gene>,
}

impl Ga2<'_> {
    fn grid(&self, x: &[f64]) -> Grid {
        let mut g = self.base.clone();
        for (k, &c) in self.cells.iter().enumerate() {
            for j in 0..3 {
                g.z[c][j] = self.levels[x[3 * k + j] as usize][j];
            }
        }
        g
    }
}

impl Fitness for Ga2<'_> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.grid(x).error(self.data)
    }
    fn fingerprint(&self) -> String {
        format!(
            "sco-ga2 rows={} data={} cells={:?} levels={}",
            self.data.x.len(),
            self.data.digest(),
            self.cells,
            self.levels.len()
        )
    }
}

/// GA3's encoding of the interior peaks: each as a position in (0.05, 0.95) between its
/// neighbours.
fn peak_positions(g: &Grid) -> Vec<f64> {
    let mut x = Vec::new();
    for p in &g.peaks {
        for m in 1..p.len() - 1 {
            x.push(((p[m] - p[m - 1]) / (p[m + 1] - p[m - 1])).clamp(0.05, 0.95));
        }
    }
    x
}

/// Decodes [`peak_positions`] into `g` (applied in order, so the partition stays sorted);
/// returns how many genes it read.
fn place_peaks(g: &mut Grid, base: &Grid, x: &[f64]) -> usize {
    let mut k = 0;
    for i in 0..3 {
        for m in 1..g.peaks[i].len() - 1 {
            let (a, b) = (g.peaks[i][m - 1], base.peaks[i][m + 1]);
            g.peaks[i][m] = a + (b - a) * x[k];
            k += 1;
        }
    }
    k
}

/// The index of the consequent level nearest to `v` for output `j`.
fn nearest_level(data: &Data, levels: usize, j: usize, v: f64) -> f64 {
    let (lo, hi) = data.level_range(j);
    (((v - lo) / (hi - lo) * (levels - 1) as f64).round()).clamp(0.0, (levels - 1) as f64)
}

/// GA3's problem: interior peaks and consequents as reals.
struct Ga3<'a> {
    data: &'a Data,
    base: Grid,
    cells: Vec<usize>,
    refine: Refine,
    genes: Vec<Gene>,
}

impl Ga3<'_> {
    fn grid(&self, x: &[f64]) -> Grid {
        let mut g = self.base.clone();
        let mut k = place_peaks(&mut g, &self.base, x);
        for &c in &self.cells {
            for j in 0..3 {
                g.z[c][j] = x[k];
                k += 1;
            }
        }
        g
    }
}

impl Fitness for Ga3<'_> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        let g = self.grid(x);
        match self.refine {
            Refine::Error => g.error(self.data),
            Refine::MutualInformation => -mutual_information(&g, self.data),
        }
    }
    fn fingerprint(&self) -> String {
        format!(
            "sco-ga3 rows={} data={} cells={:?} refine={:?} peaks={:?}",
            self.data.x.len(),
            self.data.digest(),
            self.cells,
            self.refine,
            self.base.peaks
        )
    }
}

/// Σ over outputs of the mutual information (bits) between the KB's output and the TS's,
/// from 16×16 histograms over the TS's range.
pub fn mutual_information(g: &Grid, data: &Data) -> f64 {
    const B: usize = 16;
    let mut total = 0.0;
    for j in 0..3 {
        let (lo, hi) = data.y_range[j];
        let bin = |v: f64| (((v - lo) / (hi - lo) * B as f64).floor().clamp(0.0, (B - 1) as f64)) as usize;
        let mut joint = [[0.0f64; B]; B];
        for (x, y) in data.x.iter().zip(&data.y) {
            let p = g.predict(x)[j];
            joint[bin(p)][bin(y[j])] += 1.0;
        }
        let n = data.x.len() as f64;
        let (mut pa, mut pb) = ([0.0; B], [0.0; B]);
        for a in 0..B {
            for b in 0..B {
                pa[a] += joint[a][b] / n;
                pb[b] += joint[a][b] / n;
            }
        }
        for a in 0..B {
            for b in 0..B {
                let p = joint[a][b] / n;
                if p > 0.0 {
                    total += p * (p / (pa[a] * pb[b])).log2();
                }
            }
        }
    }
    total
}

/// Adam on the consequents of the kept cells (the Sugeno parameters), each step projected onto
/// the gains' bounds ([`Data::gain_bounds`]); returns the error after each epoch.
pub fn backprop(g: &mut Grid, cells: &[usize], data: &Data, epochs: usize) -> Vec<f64> {
    let n = data.x.len() as f64;
    let scale = data.y_range.map(|(lo, hi)| hi - lo);
    let lr = 0.01;
    let (b1, b2, eps) = (0.9, 0.999, 1e-12);
    let idx: std::collections::HashMap<usize, usize> = cells.iter().enumerate().map(|(k, &c)| (c, k)).collect();
    let firing = Firing::of(g, &idx, data);
    let mut m = vec![[0.0; 3]; cells.len()];
    let mut v = vec![[0.0; 3]; cells.len()];
    let mut grad = vec![[0.0; 3]; cells.len()];
    let mut history = Vec::with_capacity(epochs);
    for epoch in 1..=epochs {
        grad.iter_mut().for_each(|gr| *gr = [0.0; 3]);
        // One pass predicts every row with the consequents so far: the gradient of this
        // epoch and the error after the previous one.
        let sq = firing.pass(g, data, |k, w, den, p, y| {
            for j in 0..3 {
                // d/dz of the scaled squared error.
                grad[k][j] += 2.0 * (p[j] - y[j]) * (w / den) / (n * scale[j] * scale[j]);
            }
        });
        if epoch > 1 {
            history.push(error_of(sq, data));
        }
        for (k, &c) in cells.iter().enumerate() {
            for j in 0..3 {
                let gr = grad[k][j];
                m[k][j] = b1 * m[k][j] + (1.0 - b1) * gr;
                v[k][j] = b2 * v[k][j] + (1.0 - b2) * gr * gr;
                let mh = m[k][j] / (1.0 - b1.powi(epoch as i32));
                let vh = v[k][j] / (1.0 - b2.powi(epoch as i32));
                // Projected onto the gain's bounds: a KB's gains stay physical.
                g.z[c][j] = data.bound(j, g.z[c][j] - lr * scale[j] * mh / (vh.sqrt() + eps));
            }
        }
    }
    if epochs > 0 {
        history.push(error_of(firing.pass(g, data, |_, _, _, _, _| {}), data));
    }
    history
}

/// [`Grid::error`] from the summed squared errors of each output.
fn error_of(sq: [f64; 3], data: &Data) -> f64 {
    let n = data.x.len() as f64;
    (0..3).map(|j| (sq[j] / n).sqrt() / (data.y_range[j].1 - data.y_range[j].0)).sum()
}

/// What fires at every row of the data on a grid's kept cells, found once: back-propagation
/// moves only the consequents, so the cells and their weights stay as they are.
struct Firing {
    /// Per row, the range of its cells in `cells`, and the sum of their weights.
    rows: Vec<(u32, u32, f64)>,
    /// Cell, its index among the trained cells (`u32::MAX`: not trained), weight.
    cells: Vec<(u32, u32, f64)>,
}

impl Firing {
    fn of(g: &Grid, trained: &std::collections::HashMap<usize, usize>, data: &Data) -> Firing {
        let mut f = Firing { rows: Vec::with_capacity(data.x.len()), cells: Vec::new() };
        for x in &data.x {
            let from = f.cells.len() as u32;
            let mut den = 0.0;
            g.fire(x, |cell, w| {
                if g.kept.as_ref().is_none_or(|k| k[cell]) {
                    let k = trained.get(&cell).map_or(u32::MAX, |&k| k as u32);
                    f.cells.push((cell as u32, k, w));
                    den += w;
                }
            });
            f.rows.push((from, f.cells.len() as u32, den));
        }
        f
    }

    /// Predicts every row as [`Grid::predict`] does (the same sums in the same order), calls
    /// `each(k, w, den, prediction, target)` for each trained cell of a row where some cell
    /// fired, and returns the squared errors summed per output as [`Grid::error`] sums them.
    fn pass(&self, g: &Grid, data: &Data, mut each: impl FnMut(usize, f64, f64, &[f64; 3], &[f64; 3])) -> [f64; 3] {
        let mut sq = [0.0; 3];
        for (&(from, to, den), y) in self.rows.iter().zip(&data.y) {
            let fired = &self.cells[from as usize..to as usize];
            let p = if den > 0.0 {
                let mut num = [0.0; 3];
                for &(cell, _, w) in fired {
                    for j in 0..3 {
                        num[j] += w * g.z[cell as usize][j];
                    }
                }
                let p = num.map(|v| v / den);
                for &(_, k, w) in fired {
                    if k != u32::MAX {
                        each(k as usize, w, den, &p, y);
                    }
                }
                p
            } else {
                g.default
            };
            for j in 0..3 {
                sq[j] += (p[j] - y[j]).powi(2);
            }
        }
        sq
    }
}

/// The GA stage runs (observer per stage, checkpoint files per stage).
pub struct StageControl<'a> {
    pub control: &'a dyn Fn(&str) -> RunControl,
    pub observer: &'a mut dyn FnMut(&str, usize) -> Box<dyn Observer>,
}

impl StageControl<'_> {
    /// Runs one GA stage under its own checkpoint (`key`) and progress (`label`); `None` when it
    /// was interrupted.
    fn run<F: Fitness>(
        &mut self,
        key: &str,
        label: &str,
        problem: &F,
        config: &GaConfig,
        seeds: &[Vec<f64>],
    ) -> Result<Option<GaResult>, GaError> {
        let result =
            ga::run(problem, config, seeds, &(self.control)(key), (self.observer)(label, config.generations).as_mut())?;
        Ok((result.reason != super::StopReason::Interrupted).then_some(result))
    }
}

/// What the chain did, stage by stage.
#[derive(Debug, Clone, Serialize)]
pub struct TrainReport {
    pub terms: [usize; 3],
    pub grid_cells: usize,
    pub kept_rules: usize,
    pub threshold: f64,
    pub error_ga1: f64,
    pub error_rating: f64,
    pub error_ga2: f64,
    pub error_ga3: f64,
    pub error_bp: f64,
    /// The final error measured with the engine on the whole TS.
    pub error_engine: f64,
    pub history: serde_json::Value,
    pub interrupted: bool,
    /// Cells given the nearest rated rule's consequents by `complete` (0: none).
    #[serde(skip_serializing_if = "is_zero")]
    pub completed_cells: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Gives every cell that was not kept the consequents of the nearest kept cell (Euclidean
/// distance in term-index space, each input's indices scaled to [0, 1]; ties go to the lower
/// cell index) and keeps every cell. Returns how many cells were filled.
pub fn complete_grid(grid: &mut Grid) -> usize {
    let Some(kept) = grid.kept.take() else { return 0 };
    let dims = [grid.peaks[0].len(), grid.peaks[1].len(), grid.peaks[2].len()];
    let coords = |c: usize| {
        let k = [c / (dims[1] * dims[2]), (c / dims[2]) % dims[1], c % dims[2]];
        [0, 1, 2].map(|i| k[i] as f64 / (dims[i] - 1).max(1) as f64)
    };
    let rated: Vec<usize> = (0..kept.len()).filter(|&c| kept[c]).collect();
    let mut filled = 0;
    for c in 0..kept.len() {
        if kept[c] || rated.is_empty() {
            continue;
        }
        let x = coords(c);
        let d2 = |r: usize| coords(r).iter().zip(&x).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        let nearest = rated.iter().copied().fold(rated[0], |best, r| if d2(r) < d2(best) { r } else { best });
        grid.z[c] = grid.z[nearest];
        filled += 1;
    }
    filled
}

/// Runs the chain. `None` when a stage was interrupted (its checkpoint lets the same call
/// resume).
pub fn train(
    signal: &TeachingSignal,
    config: &TrainConfig,
    mut stages: StageControl<'_>,
) -> Result<Option<(Engine, TrainReport)>, TrainError> {
    config.check()?;
    let full = Data::with_margin(signal, config.margin)?;
    let recorded = if config.gain_max.is_some() { None } else { recorded_max_gains(signal)? };
    let full = match config.gain_max.or(recorded) {
        Some(max) => full.with_gain_max(max),
        None => full,
    };
    let data = full.strided(config.max_rows);
    let stage_config = |k: usize| GaConfig {
        generations: config.generations[k],
        seed: config.ga.seed.wrapping_add(k as u64),
        ..config.ga.clone()
    };

    // GA1.
    let per = config.max_mfs;
    let mut genes = Vec::new();
    for _ in 0..3 {
        genes.push(Gene::Int { lo: 2, hi: per as i64 });
        genes.extend(std::iter::repeat_n(Gene::Real { lo: 0.3, hi: 1.0 }, per - 1));
    }
    let ga1 = Ga1 { data: &data, max_mfs: per, genes };
    // Start from uniform partitions of every size.
    let seeds: Vec<Vec<f64>> = (2..=per)
        .map(|n| (0..3).flat_map(|_| std::iter::once(n as f64).chain(std::iter::repeat_n(1.0, per - 1))).collect())
        .collect();
    let Some(r1) = stages.run("ga1", "GA1 terms", &ga1, &stage_config(0), &seeds)? else {
        return Ok(None);
    };
    let grid1 = ga1.grid(&r1.best);
    let error_ga1 = grid1.error(&data);

    // Rule rating on the whole TS.
    let (rating, mut means) = grid1.rate(&full);
    // A TS measured elsewhere may hold a gain outside the bounds; the KB's do not.
    for z in &mut means {
        *z = [0, 1, 2].map(|j| full.bound(j, z[j]));
    }
    let best = rating.iter().copied().fold(0.0, f64::max);
    let threshold = match config.threshold {
        Some(t) => t,
        None => {
            // The largest TL that keeps 99.5 % of the firing mass.
            let total: f64 = rating.iter().sum();
            let mut sorted: Vec<f64> = rating.clone();
            sorted.sort_by(|a, b| b.total_cmp(a));
            let mut acc = 0.0;
            let mut tl = 0.0;
            for r in sorted {
                acc += r;
                tl = r / best.max(1e-300);
                if acc >= 0.995 * total {
                    break;
                }
            }
            tl
        }
    };
    let kept = keep_rules(&rating, threshold);
    let cells: Vec<usize> = (0..kept.len()).filter(|&c| kept[c]).collect();
    if cells.is_empty() {
        return Err(TrainError::NoRuleKept);
    }
    let default = [0, 1, 2].map(|j| full.bound(j, grid1.default[j]));
    let mut grid = Grid { kept: Some(kept), z: means, default, ..grid1 };
    let error_rating = grid.error(&data);
    if config.model != Model::Sugeno {
        let mut stages = stages;
        let done = train_levels(&full, &data, grid, &cells, config, &mut stages, &stage_config)?;
        return Ok(done.map(|(engine, mut report, history)| {
            report.error_ga1 = error_ga1;
            report.error_rating = error_rating;
            report.threshold = threshold;
            report.history = serde_json::json!({
                "ga1": r1.state.history.iter().map(|g| [g.best, g.mean]).collect::<Vec<_>>(),
                "ga2": history.0,
                "ga3": history.1,
                "bp": "not applicable: BP tunes Sugeno consequents",
            });
            (engine, report)
        }));
    }

    // GA2: consequent levels.
    let levels: Vec<[f64; 3]> = (0..config.levels)
        .map(|k| {
            [0, 1, 2]
                .map(|j| full.level_range(j))
                .map(|(lo, hi)| lo + (hi - lo) * k as f64 / (config.levels - 1) as f64)
        })
        .collect();
    let nearest = |j: usize, v: f64| nearest_level(&full, config.levels, j, v);
    let ga2 = Ga2 {
        data: &data,
        base: grid.clone(),
        cells: cells.clone(),
        levels: levels.clone(),
        genes: vec![Gene::Int { lo: 0, hi: config.levels as i64 - 1 }; 3 * cells.len()],
    };
    let start2: Vec<f64> =
        cells.iter().flat_map(|&c| (0..3).map(move |j| (c, j))).map(|(c, j)| nearest(j, grid.z[c][j])).collect();
    let Some(r2) = stages.run("ga2", "GA2 rules", &ga2, &stage_config(1), &[start2])? else {
        return Ok(None);
    };
    grid = ga2.grid(&r2.best);
    let error_ga2 = grid.error(&data);

    // GA3: refine peaks and consequents.
    let interior: usize = grid.peaks.iter().map(|p| p.len() - 2).sum();
    let mut genes3 = vec![Gene::Real { lo: 0.05, hi: 0.95 }; interior];
    for _ in &cells {
        for j in 0..3 {
            let (lo, hi) = full.level_range(j);
            genes3.push(Gene::Real { lo, hi });
        }
    }
    let ga3 = Ga3 { data: &data, base: grid.clone(), cells: cells.clone(), refine: config.refine, genes: genes3 };
    let mut start3 = peak_positions(&grid);
    for &c in &cells {
        start3.extend(grid.z[c]);
    }
    let Some(r3) = stages.run("ga3", "GA3 refine", &ga3, &stage_config(2), &[start3])? else {
        return Ok(None);
    };
    grid = ga3.grid(&r3.best);
    let error_ga3 = grid.error(&data);

    // BP on the whole TS.
    let bp = backprop(&mut grid, &cells, &full, config.bp_epochs);
    let error_bp = grid.error(&full);
    let completed_cells = if config.complete { complete_grid(&mut grid) } else { 0 };

    let engine = to_engine(&grid, "kb");
    let error_engine = engine_error(&engine, &full);
    let history = serde_json::json!({
        "ga1": r1.state.history.iter().map(|g| [g.best, g.mean]).collect::<Vec<_>>(),
        "ga2": r2.state.history.iter().map(|g| [g.best, g.mean]).collect::<Vec<_>>(),
        "ga3": r3.state.history.iter().map(|g| [g.best, g.mean]).collect::<Vec<_>>(),
        "bp": bp,
    });
    let report = TrainReport {
        terms: [0, 1, 2].map(|i| grid.peaks[i].len()),
        grid_cells: grid.cells(),
        kept_rules: cells.len(),
        threshold,
        error_ga1,
        error_rating,
        error_ga2,
        error_ga3,
        error_bp,
        error_engine,
        history,
        interrupted: false,
        completed_cells,
    };
    Ok(Some((engine, report)))
}

type StageHistory = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// GA2 and GA3 for Mamdani and Tsukamoto KBs: consequents are level indices, candidates are
/// scored by the engine of that model on the TS (no BP: it tunes Sugeno consequents).
fn train_levels(
    full: &Data,
    data: &Data,
    grid: Grid,
    cells: &[usize],
    config: &TrainConfig,
    stages: &mut StageControl<'_>,
    stage_config: &dyn Fn(usize) -> GaConfig,
) -> Result<Option<(Engine, TrainReport, StageHistory)>, TrainError> {
    let nearest = |j: usize, v: f64| nearest_level(full, config.levels, j, v);
    let problem =
        LevelKb { full, data, base: grid.clone(), cells: cells.to_vec(), config, with_peaks: false, genes: Vec::new() };
    let ga2 = LevelKb { genes: vec![Gene::Int { lo: 0, hi: config.levels as i64 - 1 }; 3 * cells.len()], ..problem };
    let start2: Vec<f64> =
        cells.iter().flat_map(|&c| (0..3).map(move |j| (c, j))).map(|(c, j)| nearest(j, grid.z[c][j])).collect();
    let Some(r2) = stages.run("ga2", "GA2 rules", &ga2, &stage_config(1), std::slice::from_ref(&start2))? else {
        return Ok(None);
    };
    let error_ga2 = ga2.evaluate(&r2.best);
    // GA3: the interior peaks (positions between neighbours) and the level indices together.
    let interior: usize = grid.peaks.iter().map(|p| p.len() - 2).sum();
    let mut genes3 = vec![Gene::Real { lo: 0.05, hi: 0.95 }; interior];
    genes3.extend(vec![Gene::Int { lo: 0, hi: config.levels as i64 - 1 }; 3 * cells.len()]);
    let ga3 = LevelKb { with_peaks: true, genes: genes3, ..ga2 };
    let mut start3 = peak_positions(&grid);
    start3.extend(r2.best.iter().copied());
    let Some(r3) = stages.run("ga3", "GA3 refine", &ga3, &stage_config(2), &[start3])? else {
        return Ok(None);
    };
    let error_ga3 = ga3.evaluate(&r3.best);
    let engine = ga3.engine(&r3.best);
    let error_engine = engine_error(&engine, full);
    let report = TrainReport {
        terms: [0, 1, 2].map(|i| grid.peaks[i].len()),
        grid_cells: grid.cells(),
        kept_rules: cells.len(),
        threshold: 0.0,
        error_ga1: 0.0,
        error_rating: 0.0,
        error_ga2,
        error_ga3,
        error_bp: error_ga3,
        error_engine,
        history: serde_json::Value::Null,
        interrupted: false,
        completed_cells: 0,
    };
    let hist = |r: &ga::GaResult| r.state.history.iter().map(|g| [g.best, g.mean]).collect::<Vec<_>>();
    Ok(Some((engine, report, (hist(&r2), hist(&r3)))))
}

/// A Mamdani or Tsukamoto candidate: level indices (and, in GA3, peak positions).
struct LevelKb<'a> {
    full: &'a Data,
    data: &'a Data,
    base: Grid,
    cells: Vec<usize>,
    config: &'a TrainConfig,
    with_peaks: bool,
    genes: Vec<Gene>,
}

impl LevelKb<'_> {
    fn engine(&self, x: &[f64]) -> Engine {
        let mut g = self.base.clone();
        let k = if self.with_peaks { place_peaks(&mut g, &self.base, x) } else { 0 };
        let idx: Vec<[usize; 3]> =
            (0..self.cells.len()).map(|r| [0, 1, 2].map(|j| x[k + 3 * r + j] as usize)).collect();
        to_level_engine(&g, &self.cells, &idx, self.config.model, self.config.levels, self.full)
    }
}

impl Fitness for LevelKb<'_> {
    fn genes(&self) -> &[Gene] {
        &self.genes
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        engine_error(&self.engine(x), self.data)
    }
    fn fingerprint(&self) -> String {
        format!(
            "sco-levels model={:?} peaks={} rows={} data={} cells={:?} levels={} {:?}",
            self.config.model,
            self.with_peaks,
            self.data.x.len(),
            self.data.digest(),
            self.cells,
            self.config.levels,
            self.base.peaks
        )
    }
}

/// A Mamdani or Tsukamoto engine: the grid's inputs, `levels` output terms per output, and for
/// each kept cell the level indices of its consequents.
pub fn to_level_engine(
    g: &Grid,
    cells: &[usize],
    idx: &[[usize; 3]],
    model: Model,
    levels: usize,
    data: &Data,
) -> Engine {
    let mut engine =
        to_engine(&Grid { kept: Some((0..g.cells()).map(|c| cells.contains(&c)).collect()), ..g.clone() }, "kb");
    for j in 0..3 {
        let (lo, hi) = data.level_range(j);
        let step = (hi - lo) / (levels - 1) as f64;
        let out = &mut engine.outputs[j];
        out.terms.clear();
        match model {
            Model::Mamdani => {
                out.min = lo - step;
                out.max = hi + step;
                out.aggregation = Some(SNorm::Maximum);
                out.defuzzifier = Some(Defuzzifier::Centroid(100));
                for k in 0..levels {
                    let c = lo + step * k as f64;
                    out.terms.push(Term::new(format!("L{k}"), Shape::Triangle { a: c - step, b: c, c: c + step }));
                }
            }
            Model::Tsukamoto | Model::Sugeno => {
                out.min = lo;
                out.max = hi;
                out.aggregation = None;
                out.defuzzifier = Some(Defuzzifier::WeightedAverage(WeightedKind::Tsukamoto));
                for k in 0..levels {
                    out.terms.push(Term::new(
                        format!("L{k}"),
                        Shape::Ramp { start: data.bound(j, data.y_mean[j]), end: lo + step * k as f64 },
                    ));
                }
            }
        }
    }
    if model == Model::Mamdani {
        engine.blocks[0].implication = Some(TNorm::Minimum);
    }
    for (r, rule) in engine.blocks[0].rules.iter_mut().enumerate() {
        for c in &mut rule.consequent {
            c.term = idx[r][c.output].min(levels - 1);
        }
    }
    engine
}

/// The rules rule rating keeps: those that fired at all and whose rating is at least `tl`
/// times the best rating.
pub fn keep_rules(rating: &[f64], tl: f64) -> Vec<bool> {
    let best = rating.iter().copied().fold(0.0, f64::max);
    rating.iter().map(|&r| r > 0.0 && r >= tl * best).collect()
}

/// The error of an engine on the TS (Σ RMS / range), evaluated by the engine itself.
pub fn engine_error(engine: &Engine, data: &Data) -> f64 {
    let mut ev = engine.evaluator();
    let mut sq = [0.0; 3];
    for (x, y) in data.x.iter().zip(&data.y) {
        let p = ev.evaluate(x);
        for j in 0..3 {
            sq[j] += (p[j] - y[j]).powi(2);
        }
    }
    let n = data.x.len() as f64;
    (0..3).map(|j| (sq[j] / n).sqrt() / (data.y_range[j].1 - data.y_range[j].0)).sum()
}

/// `[lo, hi]`, or `[lo − 0.001, hi + 0.001]` when it is (nearly) a point: a variable's range is an
/// interval of positive width (a constant column of the TS, a gain every rule agrees on).
fn spread(lo: f64, hi: f64) -> (f64, f64) {
    if hi - lo < 1e-9 { (lo - 1e-3, hi + 1e-3) } else { (lo, hi) }
}

/// The grid as a Takagi–Sugeno engine: triangular partitions (inputs locked to their range),
/// one constant per kept rule and output, product conjunction; when no kept rule fires an
/// output takes the TS's mean.
pub fn to_engine(g: &Grid, name: &str) -> Engine {
    let mut engine = Engine { name: name.to_string(), ..Engine::default() };
    for i in 0..3 {
        let p = &g.peaks[i];
        let n = p.len();
        let mut v = InputVariable::new(INPUTS[i], p[0], p[n - 1]);
        v.lock_range = true;
        for k in 0..n {
            let a = if k == 0 { p[0] - (p[1] - p[0]) } else { p[k - 1] };
            let c = if k == n - 1 { p[n - 1] + (p[n - 1] - p[n - 2]) } else { p[k + 1] };
            v.terms.push(Term::new(format!("T{k}"), Shape::Triangle { a, b: p[k], c }));
        }
        engine.inputs.push(v);
    }
    let cells: Vec<usize> = (0..g.cells()).filter(|&c| g.kept.as_ref().is_none_or(|k| k[c])).collect();
    for j in 0..3 {
        let (lo, hi) =
            cells.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| (a.min(g.z[c][j]), b.max(g.z[c][j])));
        let (lo, hi) = spread(lo.min(g.default[j]), hi.max(g.default[j]));
        let mut v = OutputVariable::new(OUTPUTS[j], lo, hi);
        v.defuzzifier = Some(Defuzzifier::WeightedAverage(WeightedKind::TakagiSugeno));
        v.no_rule_fired = NoRuleFired::Value(g.default[j]);
        for (r, &c) in cells.iter().enumerate() {
            v.terms.push(Term::new(format!("r{r}"), Shape::Constant(g.z[c][j])));
        }
        engine.outputs.push(v);
    }
    let (n1, n2) = (g.peaks[1].len(), g.peaks[2].len());
    let mut block = RuleBlock {
        name: "gains".into(),
        conjunction: Some(TNorm::AlgebraicProduct),
        disjunction: Some(SNorm::Maximum),
        activation: Activation::General,
        ..RuleBlock::default()
    };
    let is = |var: usize, term: usize| {
        Antecedent::Is(Proposition { var: VarRef::Input(var), hedges: vec![], term: Some(term) })
    };
    for (r, &c) in cells.iter().enumerate() {
        let k = [c / (n1 * n2), (c / n2) % n1, c % n2];
        block.rules.push(Rule {
            antecedent: Antecedent::And(
                Box::new(Antecedent::And(Box::new(is(0, k[0])), Box::new(is(1, k[1])))),
                Box::new(is(2, k[2])),
            ),
            consequent: (0..3).map(|j| Conclusion { output: j, hedges: vec![], term: r }).collect(),
            weight: 1.0,
        });
    }
    engine.blocks.push(block);
    engine
}

/// A native KB document with the chain's provenance.
pub fn document(
    engine: Engine,
    report: &TrainReport,
    signal: &TeachingSignal,
    signal_hash: &str,
    config: &TrainConfig,
) -> KbDocument {
    let mut extra = serde_json::Map::new();
    extra.insert("teaching_signal".into(), serde_json::json!({"hash_fnv1a64": signal_hash, "rows": signal.rows.len(), "meta": signal.meta.iter().map(|(k, v)| (k.clone(), v.clone())).collect::<std::collections::BTreeMap<_, _>>()}));
    extra.insert("chain".into(), serde_json::to_value(report).unwrap_or_default());
    extra.insert(
        "settings".into(),
        serde_json::json!({"model": config.model, "max_mfs": config.max_mfs, "threshold": config.threshold, "levels": config.levels, "refine": config.refine, "bp_epochs": config.bp_epochs, "generations": config.generations, "population": config.ga.population, "max_rows": config.max_rows}),
    );
    if let Some(serde_json::Value::Object(settings)) = extra.get_mut("settings") {
        // Only when used, so that KBs built without them keep their bytes.
        if config.margin > 0.0 {
            settings.insert("margin".into(), serde_json::json!(config.margin));
        }
        if config.complete {
            settings.insert("complete".into(), serde_json::json!("nearest rated rule"));
        }
        if let Some(max) = config.gain_max {
            settings.insert("gain_max".into(), serde_json::json!(max));
        }
    }
    let criterion = signal.meta.iter().find(|(k, _)| k == "criterion").map(|(_, v)| v.clone());
    KbDocument {
        provenance: Provenance {
            tool: format!("qfi {}", env!("CARGO_PKG_VERSION")),
            method: "SCO chain: GA1 terms, rule rating, GA2 rules, GA3 refinement, BP (qfi sco train)".into(),
            seed: Some(config.ga.seed),
            criterion,
            extra,
        },
        engine,
        // The core the signal was recorded under (read_all checked it).
        pid: crate::control::teaching::core_in_meta(&signal.meta, std::path::Path::new(""))
            .ok()
            .filter(|c| !c.is_default()),
    }
}

pub use crate::control::teaching::fnv1a64;
