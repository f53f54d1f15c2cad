//! The `qfi` binary: commands, JSON keys, exit codes, one-line errors, atomic writes.

use crate::common;

use common::{qfi, stderr, stdout};
use std::path::PathBuf;

const DEMO: &str = "kb/demo/gain-schedule.json";

#[test]
fn help_for_every_command() {
    for args in [
        vec!["--help"],
        vec!["kb", "--help"],
        vec!["kb", "show", "--help"],
        vec!["kb", "eval", "--help"],
        vec!["kb", "check", "--help"],
        vec!["kb", "bench", "--help"],
        vec!["kb", "convert", "--help"],
    ] {
        let o = qfi(&args);
        assert!(o.status.success(), "{args:?}");
        assert!(stdout(&o).contains("Usage"), "{args:?}");
    }
}

#[test]
fn show_json_keys() {
    let o = qfi(&["kb", "show", DEMO, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "name",
        "engine_type",
        "inputs",
        "outputs",
        "blocks",
        "rule_count",
        "active_rule_count",
        "grid_cells",
        "grid_fast_path",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["engine_type"], "TakagiSugeno");
    assert_eq!(v["rule_count"], 27);
    assert_eq!(v["grid_cells"], 27);
    assert_eq!(v["grid_fast_path"], true);
}

#[test]
fn eval_then_check_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo.fld");
    let o = qfi(&["kb", "eval", DEMO, "--input", "kb/demo/samples.csv", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("e de ie kp kd ki"));
    let first: Vec<&str> = lines.next().unwrap().split(' ').collect();
    assert_eq!(first.len(), 6);
    assert!(first.iter().all(|f| f.split('.').nth(1).is_some_and(|d| d.len() == 9)), "9 decimals: {first:?}");
    // Its own output is a reference dataset it agrees with…
    let o = qfi(&["kb", "check", DEMO, "--against", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["mismatches"], 0);
    assert_eq!(v["rows"], 41);
    // …and a tampered one fails with exit code 1.
    let tampered = text.replacen(&first[3].to_string(), "99.000000000", 1);
    std::fs::write(&out, tampered).unwrap();
    let o = qfi(&["kb", "check", DEMO, "--against", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("1 mismatches"), "{}", stdout(&o));
}

#[test]
fn eval_without_input_uses_fuzzylites_grid() {
    let o = qfi(&["kb", "eval", DEMO]);
    assert!(o.status.success());
    // 3 inputs: ⌊1024^(1/3)⌋ = 10 values each.
    assert_eq!(stdout(&o).lines().count(), 1 + 1000);
}

#[test]
fn bench_reports_ns_per_eval() {
    let o = qfi(&["kb", "bench", DEMO, "--input", "kb/demo/samples.csv", "--runs", "3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["evaluations"], 123);
    assert!(v["ns_per_eval"].as_f64().unwrap() > 0.0);
    assert_eq!(v["grid_fast_path"], true);
}

#[test]
fn convert_between_all_formats_and_back() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| -> PathBuf { dir.path().join(name) };
    let steps = [
        (DEMO.to_string(), p("a.fll")),
        (p("a.fll").display().to_string(), p("b.fis")),
        (p("b.fis").display().to_string(), p("c.json")),
    ];
    for (from, to) in &steps {
        let o = qfi(&["kb", "convert", from, to.to_str().unwrap()]);
        assert!(o.status.success(), "{from} → {}: {}", to.display(), stderr(&o));
    }
    let a = qfi(&["kb", "eval", DEMO]);
    let c = qfi(&["kb", "eval", p("c.json").to_str().unwrap()]);
    assert_eq!(stdout(&a), stdout(&c));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p("c.json")).unwrap()).unwrap();
    assert_eq!(doc["format"], "qfi-kb");
    assert_eq!(doc["version"], 1);
    assert!(doc["provenance"]["method"].as_str().unwrap().contains("converted from"));
    // No temporary file is left behind.
    let names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}

#[test]
fn bad_input_is_one_line_and_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.fll");
    std::fs::write(&bad, "Engine: x\nInputVariable: e\n  range: 0 1\n  term: N Triangle 0 1\n").unwrap();
    let missing = dir.path().join("missing.json");
    let badname = dir.path().join("kb.txt");
    std::fs::write(&badname, "").unwrap();
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            vec!["kb".into(), "show".into(), bad.display().to_string()],
            format!("{}:4: term N: term Triangle needs 3 parameters, found 2", bad.display()),
        ),
        (
            vec!["kb".into(), "show".into(), missing.display().to_string()],
            format!("{}: cannot read", missing.display()),
        ),
        (vec!["kb".into(), "show".into(), badname.display().to_string()], "unknown knowledge-base format".into()),
        (
            vec!["kb".into(), "eval".into(), DEMO.into(), "--input".into(), bad.display().to_string()],
            "expected a number".into(),
        ),
        (
            vec![
                "kb".into(),
                "bench".into(),
                DEMO.into(),
                "--input".into(),
                "kb/demo/samples.csv".into(),
                "--runs".into(),
                "0".into(),
            ],
            "--runs: expected at least 1".into(),
        ),
        (
            vec![
                "kb".into(),
                "check".into(),
                DEMO.into(),
                "--against".into(),
                "kb/demo/samples.csv".into(),
                "--tolerance=-1".into(),
            ],
            "--tolerance".into(),
        ),
    ];
    for (args, expected) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = qfi(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{args:?}: one line, got {err}");
        assert!(err.contains(&expected), "{args:?}: expected `{expected}` in `{err}`");
    }
    // Usage errors are clap's, also exit code 2.
    assert_eq!(qfi(&["kb", "frobnicate"]).status.code(), Some(2));
    assert_eq!(qfi(&["kb", "show"]).status.code(), Some(2));
}

/// `kb show` says what each output attains over the inputs' box (issue #34): for the shipped
/// cart-pole KBs (Sugeno, triangular partitions, so each output is multilinear between term
/// peaks and its extremes sit on the sampled points) no input drawn at random gets outside it;
/// KB2's kp reaches below zero, as the issue found.
#[test]
fn kb_show_reports_the_range_each_output_attains() {
    use rand::{RngExt, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    for kb in ["kb/cartpole/kb1.json", "kb/cartpole/kb2.json"] {
        let o = qfi(&["kb", "show", kb, "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let ranges: Vec<(f64, f64)> = v["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| {
                (i["range"][0].as_str().unwrap().parse().unwrap(), i["range"][1].as_str().unwrap().parse().unwrap())
            })
            .collect();
        let attained: Vec<(f64, f64)> = v["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| (o["attained"][0].as_f64().unwrap(), o["attained"][1].as_f64().unwrap()))
            .collect();
        let mut rng = rand::rngs::StdRng::seed_from_u64(34);
        let mut csv = "e,de,ie\n".to_string();
        for _ in 0..3000 {
            let row: Vec<String> = ranges.iter().map(|&(lo, hi)| format!("{}", rng.random_range(lo..=hi))).collect();
            csv += &(row.join(",") + "\n");
        }
        let input = dir.path().join("rows.csv");
        std::fs::write(&input, csv).unwrap();
        let o = qfi(&["kb", "eval", kb, "--input", input.to_str().unwrap(), "--decimals", "12"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        for line in text.lines().skip(1) {
            let y: Vec<f64> = line.split_whitespace().skip(3).map(|t| t.parse().unwrap()).collect();
            for (g, (&y, &(lo, hi))) in y.iter().zip(&attained).enumerate() {
                assert!(y >= lo - 1e-9 && y <= hi + 1e-9, "{kb} output {g}: {y} outside [{lo}, {hi}]");
            }
        }
    }
    // A KB whose gain goes below zero somewhere is flagged (the demo schedule with one
    // consequent made negative).
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("kb/demo/gain-schedule.json").unwrap()).unwrap();
    let out = &mut doc["engine"]["outputs"][2];
    assert_eq!(out["terms"][0]["shape"], "Constant");
    out["range"][0] = serde_json::json!(-50.0);
    out["terms"][0]["params"] = serde_json::json!([-40.0]);
    let neg = dir.path().join("negative.json");
    std::fs::write(&neg, doc.to_string()).unwrap();
    let o = qfi(&["kb", "show", neg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("negative somewhere"), "{text}");
}

/// Every gain schedule the project ships, sampled densely over its inputs' box (corners and every
/// term parameter included, [`qfi::fuzzy::reach`]), outputs no negative gain: the cart-pole's
/// KBs and each joint's KB of the arm.
#[test]
fn no_shipped_kb_yields_a_negative_gain() {
    use qfi::control::{Drives, read_fcs};
    let mut engines = Vec::new();
    for kb in ["kb/cartpole/kb1.json", "kb/cartpole/kb2.json", "kb/demo/gain-schedule.json"] {
        engines.extend(read_fcs(&[kb.into()], Drives::Loop).unwrap().into_iter().map(|e| (kb.to_string(), e)));
    }
    let arm = read_fcs(&["kb/manipulator/arm-fc.json".into()], Drives::Joints(7)).unwrap();
    assert_eq!(arm.len(), 7);
    engines.extend(arm.into_iter().enumerate().map(|(j, e)| (format!("arm joint {}", j + 1), e)));
    for (name, engine) in &engines {
        let reach = qfi::fuzzy::reach::sample(engine, qfi::fuzzy::reach::DEFAULT_POINTS);
        assert!(reach.samples > 1000, "{name}: {} samples", reach.samples);
        for (out, r) in engine.outputs.iter().zip(&reach.ranges) {
            let (lo, _) = r.unwrap_or_else(|| panic!("{name} {}: no finite value", out.name));
            assert!(lo >= 0.0, "{name}: {} reaches {lo}", out.name);
        }
    }
}
