//! Issue #18's closed-loop rows as `qfi report` runs them: one 20-s run in S1 (20,000 RK4
//! steps, 4,000 control samples), the controller instantiated from its spec for the run and the
//! diagnostics recorded — a fixed PID (the shipped S1+S2 PID), an FC (KB2) and the shipped QFI
//! over FC1 and FC2 — and the controller work alone: KB2 and the shipped gate on the inputs of
//! that run's samples. `benches/vs_c.sh` compares the PID run with a plain C loop.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::control::{ControllerSpec, Drives};
use qfi::fuzzy::format::{ReadOptions, read_engine};
use qfi::gate::{Gate, GateConfig};
use qfi::plant::CartPoleModel;
use qfi::sim::{BalanceSituation, simulate_spec};

const PID: &str = "pid:kb/cartpole/pid-s1s2.json";
const FC: &str = "fc:kb/cartpole/kb2.json";
const QFI: &str = "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json";

fn at_root(spec: &str) -> String {
    let root = env!("CARGO_MANIFEST_DIR");
    spec.replace("kb/", &format!("{root}/kb/"))
}

fn runs(c: &mut Criterion) {
    let s = BalanceSituation::preset("S1").unwrap();
    for (name, spec) in [("pid", PID), ("fc_kb2", FC), ("qfi_shipped", QFI)] {
        let spec = ControllerSpec::load(&at_root(spec), Drives::Loop).unwrap();
        let mut seed = 100_000;
        c.bench_function(&format!("run20s_S1/{name}"), |b| {
            b.iter(|| {
                seed += 1;
                let out = simulate_spec(&s, CartPoleModel::Paper, &spec, seed, false).unwrap();
                black_box(out.metrics.ise)
            })
        });
    }
}

/// The `(e, ė, ∫e)` of every sample of one KB2 run in S1 (what an FC sees in the loop).
fn loop_inputs() -> Vec<[f64; 3]> {
    let s = BalanceSituation::preset("S1").unwrap();
    let spec = ControllerSpec::load(&at_root(FC), Drives::Loop).unwrap();
    let run = simulate_spec(&s, CartPoleModel::Paper, &spec, 1, true).unwrap();
    let trace = run.trace.unwrap();
    let col = |n: &str| trace.columns.iter().position(|c| c == n).unwrap();
    let (th, dth) = (col("theta"), col("dtheta"));
    // e = −θ, ė ≈ −θ̇ and ∫e by the rectangle rule: the inputs' ranges and smoothness.
    let mut ie = 0.0;
    trace
        .rows
        .iter()
        .map(|r| {
            ie -= s.ts * r[th];
            [-r[th], -r[dth], ie]
        })
        .collect()
}

fn controller_work(c: &mut Criterion) {
    let inputs = loop_inputs();
    let root = env!("CARGO_MANIFEST_DIR");
    let kb =
        |name: &str| read_engine(format!("{root}/kb/cartpole/{name}.json").as_ref(), ReadOptions::default()).unwrap();
    let (kb1, kb2) = (kb("kb1"), kb("kb2"));
    let mut ev = kb2.evaluator();
    let mut k = 0;
    c.bench_function("controller/kb2_eval_loop_inputs", |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(ev.evaluate(black_box(&inputs[k]))[0])
        })
    });
    // What the gate fuses in the shipped QFI: FC1's and FC2's gains at those inputs.
    let gains = |e: &qfi::fuzzy::Engine| -> Vec<[f64; 3]> {
        let mut ev = e.evaluator();
        inputs.iter().map(|x| <[f64; 3]>::try_from(ev.evaluate(x)).unwrap()).collect()
    };
    let fused: Vec<[[f64; 3]; 2]> = gains(&kb1).into_iter().zip(gains(&kb2)).map(|(a, b)| [a, b]).collect();
    let config: GateConfig =
        serde_json::from_str(&std::fs::read_to_string(format!("{root}/kb/cartpole/qfi.json")).unwrap()).unwrap();
    let mut gate = Gate::new(config, 2, 0.005);
    let mut k = 0;
    c.bench_function("controller/gate_shipped_2fc_3gains", |b| {
        b.iter(|| {
            k = (k + 1) % fused.len();
            black_box(gate.fuse(black_box(&fused[k])))
        })
    });
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = runs, controller_work
}
criterion_main!(benches);
