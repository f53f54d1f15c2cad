//! The cart-pole of the reference paper (§5 J, eqs. 3–5), in two forms.
//!
//! - [`CartPoleModel::Paper`] (`--plant cartpole`, the default): equations (3)–(4) exactly as
//!   printed, reading the undefined `a3` as `a2`. The cart force enters (3) and (4) with opposite
//!   signs, and so does the pole coupling; under this model one PID acting on θ alone can
//!   stabilise the pole, as the paper does.
//! - [`CartPoleModel::Physical`] (`--plant cartpole-physical`): the sign-consistent model with
//!   the net cart force `F = u + ξ − a1·ż − a2·z` in both equations. With `k = a1 = a2 = 0` and
//!   `F = 0` it conserves [`CartPole::energy`]; its cart spring makes θ-only feedback unstable.
//!
//! The state is `[θ, θ̇, z, ż, S_θ, S_z]`: the last two integrate the entropy-production rates of
//! eq. (5) alongside the motion (`dS_θ/dt`, `dS_z/dt = a1·ż²`). The input is the total force on
//! the cart, `u + ξ`.

use serde::{Deserialize, Serialize};

use super::Plant;

/// Physical parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CartPoleParams {
    /// Cart mass (kg).
    pub m_c: f64,
    /// Pole mass (kg).
    pub m: f64,
    /// Pole half-length (m).
    pub l: f64,
    /// Pole friction.
    pub k: f64,
    /// Cart friction.
    pub a1: f64,
    /// Cart spring.
    pub a2: f64,
    /// Gravity (m/s²).
    pub g: f64,
    /// Force limit: |u| ≤ u_max (N).
    pub u_max: f64,
}

impl Default for CartPoleParams {
    /// The paper's values.
    fn default() -> Self {
        CartPoleParams { m_c: 1.0, m: 0.1, l: 0.54, k: 0.4, a1: 0.1, a2: 5.0, g: 9.8, u_max: 5.0 }
    }
}

impl CartPoleParams {
    /// Checks the parameters once, so the hot loop never sees a bad one.
    pub fn check(&self) -> Result<(), super::ParamError> {
        super::check_params(
            &[
                ("plant.m_c", self.m_c),
                ("plant.m", self.m),
                ("plant.l", self.l),
                ("plant.g", self.g),
                ("plant.u_max", self.u_max),
            ],
            &[("plant.k", self.k), ("plant.a1", self.a1), ("plant.a2", self.a2)],
        )
    }
}

/// Which equations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CartPoleModel {
    /// Equations (3)–(4) as printed.
    Paper,
    /// The sign-consistent model.
    Physical,
}

/// State indices.
pub const THETA: usize = 0;
pub const DTHETA: usize = 1;
pub const Z: usize = 2;
pub const DZ: usize = 3;
pub const S_THETA: usize = 4;
pub const S_Z: usize = 5;

/// The cart-pole plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPole {
    params: CartPoleParams,
    model: CartPoleModel,
    // Derived once: the hot loop multiplies instead of dividing (divisions sit on the RK4
    // stages' critical path).
    inv_mass: f64,
    m_over_mass: f64,
    ml: f64,
}

impl CartPole {
    pub fn new(params: CartPoleParams, model: CartPoleModel) -> Self {
        let mass = params.m_c + params.m;
        CartPole { params, model, inv_mass: 1.0 / mass, m_over_mass: params.m / mass, ml: params.m * params.l }
    }

    pub fn params(&self) -> &CartPoleParams {
        &self.params
    }

    pub fn model(&self) -> CartPoleModel {
        self.model
    }

    /// Mechanical energy of the physical model (conserved when `k = a1 = a2 = 0`, `F = 0`):
    /// `½Mż² − m·l·ż·θ̇·cosθ + (2/3)·m·l²·θ̇² + m·g·l·cosθ`.
    pub fn energy(&self, x: &[f64]) -> f64 {
        let p = &self.params;
        let mm = p.m_c + p.m;
        let (th, dth, dz) = (x[THETA], x[DTHETA], x[DZ]);
        0.5 * mm * dz * dz - p.m * p.l * dz * dth * th.cos()
            + (2.0 / 3.0) * p.m * p.l * p.l * dth * dth
            + p.m * p.g * p.l * th.cos()
    }
}

impl Plant for CartPole {
    fn state_len(&self) -> usize {
        6
    }

    fn input_len(&self) -> usize {
        1
    }

    #[inline]
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let p = &self.params;
        let (th, dth, z, dz) = (x[THETA], x[DTHETA], x[Z], x[DZ]);
        let force = u[0];
        let (s, c) = super::trig::sin_cos(th);
        let inv_denom = 1.0 / (p.l * (4.0 / 3.0 - self.m_over_mass * c * c));
        let ml = self.ml;
        let (ddth, ddz) = match self.model {
            CartPoleModel::Paper => {
                let ddth = (p.g * s + c * (force + p.a1 * dz + p.a2 * z - ml * dth * dth * s) * self.inv_mass
                    - p.k * dth)
                    * inv_denom;
                let ddz = (force - p.a1 * dz - p.a2 * z + ml * (dth * dth * s - ddth * c)) * self.inv_mass;
                (ddth, ddz)
            }
            CartPoleModel::Physical => {
                let f = force - p.a1 * dz - p.a2 * z;
                let ddth = (p.g * s + c * (f - ml * dth * dth * s) * self.inv_mass - p.k * dth) * inv_denom;
                let ddz = (f - ml * (dth * dth * s - ddth * c)) * self.inv_mass;
                (ddth, ddz)
            }
        };
        dx[THETA] = dth;
        dx[DTHETA] = ddth;
        dx[Z] = dz;
        dx[DZ] = ddz;
        // Eq. (5): sin 2θ = 2 sinθ cosθ.
        dx[S_THETA] = (p.k * dth * dth + ml * dth * dth * dth * (2.0 * s * c) * self.inv_mass) * inv_denom;
        dx[S_Z] = p.a1 * dz * dz;
    }
}
