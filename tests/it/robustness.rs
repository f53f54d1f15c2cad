//! The robustness work (issue 13): the report's intervals and tests against a reference, the
//! per-run diagnostics, the built-in baselines and the criterion parser, from the command line.

use crate::common;

use common::{qfi, qfi_in, stderr, stdout};

const QFI: &str = "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json";

fn json(args: &[&str]) -> serde_json::Value {
    let o = qfi(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

fn csv_column(text: &str, name: &str) -> Vec<f64> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|c| *c == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    lines.map(|l| l.split(',').nth(i).unwrap().parse::<f64>().unwrap()).collect()
}

#[test]
fn mean_gains_of_a_fixed_pid_is_that_pid() {
    let run = |c: &str| json(&["simulate", "--situation", "S3", "--controller", c, "--seed", "100007", "--json"]);
    let (a, b) = (run("pid:120,14,6"), run("mean-gains:pid:120,14,6"));
    assert_eq!(a["metrics"], b["metrics"]);
    assert_eq!(a["metrics"]["gain_mean"], serde_json::json!({"kp": 120.0, "kd": 14.0, "ki": 6.0}));
    assert_eq!(a["metrics"]["gain_sd"], serde_json::json!({"kp": 0.0, "kd": 0.0, "ki": 0.0}));
    assert_eq!(b["controller"], "mean-gains:pid:120,14,6");
}

#[test]
fn mean_gains_of_qfi_runs_a_pid_at_its_time_mean_gains() {
    let q = json(&["simulate", "--situation", "S4", "--controller", QFI, "--seed", "100003", "--json"]);
    let g = &q["metrics"]["gain_mean"];
    let pid = format!("pid:{},{},{}", g["kp"], g["kd"], g["ki"]);
    let direct = json(&["simulate", "--situation", "S4", "--controller", &pid, "--seed", "100003", "--json"]);
    let mean = json(&[
        "simulate",
        "--situation",
        "S4",
        "--controller",
        &format!("mean-gains:{QFI}"),
        "--seed",
        "100003",
        "--json",
    ]);
    // The gains print in shortest round-trip form, so the PID is the same to the bit.
    assert_eq!(direct["metrics"], mean["metrics"]);
    // A fused controller's gains vary within the run; the baseline's do not.
    assert!(q["metrics"]["gain_sd"]["kp"].as_f64().unwrap() > 0.0);
    // mean-gains of a force replay has no gains to average; a robot cannot run it.
    let o = qfi(&["simulate", "--controller", "mean-gains:replay:nosuch.csv"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn diagnostics_agree_with_the_trace() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let v = json(&[
        "simulate",
        "--situation",
        "S3",
        "--controller",
        QFI,
        "--seed",
        "100011",
        "--json",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let m = &v["metrics"];
    let text = std::fs::read_to_string(&csv).unwrap();
    // The trace's last row repeats the final state: the metrics cover the samples.
    let samples = |c: &[f64]| c[..c.len() - 1].to_vec();
    let mean = |c: Vec<f64>| c.iter().sum::<f64>() / c.len() as f64;
    let fractions = m["no_rule_fraction"].as_array().unwrap();
    assert_eq!(fractions.len(), 2);
    for (i, f) in fractions.iter().enumerate() {
        let from_trace = mean(samples(&csv_column(&text, &format!("no_rule{}", i + 1))));
        assert!((f.as_f64().unwrap() - from_trace).abs() < 1e-12, "FC{}: {f} vs {from_trace}", i + 1);
    }
    let sat = mean(samples(&csv_column(&text, "saturated")));
    assert!((m["saturation_fraction"].as_f64().unwrap() - sat).abs() < 1e-12);
    let u = samples(&csv_column(&text, "u"));
    assert_eq!(sat, u.iter().filter(|x| x.abs() >= 5.0).count() as f64 / u.len() as f64);
    // The applied kp's mean and sd from the trace.
    let kp = samples(&csv_column(&text, "kp"));
    let kp_mean = mean(kp.clone());
    let kp_sd = (kp.iter().map(|x| (x - kp_mean).powi(2)).sum::<f64>() / (kp.len() - 1) as f64).sqrt();
    assert!((m["gain_mean"]["kp"].as_f64().unwrap() - kp_mean).abs() < 1e-9 * kp_mean);
    assert!((m["gain_sd"]["kp"].as_f64().unwrap() - kp_sd).abs() < 1e-7 * kp_sd.max(1e-9));
    let q = m["qubit_bound_fraction"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&q));
    // A fixed PID has no FCs and no gate.
    let p = json(&["simulate", "--controller", "pid:100,10,5", "--json"]);
    assert_eq!(p["metrics"]["no_rule_fraction"], serde_json::json!([]));
    assert!(p["metrics"]["qubit_bound_fraction"].is_null());
}

#[test]
fn report_rows_have_intervals_and_a_reference_comparison() {
    let v = json(&[
        "report",
        "--situations",
        "S1,S3",
        "--seeds",
        "40",
        "--controllers",
        "pid:100,12,5",
        "fc:kb/cartpole/kb1.json",
        "--reference",
        "pid:kb/cartpole/pid-s1.json",
        "--json",
    ]);
    assert_eq!(v["first_seed"], 100001);
    assert_eq!(v["reference"], "pid:kb/cartpole/pid-s1.json");
    let rows = v["rows"].as_array().unwrap();
    // The reference is added as a row of its own, without a comparison.
    assert_eq!(rows.len(), 6);
    for r in rows {
        let f = r["failure_ci95"].as_array().unwrap();
        let (lo, hi) = (f[0].as_f64().unwrap(), f[1].as_f64().unwrap());
        let rate = r["failures"].as_f64().unwrap() / r["seeds"].as_f64().unwrap();
        assert!(lo <= rate && rate <= hi, "{r}");
        if r["failures"] != 40 {
            let c = r["ise_ci95"].as_array().unwrap();
            let m = r["ise_mean"].as_f64().unwrap();
            assert!(c[0].as_f64().unwrap() < m && m < c[1].as_f64().unwrap(), "{r}");
            assert!(r["iae_ci95"][0].as_f64().unwrap() < r["iae_mean"].as_f64().unwrap());
        }
        if r["controller"] == "pid:kb/cartpole/pid-s1.json" {
            assert!(r.get("reference").is_none());
            continue;
        }
        let c = &r["reference"];
        assert_eq!(c["controller"], "pid:kb/cartpole/pid-s1.json");
        assert_eq!(c["failures"]["test"], "fisher_exact");
        let p = c["failures"]["p"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p));
    }
    // In S3 the GA-PID of S1 fails every run and pid:100,12,5 none: significantly better.
    let s3 = rows.iter().find(|r| r["situation"] == "S3" && r["controller"] == "pid:100,12,5").unwrap();
    assert_eq!(s3["failures"], 0);
    assert_eq!(s3["reference"]["failures"]["verdict"], "better");
    // In S1 neither fails; the ISE test decides on the 40 seeds both kept up.
    let s1 = rows.iter().find(|r| r["situation"] == "S1" && r["controller"] == "pid:100,12,5").unwrap();
    assert_eq!(s1["reference"]["failures"]["verdict"], "no_difference");
    assert_eq!(s1["reference"]["ise"]["test"], "mann_whitney");
    assert_eq!(s1["reference"]["ise"]["runs"], 40);
    // The Markdown table says the same.
    let md = stdout(&qfi(&[
        "report",
        "--situations",
        "S3",
        "--seeds",
        "10",
        "--controllers",
        "pid:100,12,5",
        "--reference",
        "pid:kb/cartpole/pid-s1.json",
    ]));
    assert!(md.contains("vs pid:kb/cartpole/pid-s1.json"), "{md}");
    assert!(md.contains("failures: better (p < 0.001)"), "{md}");
    assert!(md.contains("| reference |"), "{md}");
}

#[test]
fn report_warns_when_test_seeds_overlap_design_seeds() {
    let o = qfi(&[
        "report",
        "--situations",
        "S1",
        "--seeds",
        "2",
        "--seed",
        "1",
        "--controllers",
        "pid:kb/cartpole/pid-s1.json",
    ]);
    assert!(o.status.success());
    let e = stderr(&o);
    assert!(e.contains("warning: pid:kb/cartpole/pid-s1.json: its design used seeds [1, 2]"), "{e}");
    // The default seeds are past every design seed.
    let o = qfi(&["report", "--situations", "S1", "--seeds", "2", "--controllers", "pid:kb/cartpole/pid-s1.json", QFI]);
    assert!(o.status.success());
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));

    // A teaching signal keeps its seeds in a CSV comment line (`# noise_seeds: [1, 2]`); a
    // schedule replayed from it is checked too (it was not: only JSON files were read).
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.csv");
    let ts = ts.to_str().unwrap();
    let o = qfi(&[
        "sco",
        "teach",
        "--segments",
        "2",
        "--population",
        "4",
        "--generations",
        "1",
        "--noise-seeds",
        "2",
        "--out",
        ts,
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(ts).unwrap().contains("# noise_seeds: [1, 2]"));
    let spec = format!("schedule:{ts}");
    let o = qfi(&["report", "--situations", "S1", "--seeds", "2", "--seed", "2", "--controllers", &spec]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("warning: {spec}: its design used seeds [2]")), "{}", stderr(&o));
    // A seed list that is not one is said, not taken for none.
    let bad = dir.path().join("pid.json");
    let text = std::fs::read_to_string("kb/cartpole/pid-s1.json").unwrap();
    let broken = text.replacen("\"noise_seeds\": [", "\"noise_seeds\": [\"one\", ", 1);
    assert_ne!(broken, text);
    std::fs::write(&bad, broken).unwrap();
    let spec = format!("pid:{}", bad.display());
    let o = qfi(&["report", "--situations", "S1", "--seeds", "1", "--controllers", &spec]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("cannot tell which seeds its design used") && e.contains("noise_seeds: expected a list"), "{e}");
}

#[test]
fn bad_seeds_criteria_and_situations_are_one_line_and_exit_2() {
    // An output that could be written, so that the refusal is the setting's.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let x = out.to_str().unwrap();
    for args in [
        vec!["report", "--seeds", "18446744073709551615"],
        vec!["report", "--seeds", "0"],
        vec!["report", "--seed", "18446744073709551615", "--seeds", "2"],
        vec!["sco", "pid", "--criterion", "ise+nosuch", "--quiet"],
        vec!["sco", "teach", "--criterion", "entropy", "--out", x, "--quiet"],
        vec!["sco", "pid", "--situations", "S1,S3", "--quiet"],
        vec!["sco", "teach", "--situations", "S1,S2", "--out", x, "--quiet"],
        vec!["report", "--reference", "nosuch:1"],
    ] {
        let o = qfi(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
    }
    let e = stderr(&qfi(&["sco", "pid", "--criterion", "ise+nosuch", "--quiet"]));
    assert!(e.contains("unknown term `nosuch`"), "{e}");
}

#[test]
fn sco_pid_designs_one_pid_on_several_situations() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pid.json");
    let v = json(&[
        "sco",
        "pid",
        "--situations",
        "S1,S2",
        "--criterion",
        "ise+2e-4*entropy_controller",
        "--population",
        "8",
        "--generations",
        "3",
        "--quiet",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let p = &v["provenance"];
    assert_eq!(p["situations"], serde_json::json!(["S1", "S2"]));
    assert_eq!(p["design_seeds"], serde_json::json!([1, 2, 3]));
    assert_eq!(p["max_gains"], serde_json::json!([1000.0, 200.0, 100.0]));
    // Its fitness is the criterion averaged over both situations and the noise seeds.
    let spec = format!("pid:{}", out.display());
    let rows =
        json(&["report", "--situations", "S1,S2", "--seeds", "3", "--seed", "1", "--controllers", &spec, "--json"]);
    let mut total = 0.0;
    for s in ["S1", "S2"] {
        for seed in 1..=3 {
            let m = json(&["simulate", "--situation", s, "--controller", &spec, "--seed", &seed.to_string(), "--json"]);
            total +=
                m["metrics"]["ise"].as_f64().unwrap() + 2e-4 * m["metrics"]["entropy_controller"].as_f64().unwrap();
        }
    }
    assert_eq!(rows["rows"].as_array().unwrap().len(), 2);
    let fitness = p["fitness"].as_f64().unwrap();
    assert!((fitness - total / 6.0).abs() <= 1e-12 * fitness, "{fitness} vs {}", total / 6.0);
}

#[test]
fn gate_config_keeps_its_correlation_unless_the_flag_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("fc.csv");
    std::fs::write(&data, "kp1,kd1,ki1,kp2,kd2,ki2\n1,2,3,4,5,6\n2,3,4,5,6,7\n3,1,2,6,2,1\n").unwrap();
    let cfg = dir.path().join("cfg.json");
    std::fs::write(
        &cfg,
        r#"{"encoding":"direct","correlation":"temporal","dt":0.005,"measurement":"argmax","decoding":"pmax","ranges":[[0,10],[0,10],[0,10]],"q":[10,10,10]}"#,
    )
    .unwrap();
    let trace = |extra: &[&str]| {
        let mut args = vec!["gate", "--input", data.to_str().unwrap(), "--config", cfg.to_str().unwrap(), "--trace"];
        args.extend_from_slice(extra);
        let o = qfi(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let first: serde_json::Value = serde_json::from_str(stdout(&o).lines().next().unwrap()).unwrap();
        first.to_string()
    };
    // Temporal over 2 FCs: 4 qubits per gain; spatial: 2.
    let kept = trace(&[]);
    let spatial = trace(&["--correlation", "spatial"]);
    assert_ne!(kept, spatial);
    let count_qubits = |t: &str| {
        let v: serde_json::Value = serde_json::from_str(t).unwrap();
        fn find(v: &serde_json::Value) -> Option<usize> {
            match v {
                serde_json::Value::Object(m) => {
                    m.get("qubits").and_then(|q| q.as_array()).map(|a| a.len()).or_else(|| m.values().find_map(find))
                }
                serde_json::Value::Array(a) => a.iter().find_map(find),
                _ => None,
            }
        }
        find(&v).unwrap()
    };
    assert_eq!(count_qubits(&kept), 4, "{kept}");
    assert_eq!(count_qubits(&spatial), 2, "{spatial}");
}

#[test]
fn the_arm_has_the_same_baselines_intervals_and_diagnostics() {
    let arm = |c: &str| {
        json(&[
            "simulate",
            "--plant",
            "manipulator",
            "--situation",
            "control-noise",
            "--controller",
            c,
            "--seed",
            "3",
            "--json",
        ])
    };
    // mean-gains of a fixed per-joint PID is that PID.
    let (a, b) = (arm("pid:kb/manipulator/arm-pid.json"), arm("mean-gains:pid:kb/manipulator/arm-pid.json"));
    assert_eq!(a["metrics"], b["metrics"]);
    assert_eq!(a["metrics"]["gain_mean"].as_array().unwrap().len(), 7);
    // Seven FCs: one no-rule fraction each; QFC's gates have qubits.
    let q = arm("qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json");
    assert_eq!(q["metrics"]["no_rule_fraction"].as_array().unwrap().len(), 7);
    assert!(q["metrics"]["qubit_bound_fraction"].as_f64().is_some());
    assert!(q["metrics"]["gain_sd"][0]["kp"].as_f64().unwrap() > 0.0);
    let v = json(&[
        "report",
        "--plant",
        "manipulator",
        "--situations",
        "control-noise",
        "--seeds",
        "6",
        "--controllers",
        "fc:kb/manipulator/arm-fc.json",
        "--reference",
        "pid:kb/manipulator/arm-pid.json",
        "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    let fc = &rows[0];
    assert_eq!(fc["no_rule_fraction_mean"].as_array().unwrap().len(), 7);
    let c = fc["position_error_m_ci95"].as_array().unwrap();
    let m = fc["position_error_m_mean"].as_f64().unwrap();
    assert!(c[0].as_f64().unwrap() < m && m < c[1].as_f64().unwrap());
    assert_eq!(fc["reference"]["failures"]["test"], "fisher_exact");
    assert_eq!(fc["reference"]["position_error_m"]["test"], "mann_whitney");
    assert_eq!(fc["reference"]["position_error_m"]["runs"], 6);
    assert!(rows[1].get("reference").is_none());
}

/// The default controllers name `kb/…` paths; outside the repository the built-in copies of
/// the shipped files serve them, and the results are the same.
#[test]
fn the_shipped_kbs_are_found_outside_the_repository() {
    let dir = tempfile::tempdir().unwrap();
    let run = |cwd: &std::path::Path| qfi_in(cwd, &["report", "--situations", "S3", "--seeds", "2", "--json"]);
    let (outside, inside) = (run(dir.path()), run(std::path::Path::new(env!("CARGO_MANIFEST_DIR"))));
    assert!(outside.status.success(), "{}", stderr(&outside));
    assert_eq!(stdout(&outside), stdout(&inside));
    // A file on disk wins over the built-in copy.
    std::fs::create_dir_all(dir.path().join("kb/cartpole")).unwrap();
    std::fs::write(dir.path().join("kb/cartpole/pid-s1.json"), r#"{"kp": 1, "kd": 2, "ki": 3}"#).unwrap();
    let o = qfi_in(dir.path(), &["simulate", "--controller", "pid:kb/cartpole/pid-s1.json", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["metrics"]["gain_mean"], serde_json::json!({"kp": 1.0, "kd": 2.0, "ki": 3.0}));
    // Not shipped, not on disk: the usual one-line error.
    let o = qfi_in(dir.path(), &["simulate", "--controller", "fc:kb/cartpole/nosuch.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("kb/cartpole/nosuch.json: cannot read"), "{}", stderr(&o));
}
