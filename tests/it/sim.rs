//! The simulator: physics, integrators, noise, delays, determinism, the PID loop's linear
//! theory, and a pinned regression run.

use nalgebra::{DMatrix, DVector};
use qfi::control::{Controller, FixedGains, Gains, PidController, Replay};
use qfi::plant::cartpole::THETA;
use qfi::plant::{CartPole, CartPoleModel, CartPoleParams, Integrator, Plant, Rk4, Rk45, StepOutcome};
use qfi::sim::{BalanceSituation, Disturbance, simulate_balance};
use rand::SeedableRng;
use rand::rngs::StdRng;

#[test]
fn physical_model_conserves_energy() {
    let params = CartPoleParams { k: 0.0, a1: 0.0, a2: 0.0, ..CartPoleParams::default() };
    let plant = CartPole::new(params, CartPoleModel::Physical);
    let mut x = [10f64.to_radians(), 0.1, 0.0, 0.0, 0.0, 0.0];
    let e0 = plant.energy(&x);
    let mut rk4 = Rk4::new(6);
    let mut worst = 0.0f64;
    for k in 0..10_000 {
        assert_eq!(rk4.step(&plant, k as f64 * 1e-3, &mut x, &[0.0], 1e-3), StepOutcome::Ok);
        worst = worst.max(((plant.energy(&x) - e0) / e0).abs());
    }
    // The pole falls and swings through large angles; energy must still hold.
    assert!(x[THETA].abs() > 1.0 || worst > 0.0, "the pole should have moved");
    eprintln!("relative energy drift over 10 s: {worst:e}");
    assert!(worst < 1e-6, "relative energy drift {worst:e} over 10 s");
}

/// ẍ = −ω²x: closed form x = cos(ωt).
struct Oscillator(f64);

impl Plant for Oscillator {
    fn state_len(&self) -> usize {
        2
    }
    fn input_len(&self) -> usize {
        0
    }
    fn derivative(&self, _t: f64, x: &[f64], _u: &[f64], dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = -self.0 * self.0 * x[0];
    }
}

fn oscillator_error(integrator: &mut impl Integrator, dt: f64) -> f64 {
    let p = Oscillator(2.0);
    let mut x = [1.0, 0.0];
    let steps = (2.0 / dt).round() as usize;
    for k in 0..steps {
        integrator.step(&p, k as f64 * dt, &mut x, &[], dt);
    }
    (x[0] - (2.0f64 * 2.0).cos()).abs()
}

#[test]
fn rk4_is_fourth_order() {
    let e1 = oscillator_error(&mut Rk4::new(2), 0.02);
    let e2 = oscillator_error(&mut Rk4::new(2), 0.01);
    let ratio = e1 / e2;
    eprintln!("RK4 error ratio when the step halves: {ratio}");
    assert!((ratio - 16.0).abs() < 0.5, "error ratio {ratio} when the step halves");
}

#[test]
fn rk45_meets_its_tolerance_and_agrees_with_rk4() {
    let mut rk45 = Rk45::new(2, 1e-10, 1e-12);
    let e = oscillator_error(&mut rk45, 0.1);
    assert!(e < 1e-8, "RK45 error {e:e}");
    assert!(rk45.accepted > 20, "{} accepted steps", rk45.accepted);
    // On the cart-pole, over 2 s.
    let plant = CartPole::new(CartPoleParams::default(), CartPoleModel::Paper);
    let (mut a, mut b) = ([0.2, 0.1, 0.0, 0.0, 0.0, 0.0], [0.2, 0.1, 0.0, 0.0, 0.0, 0.0]);
    let (mut rk4, mut rk45) = (Rk4::new(6), Rk45::new(6, 1e-10, 1e-12));
    for k in 0..400 {
        let t = k as f64 * 0.005;
        let u = [(t * 3.0).sin()];
        for j in 0..5 {
            rk4.step(&plant, t + j as f64 * 1e-3, &mut a, &u, 1e-3);
        }
        assert_eq!(rk45.step(&plant, t, &mut b, &u, 0.005), StepOutcome::Ok);
    }
    for i in 0..6 {
        assert!((a[i] - b[i]).abs() < 1e-7, "state {i}: {} vs {}", a[i], b[i]);
    }
}

#[test]
fn noise_generators_have_their_moments() {
    let mut rng = StdRng::seed_from_u64(42);
    let n = 100_000;
    let cases = [
        (Disturbance::Gaussian { sigma: 1.5 }, 0.0, 2.25),
        (Disturbance::Rayleigh { scale: 1.0 }, (std::f64::consts::PI / 2.0).sqrt(), (4.0 - std::f64::consts::PI) / 2.0),
        (Disturbance::Uniform { low: -2.0, high: 2.0 }, 0.0, 16.0 / 12.0),
    ];
    for (d, mean, var) in cases {
        let xs: Vec<f64> = (0..n).map(|_| d.sample(&mut rng)).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
        // Within 1 % (of the standard deviation, for a zero mean).
        let scale = if mean == 0.0 { var.sqrt() } else { mean };
        assert!((m - mean).abs() <= 0.01 * scale, "{d:?}: mean {m}, expected {mean}");
        assert!((v - var).abs() <= 0.01 * var, "{d:?}: variance {v}, expected {var}");
    }
}

/// Applies no force and records what it is given.
#[derive(Default)]
struct Probe(Vec<f64>);

impl Controller for Probe {
    fn control(&mut self, _t: f64, y: &[f64], u: &mut [f64]) {
        self.0.push(y[0]);
        u[0] = 0.0;
    }
    fn reset(&mut self) {
        self.0.clear();
    }
}

#[test]
fn a_delay_of_n_samples_shifts_the_controller_input_by_n_samples() {
    let mut s = BalanceSituation::preset("S0").unwrap();
    s.duration = 1.0;
    s.fail_theta_deg = 90.0;
    let mut plain = Probe::default();
    simulate_balance(&s, CartPoleModel::Paper, &mut plain, 1, false);
    for n in [1usize, 6, 13] {
        let mut d = s.clone();
        d.delay = n as f64 * d.ts;
        d.check().unwrap();
        let mut probe = Probe::default();
        simulate_balance(&d, CartPoleModel::Paper, &mut probe, 1, false);
        assert_eq!(probe.0.len(), plain.0.len());
        for k in 0..probe.0.len() {
            let expected = plain.0[k.saturating_sub(n)];
            assert_eq!(probe.0[k].to_bits(), expected.to_bits(), "delay {n}, sample {k}");
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let s = BalanceSituation::preset("S3").unwrap();
    let csv = |seed: u64| {
        let mut c = PidController::new(FixedGains(Gains { kp: 100.0, kd: 10.0, ki: 5.0 }), s.ts, s.plant.u_max());
        simulate_balance(&s, CartPoleModel::Paper, &mut c, seed, true).trace.unwrap().to_csv()
    };
    let (a, b, c) = (csv(7), csv(7), csv(8));
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.starts_with("t,theta,dtheta,z,dz,u,kp,kd,ki,saturated\n"));
    assert_eq!(a.lines().count(), 1 + 4001);
}

#[test]
fn replaying_no_force_from_rest_stays_at_rest() {
    let mut s = BalanceSituation::preset("S0").unwrap();
    s.init.theta0_deg = 0.0;
    s.init.dtheta0 = 0.0;
    let mut replay = Replay::new(vec![(0.0, 0.0)]).unwrap();
    let out = simulate_balance(&s, CartPoleModel::Paper, &mut replay, 1, true);
    let trace = out.trace.unwrap();
    assert!(trace.rows.iter().all(|r| r[1..6].iter().all(|v| *v == 0.0)), "the cart-pole moved");
    assert_eq!(out.metrics.ise, 0.0);
    assert!(out.metrics.settled);
}

#[test]
fn replay_holds_each_force_until_the_next_row() {
    let mut r = Replay::new(vec![(0.0, 1.0), (0.5, -2.0), (1.0, 3.0)]).unwrap();
    let forces: Vec<f64> = [0.0, 0.25, 0.5, 0.75, 1.0, 7.0].iter().map(|&t| r.force_at(t)).collect();
    assert_eq!(forces, vec![1.0, 1.0, -2.0, -2.0, 3.0, 3.0]);
    assert!(Replay::new(vec![(0.0, f64::NAN)]).is_err());
    assert!(Replay::new(vec![(1.0, 0.0), (0.5, 0.0)]).is_err());
}

/// The sampled PID loop linearised at the upright equilibrium: its dominant eigenvalue's decay
/// rate is what the nonlinear simulation shows at small amplitude.
#[test]
fn linearised_closed_loop_predicts_the_decay_rate() {
    let params = CartPoleParams::default();
    let plant = CartPole::new(params, CartPoleModel::Paper);
    let (kp, kd, ki) = (100.0, 10.0, 5.0);
    let (ts, tf) = (0.005, qfi::control::pid::DERIVATIVE_FILTER_TF);
    // Continuous linearisation by central differences (first four states).
    let f = |x: &[f64; 4], u: f64| -> [f64; 4] {
        let mut dx = [0.0; 6];
        plant.derivative(0.0, &[x[0], x[1], x[2], x[3], 0.0, 0.0], &[u], &mut dx);
        [dx[0], dx[1], dx[2], dx[3]]
    };
    let h = 1e-6;
    let mut a = DMatrix::<f64>::zeros(4, 4);
    let mut b = DVector::<f64>::zeros(4);
    for j in 0..4 {
        let (mut xp, mut xm) = ([0.0; 4], [0.0; 4]);
        xp[j] = h;
        xm[j] = -h;
        let (fp, fm) = (f(&xp, 0.0), f(&xm, 0.0));
        for i in 0..4 {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let (fp, fm) = (f(&[0.0; 4], h), f(&[0.0; 4], -h));
    for i in 0..4 {
        b[i] = (fp[i] - fm[i]) / (2.0 * h);
    }
    // Zero-order hold: exp([[A, B], [0, 0]]·Ts) = [[Φ, Γ], [0, 1]].
    let mut m = DMatrix::<f64>::zeros(5, 5);
    m.view_mut((0, 0), (4, 4)).copy_from(&a);
    m.view_mut((0, 4), (4, 1)).copy_from(&b);
    let e = (m * ts).exp();
    let phi = e.view((0, 0), (4, 4)).into_owned();
    let gamma = e.view((0, 4), (4, 1)).into_owned();
    // Sampled state s_k = [x_k, ė_{k−1}, ∫e_{k−1}, e_{k−1}]; e_k = −θ_k.
    // ė_k = (Tf·ė_{k−1} + e_k − e_{k−1})/(Tf + Ts), ∫e_k = ∫e_{k−1} + Ts·e_k.
    let mut e_row = DMatrix::<f64>::zeros(1, 7);
    e_row[(0, 0)] = -1.0;
    let mut de_row = DMatrix::<f64>::zeros(1, 7);
    de_row[(0, 0)] = -1.0 / (tf + ts);
    de_row[(0, 4)] = tf / (tf + ts);
    de_row[(0, 6)] = -1.0 / (tf + ts);
    let mut ie_row = DMatrix::<f64>::zeros(1, 7);
    ie_row[(0, 0)] = -ts;
    ie_row[(0, 5)] = 1.0;
    let u_row = &e_row * kp + &de_row * kd + &ie_row * ki;
    let mut big = DMatrix::<f64>::zeros(7, 7);
    let mut x_part = DMatrix::<f64>::zeros(4, 7);
    x_part.view_mut((0, 0), (4, 4)).copy_from(&phi);
    let x_next = x_part + &gamma * &u_row;
    big.view_mut((0, 0), (4, 7)).copy_from(&x_next);
    big.view_mut((4, 0), (1, 7)).copy_from(&de_row);
    big.view_mut((5, 0), (1, 7)).copy_from(&ie_row);
    big.view_mut((6, 0), (1, 7)).copy_from(&e_row);
    let eig = big.complex_eigenvalues();
    let rho = eig.iter().map(|z| z.norm()).fold(0.0, f64::max);
    assert!(rho < 1.0, "the linearised loop must be stable (spectral radius {rho})");
    let predicted = rho.ln() / ts;
    // Simulate from a small angle (no saturation, no noise) and fit the envelope's decay.
    let mut s = BalanceSituation::preset("S0").unwrap();
    s.init.theta0_deg = 0.2;
    s.init.dtheta0 = 0.0;
    s.duration = 80.0;
    let mut c = PidController::new(FixedGains(Gains { kp, kd, ki }), ts, s.plant.u_max());
    let trace = simulate_balance(&s, CartPoleModel::Paper, &mut c, 1, true).trace.unwrap();
    assert!(trace.rows.iter().all(|r| r[5].abs() < s.plant.u_max()), "the command saturated: not the linear regime");
    // Peaks of |θ| in the second half of the run, where the slowest mode dominates.
    let th: Vec<(f64, f64)> = trace.rows.iter().map(|r| (r[0], r[THETA + 1].abs())).collect();
    let peaks: Vec<(f64, f64)> = th
        .windows(3)
        .filter(|w| w[1].1 > w[0].1 && w[1].1 >= w[2].1 && w[1].0 > 30.0 && w[1].0 < 78.0)
        .map(|w| (w[1].0, w[1].1.ln()))
        .collect();
    assert!(peaks.len() >= 4, "too few peaks: {}", peaks.len());
    let n = peaks.len() as f64;
    let (mt, my) = (peaks.iter().map(|p| p.0).sum::<f64>() / n, peaks.iter().map(|p| p.1).sum::<f64>() / n);
    let slope = peaks.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum::<f64>()
        / peaks.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    let rel = (slope - predicted).abs() / predicted.abs();
    assert!(
        rel < 0.02,
        "simulated decay rate {slope:.5}/s, linear theory {predicted:.5}/s ({:.1} % apart)",
        rel * 100.0
    );
    eprintln!("decay rate: simulated {slope:.5}/s, linear theory {predicted:.5}/s");
}

#[test]
fn rk4_and_rk45_closed_loops_agree() {
    use qfi::sim::{IntegratorKind, simulate_balance_with};
    let s = BalanceSituation::preset("S1").unwrap();
    let run = |kind| {
        let mut c = PidController::new(FixedGains(Gains { kp: 100.0, kd: 10.0, ki: 5.0 }), s.ts, s.plant.u_max());
        simulate_balance_with(&s, CartPoleModel::Paper, &mut c, 3, false, kind).metrics
    };
    let (a, b) = (run(IntegratorKind::Rk4), run(IntegratorKind::Rk45 { rtol: 1e-10, atol: 1e-12 }));
    for (name, x, y) in
        [("ise", a.ise, b.ise), ("iae", a.iae, b.iae), ("entropy_plant", a.entropy_plant, b.entropy_plant)]
    {
        assert!((x - y).abs() <= 1e-7 * x.abs(), "{name}: RK4 {x} vs RK45 {y}");
    }
}

/// A GA's fitness runs without diagnostics; its metrics are the full run's, bit for bit.
#[test]
fn metrics_only_runs_equal_full_runs() {
    use qfi::control::{ControllerSpec, Drives};
    use qfi::sim::{simulate_balance_metrics, simulate_spec};
    let s = BalanceSituation::preset("S3").unwrap();
    let spec = ControllerSpec::load("qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json", Drives::Loop)
        .unwrap();
    for seed in [100_001, 100_002] {
        let full = simulate_spec(&s, CartPoleModel::Paper, &spec, seed, false).unwrap().metrics;
        let mut c = spec.instantiate(s.ts, s.plant.u_max()).unwrap();
        let bare = simulate_balance_metrics(&s, CartPoleModel::Paper, c.as_mut(), seed);
        assert!(!full.no_rule_fraction.is_empty() && bare.no_rule_fraction.is_empty());
        let strip = |m: &qfi::sim::BalanceMetrics| qfi::sim::BalanceMetrics {
            no_rule_fraction: Vec::new(),
            saturation_fraction: 0.0,
            gain_mean: None,
            gain_sd: None,
            gain_tv: None,
            qubit_bound_fraction: None,
            ..m.clone()
        };
        assert_eq!(strip(&full), bare);
    }
}
