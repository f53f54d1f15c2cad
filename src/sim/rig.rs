//! The sampled plant as a steppable object: what happens between two controller samples
//! (sensor noise, the control-error delay line, saturation, the disturbance drawn once per
//! sample, the integration sub-steps, the metrics and the failure checks). The closed-loop
//! runner drives it from a [`Controller`](crate::control::Controller); the robot emulator
//! drives it from commands arriving over the serial link. Both see the same plant, bit for bit.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

use super::metrics::{BalanceMetrics, Failure};
use super::situation::BalanceSituation;
use crate::plant::cartpole::{DTHETA, DZ, S_THETA, S_Z, THETA, Z};
use crate::plant::{AnyPlant, Integrator, StepOutcome};

/// The seed of the sensor-noise stream, derived from the run's seed (the disturbance stream
/// uses the seed itself), so that noise in one does not shift the other.
pub(crate) fn sensor_seed(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

/// A plant in a situation, advanced one control sample at a time. The situation must have
/// passed [`BalanceSituation::check`]. Nothing here allocates after [`Rig::new`].
pub struct Rig<'a, I: Integrator> {
    plant: &'a AnyPlant,
    integrator: &'a mut I,
    s: &'a BalanceSituation,
    dist_rng: StdRng,
    sensor_rng: StdRng,
    /// Ring buffer of the last N+1 measurements.
    delay_line: Vec<[f64; 4]>,
    x: [f64; 6],
    k: usize,
    t: f64,
    u: f64,
    input: [f64; 1],
    m: BalanceMetrics,
    settle_max: f64,
    fail: f64,
    u_max: f64,
    substeps: usize,
    settle_from: f64,
}

impl<'a, I: Integrator> Rig<'a, I> {
    /// The plant at the situation's initial state; `seed` drives the disturbance and (on its
    /// own stream) the sensor noise.
    pub fn new(plant: &'a AnyPlant, integrator: &'a mut I, s: &'a BalanceSituation, seed: u64) -> Self {
        let x = [s.init.theta0_deg.to_radians(), s.init.dtheta0, s.init.z0, s.init.dz0, 0.0, 0.0];
        let m = BalanceMetrics { max_abs_theta_deg: x[THETA].abs().to_degrees(), ..BalanceMetrics::default() };
        Rig {
            plant,
            integrator,
            s,
            dist_rng: StdRng::seed_from_u64(seed),
            sensor_rng: StdRng::seed_from_u64(sensor_seed(seed)),
            delay_line: vec![[0.0f64; 4]; s.delay_samples() + 1],
            x,
            k: 0,
            t: 0.0,
            u: 0.0,
            input: [0.0],
            m,
            settle_max: 0.0,
            fail: s.fail_theta_deg.to_radians(),
            u_max: s.plant.u_max(),
            substeps: s.substeps(),
            settle_from: 0.8 * s.duration,
        }
    }

    /// The time of the current sample (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.s.ts
    }

    /// The index of the current sample.
    pub fn sample(&self) -> usize {
        self.k
    }

    /// The true state `θ, θ̇, z, ż, S_θ, S_z`.
    pub fn state(&self) -> &[f64; 6] {
        &self.x
    }

    /// The measurement the controller gets at this sample: `θ` with sensor noise, `θ̇, z, ż`,
    /// from N samples ago (the first measurement, before that). Call once per sample.
    pub fn measure(&mut self) -> [f64; 4] {
        let s = self.s;
        let noise: f64 = if s.sensor_noise > 0.0 {
            s.sensor_noise * Distribution::<f64>::sample(&StandardNormal, &mut self.sensor_rng)
        } else {
            0.0
        };
        let x = &self.x;
        let measured = [x[THETA] + noise, x[DTHETA], x[Z], x[DZ]];
        let n = self.delay_line.len();
        if self.k == 0 {
            self.delay_line.iter_mut().for_each(|slot| *slot = measured);
        }
        self.delay_line[self.k % n] = measured;
        self.delay_line[(self.k + 1) % n]
    }

    /// The command the actuator applies: a non-finite one counts and becomes 0 N; then `±u_max`.
    pub fn saturate(&mut self, u: f64) -> f64 {
        let u = if u.is_finite() {
            u
        } else {
            self.m.nan_commands += 1;
            0.0
        };
        u.clamp(-self.u_max, self.u_max)
    }

    /// Adds the controller's entropy production rate `kd·ė²` over this sample (when finite).
    pub fn add_controller_entropy(&mut self, rate: f64) {
        if rate.is_finite() {
            self.m.entropy_controller += rate * self.s.ts;
        }
    }

    /// Holds the (already saturated) command `u` over one sample with this sample's disturbance;
    /// returns the failure if the run ended inside it.
    pub fn step(&mut self, u: f64) -> Option<Failure> {
        if self.m.failed {
            return self.m.failure;
        }
        let (dt, ts, settle_from) = (self.s.dt, self.s.ts, self.settle_from);
        self.t = self.k as f64 * ts;
        self.u = u;
        self.input[0] = u + self.s.disturbance.sample(&mut self.dist_rng);
        let (m, x) = (&mut self.m, &mut self.x);
        for j in 0..self.substeps {
            let t0 = self.t + j as f64 * dt;
            let (th0, dth0) = (x[THETA], x[DTHETA]);
            let outcome = self.integrator.step(self.plant, t0, x, &self.input, dt);
            let t1 = t0 + dt;
            if outcome != StepOutcome::Ok {
                m.failed = true;
                m.failure = Some(Failure::Diverged);
                m.t_end = t0;
                return m.failure;
            }
            let (th1, dth1) = (x[THETA], x[DTHETA]);
            // Trapezoid rule on the integration grid.
            m.ise += 0.5 * dt * (th0 * th0 + th1 * th1);
            m.iae += 0.5 * dt * (th0.abs() + th1.abs());
            m.ise_dtheta += 0.5 * dt * (dth0 * dth0 + dth1 * dth1);
            m.iae_dtheta += 0.5 * dt * (dth0.abs() + dth1.abs());
            m.control_effort += dt * u * u;
            m.max_abs_theta_deg = m.max_abs_theta_deg.max(th1.abs().to_degrees());
            if t1 >= settle_from - 1e-12 {
                self.settle_max = self.settle_max.max(th1.abs().to_degrees());
            }
            if th1.abs() > self.fail {
                m.failed = true;
                m.failure = Some(Failure::PoleFell);
                m.t_end = t1;
                return m.failure;
            }
        }
        self.t += ts;
        self.k += 1;
        None
    }

    /// Whether the run has failed.
    pub fn failure(&self) -> Option<Failure> {
        self.m.failure
    }

    /// The metrics so far (as [`Rig::finish`] would report them now), the final state and the
    /// last applied command.
    pub fn finish(&self) -> (BalanceMetrics, [f64; 6], f64) {
        let mut m = self.m.clone();
        let x = self.x;
        if !m.failed {
            m.t_end = self.t;
        }
        m.final_abs_theta_deg = x[THETA].abs().to_degrees();
        m.entropy_plant = x[S_THETA] + x[S_Z];
        m.settled = !m.failed && self.settle_max <= 1.0;
        (m, x, self.u)
    }
}
