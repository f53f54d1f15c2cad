//! The QFI gate (paper §3, §4 I; DESIGN §7): fuses the gain outputs of several fuzzy
//! controllers, one gain type at a time (kp with kp, …):
//!
//! 1. normalise each FC's gain to [0, 1] by its range;
//! 2. encode it as a qubit `√(1−p)|0⟩ + √p|1⟩`, with `p` the normalised gain (`direct`) or its
//!    mid-distribution function over a sliding window (`histogram`: the fraction of the
//!    window below it plus half the fraction equal to it, so ties rank at mid-rank);
//! 3. correlate: `spatial` (every FC now), `temporal` (every FC now and Δt earlier),
//!    `spacetime` (FC1 now, FC2 Δt earlier, alternating) or `spacetime4` (every FC now and Δt
//!    earlier in one register);
//! 4. superpose: the register's product state;
//! 5. the oracle marks the basis state of maximum amplitude (the "intelligent state");
//! 6. interference (diffusion) and measurement (`argmax`, or `sampled` with a seeded
//!    generator);
//! 7. decode and scale: `Q_g · P_max` (the selected state's probability in the superposition,
//!    the paper's and the default), the classical value of the measured state (the mean
//!    normalised gain of the qubits it sets to 1), or — a qfi extension, not in the paper —
//!    `Q_g · P_after` (`amplified`: its probability after interference).
//!
//! The paper's configuration is spatial or temporal correlation, direct encoding and
//! `Q · P_max`: [`GateConfig::defaults`].
//!
//! Worked check (spatial, direct): k̄ = 0.8 and 0.6 give P(00) = 0.08, P(01) = 0.12 (qubit 0
//! set), P(10) = 0.32, P(11) = 0.48; the selected state is |11⟩ and the output `0.48·Q`.

use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

use crate::quantum::StateVector;

/// Step 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// The normalised gain itself.
    Direct,
    /// The mid-distribution function over the window (ties at mid-rank).
    Histogram,
    /// The empirical distribution function over the window, `P(x ≤ v)`: ties rank at the top,
    /// so a constant input or a new maximum encodes as p = 1 (a basis state). It was the
    /// `histogram` rule before ties ranked at mid-rank, and is kept so that configs tuned with
    /// it (the shipped manipulator's) reproduce.
    Ecdf,
}

/// Step 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Correlation {
    Spatial,
    Temporal,
    SpaceTime,
    SpaceTime4,
}

impl std::fmt::Display for Correlation {
    /// As configs and the command line name it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Correlation::Spatial => "spatial",
            Correlation::Temporal => "temporal",
            Correlation::SpaceTime => "spacetime",
            Correlation::SpaceTime4 => "spacetime4",
        })
    }
}

/// The longest time constant of the fused gains' low-pass ([`GateConfig::gain_filter_s`]).
pub const MAX_GAIN_FILTER_S: f64 = 10.0;

/// Why a gate config was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GateError {
    #[error("unknown correlation `{0}` (expected spatial, temporal, spacetime or spacetime4)")]
    UnknownCorrelation(String),
    #[error("the QFI gate needs at least one FC")]
    NoFc,
    #[error("{correlation:?} correlation needs at least 2 FCs, found {fcs}")]
    TooFewFcs { correlation: Correlation, fcs: usize },
    #[error("{fcs} FCs with {correlation:?} correlation make {qubits} qubits (at most 16)")]
    TooManyQubits { fcs: usize, correlation: Correlation, qubits: usize },
    #[error("dt: expected a non-negative number of seconds, found {0}")]
    NegativeLag(f64),
    #[error("window: expected at least 2 samples")]
    Window,
    #[error("ranges[{gain}]: expected LOW < HIGH, found [{lo}, {hi}]")]
    Range { gain: usize, lo: f64, hi: f64 },
    #[error("q: scaling factors must be finite and non-negative")]
    Scaling,
    #[error("gain_filter_s: expected a time constant in [0, {MAX_GAIN_FILTER_S}] s, found {0}")]
    GainFilter(f64),
    #[error(
        "anchor: expected finite gains and each delta_max in [0, {MAX_ANCHOR_DELTA}], found gains {gains:?}, delta_max {delta_max:?}"
    )]
    Anchor { gains: [f64; 3], delta_max: [f64; 3] },
    #[error("ts: expected a sample period in (0, {max}] s, found {0:?}", max = crate::limits::MAX_SAMPLE_PERIOD_S)]
    SamplePeriod(f64),
    /// A correlation over time whose Δt is under half a sample: it would read each sample
    /// against itself.
    #[error(
        "dt: Δt = {dt} s is under half the sample period ({ts} s), so the {correlation} correlation would compare each sample with itself; use a Δt of at least one sample, or spatial"
    )]
    LagUnderOneSample { dt: f64, ts: f64, correlation: Correlation },
    /// A window or lag longer than [`crate::limits::MAX_GATE_HISTORY`] samples.
    #[error("{what}: {samples} samples, over the limit of {max}", max = crate::limits::MAX_GATE_HISTORY)]
    History { what: &'static str, samples: f64 },
}

impl std::str::FromStr for Correlation {
    type Err = GateError;
    fn from_str(s: &str) -> Result<Self, GateError> {
        match s {
            "spatial" => Ok(Correlation::Spatial),
            "temporal" => Ok(Correlation::Temporal),
            "spacetime" => Ok(Correlation::SpaceTime),
            "spacetime4" => Ok(Correlation::SpaceTime4),
            other => Err(GateError::UnknownCorrelation(other.to_string())),
        }
    }
}

/// Step 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Measurement {
    Argmax,
    Sampled,
}

/// Step 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Decoding {
    /// `Q · P_max`: the selected state's probability in the superposition (the paper's).
    Pmax,
    /// A qfi extension, not in the paper: the selected state's probability after the
    /// interference step.
    Amplified,
    /// The classical value of the measured state.
    Classical,
}

impl Decoding {
    /// Whether this is the paper's (or an option the published record describes) rather than
    /// a qfi extension.
    pub fn is_paper(self) -> bool {
        !matches!(self, Decoding::Amplified)
    }
}

/// The gate's options (the QFI config file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateConfig {
    pub encoding: Encoding,
    /// Samples in the histogram window.
    #[serde(default = "default_window")]
    pub window: usize,
    pub correlation: Correlation,
    /// Δt of the temporal correlations, in seconds; the gate realises it as the nearest whole
    /// number of control samples (half-way rounds up), so the same config runs at any sample
    /// period (a design's own Δt is a whole number of its samples). Spatial correlation reads
    /// no lag.
    pub dt: f64,
    pub measurement: Measurement,
    pub decoding: Decoding,
    /// Normalisation range of each gain (kp, kd, ki).
    pub ranges: [(f64, f64); 3],
    /// Scaling factor Q_g of each gain.
    pub q: [f64; 3],
    /// Seed of sampled measurements.
    #[serde(default)]
    pub seed: u64,
    /// Time constant τ (s) of a first-order low-pass on each fused gain — qfi's extension, not
    /// the paper's: `k ← k + a·(k_fused − k)` with `a = ts / (τ + ts)`, started at the first
    /// fused value; 0 (the default, the paper's gate): none. It keeps the gains following the
    /// state rather than the sensor noise that reaches them through the FCs.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gain_filter_s: f64,
    /// The PID core the QFI controller's PID runs with (DESIGN §4.2); absent: the one its FCs
    /// state (the default core when they state none). The manipulator's gate per link takes
    /// the arm file's instead.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pid: Option<crate::pid_core::PidCore>,
    /// qfi's extension, absent by default (the paper's gate): the fused gains as a bounded
    /// correction of a fixed PID's, so that a design can always fall back to the gains that
    /// hold (DESIGN §7, step 9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anchor: Option<Anchor>,
}

/// A fixed PID the fused gains stay near: each output gain `k` is held to the band
/// `[k_g·(1 − δ_g), k_g·(1 + δ_g)]` around the PID's gain `k_g` (a gain that is not finite
/// becomes `k_g`), after the low-pass. `δ = 0` is exactly that PID; the GA of `sco qfi
/// --anchor` chooses `δ`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Anchor {
    /// The fixed PID's gains (kp, kd, ki).
    pub gains: [f64; 3],
    /// Each gain's largest relative correction δ, in [0, MAX_ANCHOR_DELTA].
    pub delta_max: [f64; 3],
}

/// The widest relative band an anchor allows (δ ≤ 10: the gain within [−9, 11]·k_g).
pub const MAX_ANCHOR_DELTA: f64 = 10.0;

impl Anchor {
    /// Each gain's band `[lo, hi]`.
    pub fn bands(&self) -> [(f64, f64); 3] {
        std::array::from_fn(|g| {
            let (a, b) = (self.gains[g] * (1.0 - self.delta_max[g]), self.gains[g] * (1.0 + self.delta_max[g]));
            (a.min(b), a.max(b))
        })
    }

    /// `k` held to the bands (a non-finite gain to the PID's).
    #[inline]
    pub fn hold(&self, bands: &[(f64, f64); 3], k: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|g| if k[g].is_finite() { k[g].clamp(bands[g].0, bands[g].1) } else { self.gains[g] })
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn default_window() -> usize {
    40
}

impl GateConfig {
    /// The defaults: direct encoding, the given correlation, Δt = 0.05 s, argmax, `Q·P_max`,
    /// with ranges and scaling factors from the FCs' output ranges (`Q_g` = the range's top).
    pub fn defaults(correlation: Correlation, ranges: [(f64, f64); 3]) -> Self {
        GateConfig {
            encoding: Encoding::Direct,
            window: default_window(),
            correlation,
            dt: 0.05,
            measurement: Measurement::Argmax,
            decoding: Decoding::Pmax,
            q: ranges.map(|r| r.1),
            ranges,
            seed: 1,
            gain_filter_s: 0.0,
            pid: None,
            anchor: None,
        }
    }

    /// Checks the options for `fcs` controllers sampled every `ts` seconds.
    pub fn check(&self, fcs: usize, ts: f64) -> Result<(), GateError> {
        self.check_structure(fcs)?;
        if !(ts.is_finite() && ts > 0.0 && ts <= crate::limits::MAX_SAMPLE_PERIOD_S) {
            return Err(GateError::SamplePeriod(ts));
        }
        // Δt is realised as the nearest whole number of samples (Gate::new), so a gate designed
        // at one sample period runs at another.
        let steps = self.dt / ts;
        if steps.round() > crate::limits::MAX_GATE_HISTORY as f64 {
            return Err(GateError::History { what: "dt / ts", samples: steps.round() });
        }
        if self.correlation != Correlation::Spatial && self.dt > 0.0 && steps.round() < 1.0 {
            return Err(GateError::LagUnderOneSample { dt: self.dt, ts, correlation: self.correlation });
        }
        Ok(())
    }

    /// The checks that do not depend on the sample period.
    pub fn check_structure(&self, fcs: usize) -> Result<(), GateError> {
        if fcs == 0 {
            return Err(GateError::NoFc);
        }
        if matches!(self.correlation, Correlation::Spatial | Correlation::SpaceTime) && fcs < 2 {
            return Err(GateError::TooFewFcs { correlation: self.correlation, fcs });
        }
        let qubits = self.qubits(fcs);
        if qubits > 16 {
            return Err(GateError::TooManyQubits { fcs, correlation: self.correlation, qubits });
        }
        if !(self.dt.is_finite() && self.dt >= 0.0) {
            return Err(GateError::NegativeLag(self.dt));
        }
        if matches!(self.encoding, Encoding::Histogram | Encoding::Ecdf) && self.window < 2 {
            return Err(GateError::Window);
        }
        if self.window > crate::limits::MAX_GATE_HISTORY {
            return Err(GateError::History { what: "window", samples: self.window as f64 });
        }
        for (gain, &(lo, hi)) in self.ranges.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                return Err(GateError::Range { gain, lo, hi });
            }
        }
        if !self.q.iter().all(|q| q.is_finite() && *q >= 0.0) {
            return Err(GateError::Scaling);
        }
        if !(self.gain_filter_s.is_finite() && (0.0..=MAX_GAIN_FILTER_S).contains(&self.gain_filter_s)) {
            return Err(GateError::GainFilter(self.gain_filter_s));
        }
        if let Some(a) = &self.anchor
            && !(a.gains.iter().all(|k| k.is_finite())
                && a.delta_max.iter().all(|d| (0.0..=MAX_ANCHOR_DELTA).contains(d)))
        {
            return Err(GateError::Anchor { gains: a.gains, delta_max: a.delta_max });
        }
        Ok(())
    }

    /// The fused gains' low-pass coefficient `ts / (τ + ts)` at sample period `ts` (`None`: no
    /// filter); the gate and its C export both take it from here.
    pub fn gain_filter_coefficient(&self, ts: f64) -> Option<f64> {
        (self.gain_filter_s > 0.0).then(|| ts / (self.gain_filter_s + ts))
    }

    /// Register size for `fcs` controllers.
    pub fn qubits(&self, fcs: usize) -> usize {
        match self.correlation {
            Correlation::Spatial | Correlation::SpaceTime => fcs,
            Correlation::Temporal | Correlation::SpaceTime4 => 2 * fcs,
        }
    }
}

/// What one gate evaluation did, stage by stage (`qfi gate --trace`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stage {
    pub normalised: Vec<f64>,
    /// P(|1⟩) of each qubit of the register.
    pub qubits: Vec<f64>,
    pub superposed: Vec<f64>,
    /// Amplitudes (real here) after each stage: superposition, oracle, interference.
    pub amplitudes: [Vec<f64>; 3],
    pub marked: usize,
    pub after_oracle: Vec<f64>,
    pub after_interference: Vec<f64>,
    pub measured: usize,
    pub decoded: f64,
    pub output: f64,
}

/// The gate with its memory (past normalised gains for temporal correlations and histograms).
#[derive(Debug)]
pub struct Gate {
    pub config: GateConfig,
    lag: usize,
    /// The fused gains' low-pass: its coefficient `ts / (τ + ts)` (`None`: no filter) and the
    /// gains it holds (`None` until the first fusion).
    filter: Option<f64>,
    filtered: Option<[f64; 3]>,
    /// The anchor's bands, when the config has one.
    bands: Option<[(f64, f64); 3]>,
    /// Per gain, per FC: the past normalised gains, newest last.
    history: [Vec<History>; 3],
    rng: StdRng,
    /// The last fusion's qubits (over all gains) and how many were at p = 0 or p = 1.
    last_qubits: (usize, usize),
    /// For a full window, the encoding's value and amplitudes by rank (histogram: index
    /// 2·below + equal; ecdf: the count), computed once with the same expressions: the same
    /// bits without a division and two square roots per qubit.
    ranks: Vec<(f64, f64, f64)>,
    /// Scratch of [`Gate::fuse`], allocated once: the register's P(|1⟩) per qubit and each
    /// qubit's amplitudes (√(1−p), √p), the register's real amplitudes, and its probabilities
    /// before and after interference.
    p: Vec<f64>,
    qubit: Vec<(f64, f64)>,
    amps: Vec<f64>,
    before: Vec<f64>,
    after: Vec<f64>,
}

impl Gate {
    /// A gate for `fcs` controllers sampled every `ts`; the config must have passed `check`.
    pub fn new(config: GateConfig, fcs: usize, ts: f64) -> Self {
        let lag = (config.dt / ts).round() as usize;
        let keep = lag.max(config.window) + 1;
        let rng = StdRng::seed_from_u64(config.seed);
        let history = std::array::from_fn(|_| vec![History::new(keep); fcs]);
        let states = 1usize << config.qubits(fcs).min(16);
        let filter = config.gain_filter_coefficient(ts);
        Gate {
            lag,
            filter,
            filtered: None,
            bands: config.anchor.as_ref().map(Anchor::bands),
            history,
            rng,
            last_qubits: (0, 0),
            p: Vec::with_capacity(config.qubits(fcs)),
            qubit: Vec::with_capacity(config.qubits(fcs)),
            ranks: ranks(config.encoding, config.window),
            amps: vec![0.0; states],
            before: vec![0.0; states],
            after: vec![0.0; states],
            config,
        }
    }

    pub fn reset(&mut self) {
        self.history.iter_mut().for_each(|h| h.iter_mut().for_each(History::clear));
        self.rng = StdRng::seed_from_u64(self.config.seed);
        self.last_qubits = (0, 0);
        self.filtered = None;
    }

    /// The fused gains through the low-pass, when the config has one, then held to the
    /// anchor's bands, when it has one (the low-pass goes on from the gains held).
    fn smooth(&mut self, out: [f64; 3]) -> [f64; 3] {
        let mut k = match (self.filter, self.filtered) {
            (Some(a), Some(prev)) => [0, 1, 2].map(|g| prev[g] + a * (out[g] - prev[g])),
            _ => out,
        };
        if let (Some(a), Some(bands)) = (&self.config.anchor, &self.bands) {
            k = a.hold(bands, k);
        }
        if self.filter.is_some() {
            self.filtered = Some(k);
        }
        k
    }

    /// The qubits the last fusion encoded (all gains) and how many had p exactly 0 or 1.
    pub fn last_qubits(&self) -> (usize, usize) {
        self.last_qubits
    }

    /// Fuses one sample: `gains[i]` = (kp, kd, ki) of FC i. Returns the fused gains.
    ///
    /// The register is a product state of real amplitudes and stays real through the oracle
    /// and the diffusion, so this computes the probabilities the state vector would hold
    /// with the same operations in the same order, on real numbers in buffers allocated
    /// once: equal to [`Gate::fuse_traced`] (which runs [`StateVector`]) to the bit.
    pub fn fuse(&mut self, gains: &[[f64; 3]]) -> [f64; 3] {
        self.last_qubits = (0, 0);
        let mut out = [0.0; 3];
        for (g, o) in out.iter_mut().enumerate() {
            self.remember(g, gains);
            let (mut p, mut qubit) = (std::mem::take(&mut self.p), std::mem::take(&mut self.qubit));
            self.encode_register(g, gains.len(), &mut p, &mut qubit);
            *o = self.config.q[g] * self.decide(&p, &qubit);
            (self.p, self.qubit) = (p, qubit);
        }
        self.smooth(out)
    }

    /// [`Gate::fuse`] recording every stage, on the state vector (the reference path).
    pub fn fuse_traced(&mut self, gains: &[[f64; 3]]) -> ([f64; 3], [Stage; 3]) {
        self.last_qubits = (0, 0);
        let mut stages: [Option<Stage>; 3] = [None, None, None];
        let mut out = [0.0; 3];
        for g in 0..3 {
            self.remember(g, gains);
            let normalised = self.history[g].iter().map(|h| h.back(0)).collect();
            let (mut p, mut qubits) = (Vec::new(), Vec::new());
            self.encode_register(g, gains.len(), &mut p, &mut qubits);
            let stage = self.traced(g, normalised, p, &qubits);
            out[g] = stage.output;
            stages[g] = Some(stage);
        }
        (self.smooth(out), stages.map(|s| s.unwrap_or_else(unreachable_stage)))
    }

    /// Step 1: normalises gain `g` of every FC into its history.
    fn remember(&mut self, g: usize, gains: &[[f64; 3]]) {
        let (lo, hi) = self.config.ranges[g];
        for (k, h) in gains.iter().zip(self.history[g].iter_mut()) {
            let v = k[g];
            let kbar = if v.is_finite() { ((v - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.0 };
            h.push(kbar);
        }
    }

    /// Steps 2–3: the register's P(|1⟩) per qubit into `p` and its amplitudes into `qubit`;
    /// counts the qubits at 0 or 1.
    fn encode_register(&mut self, g: usize, fcs: usize, p: &mut Vec<f64>, qubit: &mut Vec<(f64, f64)>) {
        let (encoding, window, lag, ranks) = (self.config.encoding, self.config.window, self.lag, &self.ranks);
        let encode = |h: &History, back: usize| -> (f64, f64, f64) {
            let v = h.back(back);
            let w = h.last(window);
            let full = w.len() == window && !ranks.is_empty();
            match encoding {
                Encoding::Direct => with_amplitudes(v),
                Encoding::Histogram => {
                    // The mid-distribution function over the window: P(x < v) + ½·P(x = v).
                    // Ties rank at mid-rank, so a constant signal encodes as p = ½ (an even
                    // superposition, not a basis state) and a new maximum as 1 − 1/(2w).
                    let (mut below, mut equal) = (0usize, 0usize);
                    for &x in w {
                        below += usize::from(x < v);
                        equal += usize::from(x == v);
                    }
                    if full { ranks[2 * below + equal] } else { with_amplitudes(mid_rank(below, equal, w.len())) }
                }
                Encoding::Ecdf => {
                    let count = w.iter().filter(|&&x| x <= v).count();
                    if full { ranks[count] } else { with_amplitudes(count as f64 / w.len() as f64) }
                }
            }
        };
        let hist = &self.history[g];
        p.clear();
        qubit.clear();
        let mut push = |(x, a0, a1): (f64, f64, f64)| {
            p.push(x);
            qubit.push((a0, a1));
        };
        match self.config.correlation {
            Correlation::Spatial => (0..fcs).for_each(|i| push(encode(&hist[i], 0))),
            Correlation::Temporal => {
                for h in &hist[..fcs] {
                    push(encode(h, 0));
                    push(encode(h, lag));
                }
            }
            Correlation::SpaceTime => (0..fcs).for_each(|i| push(encode(&hist[i], if i % 2 == 1 { lag } else { 0 }))),
            Correlation::SpaceTime4 => {
                (0..fcs).for_each(|i| push(encode(&hist[i], 0)));
                (0..fcs).for_each(|i| push(encode(&hist[i], lag)));
            }
        }
        self.last_qubits.0 += p.len();
        self.last_qubits.1 += p.iter().filter(|&&x| x <= 0.0 || x >= 1.0).count();
    }

    /// Steps 4–7 on real amplitudes: the decoded value (before `Q_g`) of the register `p`.
    fn decide(&mut self, p: &[f64], qubit: &[(f64, f64)]) -> f64 {
        let len = 1usize << p.len();
        let (amps, before, after) = (&mut self.amps[..len], &mut self.before[..len], &mut self.after[..len]);
        // Step 4, as `StateVector::product`: qubit i is bit i, with amplitudes √(1−p), √p.
        for (idx, (a, b)) in amps.iter_mut().zip(before.iter_mut()).enumerate() {
            let mut v = 1.0;
            for (i, &(a0, a1)) in qubit.iter().enumerate() {
                v *= if idx >> i & 1 == 1 { a1 } else { a0 };
            }
            *a = v;
            *b = v * v;
        }
        // Step 5: the oracle marks the state of maximum amplitude (`StateVector::argmax`).
        let marked = argmax(before);
        let p_max = before[marked];
        if self.config.decoding == Decoding::Pmax && self.config.measurement == Measurement::Argmax {
            // The paper's decoding reads the superposition; an argmax measurement draws
            // nothing, so interference cannot change the output.
            return p_max;
        }
        amps[marked] *= -1.0;
        // Step 6: diffusion α ↦ 2·mean − α, then the measurement.
        let mean = amps.iter().fold(0.0, |acc, a| acc + a) * (1.0 / len as f64);
        for (a, b) in amps.iter().zip(after.iter_mut()) {
            let r = mean * 2.0 - a;
            *b = r * r;
        }
        let measured = match self.config.measurement {
            Measurement::Argmax => {
                let m = argmax(after);
                if after[m] <= after[marked] + 1e-15 { marked } else { m }
            }
            Measurement::Sampled => {
                let total: f64 = after.iter().sum();
                let mut u = rand::RngExt::random::<f64>(&mut self.rng) * total;
                after
                    .iter()
                    .position(|&x| {
                        u -= x;
                        u < 0.0
                    })
                    .unwrap_or(len - 1)
            }
        };
        match self.config.decoding {
            Decoding::Pmax => p_max,
            Decoding::Amplified => after[measured],
            Decoding::Classical => classical(p, measured),
        }
    }

    /// Steps 4–7 on the state vector, recording every stage.
    fn traced(&mut self, g: usize, normalised: Vec<f64>, p: Vec<f64>, qubits: &[(f64, f64)]) -> Stage {
        let mut state = StateVector::product(qubits);
        let re = |s: &StateVector| -> Vec<f64> { s.amplitudes().iter().map(|a| a.re).collect() };
        let superposed = state.probabilities();
        let a0 = re(&state);
        let marked = state.argmax();
        let p_max = superposed[marked];
        state.oracle(&[marked]);
        let after_oracle = state.probabilities();
        let a1 = re(&state);
        state.diffusion();
        let after = state.probabilities();
        let a2 = re(&state);
        let measured = match self.config.measurement {
            Measurement::Argmax => {
                let m = state.argmax();
                if after[m] <= after[marked] + 1e-15 { marked } else { m }
            }
            Measurement::Sampled => state.sample(&mut self.rng),
        };
        let decoded = match self.config.decoding {
            Decoding::Pmax => p_max,
            Decoding::Amplified => after[measured],
            Decoding::Classical => classical(&p, measured),
        };
        Stage {
            normalised,
            qubits: p,
            superposed,
            amplitudes: [a0, a1, a2],
            marked,
            after_oracle,
            after_interference: after,
            measured,
            decoded,
            output: self.config.q[g] * decoded,
        }
    }
}

/// The last `capacity` values of a signal, newest last, in a ring buffer written twice (at
/// `i` and `i + capacity`), so the latest values are always one contiguous slice.
#[derive(Debug, Clone)]
struct History {
    buf: Vec<f64>,
    head: usize,
    len: usize,
}

impl History {
    fn new(capacity: usize) -> Self {
        History { buf: vec![0.0; 2 * capacity.max(1)], head: 0, len: 0 }
    }

    fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    fn push(&mut self, v: f64) {
        let cap = self.buf.len() / 2;
        self.buf[self.head] = v;
        self.buf[self.head + cap] = v;
        self.head = (self.head + 1) % cap;
        self.len = (self.len + 1).min(cap);
    }

    /// The last `n` values (all of them while fewer are kept), oldest first.
    fn last(&self, n: usize) -> &[f64] {
        let end = self.head + self.buf.len() / 2;
        &self.buf[end - n.min(self.len)..end]
    }

    /// The value `back` samples ago (the oldest kept while the history is shorter).
    fn back(&self, back: usize) -> f64 {
        let kept = self.last(self.len);
        kept[kept.len().saturating_sub(1 + back)]
    }
}

/// A qubit's P(|1⟩) with its amplitudes √(1−p), √p (as the state vector's product state takes
/// them).
fn with_amplitudes(p: f64) -> (f64, f64, f64) {
    (p, (1.0 - p).max(0.0).sqrt(), p.max(0.0).sqrt())
}

/// The mid-distribution value of `below` values under and `equal` at the newest, of `len`.
fn mid_rank(below: usize, equal: usize, len: usize) -> f64 {
    (below as f64 + 0.5 * equal as f64) / len as f64
}

/// Largest window whose ranks are tabulated (a table of 2·window + 1 entries).
const RANKED_WINDOW: usize = 4096;

/// [`Gate::ranks`] for a full window of `window` values.
fn ranks(encoding: Encoding, window: usize) -> Vec<(f64, f64, f64)> {
    match encoding {
        _ if window > RANKED_WINDOW => Vec::new(),
        Encoding::Direct => Vec::new(),
        // 2·below + equal = k: below = ⌊k/2⌋, equal = k mod 2 gives the same numerator
        // below + ½·equal = k/2 exactly (and so the same quotient) as any other split of k.
        Encoding::Histogram => (0..=2 * window).map(|k| with_amplitudes(mid_rank(k / 2, k % 2, window))).collect(),
        Encoding::Ecdf => (0..=window).map(|c| with_amplitudes(c as f64 / window as f64)).collect(),
    }
}

/// The basis state of largest probability, the lowest index on ties within 1e-15 (as
/// [`StateVector::argmax`] scans).
fn argmax(probabilities: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in probabilities.iter().enumerate() {
        if x > probabilities[best] + 1e-15 {
            best = i;
        }
    }
    best
}

/// The classical value of basis state `measured`: the mean P(|1⟩) of the qubits it sets.
fn classical(p: &[f64], measured: usize) -> f64 {
    let ones = || (0..p.len()).filter(|q| measured >> q & 1 == 1).map(|q| p[q]);
    let count = ones().count();
    if count == 0 { 0.0 } else { ones().sum::<f64>() / count as f64 }
}

fn unreachable_stage() -> Stage {
    Stage {
        normalised: Vec::new(),
        qubits: Vec::new(),
        superposed: Vec::new(),
        amplitudes: [Vec::new(), Vec::new(), Vec::new()],
        marked: 0,
        after_oracle: Vec::new(),
        after_interference: Vec::new(),
        measured: 0,
        decoded: f64::NAN,
        output: f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranked_encodings_are_the_divisions_they_replace() {
        // Every split of every rank of full windows of 2..=200 values (and the largest
        // tabulated): the table holds the bits the encoding computes by division and roots.
        for window in (2..=200).chain([RANKED_WINDOW]) {
            let histogram = ranks(Encoding::Histogram, window);
            for below in 0..=window {
                for equal in 0..=window - below {
                    let direct = with_amplitudes((below as f64 + 0.5 * equal as f64) / window as f64);
                    let tabled = histogram[2 * below + equal];
                    assert_eq!(
                        [tabled.0, tabled.1, tabled.2].map(f64::to_bits),
                        [direct.0, direct.1, direct.2].map(f64::to_bits),
                        "window {window}, {below} below, {equal} equal"
                    );
                }
            }
            for (count, tabled) in ranks(Encoding::Ecdf, window).into_iter().enumerate() {
                let direct = with_amplitudes(count as f64 / window as f64);
                assert_eq!(
                    [tabled.0, tabled.1, tabled.2].map(f64::to_bits),
                    [direct.0, direct.1, direct.2].map(f64::to_bits)
                );
            }
        }
        assert!(ranks(Encoding::Histogram, RANKED_WINDOW + 1).is_empty());
        assert!(ranks(Encoding::Direct, 40).is_empty());
    }
}
