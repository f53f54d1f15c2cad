//! `--plant manipulator`: situations, the per-joint PID loop and its criteria.

mod common;

use common::{qfi, stderr, stdout};
use serde_json::Value;

fn one_link(dir: &std::path::Path, control_noise: f64, extra: &str) -> String {
    let path = dir.join(format!("one-link-{control_noise}{}.json", extra.len()));
    let text = format!(
        r#"{{"name": "one-link", "role": "nominal", "arm": {{"links": [{{"length": 1, "mass": 1, "torque_max": 100}}]}},
            "init_q": [-1.5707963267948966]{extra}, "target_q": [-1.0], "control_noise": {control_noise},
            "measurement_noise": 0, "duration": 5, "dt": 0.001, "ts": 0.005}}"#
    );
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

fn run(args: &[&str]) -> Value {
    let o = qfi(args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(stdout(&o).trim()).unwrap()
}

#[test]
fn situations_are_listed_and_shown() {
    let o = qfi(&["situation", "list", "--plant", "manipulator", "--json"]);
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    let names: Vec<&str> = v.as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["nominal", "control-noise", "measurement-noise"]);
    let s: Value =
        serde_json::from_str(stdout(&qfi(&["situation", "show", "control-noise", "--json"])).trim()).unwrap();
    assert_eq!(s["arm"]["links"].as_array().unwrap().len(), 7);
    assert_eq!(s["control_noise"], 30.0);
}

#[test]
fn a_pid_brings_one_link_to_its_target() {
    let dir = tempfile::tempdir().unwrap();
    let s = one_link(dir.path(), 0.0, "");
    let v = run(&["simulate", "--plant", "manipulator", "--situation", &s, "--controller", "pid:200,20,50", "--json"]);
    let m = &v["metrics"];
    assert_eq!(v["plant"], "manipulator");
    assert_eq!(m["failed"], false);
    assert!(m["position_error_m"].as_f64().unwrap() < 0.01, "{m}");
    assert!(m["settling_time_s"].as_f64().unwrap() < 4.0, "{m}");
    assert!(m["overshoot"].as_f64().unwrap() < 0.5, "{m}");
    // Noise in the control channel: reproducible per seed, different across seeds, and worse.
    let noisy = one_link(dir.path(), 20.0, "");
    let a =
        run(&["simulate", "--plant", "manipulator", "--situation", &noisy, "--controller", "pid:200,20,50", "--json"]);
    let b =
        run(&["simulate", "--plant", "manipulator", "--situation", &noisy, "--controller", "pid:200,20,50", "--json"]);
    let c = run(&[
        "simulate",
        "--plant",
        "manipulator",
        "--situation",
        &noisy,
        "--controller",
        "pid:200,20,50",
        "--seed",
        "2",
        "--json",
    ]);
    assert_eq!(a, b);
    assert_ne!(a["metrics"]["joint_ise"], c["metrics"]["joint_ise"]);
    assert!(a["metrics"]["joint_ise"].as_f64().unwrap() > m["joint_ise"].as_f64().unwrap());
    // The per-sample record.
    let out = dir.path().join("arm.csv");
    let o = qfi(&[
        "simulate",
        "--plant",
        "manipulator",
        "--situation",
        &s,
        "--controller",
        "pid:200,20,50",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("t,q1,u1\n"), "{}", &text[..20]);
    assert_eq!(text.lines().count(), 1 + 1000 + 1);
}

#[test]
fn bad_manipulator_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = one_link(dir.path(), 0.0, ", \"oops\": 1");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--situation".into(), bad], "unknown field `oops`"),
        (vec!["--situation".into(), "S1".into()], "unknown situation `S1` (expected the manipulator's nominal"),
        (vec!["--controller".into(), "fc:kb/cartpole/kb1.json".into()], "pid:KP,KD,KI"),
    ];
    for (extra, want) in cases {
        let mut args = vec!["simulate".to_string(), "--plant".into(), "manipulator".into()];
        if !extra.contains(&"--controller".to_string()) {
            args.extend(["--controller".into(), "pid:1,1,1".into()]);
        }
        args.extend(extra);
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = qfi(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let err = stderr(&o);
        assert!(err.contains(want) && err.trim().lines().count() == 1, "{err}");
    }
    let p = dir.path().join("short.json");
    let text = std::fs::read_to_string(one_link(dir.path(), 0.0, "")).unwrap().replace("[-1.0]", "[-1.0, 2.0]");
    std::fs::write(&p, text).unwrap();
    let o =
        qfi(&["simulate", "--plant", "manipulator", "--situation", p.to_str().unwrap(), "--controller", "pid:1,1,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("target_q: expected 1 joint angles (one per link), found 2"), "{}", stderr(&o));
}
