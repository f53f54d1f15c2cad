//! Grover's search (paper §3 F; DESIGN §8) in its five stages: prepare |0…0⟩, superpose with
//! H^⊗n, then per iteration the oracle (−1 on the marked states) and interference (inversion
//! about the mean), and measure. Two ways to run it:
//!
//! - **full**: the whole 2ⁿ-amplitude state vector, H^⊗n by the fast Walsh–Hadamard
//!   transform (no matrix), each iteration O(2ⁿ);
//! - **reduced**: the two-amplitude reduction — by symmetry every marked state carries the
//!   same amplitude `a` and every unmarked one the same `b`, so an iteration is
//!   `a ← 2m + a`, `b ← 2m − b` with `m = (−K·a + (N−K)·b)/N`, O(1) for any N.
//!
//! Both are checked against the closed form `P_j = sin²((2j+1)·θ)`, `sin θ = √(K/N)`.

use super::StateVector;

/// How to run the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Full,
    Reduced,
}

/// The most qubits the full state vector is run for (2³⁰ amplitudes of 16 bytes: 16 GiB).
pub const MAX_FULL_QUBITS: usize = 30;

/// A search problem: `n` qubits, the marked basis states (distinct, each < 2ⁿ).
#[derive(Debug, Clone, PartialEq)]
pub struct Grover {
    pub qubits: usize,
    pub marked: Vec<usize>,
}

/// A search problem [`Grover::new`] refused; its text begins with the setting it is about
/// (`qubits`, `marked`), which the command line spells as its flag.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GroverError {
    #[error("qubits: expected 1..={limit} for the {method:?} method, found {qubits}")]
    Qubits { limit: usize, method: Method, qubits: usize },
    #[error("marked: expected at least one marked state")]
    NoneMarked,
    #[error("marked: state {state} is outside 0..{states} ({qubits} qubits)")]
    Outside { state: usize, states: u64, qubits: usize },
    #[error("marked: state {0} is listed twice")]
    Twice(usize),
    #[error("marked: every state is marked; there is nothing to search")]
    AllMarked,
}

impl Grover {
    /// Checks the problem for `method`.
    pub fn new(qubits: usize, marked: Vec<usize>, method: Method) -> Result<Grover, GroverError> {
        let limit = if method == Method::Full { MAX_FULL_QUBITS } else { 62 };
        if qubits == 0 || qubits > limit {
            return Err(GroverError::Qubits { limit, method, qubits });
        }
        let n_states = 1u64 << qubits;
        if marked.is_empty() {
            return Err(GroverError::NoneMarked);
        }
        if let Some(&m) = marked.iter().find(|&&m| m as u64 >= n_states) {
            return Err(GroverError::Outside { state: m, states: n_states, qubits });
        }
        let mut sorted = marked.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(GroverError::Twice(w[0]));
        }
        if sorted.len() as u64 == n_states {
            return Err(GroverError::AllMarked);
        }
        Ok(Grover { qubits, marked })
    }

    /// N = 2ⁿ.
    pub fn states(&self) -> f64 {
        (self.qubits as f64).exp2()
    }

    /// θ with sin θ = √(K/N).
    pub fn theta(&self) -> f64 {
        (self.marked.len() as f64 / self.states()).sqrt().asin()
    }

    /// The closed form after `j` iterations.
    pub fn analytic(&self, j: usize) -> f64 {
        ((2 * j + 1) as f64 * self.theta()).sin().powi(2)
    }

    /// The number of iterations that maximises the success probability: the integer nearest
    /// π/(4θ) − ½ (at least 0).
    pub fn optimal_iterations(&self) -> usize {
        (std::f64::consts::FRAC_PI_4 / self.theta() - 0.5).round().max(0.0) as usize
    }

    /// The success probability after 0, 1, …, `iterations` iterations on the full state vector.
    pub fn run_full(&self, iterations: usize) -> Vec<f64> {
        let mut s = StateVector::zero(self.qubits);
        s.h_all();
        let success = |s: &StateVector| self.marked.iter().map(|&m| s.amplitudes()[m].norm_sqr()).sum::<f64>();
        let mut out = Vec::with_capacity(iterations + 1);
        out.push(success(&s));
        for _ in 0..iterations {
            s.oracle(&self.marked);
            s.diffusion_compensated();
            out.push(success(&s));
        }
        out
    }

    /// The same by the two-amplitude reduction.
    pub fn run_reduced(&self, iterations: usize) -> Vec<f64> {
        let n = self.states();
        let k = self.marked.len() as f64;
        let (mut a, mut b) = (1.0 / n.sqrt(), 1.0 / n.sqrt());
        let mut out = Vec::with_capacity(iterations + 1);
        out.push(k * a * a);
        for _ in 0..iterations {
            // Oracle: a → −a; interference: every amplitude x → 2·mean − x.
            let mean = (-k * a + (n - k) * b) / n;
            a += 2.0 * mean;
            b = 2.0 * mean - b;
            out.push(k * a * a);
        }
        out
    }

    pub fn run(&self, method: Method, iterations: usize) -> Vec<f64> {
        match method {
            Method::Full => self.run_full(iterations),
            Method::Reduced => self.run_reduced(iterations),
        }
    }
}
