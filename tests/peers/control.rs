//! python-control, the control engineer's peer: qfi's sampled PID on a linear plant file against
//! the same loop built from python-control's exact zero-order-hold discretisation of the plant
//! (`control.c2d`) with the PID as the README and DESIGN §4.2 write it down, for every option of
//! the PID core.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::peers::control_venv;
use crate::common::{qfi, stderr};

/// The motor of `examples/plants/dcmotor.json`.
fn plant() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/plants/dcmotor.json")
}

/// A CSV's header and rows.
fn read_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap_or_default().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    (header, rows)
}

/// One case: qfi's run of `pid:KP,KD,KI[,items]` in M1 (with `delay` samples of measurement
/// delay) and python-control's loop; the largest difference of w, i and u over the samples,
/// and qfi's commands.
fn case(gains: [f64; 3], items: &[&str], delay: usize, dir: &Path) -> (f64, Vec<f64>) {
    let [kp, kd, ki] = gains;
    let mut spec = format!("pid:{kp},{kd},{ki}");
    for i in items {
        spec.push(',');
        spec.push_str(i);
    }
    let trace = dir.join(format!("trace-{}-{delay}.csv", items.join("-").replace(['=', '.'], "_")));
    let delay_s = format!("delay={}", delay as f64 * 0.01);
    let o = qfi(&[
        "simulate",
        "--plant",
        plant().to_str().unwrap(),
        "--situation",
        "M1",
        "--set",
        &delay_s,
        "--controller",
        &spec,
        "--out",
        trace.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{spec}: {}", stderr(&o));
    let (header, qfi_rows) = read_csv(&std::fs::read_to_string(&trace).unwrap());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name} in {header:?}"));
    let (w, i, u) = (col("w"), col("i"), col("V"));

    let word = |key: &str, default: &str| -> String {
        items.iter().find_map(|it| it.strip_prefix(&format!("{key}="))).unwrap_or(default).to_string()
    };
    let args = [
        kp.to_string(),
        kd.to_string(),
        ki.to_string(),
        word("tf", "0.05"),
        word("anti_windup", "none"),
        word("tt", "1"),
        word("derivative", "error"),
        delay.to_string(),
        "0.01".into(),
        "3".into(),
    ];
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/control/pid_loop.py");
    let o = Command::new(control_venv().join("bin/python")).arg(&script).arg(plant()).args(&args).output().unwrap();
    assert!(o.status.success(), "pid_loop.py: {}", String::from_utf8_lossy(&o.stderr));
    let (_, py_rows) = read_csv(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(py_rows.len(), 300, "{spec}: python-control's samples");
    // qfi's trace ends with the state at the run's end (no sample there).
    assert_eq!(qfi_rows.len(), py_rows.len() + 1, "{spec}: qfi's samples");
    let mut worst = 0.0f64;
    for (k, (a, b)) in qfi_rows.iter().zip(&py_rows).enumerate() {
        assert_eq!(a[0], b[0], "{spec}: the time of sample {k}");
        for (x, y) in [(a[w], b[1]), (a[i], b[2]), (a[u], b[3])] {
            worst = worst.max((x - y).abs());
        }
    }
    (worst, qfi_rows[..py_rows.len()].iter().map(|r| r[u]).collect())
}

pub fn qfis_discrete_pid_is_the_documented_loop_over_python_controls_c2d() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("peer-control-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Gains that hold the limit (the integral winds up without an anti-windup), and gains
    // that move within it (the derivative's options show).
    let hard = [100.0, 1.0, 200.0];
    let soft = [10.0, 0.5, 20.0];
    let cases: [([f64; 3], &[&str], usize); 9] = [
        (hard, &[], 0),
        (hard, &["anti_windup=conditional"], 0),
        (hard, &["anti_windup=back-calculation", "tt=0.05"], 0),
        (hard, &["anti_windup=back-calculation", "tt=0.05"], 2),
        (soft, &[], 0),
        (soft, &["derivative=measurement"], 0),
        (soft, &["tf=0.005"], 0),
        (soft, &["tf=0"], 2),
        (soft, &["tf=0.02", "derivative=measurement", "anti_windup=conditional"], 2),
    ];
    let mut commands = Vec::new();
    for (gains, items, delay) in cases {
        let (worst, u) = case(gains, items, delay, &dir);
        println!("{gains:?} {items:?} delay {delay}: largest difference {worst:.3e}");
        assert!(worst <= 1e-9, "{gains:?} {items:?} delay {delay}: qfi and python-control differ by {worst:e}");
        commands.push(u);
    }
    // Each option changes the loop (the comparison is not of one loop nine times).
    let differs = |a: usize, b: usize| commands[a].iter().zip(&commands[b]).any(|(x, y)| (x - y).abs() > 1e-3);
    for (a, b) in [(0, 1), (0, 2), (2, 3), (4, 5), (4, 6), (4, 7)] {
        assert!(differs(a, b), "cases {a} and {b} gave the same commands");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// python-control's `dlqr.py` with `args` (stdin `input`): its JSON.
fn dlqr(args: &[&str], input: Option<&[u8]>) -> serde_json::Value {
    use std::io::Write;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/control/dlqr.py");
    let mut child = Command::new(control_venv().join("bin/python"))
        .arg(&script)
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(input.unwrap_or_default()).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "dlqr.py: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().flat_map(numbers).collect(),
        x => vec![x.as_f64().unwrap()],
    }
}

/// The largest difference of `a` and `b`, each relative to the largest of `b`'s magnitudes.
fn relative(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / scale
}

pub fn qfis_lqr_gains_are_python_controls_dlqr() {
    // The motor: python-control's own state space from the file's parameters, c2d and dlqr.
    let plant = plant();
    for (q, r) in [(["1", "0.1"], "0.01"), (["100", "0"], "1")] {
        let spec = format!("lqr:{},{}/{r}", q[0], q[1]);
        let o = qfi(&["lqr", "show", &spec, "--plant", plant.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let ours: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let theirs = dlqr(&["motor", plant.to_str().unwrap(), "0.01", r, q[0], q[1]], None);
        for key in ["k", "ad", "bd"] {
            let d = relative(&numbers(&ours[key]), &numbers(&theirs[key]));
            println!("motor {spec}: {key} differs by {d:.2e} (relative)");
            assert!(d <= 1e-9, "motor {spec}: {key}: qfi {} against python-control {}", ours[key], theirs[key]);
        }
    }
    // The balancing plants: their linearisation is qfi's (the paper's equations have no state
    // space of python-control's); the sampling and the Riccati equation are python-control's.
    for (plant, spec) in [
        ("cartpole", "lqr:100,1,10,1/0.01"),
        ("cartpole", "lqr:1,0,0.1,0/1"),
        ("cartpole-physical", "lqr:100,1,10,1/0.01"),
        ("wip", "lqr:100,1,10,1/1"),
    ] {
        let o = qfi(&["lqr", "show", spec, "--plant", plant, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let ours: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let theirs = dlqr(&["given"], Some(&o.stdout));
        for key in ["k", "ad", "bd"] {
            let d = relative(&numbers(&ours[key]), &numbers(&theirs[key]));
            println!("{plant} {spec}: {key} differs by {d:.2e} (relative)");
            assert!(d <= 1e-9, "{plant} {spec}: {key}: qfi {} against python-control {}", ours[key], theirs[key]);
        }
        // The closed loop's poles, as sets.
        let mut ours_z: Vec<[f64; 2]> = ours["closed_loop_poles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p["z"][0].as_f64().unwrap(), p["z"][1].as_f64().unwrap()])
            .collect();
        ours_z.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let theirs_z = numbers(&theirs["poles"]);
        let flat: Vec<f64> = ours_z.iter().flatten().copied().collect();
        assert!(relative(&flat, &theirs_z) <= 1e-9, "{plant}: poles {flat:?} against {theirs_z:?}");
    }
}
