//! QFI speed: one gate evaluation for 2 FCs × 3 gains, and a 20-s closed-loop run with QFI over
//! FC1 and FC2.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::control::{ControllerSpec, Drives};
use qfi::gate::{Correlation, Gate, GateConfig};
use qfi::plant::CartPoleModel;
use qfi::sim::{BalanceSituation, simulate_balance};

fn gate(c: &mut Criterion) {
    for corr in [Correlation::Spatial, Correlation::Temporal] {
        let mut g = Gate::new(GateConfig::defaults(corr, [(0.0, 500.0), (0.0, 100.0), (0.0, 100.0)]), 2, 0.005);
        let mut k = 0.0f64;
        c.bench_function(&format!("gate/2fc_3gains_{corr:?}"), |b| {
            b.iter(|| {
                k = (k + 0.37) % 1.0;
                black_box(g.fuse(black_box(&[[300.0 * k, 40.0, 10.0], [120.0, 60.0 * k, 50.0]])))
            })
        });
    }
}

fn qfi_run(c: &mut Criterion) {
    let root = env!("CARGO_MANIFEST_DIR");
    let spec = ControllerSpec::load(
        &format!("qfi:{root}/kb/cartpole/kb1.json,{root}/kb/cartpole/kb2.json:spatial"),
        Drives::Loop,
    )
    .unwrap();
    let s = BalanceSituation::preset("S1").unwrap();
    c.bench_function("qfi/20s_run_S1", |b| {
        b.iter(|| {
            let mut ctl = spec.instantiate(s.ts, s.plant.u_max()).unwrap();
            black_box(simulate_balance(&s, CartPoleModel::Paper, ctl.as_mut(), 1, false).metrics.ise)
        })
    });
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = gate, qfi_run
}
criterion_main!(benches);
