//! The linear-quadratic regulator, the reference a control engineer asks for (DESIGN §3.5): a
//! plant linearised at its equilibrium, discretised for the controller's zero-order hold, and
//! the state feedback `u = u* − K·(x − x*)` that minimises `Σ xᵀQx + uᵀRu` by the discrete
//! algebraic Riccati equation. It measures the whole state, which no PID here does: a reference
//! row in a report, not a target for a fuzzy controller.
//!
//! The numbers: the Jacobian by central differences with one Richardson step (exact to
//! rounding on a linear plant), the zero-order hold by the matrix exponential of
//! `[[A, B], [0, 0]]·Ts` (as `control.c2d(…, 'zoh')` does), the Riccati equation by the
//! structure-preserving doubling algorithm, its solution checked by its residual and the closed
//! loop's poles inside the unit circle.

use nalgebra::{DMatrix, DVector};

use super::{Controller, SampleProbe};

/// A plant the LQR can be designed for: `n` states fed back and one input, its derivatives at
/// `t = 0` with no disturbance, and its output.
pub trait Linearisable {
    /// The states fed back (the model's own, without integrated metrics).
    fn states(&self) -> usize;
    /// `ẋ = f(x, u)` of those states.
    fn f(&self, x: &[f64], u: f64, dx: &mut [f64]);
    /// The regulated output at `x`.
    fn output(&self, x: &[f64]) -> f64;
}

/// Why an LQR cannot be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqrError {
    #[error("lqr: {found} weights of Q for a plant of {states} states ({names})")]
    Weights { found: usize, states: usize, names: String },
    #[error("lqr: expected lqr:Q1,…,Qn/R (Q's diagonal, non-negative; R positive), found `{0}`")]
    Spec(String),
    #[error(
        "lqr: the plant `{0}` has no linearisation here (the balancing plants and plant files with equations or a Model Exchange FMU have)"
    )]
    NoLinearisation(String),
    #[error("lqr: no equilibrium with the output at {r} (Newton's method did not converge from the initial state)")]
    NoEquilibrium { r: f64 },
    #[error("lqr: the plant's linearisation is not finite at its equilibrium")]
    NotFinite,
    #[error(
        "lqr: no stabilising solution of the Riccati equation (is the linearised plant stabilisable and (Q, A) detectable?)"
    )]
    NoSolution,
}

/// The weights `Q = diag(q)`, `R = r`.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrWeights {
    pub q: Vec<f64>,
    pub r: f64,
}

impl LqrWeights {
    /// `Q1,…,Qn/R`.
    pub fn parse(text: &str) -> Result<LqrWeights, LqrError> {
        let bad = || LqrError::Spec(text.into());
        let (q, r) = text.split_once('/').ok_or_else(bad)?;
        let q: Vec<f64> = q.split(',').map(|v| v.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let r: f64 = r.trim().parse().map_err(|_| bad())?;
        let ok = |v: f64| (0.0..=1e12).contains(&v);
        if q.is_empty() || q.len() > 64 || !q.iter().all(|&v| ok(v)) || !(ok(r) && r > 0.0) {
            return Err(bad());
        }
        Ok(LqrWeights { q, r })
    }
}

/// A linear model `ẋ = A x + B u` around an equilibrium, and its sampled form.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrDesign {
    /// The equilibrium: the states and the input.
    pub x_eq: Vec<f64>,
    pub u_eq: f64,
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub ts: f64,
    pub ad: DMatrix<f64>,
    pub bd: DVector<f64>,
    /// The Riccati equation's solution and the gains `K` (`u = u* − K·(x − x*)`).
    pub p: DMatrix<f64>,
    pub k: Vec<f64>,
}

impl LqrDesign {
    /// The design for `plant` at the equilibrium whose output is `r` (searched from `x0`),
    /// sampled every `ts`, with `weights`.
    pub fn new(
        plant: &dyn Linearisable,
        r: f64,
        x0: &[f64],
        ts: f64,
        weights: &LqrWeights,
    ) -> Result<LqrDesign, LqrError> {
        let n = plant.states();
        let (x_eq, u_eq) = equilibrium(plant, r, x0, 0.0).ok_or(LqrError::NoEquilibrium { r })?;
        let (a, b) = jacobian(plant, &x_eq, u_eq);
        if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
            return Err(LqrError::NotFinite);
        }
        let (ad, bd) = zoh(&a, &b, ts);
        let q = DMatrix::from_diagonal(&DVector::from_vec(weights.q.clone()));
        debug_assert_eq!(q.nrows(), n);
        let p = dare(&ad, &bd, &q, weights.r).ok_or(LqrError::NoSolution)?;
        let k = gains(&ad, &bd, &p, weights.r);
        let design = LqrDesign { x_eq, u_eq, a, b, ts, ad, bd, p, k };
        if !design.closed_loop_poles().iter().all(|z| z.norm() < 1.0) {
            return Err(LqrError::NoSolution);
        }
        Ok(design)
    }

    /// The poles of the sampled plant alone (eigenvalues of `Ad`).
    pub fn open_loop_poles(&self) -> Vec<nalgebra::Complex<f64>> {
        self.ad.complex_eigenvalues().iter().copied().collect()
    }

    /// The closed loop's poles (eigenvalues of `Ad − Bd·K`), inside the unit circle.
    pub fn closed_loop_poles(&self) -> Vec<nalgebra::Complex<f64>> {
        let k = DMatrix::from_row_slice(1, self.k.len(), &self.k);
        let bd = DMatrix::from_column_slice(self.bd.len(), 1, self.bd.as_slice());
        (&self.ad - bd * k).complex_eigenvalues().iter().copied().collect()
    }
}

/// The equilibrium `f(x, u) = 0` with `output(x) = r`, by Newton's method from `(x0, u0)` on
/// the finite-difference Jacobian of `[f; output − r]` over `[x; u]`.
pub fn equilibrium(plant: &dyn Linearisable, r: f64, x0: &[f64], u0: f64) -> Option<(Vec<f64>, f64)> {
    let n = plant.states();
    let mut z: Vec<f64> = x0.iter().copied().chain([u0]).collect();
    let residual = |z: &[f64], out: &mut [f64]| {
        plant.f(&z[..n], z[n], &mut out[..n]);
        out[n] = plant.output(&z[..n]) - r;
    };
    let mut g = vec![0.0; n + 1];
    let mut gp = vec![0.0; n + 1];
    let mut gm = vec![0.0; n + 1];
    for _ in 0..50 {
        residual(&z, &mut g);
        let scale = z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        if g.iter().all(|v| v.abs() <= 1e-12 * scale) {
            return Some((z[..n].to_vec(), z[n]));
        }
        let mut j = DMatrix::zeros(n + 1, n + 1);
        for c in 0..=n {
            let h = 1e-6 * z[c].abs().max(1.0);
            let mut zp = z.clone();
            zp[c] += h;
            let mut zm = z.clone();
            zm[c] -= h;
            residual(&zp, &mut gp);
            residual(&zm, &mut gm);
            for row in 0..=n {
                j[(row, c)] = (gp[row] - gm[row]) / (2.0 * h);
            }
        }
        let step = j.lu().solve(&DVector::from_column_slice(&g))?;
        if !step.iter().all(|v| v.is_finite()) {
            return None;
        }
        for (zi, s) in z.iter_mut().zip(step.iter()) {
            *zi -= s;
        }
    }
    residual(&z, &mut g);
    let scale = z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    g.iter().all(|v| v.abs() <= 1e-9 * scale).then(|| (z[..n].to_vec(), z[n]))
}

/// `A = ∂f/∂x`, `B = ∂f/∂u` at `(x, u)`: central differences at `h` and `h/2` combined by
/// Richardson's rule (error O(h⁴); none on a linear plant but rounding).
pub fn jacobian(plant: &dyn Linearisable, x: &[f64], u: f64) -> (DMatrix<f64>, DVector<f64>) {
    let n = plant.states();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut central = |c: usize, h: f64, out: &mut Vec<f64>| {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        let (mut up, mut um) = (u, u);
        if c < n {
            xp[c] += h;
            xm[c] -= h;
        } else {
            up += h;
            um -= h;
        }
        plant.f(&xp, up, &mut fp);
        plant.f(&xm, um, &mut fm);
        out.clear();
        out.extend(fp.iter().zip(&fm).map(|(p, m)| (p - m) / (2.0 * h)));
    };
    let (mut d1, mut d2) = (Vec::new(), Vec::new());
    for c in 0..=n {
        let at = if c < n { x[c] } else { u };
        let h = 1e-3 * at.abs().max(1.0);
        central(c, h, &mut d1);
        central(c, h / 2.0, &mut d2);
        for row in 0..n {
            let d = (4.0 * d2[row] - d1[row]) / 3.0;
            if c < n {
                a[(row, c)] = d;
            } else {
                b[row] = d;
            }
        }
    }
    (a, b)
}

/// The zero-order-hold discretisation `(Ad, Bd)` of `(A, B)` at `ts`: the blocks of
/// `exp([[A, B], [0, 0]]·ts)`.
pub fn zoh(a: &DMatrix<f64>, b: &DVector<f64>, ts: f64) -> (DMatrix<f64>, DVector<f64>) {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * ts));
    m.view_mut((0, n), (n, 1)).copy_from(&(b * ts));
    let e = m.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, 1)).column(0).into_owned())
}

/// The stabilising solution `P` of `P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q` by the
/// structure-preserving doubling algorithm (Chu, Fan, Lin and Wang 2004); `None` when it does
/// not converge or its residual is not small.
pub fn dare(a: &DMatrix<f64>, b: &DVector<f64>, q: &DMatrix<f64>, r: f64) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = b * b.transpose() / r;
    let mut hk = q.clone();
    for _ in 0..100 {
        let w = (&id + &gk * &hk).lu();
        let w_a = w.solve(&ak)?;
        let w_g = w.solve(&gk)?;
        let next_h = &hk + ak.transpose() * &hk * &w_a;
        let next_g = &gk + &ak * w_g * ak.transpose();
        let next_a = &ak * w_a;
        let change = (&next_h - &hk).norm();
        let size = next_h.norm();
        (ak, gk, hk) = (next_a, next_g, next_h);
        if !size.is_finite() {
            return None;
        }
        if change <= 1e-15 * size.max(1e-300) {
            break;
        }
    }
    // Symmetrise, then check the equation itself.
    let p = (&hk + hk.transpose()) / 2.0;
    let bt_p = b.transpose() * &p;
    let s = r + (&bt_p * b)[(0, 0)];
    let residual = a.transpose() * &p * a - (a.transpose() * bt_p.transpose()) * (&bt_p * a) / s + q - &p;
    (residual.norm() <= 1e-8 * p.norm().max(1.0)).then_some(p)
}

/// `K = (R + BᵀPB)⁻¹ BᵀPA`.
pub fn gains(a: &DMatrix<f64>, b: &DVector<f64>, p: &DMatrix<f64>, r: f64) -> Vec<f64> {
    let bt_p = b.transpose() * p;
    let s = r + (&bt_p * b)[(0, 0)];
    (bt_p * a / s).iter().copied().collect()
}

/// The LQR as a controller: `u = u* − K·(x − x*)`, limited to `±u_max` (a non-finite command
/// applies 0). The state is the measurement vector the loop gives it (the balancing plants'
/// `θ, θ̇, z, ż`, with the angle sensor's noise and the delay), or the states it is told
/// ([`Controller::observe_state`]: a plant file's, delayed as its output is). With a set-point
/// that moves, the equilibrium follows it (`equilibrium`, when given one).
pub struct LqrController<'p> {
    design: LqrDesign,
    u_max: f64,
    state: Vec<f64>,
    told: bool,
    /// The set-point of the design's equilibrium, the one the loop last gave, and the one the
    /// equilibrium in use is for.
    design_r: f64,
    reference: f64,
    solved_for: f64,
    x_eq: Vec<f64>,
    u_eq: f64,
    equilibrium: Option<Box<Equilibrium<'p>>>,
}

/// The equilibrium `(x*, u*)` for a set-point, when there is one.
type Equilibrium<'p> = dyn Fn(f64) -> Option<(Vec<f64>, f64)> + 'p;

impl<'p> LqrController<'p> {
    /// The design's feedback at its equilibrium, whose output is `r`.
    pub fn new(design: LqrDesign, r: f64, u_max: f64) -> Self {
        let n = design.k.len();
        LqrController {
            x_eq: design.x_eq.clone(),
            u_eq: design.u_eq,
            design,
            u_max,
            state: vec![0.0; n],
            told: false,
            design_r: r,
            reference: r,
            solved_for: r,
            equilibrium: None,
        }
    }

    /// The equilibrium for another set-point (the design's gains kept).
    pub fn following(mut self, equilibrium: impl Fn(f64) -> Option<(Vec<f64>, f64)> + 'p) -> Self {
        self.equilibrium = Some(Box::new(equilibrium));
        self
    }

    pub fn design(&self) -> &LqrDesign {
        &self.design
    }
}

impl Controller for LqrController<'_> {
    fn control(&mut self, _t: f64, y: &[f64], u: &mut [f64]) {
        if self.reference != self.solved_for
            && let Some(solve) = &self.equilibrium
        {
            if let Some((x, ue)) = solve(self.reference) {
                (self.x_eq, self.u_eq) = (x, ue);
            }
            self.solved_for = self.reference;
        }
        let x: &[f64] = if self.told { &self.state } else { y };
        let mut v = self.u_eq;
        for (i, (k, x_eq)) in self.design.k.iter().zip(&self.x_eq).enumerate() {
            v -= k * (x.get(i).copied().unwrap_or(f64::NAN) - x_eq);
        }
        u[0] = if v.is_finite() { v.clamp(-self.u_max, self.u_max) } else { 0.0 };
    }

    fn reset(&mut self) {
        self.told = false;
        self.reference = self.design_r;
        self.solved_for = self.reference;
        self.x_eq = self.design.x_eq.clone();
        self.u_eq = self.design.u_eq;
    }

    fn set_reference(&mut self, r: &[f64]) {
        if let Some(&r) = r.first() {
            self.reference = r;
        }
    }

    fn observe_state(&mut self, x: &[f64]) {
        self.state.clear();
        self.state.extend_from_slice(&x[..x.len().min(self.design.k.len())]);
        self.told = true;
    }

    fn probe(&self, _p: &mut SampleProbe) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ẋ = a·x + b·u`, `y = x`.
    struct Scalar {
        a: f64,
        b: f64,
    }

    impl Linearisable for Scalar {
        fn states(&self) -> usize {
            1
        }
        fn f(&self, x: &[f64], u: f64, dx: &mut [f64]) {
            dx[0] = self.a * x[0] + self.b * u;
        }
        fn output(&self, x: &[f64]) -> f64 {
            x[0]
        }
    }

    #[test]
    fn a_scalar_plant_gives_the_closed_forms() {
        let (a, b, ts, q, r) = (0.7, 2.0, 0.01, 3.0, 0.5);
        let d = LqrDesign::new(&Scalar { a, b }, 0.0, &[0.0], ts, &LqrWeights { q: vec![q], r }).unwrap();
        // The zero-order hold: e^{a·ts} and (e^{a·ts} − 1)·b/a.
        let ad = (a * ts).exp();
        let bd = (a * ts).exp_m1() * b / a;
        assert!((d.ad[(0, 0)] - ad).abs() <= 1e-15, "{} {ad}", d.ad[(0, 0)]);
        assert!((d.bd[0] - bd).abs() <= 1e-14 * bd.abs(), "{} {bd}", d.bd[0]);
        // The scalar Riccati equation bd²·P² + (r − r·ad² − q·bd²)·P − q·r = 0, its positive root.
        let (qa, qb, qc) = (bd * bd, r - r * ad * ad - q * bd * bd, -q * r);
        let p = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        assert!((d.p[(0, 0)] - p).abs() <= 1e-12 * p, "{} {p}", d.p[(0, 0)]);
        let k = bd * p * ad / (r + bd * bd * p);
        assert!((d.k[0] - k).abs() <= 1e-12 * k);
        // An unstable plant is stabilised.
        assert!(ad > 1.0 && d.closed_loop_poles()[0].norm() < 1.0);
    }

    #[test]
    fn equilibria_follow_the_output_and_an_uncontrollable_plant_is_refused() {
        // ẋ = −x + u: x* = r, u* = r.
        let (x, u) = equilibrium(&Scalar { a: -1.0, b: 1.0 }, 2.5, &[0.0], 0.0).unwrap();
        assert!((x[0] - 2.5).abs() < 1e-12 && (u - 2.5).abs() < 1e-12);
        // An unstable mode the input does not reach.
        let none = LqrDesign::new(&Scalar { a: 1.0, b: 0.0 }, 0.0, &[0.0], 0.01, &LqrWeights { q: vec![1.0], r: 1.0 });
        assert!(none.is_err(), "{none:?}");
    }

    #[test]
    fn weights_read_as_written_or_are_refused() {
        assert_eq!(LqrWeights::parse("1,0.5,2/0.1").unwrap(), LqrWeights { q: vec![1.0, 0.5, 2.0], r: 0.1 });
        for bad in ["1,2", "1,2/0", "1,-1/1", "/1", "1,x/1", "1/nan", "1/inf"] {
            assert!(LqrWeights::parse(bad).is_err(), "{bad}");
        }
    }
}
