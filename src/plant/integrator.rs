//! Integrators: classical RK4 with preallocated stages, and adaptive Dormand–Prince RK45 with
//! error control.

// The stage formulas read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::Plant;

/// Why a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// The state advanced by the full step and is finite.
    Ok,
    /// The new state has a non-finite component.
    NonFinite,
    /// The adaptive integrator could not meet its tolerance above its minimum step.
    StepTooSmall,
}

/// Advances a state by one step `dt` under a constant input.
pub trait Integrator {
    fn step<P: Plant>(&mut self, plant: &P, t: f64, x: &mut [f64], u: &[f64], dt: f64) -> StepOutcome;
}

fn finite(x: &[f64]) -> StepOutcome {
    if x.iter().all(|v| v.is_finite()) { StepOutcome::Ok } else { StepOutcome::NonFinite }
}

/// Classical fourth-order Runge–Kutta.
#[derive(Debug, Clone, Default)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    /// Stages sized for `n` states.
    pub fn new(n: usize) -> Self {
        Rk4 { k1: vec![0.0; n], k2: vec![0.0; n], k3: vec![0.0; n], k4: vec![0.0; n], tmp: vec![0.0; n] }
    }
}

impl Integrator for Rk4 {
    #[inline]
    fn step<P: Plant>(&mut self, plant: &P, t: f64, x: &mut [f64], u: &[f64], dt: f64) -> StepOutcome {
        let n = x.len();
        if self.k1.len() != n {
            *self = Rk4::new(n);
        }
        let h2 = 0.5 * dt;
        plant.derivative(t, x, u, &mut self.k1);
        for i in 0..n {
            self.tmp[i] = x[i] + h2 * self.k1[i];
        }
        plant.derivative(t + h2, &self.tmp, u, &mut self.k2);
        for i in 0..n {
            self.tmp[i] = x[i] + h2 * self.k2[i];
        }
        plant.derivative(t + h2, &self.tmp, u, &mut self.k3);
        for i in 0..n {
            self.tmp[i] = x[i] + dt * self.k3[i];
        }
        plant.derivative(t + dt, &self.tmp, u, &mut self.k4);
        let h6 = dt / 6.0;
        for i in 0..n {
            x[i] += h6 * (self.k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
        finite(x)
    }
}

/// Dormand–Prince 5(4) with adaptive sub-steps inside each requested step.
#[derive(Debug, Clone)]
pub struct Rk45 {
    /// Relative and absolute tolerances of the local error.
    pub rtol: f64,
    pub atol: f64,
    /// Smallest sub-step before giving up.
    pub min_step: f64,
    h: f64,
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
    y5: Vec<f64>,
    /// Sub-steps taken and rejected so far (solver statistics).
    pub accepted: usize,
    pub rejected: usize,
}

impl Rk45 {
    pub fn new(n: usize, rtol: f64, atol: f64) -> Self {
        Rk45 {
            rtol,
            atol,
            min_step: 1e-12,
            h: 0.0,
            k: std::array::from_fn(|_| vec![0.0; n]),
            tmp: vec![0.0; n],
            y5: vec![0.0; n],
            accepted: 0,
            rejected: 0,
        }
    }
}

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// Fifth-order weights (= the last row of A) and the error weights (fifth minus fourth order).
const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

impl Integrator for Rk45 {
    fn step<P: Plant>(&mut self, plant: &P, t0: f64, x: &mut [f64], u: &[f64], dt: f64) -> StepOutcome {
        let n = x.len();
        if self.tmp.len() != n {
            *self = Rk45::new(n, self.rtol, self.atol);
        }
        let t_end = t0 + dt;
        let mut t = t0;
        if self.h <= 0.0 || self.h > dt {
            self.h = dt;
        }
        while t < t_end {
            let h = self.h.min(t_end - t);
            for s in 0..7 {
                for i in 0..n {
                    let mut acc = x[i];
                    for (j, a) in A[s].iter().enumerate().take(s) {
                        acc += h * a * self.k[j][i];
                    }
                    self.tmp[i] = acc;
                }
                plant.derivative(t + C[s] * h, &self.tmp, u, &mut self.k[s]);
            }
            let mut err = 0.0f64;
            for i in 0..n {
                let mut y5 = x[i];
                let mut e = 0.0;
                for s in 0..7 {
                    y5 += h * B5[s] * self.k[s][i];
                    e += h * E[s] * self.k[s][i];
                }
                self.y5[i] = y5;
                let scale = self.atol + self.rtol * x[i].abs().max(y5.abs());
                err = err.max((e / scale).abs());
            }
            if !err.is_finite() {
                return StepOutcome::NonFinite;
            }
            if err <= 1.0 {
                t += h;
                x.copy_from_slice(&self.y5);
                self.accepted += 1;
            } else {
                self.rejected += 1;
            }
            let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
            self.h = h * factor;
            if self.h < self.min_step {
                return StepOutcome::StepTooSmall;
            }
        }
        finite(x)
    }
}
