//! Simulator speed: one RK4 step of the cart-pole, and a whole 20-s closed-loop run with a
//! fixed-gain PID (20,000 integration steps, 4,000 control samples). `benches/vs_gymnasium.sh`
//! compares the plant step with gymnasium's CartPole. `file_plant/*`: the same 20-s run of the
//! cart-pole defined in `examples/plants/cartpole.json` beside the built-in one, then both
//! timed in turns on the same work and the ratio printed. `fmu_plant/*`: the same run of the
//! project's cart-pole FMU (examples/fmu/cartpole, built first) through Model Exchange (qfi's
//! RK4 on the FMU's derivatives), Co-Simulation at dt and Co-Simulation once per sample, each
//! asserted equal to the built-in's first, then all four timed in turns and the overhead per
//! integration step printed.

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

/// The built-in cart-pole's 20-s PID run in S1, and the file's.
fn file_plant(c: &mut Criterion) {
    use qfi::sim::file_plant::FileLoop;
    use qfi::sim::scenario::Design;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/plants/cartpole.json");
    let file = FileLoop::read(&path).expect("the shipped plant file");
    let fs = file.situations().iter().find(|s| s.name == "S1").expect("S1").clone();
    let s = BalanceSituation::preset("S1").unwrap();
    let gains = Gains { kp: 100.0, kd: 10.0, ki: 5.0 };
    let builtin = || {
        let mut pid = PidController::new(FixedGains(gains), s.ts, s.plant.u_max());
        black_box(simulate_balance(&s, CartPoleModel::Paper, &mut pid, 1, false).metrics.ise)
    };
    let from_file = || {
        let mut pid = PidController::new(FixedGains(gains), fs.ts, fs.u_max());
        black_box(file.run_controller(&fs, &mut pid, 1).ise)
    };
    assert_eq!(builtin(), from_file(), "the file's run is the built-in's");
    c.bench_function("file_plant/builtin_20s_pid_run_S1", |b| b.iter(builtin));
    c.bench_function("file_plant/file_20s_pid_run_S1", |b| b.iter(from_file));
    // Both in turns, so that a change in the machine's speed meets both alike.
    let (mut tb, mut tf) = (std::time::Duration::ZERO, std::time::Duration::ZERO);
    for _ in 0..40 {
        let t = std::time::Instant::now();
        builtin();
        tb += t.elapsed();
        let t = std::time::Instant::now();
        from_file();
        tf += t.elapsed();
    }
    println!(
        "file_plant: 40 runs each in turns: built-in {:.2} ms, file {:.2} ms a run: file / built-in = {:.2}",
        tb.as_secs_f64() * 25.0,
        tf.as_secs_f64() * 25.0,
        tf.as_secs_f64() / tb.as_secs_f64()
    );
}

/// The built-in cart-pole's 20-s PID run in S1, and the cart-pole FMU's through each interface.
fn fmu_plant(c: &mut Criterion) {
    use qfi::fmi::import::Kind;
    use qfi::plant::file::fmu::CsStep;
    use qfi::sim::file_plant::FileLoop;
    use qfi::sim::scenario::Design;
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/fmu/cartpole");
    let (bytes, _) = qfi::fmi::build::build_dir(&src).expect("the cart-pole FMU builds");
    let dir = qfi::fsio::PrivateDir::new("bench").unwrap();
    let path = dir.path().join("cartpole.fmu");
    std::fs::write(&path, bytes).unwrap();
    let s = BalanceSituation::preset("S1").unwrap();
    let gains = Gains { kp: 100.0, kd: 10.0, ki: 5.0 };
    let builtin = || {
        let mut pid = PidController::new(FixedGains(gains), s.ts, s.plant.u_max());
        black_box(simulate_balance(&s, CartPoleModel::Paper, &mut pid, 1, false).metrics.ise)
    };
    let interfaces = [
        ("model_exchange", Kind::ModelExchange, None),
        ("co_simulation_dt", Kind::CoSimulation, Some(CsStep::Dt)),
        ("co_simulation_sample", Kind::CoSimulation, Some(CsStep::Sample)),
    ];
    let loops: Vec<FileLoop> =
        interfaces.iter().map(|(_, k, step)| FileLoop::from_fmu(&path, Some(*k), *step).expect("the FMU")).collect();
    let run = |l: &FileLoop| {
        let fs = l.situations().iter().find(|s| s.name == "S1").expect("S1");
        let mut pid = PidController::new(FixedGains(gains), fs.ts, fs.u_max());
        black_box(l.run_controller(fs, &mut pid, 1).ise)
    };
    for (l, (name, _, _)) in loops.iter().zip(&interfaces) {
        if *name == "co_simulation_sample" {
            // Its ISE integrates at the samples: the trajectory is the built-in's, its
            // integral a coarser one.
            assert!((run(l) - builtin()).abs() < 1e-3 * builtin(), "{name}");
        } else {
            assert_eq!(run(l), builtin(), "{name}: the FMU's run is the built-in's");
        }
    }
    c.bench_function("fmu_plant/builtin_20s_pid_run_S1", |b| b.iter(builtin));
    for (l, (name, _, _)) in loops.iter().zip(&interfaces) {
        c.bench_function(&format!("fmu_plant/{name}_20s_pid_run_S1"), |b| b.iter(|| run(l)));
    }
    let mut t = [std::time::Duration::ZERO; 4];
    for _ in 0..20 {
        let start = std::time::Instant::now();
        builtin();
        t[0] += start.elapsed();
        for (k, l) in loops.iter().enumerate() {
            let start = std::time::Instant::now();
            run(l);
            t[k + 1] += start.elapsed();
        }
    }
    // 20,000 integration steps a run (4,000 samples).
    let per_step = |d: std::time::Duration| d.as_secs_f64() / 20.0 / 20_000.0 * 1e9;
    println!(
        "fmu_plant: 20 runs each in turns, per integration step: built-in {:.0} ns; Model Exchange {:.0} ns (+{:.0}); Co-Simulation at dt {:.0} ns (+{:.0}); once per sample {:.0} ns (+{:.0})",
        per_step(t[0]),
        per_step(t[1]),
        per_step(t[1]) - per_step(t[0]),
        per_step(t[2]),
        per_step(t[2]) - per_step(t[0]),
        per_step(t[3]),
        per_step(t[3]) - per_step(t[0]),
    );
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = plant_step, closed_loop, file_plant, fmu_plant
}
criterion_main!(benches);
