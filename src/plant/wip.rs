//! The inverted-pendulum robot of the paper's Benchmarks 2 and 3 (Fig. 13): a two-wheeled,
//! self-balancing body. The paper gives no equations or parameters; this is the standard
//! planar wheeled inverted pendulum (Lagrange's equations for the wheel angle φ and the body's
//! pitch θ from the vertical), with the motor between body and wheels and viscous friction in
//! its bearings.
//!
//! With `A = (M + m)·r² + I_w`, `B = M·r·l`, `C = M·l² + I_b`, the relative speed `ω = φ̇ − θ̇` and
//! the motor torque on the body `u` (positive pitches the body forward; the wheels get `−u`):
//!
//! ```text
//! A·φ̈ + B·cosθ·θ̈ = B·sinθ·θ̇² − u − b·ω
//! B·cosθ·φ̈ + C·θ̈ = M·g·l·sinθ + u + b·ω
//! ```
//!
//! The state is `θ, θ̇, x, ẋ, S_θ, S_x` with `x = r·φ` the distance rolled, as the cart-pole's
//! `z`; `S_x` integrates the bearings' dissipation `b·ω²` (the plant's entropy production up to
//! the temperature), `S_θ` stays 0 (no other friction). As with the cart-pole, the controller's
//! `u = kp·e + …` with `e = −θ` pushes the body back up.

use serde::{Deserialize, Serialize};

use super::Plant;
use super::cartpole::{DTHETA, DZ, S_THETA, S_Z, THETA, Z};

/// Physical parameters (SI units). The defaults are a small balancing robot: a 1.5-kg body
/// whose centre of mass is 15 cm above the axle, 10-cm wheels, 2 N·m of motor torque; upright
/// it falls with a time constant of 0.15 s (unstable pole at 6.8 rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WipParams {
    /// Body mass (kg).
    pub m_b: f64,
    /// Mass of the two wheels (kg).
    pub m_w: f64,
    /// Wheel radius (m).
    pub r: f64,
    /// Axle to the body's centre of mass (m).
    pub l: f64,
    /// Body's pitch inertia about its centre of mass (kg·m²).
    pub i_b: f64,
    /// The wheels' inertia about the axle (kg·m²).
    pub i_w: f64,
    /// Viscous friction of the motor bearings (N·m·s).
    pub b: f64,
    /// Gravity (m/s²).
    pub g: f64,
    /// Torque limit: |u| ≤ u_max (N·m).
    pub u_max: f64,
}

impl Default for WipParams {
    fn default() -> Self {
        WipParams { m_b: 1.5, m_w: 0.3, r: 0.05, l: 0.15, i_b: 0.04, i_w: 3.75e-4, b: 0.005, g: 9.8, u_max: 2.0 }
    }
}

impl WipParams {
    /// Checks the parameters once, so the hot loop never sees a bad one.
    pub fn check(&self) -> Result<(), super::ParamError> {
        super::check_params(
            &[
                ("plant.m_b", self.m_b),
                ("plant.m_w", self.m_w),
                ("plant.r", self.r),
                ("plant.l", self.l),
                ("plant.g", self.g),
                ("plant.u_max", self.u_max),
            ],
            &[("plant.i_b", self.i_b), ("plant.i_w", self.i_w), ("plant.b", self.b)],
        )
    }
}

/// The wheeled inverted pendulum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wip {
    params: WipParams,
    a: f64,
    bb: f64,
    c: f64,
    mgl: f64,
}

impl Wip {
    pub fn new(params: WipParams) -> Self {
        let p = params;
        Wip {
            params,
            a: (p.m_b + p.m_w) * p.r * p.r + p.i_w,
            bb: p.m_b * p.r * p.l,
            c: p.m_b * p.l * p.l + p.i_b,
            mgl: p.m_b * p.g * p.l,
        }
    }

    pub fn params(&self) -> &WipParams {
        &self.params
    }

    /// Kinetic plus potential energy (conserved when `b = 0` and `u = 0`).
    pub fn energy(&self, x: &[f64]) -> f64 {
        let (th, dth, dphi) = (x[THETA], x[DTHETA], x[DZ] / self.params.r);
        0.5 * self.a * dphi * dphi + self.bb * th.cos() * dphi * dth + 0.5 * self.c * dth * dth + self.mgl * th.cos()
    }
}

impl Plant for Wip {
    fn state_len(&self) -> usize {
        6
    }

    fn input_len(&self) -> usize {
        1
    }

    #[inline]
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let p = &self.params;
        let (th, dth, dz) = (x[THETA], x[DTHETA], x[DZ]);
        let dphi = dz / p.r;
        let (s, c) = super::trig::sin_cos(th);
        let w = dphi - dth;
        let friction = p.b * w;
        let bc = self.bb * c;
        // The 2×2 mass matrix [[A, B cosθ], [B cosθ, C]] solved by Cramer's rule.
        let r1 = self.bb * s * dth * dth - u[0] - friction;
        let r2 = self.mgl * s + u[0] + friction;
        let inv_det = 1.0 / (self.a * self.c - bc * bc);
        let ddphi = (self.c * r1 - bc * r2) * inv_det;
        let ddth = (self.a * r2 - bc * r1) * inv_det;
        dx[THETA] = dth;
        dx[DTHETA] = ddth;
        dx[Z] = dz;
        dx[DZ] = p.r * ddphi;
        dx[S_THETA] = 0.0;
        dx[S_Z] = friction * w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Integrator, Rk4};

    #[test]
    fn without_friction_or_torque_the_energy_is_conserved() {
        let wip = Wip::new(WipParams { b: 0.0, ..WipParams::default() });
        let mut x = [0.3, 0.5, 0.0, 0.2, 0.0, 0.0];
        let e0 = wip.energy(&x);
        let mut rk4 = Rk4::new(6);
        for k in 0..5000 {
            rk4.step(&wip, k as f64 * 1e-4, &mut x, &[0.0], 1e-4);
        }
        let drift = (wip.energy(&x) - e0).abs() / e0.abs();
        assert!(drift < 1e-9, "relative energy drift {drift}");
        // It fell (an unstable equilibrium), so the test did exercise the dynamics.
        assert!(x[THETA].abs() > 1.0);
    }

    #[test]
    fn it_falls_forward_and_a_forward_torque_pushes_it_further() {
        let wip = Wip::new(WipParams::default());
        let mut dx = [0.0; 6];
        wip.derivative(0.0, &[0.05, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.0], &mut dx);
        assert!(dx[DTHETA] > 0.0);
        let free = dx[DTHETA];
        wip.derivative(0.0, &[0.05, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.1], &mut dx);
        assert!(dx[DTHETA] > free);
        // The wheels roll the other way to the torque on the body.
        assert!(dx[DZ] < 0.0);
    }
}
