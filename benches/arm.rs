//! The manipulator's dynamics: one RK4 step (four forward-dynamics evaluations: RNEA for the
//! bias forces, CRBA for the mass matrix, a Cholesky solve) of the 7-link arm, and the parts.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::plant::arm::{Arm, ArmParams};
use qfi::plant::{Integrator, Rk4};

fn arm(c: &mut Criterion) {
    let arm = Arm::new(ArmParams::default());
    let q = [0.2, 0.3, -0.2, 0.1, 0.4, -0.3, 0.2];
    let qd = [0.1, -0.2, 0.3, 0.0, 0.5, -0.1, 0.2];
    c.bench_function("arm7/mass_matrix", |b| b.iter(|| black_box(arm.mass_matrix(black_box(&q)))));
    c.bench_function("arm7/rnea", |b| b.iter(|| black_box(arm.inverse_dynamics(black_box(&q), &qd, &[0.0; 7]))));
    c.bench_function("arm7/forward_dynamics", |b| {
        b.iter(|| black_box(arm.forward_dynamics(black_box(&q), &qd, &[1.0; 7])))
    });
    let mut rk4 = Rk4::new(14);
    let mut x = [0.0; 14];
    x[..7].copy_from_slice(&q);
    let tau = [5.0; 7];
    c.bench_function("arm7/rk4_step_1ms", |b| {
        b.iter(|| {
            let mut y = x;
            rk4.step(&arm, 0.0, &mut y, black_box(&tau), 1e-3);
            black_box(y[0])
        })
    });
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = arm
}
criterion_main!(benches);
