//! Sharded reports: `report … --shard K/N --out PART.json` and `report merge`, which prints
//! exactly what the unsharded report prints.

use std::path::{Path, PathBuf};

use super::common;

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(args: &[&str]) -> String {
    let o = common::qfi(args);
    assert!(o.status.success(), "{args:?}: {}", common::stderr(&o));
    common::stdout(&o)
}

/// A failure of exit code 2 with one `qfi: …` line containing `what`.
fn refused(args: &[&str], what: &str) {
    let o = common::qfi(args);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.starts_with("qfi: ") && err.trim_end().lines().count() == 1 && err.contains(what), "{args:?}: {err}");
}

/// A part's text with its digest recomputed as qfi computes it (FNV-1a 64 of its JSON without
/// the `digest` field): what a forger who knows the format can do.
fn redigest(text: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    v["digest"] = qfi::hash::json_digest_without(&v, "digest").into();
    v.to_string()
}

/// Issue #35 item 5: `report merge` printed whatever a part said — an ISE of 0.5, NaN, inf or
/// −1, a saturation fraction of 5, a no-rule fraction of 7, `failed` without a failure kind, an
/// FC run claiming three FCs, a PID's metrics in the FC's cell — and a forged controller
/// `replay:/etc/shadow` made it read and print that file's first line. A part now carries a
/// digest over its contents, every run is checked against what a run of its controller can be,
/// and the merge opens only the files the shards read, checked against their digests first.
#[test]
fn a_merge_refuses_forged_parts_and_reads_no_file_the_shards_did_not() {
    let d = dir("shard-forged");
    let part = d.join("p.json");
    ok(&[
        "report",
        "--situations",
        "S1",
        "--controllers",
        "pid:40,10,1",
        "fc:kb/cartpole/kb1.json",
        "--seeds",
        "2",
        "--shard",
        "0/1",
        "--out",
        part.to_str().unwrap(),
        "--quiet",
    ]);
    let text = std::fs::read_to_string(&part).unwrap();
    let good = ok(&["report", "merge", part.to_str().unwrap()]);
    assert!(good.contains("fc:kb/cartpole/kb1.json"), "{good}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let runs: Vec<String> = v["runs"].as_array().unwrap().iter().map(|r| r.as_str().unwrap().to_string()).collect();
    assert_eq!(runs.len(), 4, "two controllers × two seeds");
    // Jobs 0, 1: the PID; 2, 3: the FC. A run's words: the job, ise iae ise_dθ iae_dθ max final
    // effort S_plant S_u, failed, failure kind, t_end, settled, NaN commands, saturation, …
    let forged = |job: usize, edit: &dyn Fn(&mut Vec<String>)| {
        let mut v = v.clone();
        let mut words: Vec<String> = runs[job].split(' ').map(str::to_string).collect();
        edit(&mut words);
        v["runs"][job] = serde_json::Value::String(words.join(" "));
        let f = d.join(format!("forged-{job}.json"));
        std::fs::write(&f, redigest(&v.to_string())).unwrap();
        f.to_str().unwrap().to_string()
    };
    // Edited without a new digest: a plausible ISE of 0.5.
    let mut plausible = v.clone();
    let mut w: Vec<String> = runs[0].split(' ').map(str::to_string).collect();
    w[1] = "0.5".into();
    plausible["runs"][0] = serde_json::Value::String(w.join(" "));
    let f = d.join("plausible.json");
    std::fs::write(&f, plausible.to_string()).unwrap();
    refused(&["report", "merge", f.to_str().unwrap()], "do not match its digest");
    // Re-digested, each impossible record is refused.
    for (value, why) in [("NaN", "ise NaN"), ("inf", "ise inf"), ("-1.0", "ise -1.0")] {
        let f = forged(0, &|w| w[1] = value.into());
        refused(&["report", "merge", &f], why);
    }
    refused(&["report", "merge", &forged(0, &|w| w[15] = "5.0".into())], "saturation_fraction 5.0");
    let failed_without_kind = |w: &mut Vec<String>| {
        w[10] = "1".into();
        w[11] = "0".into();
    };
    refused(&["report", "merge", &forged(1, &failed_without_kind)], "failure flag without its kind");
    let no_rule = |w: &mut Vec<String>| {
        let n = w.len();
        w[n - 5] = "7.0".into();
    };
    refused(&["report", "merge", &forged(2, &no_rule)], "no_rule_fraction 7.0");
    let three_fcs = |w: &mut Vec<String>| {
        let n = w.len();
        let f = w[n - 5].clone();
        w.splice(n - 6..n - 4, ["3".to_string(), f.clone(), f.clone(), f]);
    };
    refused(&["report", "merge", &forged(3, &three_fcs)], "3 no-rule fractions for a controller of 1 FCs");
    let pid_in_fc_cell = |w: &mut Vec<String>| {
        let pid: Vec<String> = runs[0].split(' ').map(str::to_string).collect();
        w.splice(1.., pid[1..].iter().cloned());
    };
    refused(&["report", "merge", &forged(2, &pid_in_fc_cell)], "0 no-rule fractions for a controller of 1 FCs");

    // A controller the shards never ran, naming a secret file: refused, and nothing of it shown.
    let secret = d.join("secret.csv");
    std::fs::write(&secret, "TOPSECRET,LINE\n1,2\n").unwrap();
    let mut spy = v.clone();
    spy["work"]["controllers"][1] = serde_json::Value::String(format!("replay:{}", secret.display()));
    let f = d.join("spy.json");
    std::fs::write(&f, redigest(&spy.to_string())).unwrap();
    let o = common::qfi(&["report", "merge", f.to_str().unwrap()]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("not a file the shards read"), "{err}");
    assert!(!err.contains("TOPSECRET"), "{err}");
    // Listing the file too does not help: its digest is not the one the part claims.
    let files = spy["files"].as_array_mut().unwrap();
    files.push(serde_json::json!({"path": secret, "bytes": 20, "digest": "0123456789abcdef"}));
    std::fs::write(&f, redigest(&spy.to_string())).unwrap();
    let o = common::qfi(&["report", "merge", f.to_str().unwrap()]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("changed since the shards ran"), "{err}");
    assert!(!err.contains("TOPSECRET"), "{err}");
}

#[test]
fn merged_shards_print_exactly_the_unsharded_report() {
    let d = dir("shard-report");
    // Two situations (S3 swept over its delay), three controllers, a reference: the statistics
    // and the tests of every row are in what is compared.
    let work: Vec<String> = [
        "report",
        "--situations",
        "S1,S3",
        "--sweep",
        "delay=0.02:0.04:0.02",
        "--controllers",
        "pid:kb/cartpole/pid-s1.json",
        "fc:kb/cartpole/kb1.json",
        "mean-gains:fc:kb/cartpole/kb1.json",
        "--reference",
        "pid:kb/cartpole/pid-s1s2.json",
        "--seeds",
        "25",
    ]
    .map(String::from)
    .to_vec();
    let with =
        |extra: &[&str]| -> Vec<String> { work.iter().cloned().chain(extra.iter().map(|s| s.to_string())).collect() };
    let run = |extra: &[&str]| -> String { ok(&with(extra).iter().map(String::as_str).collect::<Vec<_>>()) };
    let (md, json) = (run(&[]), run(&["--json"]));
    assert!(md.contains("| 0.04 | S3 |") && json.contains(r#""reference":"#), "{md}");
    for n in [1usize, 2, 3, 7] {
        let mut parts = Vec::new();
        for k in 0..n {
            let p = d.join(format!("n{n}-k{k}.json"));
            let _ = run(&["--shard", &format!("{k}/{n}"), "--out", p.to_str().unwrap()]);
            parts.push(p.to_str().unwrap().to_string());
        }
        // In any order.
        parts.reverse();
        let merge = |extra: &[&str]| -> String {
            let args: Vec<&str> = ["report", "merge"]
                .into_iter()
                .chain(parts.iter().map(String::as_str))
                .chain(extra.iter().copied())
                .collect();
            ok(&args)
        };
        assert_eq!(merge(&[]), md, "N = {n}");
        assert_eq!(merge(&["--json"]), json, "N = {n}");
        let out = d.join(format!("merged{n}.md"));
        assert_eq!(merge(&["--out", out.to_str().unwrap()]), "");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), md);
    }
    // A rerun of one shard replaces its part with the same bytes.
    let p = d.join("n3-k1.json");
    let before = std::fs::read(&p).unwrap();
    let _ = run(&["--shard", "1/3", "--out", p.to_str().unwrap()]);
    assert_eq!(std::fs::read(&p).unwrap(), before);
    assert_eq!(
        std::fs::read_dir(&d)
            .unwrap()
            .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().contains(".tmp"))
            .count(),
        0
    );

    let part = |n: usize, k: usize| d.join(format!("n{n}-k{k}.json")).to_str().unwrap().to_string();
    let (p30, p31, p32) = (part(3, 0), part(3, 1), part(3, 2));
    refused(&["report", "merge", &p30, &p32], "shard 1/3 is missing");
    refused(&["report", "merge", &p30, &p31, &p31, &p32], "shard 1/3 is given twice");
    refused(&["report", "merge", &p30, &p31, &part(2, 1)], "a part of another run");
    // The same flags with other seeds: another report.
    let other = d.join("other.json");
    let mut args = with(&["--shard", "0/3", "--out", other.to_str().unwrap()]);
    let at = args.iter().position(|a| a == "25").unwrap();
    args[at] = "26".into();
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    refused(&["report", "merge", other.to_str().unwrap(), &p31, &p32], "a part of another run");
    // A damaged part: one line, exit 2.
    let broken = d.join("broken.json");
    let text = std::fs::read_to_string(&p31).unwrap();
    let damaged = text.replacen(r#""runs":[""#, r#""runs":["x"#, 1);
    std::fs::write(&broken, &damaged).unwrap();
    refused(&["report", "merge", &p30, broken.to_str().unwrap(), &p32], "do not match its digest");
    std::fs::write(&broken, redigest(&damaged)).unwrap();
    refused(&["report", "merge", &p30, broken.to_str().unwrap(), &p32], "runs[0]");
    std::fs::write(&broken, &text[..text.len() / 2]).unwrap();
    refused(&["report", "merge", &p30, broken.to_str().unwrap(), &p32], "invalid JSON");
    refused(&["report", "merge", &p30, "kb/cartpole/kb1.json", &p32], "format");

    refused(&with(&["--shard", "0/3"]).iter().map(String::as_str).collect::<Vec<_>>(), "needs --out");
    // More runs than one process holds (and a merge could join): refused before any run.
    refused(
        &["report", "--situations", "S1,S2", "--controllers", "pid:1,2,3", "--seeds", "6000000"],
        "more than 10000000 runs",
    );
    for bad in ["3/3", "1", "a/b", "0/0"] {
        refused(&with(&["--shard", bad, "--out", "x.json"]).iter().map(String::as_str).collect::<Vec<_>>(), "--shard");
    }
    refused(
        &with(&["--shard", "0/2", "--out", "x.json", "--figure", "f.svg"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        "--figure",
    );
}

#[test]
fn a_merge_refuses_parts_whose_files_changed_since() {
    let d = dir("shard-changed");
    let kb = d.join("pid.json");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/cartpole/pid-s1.json"), &kb).unwrap();
    let c = format!("pid:{}", kb.display());
    let part = |k: usize| d.join(format!("p{k}.json")).to_str().unwrap().to_string();
    for k in 0..2 {
        ok(&[
            "report",
            "--situations",
            "S1",
            "--controllers",
            &c,
            "--seeds",
            "10",
            "--shard",
            &format!("{k}/2"),
            "--out",
            &part(k),
        ]);
    }
    let before = ok(&["report", "merge", &part(0), &part(1)]);
    assert!(before.contains("S1"));
    let text = std::fs::read_to_string(&kb).unwrap();
    let changed = text.replacen("\"kp\": ", "\"kp\": 1", 1);
    assert_ne!(changed, text);
    std::fs::write(&kb, changed).unwrap();
    refused(&["report", "merge", &part(0), &part(1)], "changed since the shards ran");
}

#[test]
fn a_robustness_map_merges_to_the_unsharded_map_and_draws_it() {
    let d = dir("shard-map");
    let work = [
        "map",
        "--situation",
        "S3",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
        "--controller",
        "fc:kb/cartpole/kb2.json",
        "--x",
        "delay=0:0.03:0.015",
        "--y",
        "sensor_noise=0:0.02:0.01",
        "--seeds",
        "12",
    ];
    let md = ok(&work);
    let json = ok(&[&work[..], &["--json"]].concat());
    assert!(
        md.contains("## fc:kb/cartpole/kb2.json") && md.contains("| sensor_noise \\ delay | 0 | 0.015 | 0.03 |"),
        "{md}"
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["cells"].as_array().unwrap().len(), 3 * 3 * 2);
    // `--controller A B` (DESIGN §3.1's `--controller SPEC…`) is the flag given twice.
    let mut listed: Vec<&str> = work.to_vec();
    listed.remove(listed.iter().rposition(|w| *w == "--controller").unwrap());
    assert_eq!(ok(&listed), md);
    // The cell at S3's delay (0.03) and noise 0.01 equals the report of S3 with that noise.
    let cell = v["cells"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["controller"] == "fc:kb/cartpole/kb2.json" && c["x"] == 0.03 && c["y"] == 0.01)
        .unwrap()
        .clone();
    let s3 = ok(&[
        "report",
        "--situations",
        "S3",
        "--set",
        "sensor_noise=0.01",
        "--controllers",
        "fc:kb/cartpole/kb2.json",
        "--seeds",
        "12",
        "--json",
    ]);
    let s3: serde_json::Value = serde_json::from_str(&s3).unwrap();
    assert_eq!(cell["failures"], s3["rows"][0]["failures"]);
    assert_eq!(cell["ise_mean"], s3["rows"][0]["ise_mean"]);
    for n in [1usize, 3] {
        let parts: Vec<String> = (0..n)
            .map(|k| {
                let p = d.join(format!("m{n}-{k}.json"));
                ok(&[&work[..], &["--shard", &format!("{k}/{n}"), "--out", p.to_str().unwrap()]].concat());
                p.to_str().unwrap().to_string()
            })
            .collect();
        let merge = |extra: &[&str]| -> String {
            ok(&["map", "merge"]
                .into_iter()
                .chain(parts.iter().map(String::as_str))
                .chain(extra.iter().copied())
                .collect::<Vec<_>>())
        };
        assert_eq!(merge(&[]), md, "N = {n}");
        let png = d.join(format!("map{n}.png"));
        assert_eq!(merge(&["--json", "--plot", png.to_str().unwrap()]), json, "N = {n}");
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    }
    let svg = d.join("map.svg");
    ok(&[&work[..], &["--plot", svg.to_str().unwrap(), "--metric", "ise", "--quiet"]].concat());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("S3") && text.contains("S1, S2") && text.contains("mean ISE"),
        "marks and scale in the figure"
    );
    let p0 = d.join("m3-0.json").to_str().unwrap().to_string();
    let p1 = d.join("m3-1.json").to_str().unwrap().to_string();
    refused(&["map", "merge", &p0, &p1], "shard 2/3 is missing");
    refused(&["report", "merge", &p0], "format");
    refused(&[&work[..], &["--metric", "speed"]].concat(), "--metric");
    refused(&["map", "--situation", "S3", "--controller", "pid:1,2,3", "--x", "delay=0:0.01:0.01"], "--y");
    refused(
        &["map", "--situation", "S3", "--controller", "pid:1,2,3", "--x", "delay=0:0.01:0.01", "--y", "delay=0:1:1"],
        "same field",
    );
    refused(
        &[
            "map",
            "--situation",
            "S3",
            "--controller",
            "pid:1,2,3",
            "--x",
            "delay=0:1:0.001",
            "--y",
            "plant.m=0.1:0.2:0.0001",
        ],
        "cells",
    );
    refused(
        &["map", "--situation", "S3", "--controller", "pid:1,2,3", "--x", "nonsense=0:1:1", "--y", "delay=0:0.01:0.01"],
        "--x",
    );
}

/// The manipulator gets every flag the cart-pole has (issue #33): a sharded report with a
/// sweep, `--set`, `--chain` and a reference merges to exactly the unsharded one; so does a
/// map, whose cells are the compared metric of the plant (the positioning error).
#[test]
fn the_manipulator_shards_sweeps_and_maps_like_the_cartpole() {
    let d = dir("shard-manipulator");
    let link = r#"{"length": 0.5, "mass": 0.8, "friction": 0.5, "torque_max": 500}"#;
    let chain = d.join("chain.json");
    std::fs::write(&chain, format!(r#"{{"links": [{}]}}"#, [link; 7].join(", "))).unwrap();
    let chain = chain.to_str().unwrap();
    let work: Vec<&str> = vec![
        "report",
        "--plant",
        "manipulator",
        "--chain",
        chain,
        "--situations",
        "nominal,control-noise",
        "--set",
        "duration=1",
        "--sweep",
        "control_noise=0:60:30",
        "--controllers",
        "pid:kb/manipulator/arm-pid.json",
        "qfi:kb/manipulator/arm-fc.json@kb/manipulator/arm-qfi.json",
        "--reference",
        "pid:kb/manipulator/arm-pid.json",
        "--seeds",
        "4",
        "--seed",
        "500001",
        "--quiet",
    ];
    let (md, json) = (ok(&work), ok(&[&work[..], &["--json"]].concat()));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let rows = v["rows"].as_array().unwrap();
    // 2 situations × 3 noise levels × 2 controllers, each with its swept value.
    assert_eq!(rows.len(), 12, "{md}");
    assert_eq!(rows[2]["sweep"], serde_json::json!(["control_noise", 30.0]));
    let error = |i: usize| rows[i]["position_error_m_mean"].as_f64().unwrap();
    assert_ne!(error(0), error(2), "the swept noise changes the runs");
    assert!(rows[1]["reference"]["failures"].is_object() && rows[0].get("reference").is_none());
    assert!(md.contains("| 60 | control-noise |"), "{md}");
    let parts: Vec<String> = (0..3)
        .map(|k| {
            let p = d.join(format!("arm-{k}.json"));
            let _ = ok(&[&work[..], &["--shard", &format!("{k}/3"), "--out", p.to_str().unwrap()]].concat());
            p.to_str().unwrap().to_string()
        })
        .collect();
    let merge = |extra: &[&str]| -> String {
        ok(&["report", "merge"]
            .into_iter()
            .chain(parts.iter().map(String::as_str))
            .chain(extra.iter().copied())
            .collect::<Vec<_>>())
    };
    assert_eq!(merge(&[]), md);
    assert_eq!(merge(&["--json"]), json);
    // The chain is part of what the parts record: a changed chain file is noticed.
    std::fs::write(chain, format!(r#"{{"links": [{}]}}"#, vec![link.replace("0.8", "0.9"); 7].join(", "))).unwrap();
    let args: Vec<&str> = ["report", "merge"].into_iter().chain(parts.iter().map(String::as_str)).collect();
    refused(&args, "changed since the shards ran");

    let map: Vec<&str> = vec![
        "map",
        "--plant",
        "manipulator",
        "--situation",
        "nominal",
        "--set",
        "duration=1",
        "--controller",
        "pid:kb/manipulator/arm-pid.json",
        "--x",
        "control_noise=0:60:60",
        "--y",
        "measurement_noise=0:0.05:0.05",
        "--seeds",
        "3",
        "--json",
        "--quiet",
    ];
    let whole = ok(&map);
    let m: serde_json::Value = serde_json::from_str(&whole).unwrap();
    let cells = m["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    assert!(cells.iter().all(|c| c["position_error_m_mean"].as_f64().is_some_and(|e| e > 0.0)), "{whole}");
    let parts: Vec<String> = (0..2)
        .map(|k| {
            let p = d.join(format!("map-{k}.json"));
            let _ = ok(&[&map[..], &["--shard", &format!("{k}/2"), "--out", p.to_str().unwrap()]].concat());
            p.to_str().unwrap().to_string()
        })
        .collect();
    let svg = d.join("arm-map.svg");
    let merged = ok(&[
        "map",
        "merge",
        &parts[0],
        &parts[1],
        "--json",
        "--metric",
        "position_error_m",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(merged, whole);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("mean position error (m)"));
    refused(&[&map[..], &["--metric", "ise"]].concat(), "expected failure or position_error_m");
    // What the arm cannot do is refused by its scenario, in one line.
    refused(
        &[
            "simulate",
            "--plant",
            "manipulator",
            "--controller",
            "pid:kb/manipulator/arm-pid.json",
            "--integrator",
            "rk45",
        ],
        "--integrator: the manipulator runs with the rk4 integrator only",
    );
    refused(
        &["simulate", "--plant", "manipulator", "--controller", "pid:1,1,1", "--set", "target_q.8=1"],
        "unknown key `target_q.8` (known here: target_q.1, target_q.2",
    );
}

/// The record checks of a merge accept every run qfi makes: each kind of controller (PID, FC,
/// QFI, mean gains, force replay, gain schedule) on each plant, sharded and merged.
#[test]
fn a_merge_accepts_the_runs_of_every_kind_of_controller_on_every_plant() {
    let d = dir("shard-every-kind");
    let ts = d.join("ts.csv");
    common::short_teaching_signal(&ts);
    let replay = d.join("replay.csv");
    std::fs::write(&replay, "t,u\n0,0.5\n0.5,-0.5\n1,0\n").unwrap();
    let (schedule, replay) = (format!("schedule:{}", ts.display()), format!("replay:{}", replay.display()));
    let cartpole: Vec<&str> = qfi::sim::PlantName::CartPole
        .report_controllers()
        .iter()
        .copied()
        .chain([schedule.as_str(), replay.as_str()])
        .collect();
    let arm: Vec<&str> = qfi::sim::PlantName::Manipulator.report_controllers().to_vec();
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        ("cartpole", cartpole, "duration=1"),
        ("wip", vec!["pid:40,10,1", "mean-gains:pid:40,10,1"], "duration=1"),
        ("pendulum", vec!["pid:20,2,1", "mean-gains:pid:20,2,1"], "duration=1"),
        ("manipulator", arm, "duration=0.5"),
    ];
    for (plant, controllers, set) in cases {
        let part = d.join(format!("{plant}.json"));
        let mut args = vec!["report", "--plant", plant, "--seeds", "1", "--set", set, "--controllers"];
        args.extend(&controllers);
        args.extend(["--shard", "0/1", "--out", part.to_str().unwrap(), "--quiet"]);
        ok(&args);
        let merged = ok(&["report", "merge", part.to_str().unwrap()]);
        assert!(merged.contains(controllers[0]), "{plant}: {merged}");
    }
}

/// #35 "Smaller": `--seed 100001` given was "another run" than the same default left implicit,
/// and a part claiming 10¹⁸ shares printed "999998 of 10^18 shares not given".
#[test]
fn the_defaults_given_or_not_are_one_run_and_share_counts_are_bounded() {
    let d = dir("shard-defaults");
    let part = |k: usize| d.join(format!("p{k}.json")).to_str().unwrap().to_string();
    let base = ["report", "--situations", "S1", "--controllers", "pid:40,10,1", "--set", "duration=0.5", "--quiet"];
    let mut a: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    a.extend(["--seed", "100001", "--seeds", "200", "--shard", "0/2", "--out", &part(0)].map(String::from));
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let mut b: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    b.extend(["--shard", "1/2", "--out", &part(1)].map(String::from));
    ok(&b.iter().map(String::as_str).collect::<Vec<_>>());
    let merged = ok(&["report", "merge", &part(0), &part(1)]);
    assert!(merged.contains("200 seeds per cell (seeds 100001–100200)"), "{merged}");

    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(part(0)).unwrap()).unwrap();
    v["shards"] = serde_json::json!(1_000_000_000_000_000_000u64);
    let forged = d.join("forged.json");
    std::fs::write(&forged, redigest(&v.to_string())).unwrap();
    refused(
        &["report", "merge", forged.to_str().unwrap()],
        "shards 1000000000000000000: expected a share count 1..=1000000",
    );
}
