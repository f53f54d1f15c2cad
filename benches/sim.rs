//! Simulator speed: one RK4 step of the cart-pole, and a whole 20-s closed-loop run with a
//! fixed-gain PID (20,000 integration steps, 4,000 control samples). `benches/vs_gymnasium.sh`
//! compares the plant step with gymnasium's CartPole.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::control::{FixedGains, Gains, PidController};
use qfi::plant::{CartPole, CartPoleModel, CartPoleParams, Integrator, Rk4};
use qfi::sim::{BalanceSituation, simulate_balance};

fn plant_step(c: &mut Criterion) {
    let plant = CartPole::new(CartPoleParams::default(), CartPoleModel::Paper);
    let mut rk4 = Rk4::new(6);
    let mut x = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0];
    c.bench_function("cartpole/rk4_step", |b| {
        b.iter(|| {
            rk4.step(&plant, 0.0, black_box(&mut x), black_box(&[0.5]), 1e-3);
            if x[0].abs() > 0.5 {
                x = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0];
            }
        })
    });
}

fn closed_loop(c: &mut Criterion) {
    for name in ["S0", "S3"] {
        let s = BalanceSituation::preset(name).unwrap();
        c.bench_function(&format!("cartpole/20s_pid_run_{name}"), |b| {
            b.iter(|| {
                let mut pid =
                    PidController::new(FixedGains(Gains { kp: 100.0, kd: 10.0, ki: 5.0 }), s.ts, s.plant.u_max());
                black_box(simulate_balance(&s, CartPoleModel::Paper, &mut pid, 1, false).metrics.ise)
            })
        });
    }
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = plant_step, closed_loop
}
criterion_main!(benches);
