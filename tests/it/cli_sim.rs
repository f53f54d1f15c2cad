//! `qfi simulate | report | situation` from the command line: the pinned regression run, JSON
//! keys, CSV and plots, and one-line errors with exit code 2.

use crate::common;

use common::{qfi, stderr, stdout};

#[test]
fn pid_on_s1_matches_its_golden_metrics() {
    let o = qfi(&[
        "simulate",
        "--situation",
        "S1",
        "--controller",
        "pid:kb/cartpole/pid-hand.json",
        "--seed",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/simulate-pid-s1.json")).unwrap(),
    )
    .unwrap();
    for key in ["plant", "situation", "controller", "seed"] {
        assert_eq!(got[key], golden[key], "{key}");
    }
    let (g, e) = (got["metrics"].as_object().unwrap(), golden["metrics"].as_object().unwrap());
    assert_eq!(g.keys().collect::<Vec<_>>(), e.keys().collect::<Vec<_>>());
    for (k, ev) in e {
        match (g[k].as_f64(), ev.as_f64()) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-12), "{k}: {a} vs golden {b}"),
            _ => assert_eq!(&g[k], ev, "{k}"),
        }
    }
    assert_eq!(golden["metrics"]["failed"], false);
    assert_eq!(golden["metrics"]["settled"], true);
}

#[test]
fn simulate_json_has_the_design_keys() {
    let o = qfi(&["simulate", "--situation", "S3", "--controller", "fc:kb/demo/gain-schedule.json", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in ["plant", "situation", "controller", "seed", "metrics"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in [
        "ise",
        "iae",
        "ise_dtheta",
        "iae_dtheta",
        "max_abs_theta_deg",
        "final_abs_theta_deg",
        "control_effort",
        "entropy_plant",
        "entropy_controller",
        "failed",
        "failure",
        "settled",
    ] {
        assert!(v["metrics"].get(key).is_some(), "missing metrics.{key}");
    }
}

#[test]
fn simulate_writes_csv_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let svg = dir.path().join("run.svg");
    let png = dir.path().join("run.png");
    for plot in [&svg, &png] {
        let o = qfi(&[
            "simulate",
            "--plant",
            "cartpole",
            "--situation",
            "S1",
            "--controller",
            "fc:kb/demo/gain-schedule.json",
            "--duration",
            "2",
            "--out",
            csv.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,theta,dtheta,z,dz,u,kp,kd,ki,saturated,no_rule1\n"), "{}", &text[..80]);
    assert_eq!(text.lines().count(), 1 + 401);
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        svg_text.contains("<svg") && svg_text.contains("seed 1") && svg_text.contains("fc:kb/demo/gain-schedule.json")
    );
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[..8], b"\x89PNG\r\n\x1a\n");
    let names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}

/// A figure names the command in its unit: a force on the cart, a torque on the robot's wheels
/// and at the pendulum's pivot (the robot's and the pendulum's were once labelled in N).
#[test]
fn a_figure_labels_the_command_in_its_plants_unit() {
    let dir = tempfile::tempdir().unwrap();
    for (plant, situation, unit) in
        [("cartpole", "S1", "\nu (N)\n"), ("wip", "R1", "\nu (N·m)\n"), ("pendulum", "P1", "\nu (N·m)\n")]
    {
        let svg = dir.path().join(format!("{plant}.svg"));
        let svg = svg.to_str().unwrap();
        let args = ["simulate", "--plant", plant, "--situation", situation, "--controller", "pid:60,8,1"];
        let o = qfi(&[&args[..], &["--duration", "1", "--plot", svg]].concat());
        assert!(o.status.success(), "{plant}: {}", stderr(&o));
        let text = std::fs::read_to_string(svg).unwrap();
        assert!(text.contains(unit), "{plant}: no `{unit}` in its figure");
        assert_eq!(text.contains("\nu (N)\n"), plant == "cartpole", "{plant}");
    }
}

#[test]
fn report_json_rows() {
    let o = qfi(&["report", "--situations", "S1,S3", "--seeds", "3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 20);
    for r in rows {
        for key in [
            "situation",
            "controller",
            "seeds",
            "failures",
            "ise_mean",
            "ise_sd",
            "iae_mean",
            "iae_sd",
            "entropy_plant_mean",
            "control_effort_mean",
        ] {
            assert!(r.get(key).is_some(), "missing {key}");
        }
        assert_eq!(r["seeds"], 3);
    }
    let dir = tempfile::tempdir().unwrap();
    let (fig, curve) = (dir.path().join("fig.svg"), dir.path().join("curve.png"));
    let o = qfi(&[
        "report",
        "--situations",
        "S1",
        "--seeds",
        "2",
        "--sweep",
        "delay=0:0.01:0.005",
        "--figure",
        fig.to_str().unwrap(),
        "--curve",
        curve.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&fig).unwrap().contains("<svg"));
    assert_eq!(&std::fs::read(&curve).unwrap()[..4], b"\x89PNG");
    let o = qfi(&["report", "--situations", "S1", "--seeds", "1", "--curve", curve.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "--curve without --sweep");
    let md = stdout(&qfi(&["report", "--situations", "S1", "--seeds", "2", "--sweep", "delay=0:0.01:0.005"]));
    assert_eq!(md.lines().filter(|l| l.starts_with("| 0")).count(), 30, "{md}");
}

#[test]
fn situation_show_and_list() {
    let o = qfi(&["situation", "show", "S4", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["plant"]["m"], 0.2);
    assert_eq!(v["init"]["theta0_deg"], 12.0);
    assert_eq!(v["disturbance"]["kind"], "gaussian");
    // A shown situation is a situation file.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s4.json");
    std::fs::write(&f, stdout(&o)).unwrap();
    let a = qfi(&["simulate", "--situation", "S4", "--controller", "pid:100,10,5", "--json"]);
    let b = qfi(&["simulate", "--situation", f.to_str().unwrap(), "--controller", "pid:100,10,5", "--json"]);
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&stdout(&a)).unwrap(), serde_json::from_str(&stdout(&b)).unwrap());
    assert_eq!(a["metrics"], b["metrics"]);
    assert_eq!(stdout(&qfi(&["situation", "list"])).lines().count(), 5);
}

#[test]
fn bad_input_is_one_line_and_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing_col = dir.path().join("forces.csv");
    std::fs::write(&missing_col, "time,force\n0,1\n").unwrap();
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, "t,u\n0,1\n0.5,nan\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--situation".into(), "S9".into(), "--controller".into(), "pid:1,2,3".into()], "unknown situation `S9`"),
        (
            vec!["--set".into(), "plant.mass=1".into(), "--controller".into(), "pid:1,2,3".into()],
            "unknown key `plant.mass`",
        ),
        (
            vec!["--set".into(), "plant.m=heavy".into(), "--controller".into(), "pid:1,2,3".into()],
            "plant.m: expected a number",
        ),
        (
            vec!["--set".into(), "delay=0.001".into(), "--controller".into(), "pid:1,2,3".into()],
            "whole number of control samples",
        ),
        (vec!["--controller".into(), "pid:1,2".into()], "expected pid:KP,KD,KI"),
        (vec!["--controller".into(), "pd:1,2,3".into()], "unknown controller kind `pd`"),
        (vec!["--controller".into(), "fc:missing.json".into()], "missing.json: cannot read"),
        (vec!["--controller".into(), format!("replay:{}", missing_col.display())], "expected a column `t`"),
        (vec!["--controller".into(), format!("replay:{}", nan.display())], "row 2: t and u must be finite numbers"),
        (vec!["--plant".into(), "segway".into(), "--controller".into(), "pid:1,2,3".into()], "unknown plant `segway`"),
        (
            vec!["--controller".into(), "pid:1,2,3".into(), "--plot".into(), "x.gif".into()],
            "expected a .svg or .png file",
        ),
    ];
    for (args, expected) in cases {
        let mut full = vec!["simulate".to_string()];
        full.extend(args);
        let full: Vec<&str> = full.iter().map(String::as_str).collect();
        let o = qfi(&full);
        assert_eq!(o.status.code(), Some(2), "{full:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{full:?}: {err}");
        assert!(err.contains(expected), "{full:?}: expected `{expected}` in `{err}`");
    }
    let gate_csv = dir.path().join("gate.csv");
    std::fs::write(&gate_csv, "kp1,kd1,kp2\n1,2,3\n").unwrap();
    let o = qfi(&["gate", "--input", gate_csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("expected a column `ki1`"), "{}", stderr(&o));
    let o = qfi(&["report", "--sweep", "delay=0:1", "--seeds", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("KEY=START:END:STEP"));
}

/// Every shipped controller × situation, seeds 1–3 (they overlap the design seeds: a
/// regression pin, not a result): ISE, IAE and failures pinned to 1e-9.
/// Regenerate on purpose (and review the diff) with the command in tests/golden/README.md.
#[test]
fn the_report_matches_its_golden_file() {
    let o = qfi(&["report", "--seeds", "3", "--seed", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/report-cartpole.json")).unwrap(),
    )
    .unwrap();
    let (g, e) = (got["rows"].as_array().unwrap(), golden["rows"].as_array().unwrap());
    assert_eq!(g.len(), e.len(), "rows");
    for (a, b) in g.iter().zip(e) {
        let cell = format!("{} / {}", b["situation"], b["controller"]);
        assert_eq!(a["situation"], b["situation"]);
        assert_eq!(a["controller"], b["controller"]);
        assert_eq!(a["failures"], b["failures"], "{cell}: failures");
        assert_eq!(a["settled"], b["settled"], "{cell}: settled");
        for key in ["ise_mean", "iae_mean"] {
            match (a[key].as_f64(), b[key].as_f64()) {
                (Some(x), Some(y)) => assert!((x - y).abs() <= 1e-9 * y.abs(), "{cell}: {key} {x} vs golden {y}"),
                (x, y) => assert_eq!(x, y, "{cell}: {key}"),
            }
        }
    }
}

/// `gain_tv` (issue #34): each applied gain's total variation per second. A fixed PID's is 0 on
/// every plant; QFI's is what its trace's kp column says, Σ|Δkp| over the samples / t_end.
#[test]
fn gain_tv_is_zero_for_fixed_gains_and_the_traces_variation_for_qfi() {
    for (plant, spec) in [
        ("cartpole", "pid:kb/cartpole/pid-s1.json"),
        ("pendulum", "pid:20,2,1"),
        ("manipulator", "pid:kb/manipulator/arm-pid.json"),
    ] {
        let o = qfi(&["simulate", "--plant", plant, "--controller", spec, "--set", "duration=1", "--json"]);
        assert!(o.status.success(), "{plant}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        let tv = &v["metrics"]["gain_tv"];
        let all: Vec<&serde_json::Value> =
            if tv.is_array() { tv.as_array().unwrap().iter().collect() } else { vec![tv] };
        assert!(!all.is_empty(), "{plant}: {v}");
        for g in all {
            for k in ["kp", "kd", "ki"] {
                assert_eq!(g[k].as_f64(), Some(0.0), "{plant}: {g}");
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("qfi.csv");
    let spec = "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json";
    let o = qfi(&["simulate", "--situation", "S3", "--controller", spec, "--json", "--out", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let kp_col = lines.next().unwrap().split(',').position(|c| c == "kp").unwrap();
    let kp: Vec<f64> = lines.map(|l| l.split(',').nth(kp_col).unwrap().parse().unwrap()).collect();
    // The trace's last row repeats the final state with the last gains: no change.
    let variation: f64 = kp.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    let t_end = v["metrics"]["t_end"].as_f64().unwrap();
    let tv = v["metrics"]["gain_tv"]["kp"].as_f64().unwrap();
    assert!(tv > 100.0, "{tv}");
    assert!((tv - variation / t_end).abs() <= 1e-9 * tv, "{tv} vs {}", variation / t_end);
}
