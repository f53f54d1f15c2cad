//! The manipulator: one RK4 step (four forward-dynamics evaluations: RNEA for the bias forces,
//! CRBA for the mass matrix, a Cholesky solve) of the 7-link arm and its parts, and one whole
//! control iteration of the shipped controllers (issue 7's target: 7 FCs, 7 QFI gates and one
//! dynamics step ≤ 20 µs). The control period is the integration step (1 ms), so one control
//! iteration is one controller call and one RK4 step.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::control::Controller;
use qfi::control::{ControllerSpec, Drives};
use qfi::plant::manipulator::{Manipulator, ManipulatorParams};
use qfi::plant::{Integrator, Rk4};
use qfi::sim::manipulator::ManipulatorSituation;

fn arm(c: &mut Criterion) {
    let arm = Manipulator::new(ManipulatorParams::default());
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

/// One control iteration of `spec` in the nominal situation: the controller on a measured
/// state, then one RK4 step of the arm under its torques. The state is reset every 1000
/// iterations so the run stays near the arm's working region.
fn iteration(c: &mut Criterion, name: &str, spec: &ControllerSpec) {
    let s = ManipulatorSituation::preset("nominal").expect("nominal");
    let arm = Manipulator::new(s.arm.clone());
    let mut ctl = spec.instantiate_joints(&s.joint_loop()).expect("controller");
    let mut rk4 = Rk4::new(14);
    let mut x = [0.0; 14];
    x[..7].copy_from_slice(&s.init_q);
    let (mut u, mut k) = ([0.0; 7], 0usize);
    c.bench_function(name, |b| {
        b.iter(|| {
            if k % 1000 == 0 {
                x = [0.0; 14];
                x[..7].copy_from_slice(&s.init_q);
                ctl.reset();
            }
            let t = (k % 1000) as f64 * s.ts;
            ctl.control(t, black_box(&x[..7]), &mut u);
            rk4.step(&arm, t, &mut x, &u, s.dt);
            k += 1;
            black_box(x[0])
        })
    });
}

fn control(c: &mut Criterion) {
    let fcs =
        ControllerSpec::load("fc:kb/manipulator/arm-fc.json", Drives::Joints(7)).expect("the shipped arm-fc.json");
    let qfi = ControllerSpec::load("qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json", Drives::Joints(7))
        .expect("the shipped arm files");
    iteration(c, "arm7/control_iteration/fc7", &fcs);
    iteration(c, "arm7/control_iteration/qfi7", &qfi);
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = arm, control
}
criterion_main!(benches);
