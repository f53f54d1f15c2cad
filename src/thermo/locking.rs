//! Locking of classical correlation (paper §3 G, eq. 2; DiVincenzo et al. 2004) with
//! `U₁ = H^⊗n`: Alice holds a random n-bit string k and a random bit t, Bob holds `U_t|k⟩`,
//!
//! `ρ = 1/(2d) Σ_{k,t} |k t⟩⟨k t|_A ⊗ (U_t|k⟩⟨k|U_t†)_B`, `d = 2ⁿ`.
//!
//! Bob measuring in the computational basis learns `½·log₂ d` bits about Alice's (k, t); once
//! Alice sends t (one bit), he measures in the basis `U_t` and learns all `log₂ d + 1` bits
//! (counting the message); the quantum mutual information is `log₂ d`.
//!
//! ρ is block diagonal in Alice's classical basis, so everything is computed block by block
//! (d = 64 at n = 6 would make the full matrix 8192 × 8192); [`full_density`] builds the whole
//! matrix for small n to check that structure.

use nalgebra::Complex;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{CMat, shannon, von_neumann};

const LN2: f64 = std::f64::consts::LN_2;

/// ⟨i|H^⊗n|k⟩.
fn hadamard(i: usize, k: usize, d: usize) -> f64 {
    let sign = if (i & k).count_ones().is_multiple_of(2) { 1.0 } else { -1.0 };
    sign / (d as f64).sqrt()
}

/// `U_t` as a matrix (U₀ = I, U₁ = H^⊗n).
pub fn u(t: usize, n: usize) -> CMat {
    let d = 1 << n;
    CMat::from_fn(d, d, |i, k| Complex::new(if t == 0 { f64::from(u8::from(i == k)) } else { hadamard(i, k, d) }, 0.0))
}

/// Bob's state in block (k, t): `U_t|k⟩⟨k|U_t†`.
pub fn block(k: usize, t: usize, n: usize) -> CMat {
    let col = u(t, n).column(k).into_owned();
    &col * col.adjoint()
}

/// The classical mutual information (bits) between Alice's (k, t) and the outcome of Bob
/// measuring in the orthonormal basis `basis_t` (columns), which may depend on t (after the
/// message) or not (before it).
pub fn classical_mi(n: usize, basis: &dyn Fn(usize) -> CMat, bob_knows_t: bool) -> f64 {
    let d = 1 << n;
    let mut joint = Vec::with_capacity(2 * d * d); // p(k, t, b)
    let mut bob = vec![0.0; if bob_knows_t { 2 * d } else { d }]; // p(b) or p(b, t)
    for t in 0..2 {
        let v = basis(t);
        let ut = u(t, n);
        let amps = v.adjoint() * &ut; // ⟨v_b|U_t|k⟩ at (b, k)
        for k in 0..d {
            for b in 0..d {
                let p = amps[(b, k)].norm_sqr() / (2 * d) as f64;
                joint.push(p);
                bob[if bob_knows_t { b + d * t } else { b }] += p;
            }
        }
    }
    // I = H(A) + H(B') − H(A, B'), with A uniform over 2d values; when Bob knows t it is
    // part of both A and B', so H(A, B') = H(k, t, b).
    (((2 * d) as f64).ln() + shannon(&bob) - shannon(&joint)) / LN2
}

/// What the command reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LockingReport {
    pub n: usize,
    pub i_before_bits: f64,
    /// After the one-bit message, counting it.
    pub i_after_bits: f64,
    pub quantum_mi_bits: f64,
}

/// The three numbers for n qubits.
pub fn locking(n: usize) -> LockingReport {
    let d = 1 << n;
    let before = classical_mi(n, &|_| u(0, n), false);
    let after = classical_mi(n, &|t| u(t, n), true);
    // S(A) = ln 2d (uniform classical register); S(B) of ρ_B = Σ blocks / 2d; S(AB) = ln 2d +
    // Σ (1/2d) S(block) since ρ is block diagonal in A's basis.
    let mut rho_b = CMat::zeros(d, d);
    let mut s_blocks = 0.0;
    for t in 0..2 {
        for k in 0..d {
            let b = block(k, t, n);
            s_blocks += von_neumann(&b) / (2 * d) as f64;
            rho_b += b.unscale((2 * d) as f64);
        }
    }
    let s_a = ((2 * d) as f64).ln();
    let s_ab = s_a + s_blocks;
    let qmi = (s_a + von_neumann(&rho_b) - s_ab) / LN2;
    LockingReport { n, i_before_bits: before, i_after_bits: after, quantum_mi_bits: qmi }
}

/// The whole ρ of eq. (2) (dimension 2d·d; index `(k + d·t)·d + b`), for checking the block
/// computation at small n.
pub fn full_density(n: usize) -> CMat {
    let d = 1 << n;
    let mut m = CMat::zeros(2 * d * d, 2 * d * d);
    for t in 0..2 {
        for k in 0..d {
            let a = k + d * t;
            let b = block(k, t, n).unscale((2 * d) as f64);
            m.view_mut((a * d, a * d), (d, d)).copy_from(&b);
        }
    }
    m
}

/// `Tr_B` and `Tr_A` of a matrix on A ⊗ B with dimensions `da`, `db`.
pub fn partial_traces(m: &CMat, da: usize, db: usize) -> (CMat, CMat) {
    let mut ra = CMat::zeros(da, da);
    let mut rb = CMat::zeros(db, db);
    for a in 0..da {
        for a2 in 0..da {
            for b in 0..db {
                ra[(a, a2)] += m[(a * db + b, a2 * db + b)];
            }
        }
    }
    for b in 0..db {
        for b2 in 0..db {
            for a in 0..da {
                rb[(b, b2)] += m[(a * db + b, a * db + b2)];
            }
        }
    }
    (ra, rb)
}

/// A Haar-random d × d unitary (QR of a complex Gaussian matrix, phases fixed).
pub fn random_unitary(d: usize, rng: &mut impl Rng) -> CMat {
    let g = CMat::from_fn(d, d, |_, _| {
        let (re, im): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
        Complex::new(re, im)
    });
    let qr = g.qr();
    let (mut q, r) = (qr.q(), qr.r());
    for j in 0..d {
        let diag = r[(j, j)];
        let phase = if diag.norm() > 0.0 { diag / diag.norm() } else { Complex::new(1.0, 0.0) };
        let mut col = q.column_mut(j);
        col *= phase;
    }
    q
}

/// A random product basis: a Haar-random 2 × 2 unitary on each of n qubits (basis index bit i
/// is qubit i), so the sampled bases include ones near the computational and Hadamard bases.
pub fn random_product_unitary(n: usize, rng: &mut impl Rng) -> CMat {
    let mut m = CMat::identity(1, 1);
    for _ in 0..n {
        m = random_unitary(2, rng).kronecker(&m);
    }
    m
}
