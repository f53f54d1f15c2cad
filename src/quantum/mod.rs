//! A small state-vector simulator: complex amplitudes of n qubits (basis index bit i is qubit
//! i), Hadamard on one qubit and on all of them by the fast Walsh–Hadamard transform, Ry state
//! preparation, product states, the phase oracle, the diffusion operator (inversion about the
//! mean), measurement probabilities and seeded sampling, and density matrices with partial
//! traces for small registers. No dense 2ⁿ×2ⁿ matrix is formed on the hot path.

pub mod grover;

use std::ops::{Add, Mul, Sub};

use rand::{Rng, RngExt};

/// A complex number.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct C64 {
    pub re: f64,
    pub im: f64,
}

impl C64 {
    pub const ZERO: C64 = C64 { re: 0.0, im: 0.0 };
    pub const ONE: C64 = C64 { re: 1.0, im: 0.0 };

    pub fn new(re: f64, im: f64) -> Self {
        C64 { re, im }
    }

    pub fn conj(self) -> Self {
        C64 { re: self.re, im: -self.im }
    }

    pub fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }

    pub fn scale(self, k: f64) -> Self {
        C64 { re: self.re * k, im: self.im * k }
    }
}

impl Add for C64 {
    type Output = C64;
    fn add(self, o: C64) -> C64 {
        C64 { re: self.re + o.re, im: self.im + o.im }
    }
}

impl Sub for C64 {
    type Output = C64;
    fn sub(self, o: C64) -> C64 {
        C64 { re: self.re - o.re, im: self.im - o.im }
    }
}

impl Mul for C64 {
    type Output = C64;
    fn mul(self, o: C64) -> C64 {
        C64 { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
}

/// Σ αᵢ with compensation (error O(ε) independent of the count), in one pass: Knuth's
/// branch-free TwoSum on four interleaved lanes (re and im of even and odd amplitudes), so
/// the loop is not bound by one addition's latency; the lanes are combined the same way.
fn compensated_sum(amps: &[C64]) -> C64 {
    #[inline(always)]
    fn two_sum(s: &mut f64, c: &mut f64, x: f64) {
        let t = *s + x;
        let b = t - *s;
        *c += (*s - (t - b)) + (x - b);
        *s = t;
    }
    let (mut s, mut c) = ([0.0f64; 4], [0.0f64; 4]);
    let mut pairs = amps.chunks_exact(2);
    for p in &mut pairs {
        two_sum(&mut s[0], &mut c[0], p[0].re);
        two_sum(&mut s[1], &mut c[1], p[0].im);
        two_sum(&mut s[2], &mut c[2], p[1].re);
        two_sum(&mut s[3], &mut c[3], p[1].im);
    }
    if let [last] = pairs.remainder() {
        two_sum(&mut s[0], &mut c[0], last.re);
        two_sum(&mut s[1], &mut c[1], last.im);
    }
    let combine = |a: usize, b: usize| {
        let (mut total, mut comp) = (0.0, c[a] + c[b]);
        two_sum(&mut total, &mut comp, s[a]);
        two_sum(&mut total, &mut comp, s[b]);
        total + comp
    };
    C64::new(combine(0, 2), combine(1, 3))
}

/// The state of `n` qubits.
#[derive(Debug, Clone, PartialEq)]
pub struct StateVector {
    n: usize,
    amps: Vec<C64>,
}

impl StateVector {
    /// |0…0⟩.
    pub fn zero(n: usize) -> Self {
        let mut amps = vec![C64::ZERO; 1 << n];
        amps[0] = C64::ONE;
        StateVector { n, amps }
    }

    /// A basis state.
    pub fn basis(n: usize, index: usize) -> Self {
        let mut amps = vec![C64::ZERO; 1 << n];
        amps[index] = C64::ONE;
        StateVector { n, amps }
    }

    /// From amplitudes (length a power of two).
    pub fn from_amplitudes(amps: Vec<C64>) -> Option<Self> {
        let len = amps.len();
        if len == 0 || !len.is_power_of_two() {
            return None;
        }
        Some(StateVector { n: len.trailing_zeros() as usize, amps })
    }

    /// The product state ⊗ᵢ (aᵢ|0⟩ + bᵢ|1⟩) of real single-qubit amplitudes; qubit i is bit i.
    pub fn product(qubits: &[(f64, f64)]) -> Self {
        let n = qubits.len();
        let mut amps = vec![C64::ZERO; 1 << n];
        for (idx, a) in amps.iter_mut().enumerate() {
            let mut v = 1.0;
            for (i, &(a0, a1)) in qubits.iter().enumerate() {
                v *= if idx >> i & 1 == 1 { a1 } else { a0 };
            }
            *a = C64::new(v, 0.0);
        }
        StateVector { n, amps }
    }

    /// The tensor product `self ⊗ other`: `self`'s qubits keep their indices, `other`'s come
    /// after them.
    pub fn tensor(&self, other: &StateVector) -> StateVector {
        let mut amps = Vec::with_capacity(self.amps.len() * other.amps.len());
        for b in &other.amps {
            for a in &self.amps {
                amps.push(*a * *b);
            }
        }
        StateVector { n: self.n + other.n, amps }
    }

    pub fn qubits(&self) -> usize {
        self.n
    }

    pub fn amplitudes(&self) -> &[C64] {
        &self.amps
    }

    /// Σ|α|².
    pub fn norm_sqr(&self) -> f64 {
        self.amps.iter().map(|a| a.norm_sqr()).sum()
    }

    /// Hadamard on qubit `q`.
    pub fn h(&mut self, q: usize) {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let bit = 1 << q;
        for i in 0..self.amps.len() {
            if i & bit == 0 {
                let (a, b) = (self.amps[i], self.amps[i | bit]);
                self.amps[i] = (a + b).scale(s);
                self.amps[i | bit] = (a - b).scale(s);
            }
        }
    }

    /// H^⊗n by the fast Walsh–Hadamard transform (n·2ⁿ operations).
    pub fn h_all(&mut self) {
        let len = self.amps.len();
        let mut half = 1;
        while half < len {
            for start in (0..len).step_by(2 * half) {
                for i in start..start + half {
                    let (a, b) = (self.amps[i], self.amps[i + half]);
                    self.amps[i] = a + b;
                    self.amps[i + half] = a - b;
                }
            }
            half *= 2;
        }
        let s = 1.0 / (len as f64).sqrt();
        self.amps.iter_mut().for_each(|a| *a = a.scale(s));
    }

    /// Ry(θ) on qubit `q`: [[cos θ/2, −sin θ/2], [sin θ/2, cos θ/2]].
    pub fn ry(&mut self, q: usize, theta: f64) {
        let (s, c) = (0.5 * theta).sin_cos();
        let bit = 1 << q;
        for i in 0..self.amps.len() {
            if i & bit == 0 {
                let (a, b) = (self.amps[i], self.amps[i | bit]);
                self.amps[i] = a.scale(c) - b.scale(s);
                self.amps[i | bit] = a.scale(s) + b.scale(c);
            }
        }
    }

    /// The phase oracle: −1 on the marked basis states.
    pub fn oracle(&mut self, marked: &[usize]) {
        for &m in marked {
            if let Some(a) = self.amps.get_mut(m) {
                *a = a.scale(-1.0);
            }
        }
    }

    /// Diffusion 2|s⟩⟨s| − I about the uniform state |s⟩: α ↦ 2·mean − α.
    pub fn diffusion(&mut self) {
        let len = self.amps.len() as f64;
        let mean = self.amps.iter().fold(C64::ZERO, |acc, a| acc + *a).scale(1.0 / len);
        self.amps.iter_mut().for_each(|a| *a = mean.scale(2.0) - *a);
    }

    /// [`StateVector::diffusion`] with the mean as a compensated sum: a plain
    /// running sum over 2²⁰ amplitudes loses ~1e-10 per iteration, which Grover's hundreds of
    /// iterations accumulate. (The QFI gate's registers of a few qubits keep the plain sum,
    /// which their shipped settings were found with.)
    pub fn diffusion_compensated(&mut self) {
        let len = self.amps.len() as f64;
        let mean = compensated_sum(&self.amps).scale(1.0 / len);
        self.amps.iter_mut().for_each(|a| *a = mean.scale(2.0) - *a);
    }

    /// |α_b|² for every basis state.
    pub fn probabilities(&self) -> Vec<f64> {
        self.amps.iter().map(|a| a.norm_sqr()).collect()
    }

    /// The basis state of largest probability (the lowest index on ties).
    pub fn argmax(&self) -> usize {
        let mut best = 0;
        for (i, a) in self.amps.iter().enumerate() {
            if a.norm_sqr() > self.amps[best].norm_sqr() + 1e-15 {
                best = i;
            }
        }
        best
    }

    /// A measurement outcome drawn with the Born probabilities.
    pub fn sample(&self, rng: &mut impl Rng) -> usize {
        let total = self.norm_sqr();
        let mut u = rng.random::<f64>() * total;
        for (i, a) in self.amps.iter().enumerate() {
            u -= a.norm_sqr();
            if u < 0.0 {
                return i;
            }
        }
        self.amps.len() - 1
    }

    /// The density matrix |ψ⟩⟨ψ| (small registers only).
    pub fn density(&self) -> DensityMatrix {
        let d = self.amps.len();
        let mut m = vec![C64::ZERO; d * d];
        for i in 0..d {
            for j in 0..d {
                m[i * d + j] = self.amps[i] * self.amps[j].conj();
            }
        }
        DensityMatrix { n: self.n, m }
    }
}

/// A density matrix of `n` qubits (dense, for small registers).
#[derive(Debug, Clone, PartialEq)]
pub struct DensityMatrix {
    pub n: usize,
    /// Row-major 2ⁿ×2ⁿ.
    pub m: Vec<C64>,
}

impl DensityMatrix {
    pub fn dim(&self) -> usize {
        1 << self.n
    }

    pub fn trace(&self) -> C64 {
        (0..self.dim()).fold(C64::ZERO, |acc, i| acc + self.m[i * self.dim() + i])
    }

    /// The reduced state of the qubits in `keep` (in that order), tracing out the others.
    pub fn partial_trace(&self, keep: &[usize]) -> DensityMatrix {
        let k = keep.len();
        let dk = 1 << k;
        let d = self.dim();
        let mut out = vec![C64::ZERO; dk * dk];
        let traced: Vec<usize> = (0..self.n).filter(|q| !keep.contains(q)).collect();
        let compose = |kept_bits: usize, traced_bits: usize| -> usize {
            let mut idx = 0;
            for (j, &q) in keep.iter().enumerate() {
                idx |= (kept_bits >> j & 1) << q;
            }
            for (j, &q) in traced.iter().enumerate() {
                idx |= (traced_bits >> j & 1) << q;
            }
            idx
        };
        for a in 0..dk {
            for b in 0..dk {
                let mut acc = C64::ZERO;
                for t in 0..(1 << traced.len()) {
                    acc = acc + self.m[compose(a, t) * d + compose(b, t)];
                }
                out[a * dk + b] = acc;
            }
        }
        DensityMatrix { n: k, m: out }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_state_of_the_worked_example() {
        // k̄1 = 0.8 (qubit 0), k̄2 = 0.6 (qubit 1): P(b1 b0).
        let s = StateVector::product(&[((0.2f64).sqrt(), (0.8f64).sqrt()), ((0.4f64).sqrt(), (0.6f64).sqrt())]);
        let p = s.probabilities();
        let expect = [0.2 * 0.4, 0.8 * 0.4, 0.2 * 0.6, 0.8 * 0.6];
        for (a, b) in p.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(s.argmax(), 3);
        assert!((p[3] - 0.48).abs() < 1e-15);
        // The same state as a tensor product of one-qubit registers.
        let a = StateVector::product(&[((0.2f64).sqrt(), (0.8f64).sqrt())]);
        let b = StateVector::product(&[((0.4f64).sqrt(), (0.6f64).sqrt())]);
        let t = a.tensor(&b);
        for (x, y) in t.amplitudes().iter().zip(s.amplitudes()) {
            assert!((*x - *y).norm_sqr() < 1e-30);
        }
    }
}
