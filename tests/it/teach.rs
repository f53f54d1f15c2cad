//! The teaching signal: the scheduled PID, the TS file format and its validation.

use qfi::control::{FixedGains, Gains, PidController, TimeSchedule};
use qfi::plant::CartPoleModel;
use qfi::sco::teach::TeachingSignal;
use qfi::sim::{BalanceSituation, simulate_balance};
use std::process::Command;

#[test]
fn a_constant_schedule_is_the_fixed_pid() {
    let s = BalanceSituation::preset("S1").unwrap();
    let g = Gains { kp: 100.0, kd: 10.0, ki: 5.0 };
    let mut fixed = PidController::new(FixedGains(g), s.ts, s.plant.u_max());
    let mut scheduled = PidController::new(TimeSchedule::new(vec![g; 7], s.duration / 7.0), s.ts, s.plant.u_max());
    let a = simulate_balance(&s, CartPoleModel::Paper, &mut fixed, 4, false).metrics;
    let b = simulate_balance(&s, CartPoleModel::Paper, &mut scheduled, 4, false).metrics;
    assert_eq!(a, b);
}

#[test]
fn a_schedule_switches_gains_at_segment_boundaries() {
    let s = BalanceSituation::preset("S0").unwrap();
    let segs = vec![Gains { kp: 100.0, kd: 10.0, ki: 5.0 }, Gains { kp: 80.0, kd: 12.0, ki: 1.0 }];
    let mut c = PidController::new(TimeSchedule::new(segs, 10.0), s.ts, s.plant.u_max());
    let trace = simulate_balance(&s, CartPoleModel::Paper, &mut c, 1, true).trace.unwrap();
    let kp = trace.columns.iter().position(|c| c == "kp").unwrap();
    for r in &trace.rows[..trace.rows.len() - 1] {
        assert_eq!(r[kp], if r[0] < 10.0 - 1e-9 { 100.0 } else { 80.0 }, "t = {}", r[0]);
    }
}

#[test]
fn teaching_signal_files_are_validated() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = write("good.csv", "# situation: S1\nt,e,de,ie,kp,kd,ki\n0,0.1,0,0,1,2,3\n0.005,0.09,-2,0.0005,1,2,3\n");
    let ts = TeachingSignal::read(&good, 2).unwrap();
    assert_eq!(ts.rows.len(), 2);
    assert_eq!(ts.meta, vec![("situation".to_string(), "S1".to_string())]);
    let missing = write("missing.csv", "t,e,de,kp,kd,ki\n0,0,0,1,2,3\n");
    assert!(TeachingSignal::read(&missing, 1).unwrap_err().to_string().contains("missing `ie`"));
    let nan = write("nan.csv", "t,e,de,ie,kp,kd,ki\n0,0,0,0,1,2,3\n0.005,nan,0,0,1,2,3\n");
    assert!(TeachingSignal::read(&nan, 1).unwrap_err().to_string().contains("data row 2: `e` is NaN"));
    let short = write("short.csv", "t,e,de,ie,kp,kd,ki\n0,0,0,0,1,2,3\n");
    assert!(TeachingSignal::read(&short, 10).unwrap_err().to_string().contains("needs at least 10"));
    // Round trip of what `sco teach` writes.
    let ts2 = TeachingSignal {
        rows: vec![[0.0, 0.1, 0.2, 0.3, 1.0, 2.0, 3.0]; 3],
        meta: vec![("criterion".into(), "ise".into())],
    };
    let p = write("rt.csv", &ts2.to_csv());
    assert_eq!(TeachingSignal::read(&p, 1).unwrap(), ts2);
}

#[test]
fn sco_teach_writes_a_teaching_signal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ts.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_qfi"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "sco",
            "teach",
            "--situation",
            "S2",
            "--criterion",
            "iae+iae_dtheta",
            "--segments",
            "4",
            "--noise-seeds",
            "1",
        ])
        .args([
            "--population",
            "6",
            "--generations",
            "1",
            "--quiet",
            "--start-from",
            "kb/cartpole/pid-s2.json",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["segments"], 4);
    assert_eq!(v["schedule"].as_array().unwrap().len(), 4);
    let ts = TeachingSignal::read(&out, 4000).unwrap();
    assert_eq!(ts.rows.len(), v["rows"].as_u64().unwrap() as usize);
    for key in ["plant", "situation", "criterion", "noise_seeds", "fitness", "seed", "schedule", "start_from"] {
        assert!(ts.meta.iter().any(|(k, _)| k == key), "missing {key}");
    }
    // Seeded with the S2 PID, the schedule is at least as good as it.
    let fitness: f64 = v["fitness"].as_f64().unwrap();
    let sim = Command::new(env!("CARGO_BIN_EXE_qfi"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["simulate", "--situation", "S2", "--controller", "pid:kb/cartpole/pid-s2.json", "--seed", "1", "--json"])
        .output()
        .unwrap();
    let m: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let pid_fitness = m["metrics"]["iae"].as_f64().unwrap() + m["metrics"]["iae_dtheta"].as_f64().unwrap();
    assert!(fitness <= pid_fitness + 1e-12, "schedule {fitness} worse than the PID it started from ({pid_fitness})");
    let o = Command::new(env!("CARGO_BIN_EXE_qfi"))
        .args(["sco", "teach", "--situation", "S4", "--out", "x.csv", "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
