//! The state-vector simulator at scale: H^⊗n by the fast Walsh–Hadamard transform and one
//! Grover iteration (oracle + inversion about the mean) on 24 qubits (2²⁴ amplitudes of 16
//! bytes: 256 MiB), next to the memory-bandwidth bound they are compared with: one read and
//! one write of the whole vector (`copy_256MiB`). H^⊗24 makes 24 such passes; a Grover
//! iteration two (the compensated sum, then the update).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::quantum::StateVector;

fn quantum(c: &mut Criterion) {
    let n = 24;
    let mut s = StateVector::zero(n);
    s.h_all();
    let mut g = c.benchmark_group("quantum24");
    g.sample_size(10);
    g.bench_function("h_all", |b| b.iter(|| s.h_all()));
    g.bench_function("grover_iteration", |b| {
        b.iter(|| {
            s.oracle(black_box(&[12345]));
            s.diffusion_compensated();
        })
    });
    let src = vec![1.0f64; 2 << n];
    let mut dst = vec![0.0f64; 2 << n];
    g.bench_function("copy_256MiB", |b| b.iter(|| dst.copy_from_slice(black_box(&src))));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = quantum
}
criterion_main!(benches);
