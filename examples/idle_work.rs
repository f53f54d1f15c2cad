//! The host's per-cycle work (decode a sensor frame, run the controller, encode the command)
//! timed the way a paced session sees it: after an idle gap (sleeping, or busy-waiting) of the
//! given length, with no serial port involved. Separates what the machine does to code that
//! runs after 11 ms of idling (cold caches, a descheduled vCPU) from the link's own cost.
//! `warm` sleeps, then spends the gap's last millisecond repeating the work on a shadow
//! controller every 100 µs, as `qfi remote --keep-warm-us 100` does.
//!
//!   cargo run --release --example idle_work -- [GAP_MS] [CYCLES] [sleep|spin|warm] [fc|qfi]
//!
//! Used by `benches/link.sh`.

use std::time::{Duration, Instant};

use qfi::control::{ControllerSpec, Drives};
use qfi::link::codec::{RobotFrame, command_into};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let gap = Duration::from_secs_f64(args.get(1).and_then(|s| s.parse().ok()).unwrap_or(11.0) / 1000.0);
    let cycles: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let spin = args.get(3).is_some_and(|s| s == "spin");
    let warm = args.get(3).is_some_and(|s| s == "warm");
    let root = env!("CARGO_MANIFEST_DIR");
    let spec = match args.get(4).map(String::as_str) {
        Some("qfi") => {
            format!("qfi:{root}/kb/cartpole/kb1.json,{root}/kb/cartpole/kb2.json@{root}/kb/cartpole/qfi.json")
        }
        _ => format!("fc:{root}/kb/cartpole/kb1.json"),
    };
    let spec = ControllerSpec::load(&spec, Drives::Loop).unwrap_or_else(|e| panic!("{e}"));
    let mut ctl = spec.instantiate(0.005, 5.0).unwrap_or_else(|e| panic!("{e}"));
    let mut shadow = spec.instantiate(0.005, 5.0).unwrap_or_else(|e| panic!("{e}"));
    let (mut shadow_out, mut shadow_u) = (String::new(), [0.0]);
    let lines: Vec<String> = (0..64u32)
        .map(|k| {
            let th = 0.17 * (-(k as f64) / 20.0).exp() * (k as f64 * 0.3).cos();
            let f =
                RobotFrame::Sensors { seq: k, t_ms: 5 * k as u64, y: vec![th, -0.11 * th, 0.013 * k as f64, -0.002] };
            f.encode().trim_end().to_string()
        })
        .collect();
    let (mut out, mut u, mut ns) = (String::new(), [0.0], Vec::with_capacity(cycles));
    for i in 0..cycles {
        let until = Instant::now() + gap;
        if spin {
            while Instant::now() < until {
                std::hint::spin_loop();
            }
        } else if warm {
            // Sleep most of the gap, then keep the working set warm: the same work on a shadow
            // controller (sharing the KBs) every 100 µs over the last 1 ms.
            let wake = until.checked_sub(Duration::from_millis(1)).unwrap_or(until);
            if let Some(d) = wake.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            let mut next = Instant::now();
            while Instant::now() < until {
                if Instant::now() >= next {
                    if let Ok(RobotFrame::Sensors { seq, t_ms, y }) = RobotFrame::decode(&lines[(i + 7) % lines.len()])
                    {
                        shadow.control(t_ms as f64 / 1000.0, &y, &mut shadow_u);
                        command_into(&mut shadow_out, seq, &shadow_u);
                    }
                    next += Duration::from_micros(100);
                }
                std::hint::spin_loop();
            }
        } else {
            std::thread::sleep(gap);
        }
        let t0 = Instant::now();
        if let Ok(RobotFrame::Sensors { seq, t_ms, y }) = RobotFrame::decode(&lines[i % lines.len()]) {
            ctl.control(t_ms as f64 / 1000.0, &y, &mut u);
            command_into(&mut out, seq, &u);
        }
        ns.push(t0.elapsed().as_nanos() as u64);
    }
    ns.sort_unstable();
    let q = |p: f64| ns[((p * ns.len() as f64).ceil() as usize).clamp(1, ns.len()) - 1] as f64 / 1000.0;
    println!("{:.1} {:.1} {:.1}", q(0.5), q(0.99), q(1.0));
}
