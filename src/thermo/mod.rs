//! Information-thermodynamic measures (paper's appendix; DESIGN §8), on dense Hermitian
//! matrices (nalgebra, complex): von Neumann and Shannon entropies, relative entropy, the
//! quantum-classical mutual information of a measurement (POVM), and the work bound
//!
//! `W ≥ W_LB(α) = ΔF(α) − α⁻¹·D_KL(ρ₀ ‖ ρ_can,0(α))`
//!
//! of a thermally isolated process from `H₀` to `H_T` starting in `ρ₀`, with the α that
//! maximises it. All entropies are in nats (÷ ln 2 for bits). The cart-pole's entropy
//! production (paper eq. 5) is computed by the simulator (`sim::BalanceMetrics::entropy_plant`).
//!
//! The maximising α has a closed characterisation used here: writing `S_can,T(α)` for the
//! entropy of `e^{−αH_T}/Z_T`, `dW_LB/dα = (S(ρ₀) − S_can,T(α))/α²`, so `W_LB` is largest where
//! the final canonical state has the initial state's entropy (`S_can,T` falls monotonically
//! from ln d at α = 0 to the log of the ground degeneracy as α → ∞), found by bisection.

pub mod locking;

use nalgebra::{Complex, DMatrix, SymmetricEigen};

/// A complex matrix.
pub type CMat = DMatrix<Complex<f64>>;

/// Eigenvalues below this are treated as zero in `x ln x`.
const ZERO: f64 = 1e-14;

/// Eigenvalues and eigenvectors (columns) of a Hermitian matrix.
pub fn eigen(m: &CMat) -> (Vec<f64>, CMat) {
    let e = SymmetricEigen::new(m.clone());
    (e.eigenvalues.iter().copied().collect(), e.eigenvectors)
}

/// `f(M)` of a Hermitian `M` by its eigendecomposition.
pub fn apply(m: &CMat, f: impl Fn(f64) -> f64) -> CMat {
    let (w, v) = eigen(m);
    let d = CMat::from_diagonal(&nalgebra::DVector::from_iterator(w.len(), w.iter().map(|&x| Complex::new(f(x), 0.0))));
    &v * d * v.adjoint()
}

/// `−Σ pᵢ ln pᵢ` (zero terms dropped).
pub fn shannon(p: &[f64]) -> f64 {
    -p.iter().filter(|&&x| x > ZERO).map(|&x| x * x.ln()).sum::<f64>()
}

/// `S(ρ) = −Tr ρ ln ρ`.
pub fn von_neumann(rho: &CMat) -> f64 {
    shannon(&eigen(rho).0)
}

/// `Tr ρ (ln ρ − ln σ)`; infinite when ρ has weight outside σ's support.
pub fn relative_entropy(rho: &CMat, sigma: &CMat) -> f64 {
    let (ws, vs) = eigen(sigma);
    // ⟨ln σ⟩_ρ = Σⱼ ln sⱼ ⟨vⱼ|ρ|vⱼ⟩.
    let mut cross = 0.0;
    for (j, &s) in ws.iter().enumerate() {
        let v = vs.column(j);
        let weight = (v.adjoint() * rho * v)[(0, 0)].re;
        if weight > 1e-12 {
            if s <= ZERO {
                return f64::INFINITY;
            }
            cross += weight * s.ln();
        }
    }
    -von_neumann(rho) - cross
}

/// `Tr A B` (real part: both Hermitian).
pub fn trace_product(a: &CMat, b: &CMat) -> f64 {
    (a * b).trace().re
}

/// The three terms of a measurement's information and the quantum-classical mutual
/// information they make (Sagawa–Ueda): with effects `D_k = M_k†M_k`, `p_k = Tr D_k ρ` and
/// `σ_k = √D_k ρ √D_k`, `H(ρ:X) = −Σ Tr σ_k ln σ_k` and
/// `I = S(ρ) + H(p) − H(ρ:X) = S(ρ) − Σ p_k S(σ_k/p_k)`. It is 0 for an uninformative
/// measurement (D_k ∝ I) and H(p) for a projective one that commutes with ρ. (The appendix
/// prints the two H terms with their signs exchanged, which gives neither limit.)
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PovmTerms {
    pub s_rho: f64,
    pub h_p: f64,
    pub h_rho_x: f64,
    pub information: f64,
    pub p: Vec<f64>,
}

/// A matrix, state or measurement refused, naming it (`effects[2]`, `initial[0][1]`, `state`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThermoError {
    #[error("{what}: expected {d}×{d}")]
    Dimension { what: String, d: usize },
    #[error("{what}: not positive semidefinite")]
    NotPsd { what: String },
    #[error("effects: they must sum to the identity")]
    NotComplete,
    #[error("{what}: expected a square matrix, found {rows}×{cols}")]
    NotSquare { what: String, rows: usize, cols: usize },
    #[error("{what}: not Hermitian (largest |M − M†| entry {deviation:.3e})")]
    NotHermitian { what: String, deviation: f64 },
    #[error("{what}: trace {trace}, expected 1")]
    Trace { what: String, trace: f64 },
    #[error("{what}: not positive semidefinite (eigenvalue {eigenvalue:.3e})")]
    NegativeEigenvalue { what: String, eigenvalue: f64 },
    #[error("dimensions: initial Hamiltonian {h0}, final {ht}, state {rho}: expected all equal")]
    Dimensions { h0: usize, ht: usize, rho: usize },
    /// A JSON value of the wrong shape: `WHAT: expected EXPECTED`.
    #[error("{what}: expected {expected}")]
    Json { what: String, expected: String },
    #[error("expected {{\"rho\": [[…]]}} or {{\"psi\": […]}}")]
    NoState,
    #[error("psi: expected a non-zero vector")]
    ZeroVector,
}

/// Checks the effects sum to the identity (1e-9) and measures `rho` with them.
pub fn povm_terms(rho: &CMat, effects: &[CMat]) -> Result<PovmTerms, ThermoError> {
    let d = rho.nrows();
    let mut sum = CMat::zeros(d, d);
    for (k, e) in effects.iter().enumerate() {
        if e.nrows() != d || e.ncols() != d {
            return Err(ThermoError::Dimension { what: format!("effects[{k}]"), d });
        }
        check_hermitian(e, &format!("effects[{k}]"))?;
        if eigen(e).0.iter().any(|&w| w < -1e-9) {
            return Err(ThermoError::NotPsd { what: format!("effects[{k}]") });
        }
        sum += e;
    }
    if max_abs(&(sum - CMat::identity(d, d))) > 1e-9 {
        return Err(ThermoError::NotComplete);
    }
    let mut p = Vec::with_capacity(effects.len());
    let mut h_rho_x = 0.0;
    for e in effects {
        let root = apply(e, |x| x.max(0.0).sqrt());
        let sigma = &root * rho * &root;
        p.push(sigma.trace().re);
        h_rho_x += shannon(&eigen(&sigma).0);
    }
    let s_rho = von_neumann(rho);
    let h_p = shannon(&p);
    Ok(PovmTerms { s_rho, h_p, h_rho_x, information: s_rho + h_p - h_rho_x, p })
}

/// The largest entry modulus.
pub fn max_abs(m: &CMat) -> f64 {
    m.iter().map(|c| c.norm()).fold(0.0, f64::max)
}

/// Refuses a non-Hermitian matrix, naming it.
pub fn check_hermitian(m: &CMat, what: &str) -> Result<(), ThermoError> {
    if m.nrows() != m.ncols() {
        return Err(ThermoError::NotSquare { what: what.into(), rows: m.nrows(), cols: m.ncols() });
    }
    let err = max_abs(&(m - m.adjoint()));
    if !err.is_finite() || err > 1e-9 {
        return Err(ThermoError::NotHermitian { what: what.into(), deviation: err });
    }
    Ok(())
}

/// Refuses anything but a density matrix (Hermitian, PSD, trace 1, to 1e-9).
pub fn check_density(m: &CMat, what: &str) -> Result<(), ThermoError> {
    check_hermitian(m, what)?;
    let tr = m.trace().re;
    if (tr - 1.0).abs() > 1e-9 {
        return Err(ThermoError::Trace { what: what.into(), trace: tr });
    }
    let min = eigen(m).0.into_iter().fold(f64::INFINITY, f64::min);
    if min < -1e-9 {
        return Err(ThermoError::NegativeEigenvalue { what: what.into(), eigenvalue: min });
    }
    Ok(())
}

/// A thermally isolated process: Hamiltonian `h0` then `ht`, initial state `rho0`.
#[derive(Debug, Clone)]
pub struct WorkProblem {
    pub h0: CMat,
    pub ht: CMat,
    pub rho0: CMat,
    e0: Vec<f64>,
    et: Vec<f64>,
}

/// What the bound is at one α.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WorkBound {
    pub alpha: f64,
    pub delta_f: f64,
    /// `α⁻¹·D_KL(ρ₀ ‖ ρ_can,0(α))`.
    pub relative_entropy_term: f64,
    pub w_lb: f64,
}

impl WorkProblem {
    pub fn new(h0: CMat, ht: CMat, rho0: CMat) -> Result<WorkProblem, ThermoError> {
        check_hermitian(&h0, "initial Hamiltonian")?;
        check_hermitian(&ht, "final Hamiltonian")?;
        check_density(&rho0, "state")?;
        if h0.nrows() != ht.nrows() || h0.nrows() != rho0.nrows() {
            return Err(ThermoError::Dimensions { h0: h0.nrows(), ht: ht.nrows(), rho: rho0.nrows() });
        }
        let (e0, et) = (eigen(&h0).0, eigen(&ht).0);
        Ok(WorkProblem { h0, ht, rho0, e0, et })
    }

    /// `ln Z(α)` of a spectrum, shifted by its ground energy for stability.
    fn ln_z(e: &[f64], alpha: f64) -> f64 {
        let g = e.iter().copied().fold(f64::INFINITY, f64::min);
        -alpha * g + e.iter().map(|&x| (-alpha * (x - g)).exp()).sum::<f64>().ln()
    }

    /// `F(α) = −α⁻¹ ln Z(α)` of the initial (`final_ = false`) or final Hamiltonian.
    pub fn free_energy(&self, alpha: f64, final_: bool) -> f64 {
        -Self::ln_z(if final_ { &self.et } else { &self.e0 }, alpha) / alpha
    }

    /// The canonical state `e^{−αH}/Z` of the initial or final Hamiltonian.
    pub fn canonical(&self, alpha: f64, final_: bool) -> CMat {
        let (h, e) = if final_ { (&self.ht, &self.et) } else { (&self.h0, &self.e0) };
        let g = e.iter().copied().fold(f64::INFINITY, f64::min);
        let m = apply(h, |x| (-alpha * (x - g)).exp());
        let z = m.trace().re;
        m.unscale(z)
    }

    /// `D_KL(ρ₀ ‖ ρ_can,0(α))` with the canonical state's logarithm written out,
    /// `ln ρ_can = −αH₀ − ln Z₀`: `−S(ρ₀) + α⟨H₀⟩ + ln Z₀(α)` — exact where the canonical
    /// state's tiny eigenvalues would defeat a numerical matrix logarithm.
    pub fn relative_entropy_to_canonical(&self, alpha: f64) -> f64 {
        -von_neumann(&self.rho0) + alpha * trace_product(&self.rho0, &self.h0) + Self::ln_z(&self.e0, alpha)
    }

    /// `W_LB(α)`: free energies from the spectra, the relative entropy as above.
    pub fn bound(&self, alpha: f64) -> WorkBound {
        let delta_f = self.free_energy(alpha, true) - self.free_energy(alpha, false);
        let d = self.relative_entropy_to_canonical(alpha);
        WorkBound { alpha, delta_f, relative_entropy_term: d / alpha, w_lb: delta_f - d / alpha }
    }

    /// Entropy of the final canonical state at α.
    fn s_can_final(&self, alpha: f64) -> f64 {
        let g = self.et.iter().copied().fold(f64::INFINITY, f64::min);
        let w: Vec<f64> = self.et.iter().map(|&x| (-alpha * (x - g)).exp()).collect();
        let z: f64 = w.iter().sum();
        shannon(&w.iter().map(|x| x / z).collect::<Vec<_>>())
    }

    /// The α that maximises `W_LB` (relative precision 1e-12), or `None` when the supremum is
    /// at α → 0 (ρ₀ as mixed as the maximally mixed state) or α → ∞ (ρ₀ purer than the final
    /// ground space allows).
    pub fn best_alpha(&self) -> Option<f64> {
        let s = von_neumann(&self.rho0);
        let f = |a: f64| self.s_can_final(a) - s;
        // S_can,T falls with α: bracket the root on a log scale.
        let (mut lo, mut hi) = (1e-12f64, 1e-12f64);
        if f(lo) <= 0.0 {
            return None;
        }
        while f(hi) > 0.0 {
            hi *= 2.0;
            if hi > 1e12 {
                return None;
            }
        }
        lo = lo.max(hi / 2.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                lo = mid
            } else {
                hi = mid
            }
            if hi - lo <= 1e-13 * hi {
                break;
            }
        }
        Some(0.5 * (lo + hi))
    }
}

/// Parses a matrix from JSON: rows of numbers or `[re, im]` pairs.
pub fn matrix_from_json(v: &serde_json::Value, what: &str) -> Result<CMat, ThermoError> {
    let json = |what: String, expected: String| ThermoError::Json { what, expected };
    let rows = v.as_array().ok_or_else(|| json(what.into(), "an array of rows".into()))?;
    let n = rows.len();
    if n == 0 {
        return Err(json(what.into(), "at least one row".into()));
    }
    let mut m = CMat::zeros(n, n);
    for (i, r) in rows.iter().enumerate() {
        let r = r.as_array().ok_or_else(|| json(format!("{what}[{i}]"), "a row (array)".into()))?;
        if r.len() != n {
            return Err(json(format!("{what}[{i}]"), format!("{n} entries (a square matrix), found {}", r.len())));
        }
        for (j, x) in r.iter().enumerate() {
            m[(i, j)] = complex_from_json(x)
                .ok_or_else(|| json(format!("{what}[{i}][{j}]"), format!("a number or [re, im], found {x}")))?;
        }
    }
    Ok(m)
}

fn complex_from_json(x: &serde_json::Value) -> Option<Complex<f64>> {
    match x {
        serde_json::Value::Number(n) => n.as_f64().map(|re| Complex::new(re, 0.0)),
        serde_json::Value::Array(p) if p.len() == 2 => Some(Complex::new(p[0].as_f64()?, p[1].as_f64()?)),
        _ => None,
    }
    .filter(|c| c.re.is_finite() && c.im.is_finite())
}

/// A state from JSON: `{"rho": matrix}` or `{"psi": vector}` (normalised here).
pub fn state_from_json(v: &serde_json::Value) -> Result<CMat, ThermoError> {
    if let Some(m) = v.get("rho") {
        return matrix_from_json(m, "rho");
    }
    let Some(psi) = v.get("psi").and_then(|p| p.as_array()) else {
        return Err(ThermoError::NoState);
    };
    let amps: Vec<Complex<f64>> = psi
        .iter()
        .enumerate()
        .map(|(i, x)| {
            complex_from_json(x).ok_or_else(|| ThermoError::Json {
                what: format!("psi[{i}]"),
                expected: format!("a number or [re, im], found {x}"),
            })
        })
        .collect::<Result<_, _>>()?;
    let norm: f64 = amps.iter().map(|a| a.norm_sqr()).sum::<f64>().sqrt();
    if amps.is_empty() || norm <= 0.0 {
        return Err(ThermoError::ZeroVector);
    }
    let v = nalgebra::DVector::from_iterator(amps.len(), amps.iter().map(|a| a / norm));
    Ok(&v * v.adjoint())
}
