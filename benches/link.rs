//! Host-side work per control cycle of the serial link, without I/O: decode a sensor frame,
//! run the controller (FC1, or QFI over FC1 and FC2), encode the command frame. The pty round
//! trip is timed by `benches/link.sh`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::control::{ControllerSpec, Drives};
use qfi::link::codec::{RobotFrame, command_into};

fn cycle(c: &mut Criterion) {
    let root = env!("CARGO_MANIFEST_DIR");
    // Sensor frames as the emulator sends them (full-precision numbers), cycling.
    let lines: Vec<String> = (0..64u32)
        .map(|k| {
            let th = 0.17 * (-(k as f64) / 20.0).exp() * (k as f64 * 0.3).cos();
            let y = vec![th, -0.11 * th + 1e-3, 0.013 * k as f64, -0.0021 * k as f64];
            let f = RobotFrame::Sensors { seq: k, t_ms: 5 * k as u64, y };
            f.encode().trim_end().to_string()
        })
        .collect();
    for (name, spec) in [
        ("fc1", format!("fc:{root}/kb/cartpole/kb1.json")),
        (
            "qfi_tuned",
            format!("qfi:{root}/kb/cartpole/kb1.json,{root}/kb/cartpole/kb2.json@{root}/kb/cartpole/qfi.json"),
        ),
    ] {
        let spec = ControllerSpec::load(&spec, Drives::Loop).unwrap();
        let mut ctl = spec.instantiate(0.005, 5.0).unwrap();
        let mut out = String::with_capacity(64);
        let mut u = [0.0];
        let mut i = 0;
        c.bench_function(&format!("link/host_cycle_{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % lines.len();
                if let Ok(RobotFrame::Sensors { seq, t_ms, y }) = RobotFrame::decode(black_box(&lines[i])) {
                    ctl.control(t_ms as f64 / 1000.0, &y, &mut u);
                    command_into(&mut out, seq, &u);
                }
                black_box(out.len())
            })
        });
    }
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = cycle
}
criterion_main!(benches);
