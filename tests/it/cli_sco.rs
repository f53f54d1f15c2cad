//! `qfi sco pid` from the command line.

use crate::common;

use common::qfi;

#[test]
fn sco_pid_writes_a_gains_file_with_provenance_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pid.json");
    let ck = dir.path().join("ck");
    let args = |gens: &str| {
        vec![
            "sco".to_string(),
            "pid".into(),
            "--situation".into(),
            "S1".into(),
            "--criterion".into(),
            "ise+0.001*control_effort".into(),
            "--noise-seeds".into(),
            "1".into(),
            "--population".into(),
            "8".into(),
            "--generations".into(),
            gens.into(),
            "--checkpoint".into(),
            ck.display().to_string(),
            "--quiet".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    let run = |gens: &str| {
        let a = args(gens);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        qfi(&a)
    };
    let o = run("2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["format"], "qfi-gains");
    for k in ["kp", "kd", "ki"] {
        assert!(doc[k].as_f64().unwrap() >= 0.0);
    }
    let p = &doc["provenance"];
    assert_eq!(p["situation"], "S1");
    assert_eq!(p["seed"], 1);
    assert_eq!(p["generations"], 2);
    assert_eq!(p["history"].as_array().unwrap().len(), 3);
    // Resuming from the checkpoint continues the same run for more generations.
    let o = run("4");
    assert!(o.status.success());
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["provenance"]["generations"], 4);
    assert_eq!(doc["provenance"]["evaluations"], 8 + 4 * 6);
    // The written gains drive a simulation.
    let o = qfi(&["simulate", "--situation", "S1", "--controller", &format!("pid:{}", out.display()), "--json"]);
    assert!(o.status.success());
}

#[test]
fn sco_pid_refuses_bad_input_and_test_situations() {
    for (args, expected) in [
        (vec!["--situation", "S3"], "test-only (contingency) situation"),
        (vec!["--criterion", "ise+speed"], "unknown term `speed`"),
        (vec!["--max-gains", "1,2"], "--max-gains"),
        (vec!["--population", "1"], "population"),
        (vec!["--noise-seeds", "0"], "--noise-seeds"),
    ] {
        let mut full = vec!["sco", "pid", "--quiet", "--generations", "1"];
        full.extend(args);
        let o = qfi(&full);
        assert_eq!(o.status.code(), Some(2), "{full:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(expected), "expected `{expected}` in `{err}`");
    }
}

#[test]
fn sco_qfi_writes_a_gate_config_the_qfi_controller_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("qfi.json");
    let o = qfi(&[
        "sco",
        "qfi",
        "--kbs",
        "kb/cartpole/kb1.json,kb/cartpole/kb2.json",
        "--situations",
        "S1",
        "--noise-seeds",
        "1",
        "--population",
        "6",
        "--generations",
        "1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.with_extension("provenance.json").exists());
    let spec = format!("qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@{}", out.display());
    let o = qfi(&["simulate", "--situation", "S1", "--controller", &spec, "--duration", "1", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let both = "kb/cartpole/kb1.json,kb/cartpole/kb2.json";
    for (args, expected) in [
        (vec!["--kbs", both, "--situations", "S3"], "test-only"),
        (vec!["--kbs", both, "--correlation", "timely"], "unknown correlation"),
        (vec!["--kbs", "kb/cartpole/kb1.json"], "at least 2"),
    ] {
        let mut full = vec!["sco", "qfi", "--quiet", "--generations", "1"];
        full.extend(args);
        let o = qfi(&full);
        assert_eq!(o.status.code(), Some(2), "{full:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expected), "expected `{expected}` in `{err}`");
    }
}

/// A role is one of `nominal`, `design`, `contingency`: a file saying `Contingency` (or any
/// other spelling) was once taken for a design situation and slipped past the design-only
/// guard; it is refused when read.
#[test]
fn a_situation_role_outside_the_three_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let s3 = qfi(&["situation", "show", "S3", "--json"]);
    assert!(s3.status.success());
    let text = String::from_utf8_lossy(&s3.stdout).replace("\"contingency\"", "\"Contingency\"");
    let path = dir.path().join("s3-renamed.json");
    std::fs::write(&path, text).unwrap();
    let o = qfi(&["sco", "pid", "--quiet", "--generations", "1", "--situation", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("Contingency") && err.contains("contingency"), "{err}");
}

/// A robust criterion (issue #34): `sco pid --criterion 'worst(ise)'` judges a candidate by its
/// worst noise seed, `cvar(A, ise)` by the mean of its worst fraction A; what `simulate` makes of
/// the gains found on those seeds says the same.
#[test]
fn a_tail_criterion_scores_the_worst_runs_of_a_design() {
    let dir = tempfile::tempdir().unwrap();
    let ise_on = |gains: &str, seed: &str| -> f64 {
        let o =
            qfi(&["simulate", "--situation", "S1", "--controller", &format!("pid:{gains}"), "--seed", seed, "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["metrics"]["failed"], false);
        v["metrics"]["ise"].as_f64().unwrap()
    };
    for (criterion, expect) in [("worst(ise)", 1usize), ("cvar(0.5, ise)", 2), ("ise", 4)] {
        let out = dir.path().join("pid.json");
        let o = qfi(&[
            "sco",
            "pid",
            "--situation",
            "S1",
            "--criterion",
            criterion,
            "--noise-seeds",
            "4",
            "--population",
            "6",
            "--generations",
            "2",
            "--quiet",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["provenance"]["criterion"], criterion);
        let mut ise: Vec<f64> = ["1", "2", "3", "4"].iter().map(|s| ise_on(out.to_str().unwrap(), s)).collect();
        ise.sort_by(|a, b| b.total_cmp(a));
        // The mean of the `expect` worst of the four seeds, summed in the order the tail takes them.
        let want = ise[..expect].iter().sum::<f64>() / expect as f64;
        let got = v["provenance"]["fitness"].as_f64().unwrap();
        if expect == 4 {
            assert!((got - want).abs() <= 1e-12 * want, "{criterion}: {got} vs {want}");
        } else {
            assert_eq!(got, want, "{criterion}");
        }
    }
    let o = qfi(&["sco", "pid", "--criterion", "cvar(2, ise)", "--quiet", "--generations", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cvar(A, EXPR) with A in (0, 1]"));
}

/// Design variants (issue #34): a design may judge its candidates on its situations' own
/// plant parameters moved within a declared band of at most ±10 % (every test family goes
/// further), recorded in the provenance; a variant past the band is refused in one line.
#[test]
fn design_variants_keep_a_plant_parameter_within_its_band() {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.csv").to_str().unwrap().to_string();
    let o = qfi(&[
        "sco",
        "pid",
        "--variants",
        "plant.m=0.095,0.105",
        "--variant-band",
        "0.05",
        "--population",
        "4",
        "--generations",
        "1",
        "--noise-seeds",
        "1",
        "--quiet",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["provenance"]["variants"], serde_json::json!(["plant.m=0.095,0.105"]));
    assert_eq!(v["provenance"]["variant_band"], 0.05);
    // Without variants the provenance says nothing of them (the shipped files' bytes).
    let o = qfi(&["sco", "pid", "--population", "4", "--generations", "1", "--noise-seeds", "1", "--quiet", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["provenance"].get("variants").is_none());
    for (args, expected) in [
        (
            vec!["sco", "pid", "--variants", "plant.m=0.106", "--variant-band", "0.05"],
            "6.0 % from the design situation's 0.1",
        ),
        (
            vec!["sco", "qfi", "--kbs", "kb/cartpole/kb1.json,kb/cartpole/kb2.json", "--variants", "plant.l=0.6"],
            "at most ±10 %",
        ),
        (vec!["sco", "teach", "--variants", "plant.k=0.5", "--out", &ts], "at most ±10 %"),
        (vec!["sco", "pid", "--variant-band", "0.2"], "--variant-band: expected 0..=0.1"),
        (vec!["sco", "pid", "--variants", "ts=0.005,0.01"], "keep the sample period"),
    ] {
        let o = qfi(&[&args[..], &["--quiet", "--generations", "1", "--population", "4"]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(expected), "expected `{expected}` in {err}");
    }
}

/// The fused gains' low-pass (issue #34, qfi's extension): `sco qfi --gain-filters` lets the GA
/// choose its time constant among the listed ones on the design situations, records the list in
/// the provenance, and the written config's `gain_filter_s` is one of them; `simulate` with it
/// scores exactly the GA's fitness. Without the flag the config has no such field (the paper's
/// gate); a time constant out of [0, 10] s is refused.
#[test]
fn sco_qfi_chooses_the_fused_gains_low_pass_among_the_listed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("q.json");
    let both = "kb/cartpole/kb1.json,kb/cartpole/kb2.json";
    let common = ["sco", "qfi", "--kbs", both, "--situations", "S1", "--noise-seeds", "1", "--criterion", "ise"];
    let mut args = common.to_vec();
    args.extend(["--set", "duration=2", "--gain-filters", "0.05,0.2", "--population", "6", "--generations", "2"]);
    args.extend(["--quiet", "--json", "--out", out.to_str().unwrap()]);
    let o = qfi(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let tau = config["gain_filter_s"].as_f64().unwrap();
    assert!(tau == 0.05 || tau == 0.2, "{tau}");
    let prov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("provenance.json")).unwrap()).unwrap();
    assert_eq!(prov["gain_filters_s"], serde_json::json!([0.05, 0.2]));
    let spec = format!("qfi:{both}@{}", out.display());
    let o =
        qfi(&["simulate", "--situation", "S1", "--controller", &spec, "--set", "duration=2", "--seed", "1", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ise = run["metrics"]["ise"].as_f64().unwrap();
    let fitness = printed["fitness"].as_f64().unwrap();
    assert!((ise - fitness).abs() <= 1e-12 * fitness.abs().max(1e-12), "simulate {ise} vs GA {fitness}");
    // Without the flag: no field, no provenance entry.
    let plain = dir.path().join("p.json");
    let mut args = common.to_vec();
    args.extend(["--set", "duration=1", "--population", "4", "--generations", "1", "--quiet", "--out"]);
    args.push(plain.to_str().unwrap());
    assert!(qfi(&args).status.success());
    let text = std::fs::read_to_string(&plain).unwrap();
    assert!(!text.contains("gain_filter_s"), "{text}");
    let prov = std::fs::read_to_string(plain.with_extension("provenance.json")).unwrap();
    assert!(!prov.contains("gain_filters_s"), "{prov}");
    for bad in ["-0.1", "11", "nan"] {
        let flag = format!("--gain-filters={bad}");
        let mut args = common.to_vec();
        args.extend([flag.as_str(), "--generations", "1", "--quiet"]);
        super::common::assert_refused(&qfi(&args), "--gain-filters");
    }
}
