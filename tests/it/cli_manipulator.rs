//! `--plant manipulator`: situations, the per-joint PID loop and its criteria.

use crate::common;

use common::{qfi, stderr, stdout};
use serde_json::Value;

fn one_link(dir: &std::path::Path, control_noise: f64, extra: &str) -> String {
    let path = dir.join(format!("one-link-{control_noise}{}.json", extra.len()));
    let text = format!(
        r#"{{"name": "one-link", "role": "nominal", "arm": {{"links": [{{"length": 1, "mass": 1, "torque_max": 100}}]}},
            "init_q": [-1.5707963267948966]{extra}, "target_q": [-1.0], "control_noise": {control_noise},
            "measurement_noise": 0, "duration": 5, "dt": 0.001, "ts": 0.005, "derivative_filter": 0.05}}"#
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
    assert_eq!(a["metrics"], b["metrics"]);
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
    assert!(text.starts_with("t,q1,u1,e1,de1,ie1,kp1,kd1,ki1\n"), "{}", &text[..40]);
    assert_eq!(text.lines().count(), 1 + 1000 + 1);
}

#[test]
fn bad_manipulator_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = one_link(dir.path(), 0.0, ", \"oops\": 1");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--situation".into(), bad], "unknown field `oops`"),
        (vec!["--situation".into(), "S1".into()], "unknown situation `S1` (expected the manipulator's nominal"),
        (
            vec!["--controller".into(), "fc:kb/cartpole/kb1.json".into()],
            "format: expected \"qfi-arm-fc\", found \"qfi-kb\"",
        ),
        (
            vec!["--controller".into(), "replay:x.csv".into()],
            "fc:ARM-FC.json, qfi:ARM-FC.json@ARM-QFI.json or mean-gains:SPEC",
        ),
        (
            vec![
                "--controller".into(),
                "fc:kb/manipulator/arm-fc.json".into(),
                "--situation".into(),
                one_link(dir.path(), 0.0, ""),
            ],
            "7 joints for a chain of 1",
        ),
        (vec!["--controller".into(), "qfi:kb/manipulator/arm-fc.json".into()], "expected qfi:ARM-FC.json@ARM-QFI.json"),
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

/// A small chain (`links` links of 1 m and 1 kg) as a design situation.
fn small_chain(dir: &std::path::Path, links: usize, role: &str) -> String {
    let path = dir.join(format!("chain-{links}-{role}.json"));
    let link = r#"{"length": 1, "mass": 1, "friction": 0.5, "torque_max": 200}"#;
    let list = vec![link; links].join(", ");
    let zeros = vec!["0.0"; links - 1].join(", ");
    let targets = vec!["0.2"; links - 1].join(", ");
    let sep = if links > 1 { ", " } else { "" };
    let text = format!(
        r#"{{"name": "chain{links}", "role": "{role}", "arm": {{"links": [{list}]}},
            "init_q": [-1.5707963267948966{sep}{zeros}], "target_q": [-1.2{sep}{targets}], "control_noise": 0,
            "measurement_noise": 0, "duration": 1.5, "dt": 0.001, "ts": 0.001, "derivative_filter": 0.005}}"#
    );
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn sco_arm_builds_every_file_and_they_drive_the_arm() {
    let dir = tempfile::tempdir().unwrap();
    let s = small_chain(dir.path(), 3, "nominal");
    let design = |out: &std::path::Path| {
        let out = out.to_str().unwrap().to_string();
        let args = [
            "sco",
            "arm",
            "--situation",
            &s,
            "--out",
            &out,
            "--generations",
            "3,2,2",
            "--population",
            "8",
            "--stage-generations",
            "2,2,2",
            "--segments",
            "2",
            "--json",
        ];
        run(&args)
    };
    let out = dir.path().join("design");
    let v = design(&out);
    assert_eq!(v["seed"], 1);
    assert_eq!(v["joints"].as_array().unwrap().len(), 3);
    // The teaching GA starts from the GA-PID, so its schedule is at least as good.
    assert!(v["fitness"]["teach"].as_f64().unwrap() <= v["fitness"]["pid"].as_f64().unwrap());
    for f in ["arm-pid.json", "arm-fc.json", "arm-qfi.json", "ts/joint1.csv", "ts/joint3.csv"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let ts = std::fs::read_to_string(out.join("ts/joint2.csv")).unwrap();
    assert!(ts.contains("# joint: 2") && ts.contains("\nt,e,de,ie,kp,kd,ki\n"), "{}", &ts[..300]);
    // Three links: each fuses itself and the next two, wrapping.
    let q: Value = serde_json::from_str(&std::fs::read_to_string(out.join("arm-qfi.json")).unwrap()).unwrap();
    assert_eq!(q["format"], "qfi-arm-qfi");
    assert_eq!(q["neighbours"], 3);
    assert_eq!(q["links"].as_array().unwrap().len(), 3);
    // Every file drives the arm, and the fitness recorded for the GA-PID and the QFI stage is the
    // default criterion recomputed from a run of the written file: the files hold the best genomes.
    let file = |f: &str| out.join(f).display().to_string();
    let criterion = |m: &Value| {
        m["joint_ise"].as_f64().unwrap()
            + m["position_error_m"].as_f64().unwrap()
            + 0.1 * m["settling_time_s"].as_f64().unwrap()
            + 1e-7 * m["control_effort"].as_f64().unwrap()
    };
    for (spec, stage) in [
        (format!("pid:{}", file("arm-pid.json")), Some("pid")),
        (format!("fc:{}", file("arm-fc.json")), None),
        (format!("qfi:{}@{}", file("arm-fc.json"), file("arm-qfi.json")), Some("qfi")),
    ] {
        let r = run(&["simulate", "--plant", "manipulator", "--situation", &s, "--controller", &spec, "--json"]);
        let m = &r["metrics"];
        assert_eq!(m["failed"], false, "{spec}: {r}");
        if let Some(stage) = stage {
            let (got, want) = (criterion(m), v["fitness"][stage].as_f64().unwrap());
            assert!((got - want).abs() < 1e-9 * want.max(1.0), "{stage}: {got} vs recorded {want}");
        }
    }
    // Same command, same files.
    let again = dir.path().join("again");
    design(&again);
    for f in ["arm-pid.json", "arm-fc.json", "arm-qfi.json", "ts/joint1.csv"] {
        let a = std::fs::read_to_string(out.join(f)).unwrap();
        let b = std::fs::read_to_string(again.join(f)).unwrap();
        assert_eq!(a.replace(out.to_str().unwrap(), ""), b.replace(again.to_str().unwrap(), ""), "{f}");
    }
}

#[test]
fn sco_arm_refuses_test_situations_and_bad_flags() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = dir.path().join("o");
    let o = o.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--situation", "control-noise"], "a test-only (contingency) situation; design steps may not see it"),
        (vec!["--criterion", "ise"], "unknown term `ise`"),
        (vec!["--max-gains", "1,2"], "--max-gains: expected three positive numbers"),
        (vec!["--generations", "1,2"], "--generations: expected three numbers"),
        (vec!["--segments", "0"], "--segments: expected 1..="),
    ];
    for (extra, want) in cases {
        let mut args = vec!["sco", "arm", "--out", o];
        args.extend(extra);
        let r = qfi(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = stderr(&r);
        assert!(err.contains(want) && err.trim().lines().count() == 1, "{err}");
    }
    assert!(!out.join("arm-pid.json").exists());
}

#[test]
fn bad_arm_controller_files_are_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let fc = std::fs::read_to_string("kb/manipulator/arm-fc.json").unwrap();
    let qfi_text = std::fs::read_to_string("kb/manipulator/arm-qfi.json").unwrap();
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let v: Value = serde_json::from_str(&fc).unwrap();
    let mut six = v.clone();
    six["joints"].as_array_mut().unwrap().pop();
    let six = write("six.json", six.to_string());
    let mut broken = v.clone();
    broken["joints"][3]["engine"]["inputs"] = Value::String("x".into());
    let broken = write("broken.json", broken.to_string());
    let version = write("v2.json", fc.replacen("\"version\": 1", "\"version\": 2", 1));
    let q: Value = serde_json::from_str(&qfi_text).unwrap();
    let mut nb = q.clone();
    nb["neighbours"] = 9.into();
    let nb = write("nb.json", nb.to_string());
    let mut dt = q.clone();
    dt["links"][2]["dt"] = (-1.0).into();
    let dt = write("dt.json", dt.to_string());
    let good_fc = "kb/manipulator/arm-fc.json";
    let cases = [
        (format!("fc:{six}"), "6 joints for a chain of 7".to_string()),
        (format!("fc:{broken}"), format!("{broken}: joints[3]: ")),
        (format!("fc:{version}"), "version: this qfi reads version 1, found 2".to_string()),
        (format!("qfi:{good_fc}@{nb}"), "found 7 links and 9 neighbours".to_string()),
        (format!("qfi:{good_fc}@{dt}"), "links[2]: dt: expected a non-negative number".to_string()),
        ("pid:missing.json".to_string(), "missing.json".to_string()),
    ];
    for (spec, want) in cases {
        let o = qfi(&["simulate", "--plant", "manipulator", "--controller", &spec]);
        assert_eq!(o.status.code(), Some(2), "{spec}");
        let err = stderr(&o);
        assert!(err.contains(&want) && err.trim().lines().count() == 1, "{spec}: {err}");
    }
}

#[test]
fn the_shipped_controllers_reach_the_target_on_nominal() {
    // What `qfi sco arm` built on the nominal situation, run there (the design situation):
    // every controller lifts the 7 m arm (its end effector starts 8.8 m from the target) and
    // ends within 25 cm of it.
    for spec in [
        "pid:kb/manipulator/arm-pid.json",
        "fc:kb/manipulator/arm-fc.json",
        "qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json",
    ] {
        let v = run(&["simulate", "--plant", "manipulator", "--controller", spec, "--json"]);
        let m = &v["metrics"];
        assert_eq!(m["failed"], false, "{spec}");
        assert!(m["position_error_m"].as_f64().unwrap() < 0.25, "{spec}: {m}");
    }
}

#[test]
fn the_manipulator_report_has_every_cell_and_a_figure() {
    let dir = tempfile::tempdir().unwrap();
    let fig = dir.path().join("arm.png");
    let v = run(&["report", "--plant", "manipulator", "--seeds", "2", "--json", "--figure", fig.to_str().unwrap()]);
    assert_eq!(v["seeds"], 2);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 9);
    for r in rows {
        assert_eq!(r["seeds"], 2);
        assert!(r["position_error_m_mean"].as_f64().is_some() || r["failures"] == 2, "{r}");
        // A report holds results: no wall-clock time, so the same seeds give the same bytes.
        assert!(r.get("control_us_per_iteration").is_none(), "{r}");
    }
    let sits: Vec<&str> = rows.iter().map(|r| r["situation"].as_str().unwrap()).collect();
    assert_eq!(&sits[..4], ["nominal", "nominal", "nominal", "control-noise"]);
    let png = std::fs::read(&fig).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // Markdown names the criteria.
    let o = qfi(&["report", "--plant", "manipulator", "--seeds", "1", "--situations", "nominal"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = stdout(&o);
    assert!(md.contains("position error (m)") && !md.contains("µs") && md.lines().count() > 4, "{md}");
    let again = qfi(&["report", "--plant", "manipulator", "--seeds", "1", "--situations", "nominal"]);
    assert_eq!(stdout(&again), md, "the same seeds give the same bytes");
}

#[test]
fn a_chain_file_replaces_the_arm_and_bad_ones_are_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let link = |m: f64| format!(r#"{{"length": 0.5, "mass": {m}, "friction": 0.5, "torque_max": 500}}"#);
    let light = write("light.json", &format!(r#"{{"links": [{}]}}"#, vec![link(0.5); 7].join(", ")));
    let base =
        run(&["simulate", "--plant", "manipulator", "--controller", "pid:kb/manipulator/arm-pid.json", "--json"]);
    let v = run(&[
        "simulate",
        "--plant",
        "manipulator",
        "--chain",
        &light,
        "--controller",
        "pid:kb/manipulator/arm-pid.json",
        "--json",
    ]);
    assert_eq!(v["metrics"]["failed"], false);
    assert_ne!(v["metrics"]["joint_ise"], base["metrics"]["joint_ise"]);
    let cases = [
        (
            write("len.json", &format!(r#"{{"links": [{}]}}"#, link(1.0).replace("0.5,", "-1,"))),
            "links[0].length: expected a positive number",
        ),
        (
            write("mass.json", &format!(r#"{{"links": [{}]}}"#, vec![link(0.0); 7].join(", "))),
            "links[0].mass: expected a positive number",
        ),
        (
            write("three.json", &format!(r#"{{"links": [{}]}}"#, vec![link(1.0); 3].join(", "))),
            "3 links, but situation nominal poses 7 joints",
        ),
        (write("none.json", r#"{"links": []}"#), "links: expected 1 to 32 links, found 0"),
        (
            write("limit.json", &format!(r#"{{"links": [{}]}}"#, vec![link(1.0).replace("500", "0"); 7].join(", "))),
            "links[0].torque_max: expected a positive number",
        ),
    ];
    for (path, want) in cases {
        for cmd in [
            vec!["simulate", "--controller", "pid:1,1,1"],
            vec!["report", "--seeds", "1"],
            vec!["sco", "arm", "--out", "x"],
        ] {
            let mut args = cmd.clone();
            args.extend(["--plant", "manipulator", "--chain", &path]);
            if cmd[0] == "sco" {
                args.retain(|a| *a != "--plant" && *a != "manipulator");
            }
            let o = qfi(&args);
            assert_eq!(o.status.code(), Some(2), "{args:?}");
            let err = stderr(&o);
            assert!(err.contains(want) && err.contains(&path) && err.trim().lines().count() == 1, "{args:?}: {err}");
        }
    }
    let o = qfi(&["simulate", "--chain", &light, "--controller", "pid:1,1,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--chain: only for --plant manipulator"));
}

#[test]
fn the_mean_gains_baseline_is_the_time_mean_of_qfcs_fused_gains_on_nominal() {
    // kb/manipulator/arm-qfc-mean-gains.json must be what scripts/arm-mean-gains.py makes of a
    // nominal QFC run (the README's baseline that separates fusion from gain level).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("qfc.csv");
    let spec = "qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json";
    let o = qfi(&["simulate", "--plant", "manipulator", "--controller", spec, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let shipped: Value =
        serde_json::from_str(&std::fs::read_to_string("kb/manipulator/arm-qfc-mean-gains.json").unwrap()).unwrap();
    let joints = shipped["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 7);
    for (i, j) in joints.iter().enumerate() {
        for g in ["kp", "kd", "ki"] {
            let c = head.iter().position(|h| *h == format!("{g}{}", i + 1)).unwrap();
            let mean = rows.iter().map(|r| r[c]).sum::<f64>() / rows.len() as f64;
            let got = j[g].as_f64().unwrap();
            assert!((got - mean).abs() <= 1e-9 * mean.abs().max(1.0), "joint {} {g}: {got} vs {mean}", i + 1);
        }
    }
}

/// `sco pid` serves every plant (issue #33): on the manipulator it tunes one PID per joint
/// against the manipulator's own criterion (its compared metric by default), writes the
/// per-joint gains file, and `simulate` runs what it wrote.
#[test]
fn sco_pid_tunes_one_pid_per_joint_of_the_manipulator() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pid.json");
    let out = out.to_str().unwrap();
    let args = [
        "sco",
        "pid",
        "--plant",
        "manipulator",
        "--situation",
        "nominal",
        "--set",
        "duration=0.5",
        "--max-gains",
        "2000,2000,1000",
        "--population",
        "4",
        "--generations",
        "1",
        "--noise-seeds",
        "1",
        "--quiet",
        "--out",
        out,
        "--json",
    ];
    let v = run(&args);
    assert_eq!(v["format"], "qfi-arm-gains");
    assert_eq!(v["joints"].as_array().unwrap().len(), 7);
    assert_eq!(v["provenance"]["criterion"], "position_error_m");
    assert_eq!(v["provenance"]["design_seeds"], serde_json::json!([1]));
    let written: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    assert_eq!(written, v);
    let spec = format!("pid:{out}");
    let m = run(&["simulate", "--plant", "manipulator", "--controller", &spec, "--set", "duration=0.5", "--json"]);
    assert_eq!(m["metrics"]["position_error_m"].as_f64().unwrap(), v["provenance"]["fitness"].as_f64().unwrap());
    let o = qfi(&["sco", "pid", "--plant", "manipulator", "--criterion", "ise", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown term `ise`") && stderr(&o).contains("position_error_m"), "{}", stderr(&o));
}

#[test]
fn sco_teach_refuses_a_plant_of_several_joints_in_one_line() {
    let o = qfi(&["sco", "teach", "--plant", "manipulator", "--out", "never.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("its 7 joints have a teaching signal each") && e.trim().lines().count() == 1, "{e}");
    assert!(!std::path::Path::new("never.csv").exists());
}

/// `sco qfi` serves every plant (issue #33): on the manipulator it chooses the gates' settings
/// over the shipped FCs (one `qfi-arm-fc` file) against the manipulator's criterion, writes a
/// settings file `qfi:FC@FILE` reads, its provenance inside, and `simulate` with what it wrote
/// scores what the GA said.
#[test]
fn sco_qfi_chooses_the_manipulators_gate_settings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("arm-qfi.json");
    let out = out.to_str().unwrap();
    let fc = "kb/manipulator/arm-fc.json";
    let mut args = vec!["sco", "qfi", "--plant", "manipulator", "--kbs", fc, "--set", "duration=0.5"];
    args.extend(["--population", "4", "--generations", "1", "--noise-seeds", "1", "--quiet", "--out", out, "--json"]);
    let v = run(&args);
    assert_eq!(v["config"]["links"].as_array().unwrap().len(), 7);
    let written: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    assert_eq!(written["format"], "qfi-arm-qfi");
    assert_eq!(written["links"], v["config"]["links"]);
    let p = &written["provenance"];
    assert_eq!(p["criterion"], "position_error_m");
    assert_eq!(p["situations"], serde_json::json!(["nominal"]));
    assert_eq!(p["design_seeds"], serde_json::json!([1]));
    assert_eq!(p["fitness"], v["fitness"]);
    let spec = format!("qfi:{fc}@{out}");
    let m = run(&["simulate", "--plant", "manipulator", "--controller", &spec, "--set", "duration=0.5", "--json"]);
    assert_eq!(m["metrics"]["failed"], false);
    assert_eq!(m["metrics"]["position_error_m"].as_f64().unwrap(), v["fitness"].as_f64().unwrap());
    // The FCs of a chain are one file.
    let o = qfi(&["sco", "qfi", "--plant", "manipulator", "--kbs", &format!("{fc},{fc}"), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("2 FC files for a chain of 7 joints"), "{}", stderr(&o));
}
