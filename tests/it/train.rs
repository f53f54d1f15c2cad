//! The SCO chain: rule rating, BP, the engine it writes, and the command.

use qfi::sco::teach::TeachingSignal;
use qfi::sco::train::{Data, Grid, backprop, engine_error, keep_rules, to_engine};
use std::process::Command;

use crate::common;

use common::qfi;

/// A TS whose samples sit in known cells of a 3×3×3 grid on [-1, 1]³.
fn hand_ts() -> TeachingSignal {
    let mut rows = Vec::new();
    // Many samples at the centre, a few at one corner, one at another.
    for k in 0..100 {
        let t = k as f64 * 0.005;
        rows.push([t, 0.0, 0.0, 0.0, 10.0, 1.0, 0.1]);
    }
    for k in 0..10 {
        rows.push([k as f64, 1.0, 1.0, 1.0, 20.0, 2.0, 0.2]);
    }
    rows.push([99.0, -1.0, -1.0, -1.0, 30.0, 3.0, 0.3]);
    TeachingSignal { rows, meta: vec![] }
}

#[test]
fn rule_rating_drops_exactly_the_rules_under_the_threshold() {
    let data = Data::new(&hand_ts()).unwrap();
    let g = Grid::uniform(&data, [3, 3, 3]);
    let rating = g.rating(&data);
    // Each sample sits on a vertex: it fires one cell with weight 1.
    let centre = (3 + 1) * 3 + 1;
    let corner = 26;
    let origin = 0;
    assert_eq!(rating[centre], 100.0);
    assert_eq!(rating[corner], 10.0);
    assert_eq!(rating[origin], 1.0);
    assert_eq!(rating.iter().filter(|&&r| r > 0.0).count(), 3);
    let kept = |tl: f64| -> Vec<usize> {
        keep_rules(&rating, tl).iter().enumerate().filter(|(_, k)| **k).map(|(c, _)| c).collect()
    };
    assert_eq!(kept(0.0), vec![origin, centre, corner]);
    assert_eq!(kept(0.01), vec![origin, centre, corner]);
    assert_eq!(kept(0.011), vec![centre, corner]);
    assert_eq!(kept(0.1), vec![centre, corner]);
    assert_eq!(kept(0.1001), vec![centre]);
}

#[test]
fn bp_lowers_the_approximation_error_and_the_engine_agrees() {
    // y = 5 + 3e − 2de + ie² sampled on a lattice: not exactly representable by the grid.
    let mut rows = Vec::new();
    for a in 0..21 {
        for b in 0..21 {
            for c in 0..5 {
                let (e, de, ie) = (-1.0 + a as f64 * 0.1, -1.0 + b as f64 * 0.1, -1.0 + c as f64 * 0.5);
                rows.push([0.0, e, de, ie, 5.0 + 3.0 * e - 2.0 * de + ie * ie, 1.0 + e * de, 2.0 - ie]);
            }
        }
    }
    let data = Data::new(&TeachingSignal { rows, meta: vec![] }).unwrap();
    let mut g = Grid::uniform(&data, [4, 4, 3]);
    let before = g.error(&data);
    let cells: Vec<usize> = (0..g.cells()).collect();
    let history = backprop(&mut g, &cells, &data, 200);
    let after = g.error(&data);
    assert!(after < 0.2 * before, "BP: {before} → {after}");
    eprintln!("BP: {before} → {after}; history {:?}", history.iter().step_by(20).collect::<Vec<_>>());
    // Adam may wobble, but it ends at (within 1 % of) the lowest error it reached.
    let lowest = history.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(after <= 1.01 * lowest, "BP ended at {after}, having reached {lowest}");
    // The engine written from the grid computes what the grid predicts.
    let engine = to_engine(&g, "t");
    assert!(engine.evaluator().uses_grid());
    let e = engine_error(&engine, &data);
    assert!((e - after).abs() < 1e-6, "engine {e} vs grid {after}");
}

#[test]
fn sco_train_builds_a_kb_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    // A small teaching signal from a short GA.
    let ts = dir.path().join("ts.csv");
    common::short_teaching_signal(&ts);
    let kb = dir.path().join("kb.json");
    // A short chain on it; `extra` flags added.
    let train = |ts: &std::path::Path, out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "sco",
            "train",
            "--ts",
            ts.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--stage-generations",
            "2,2,2",
            "--population",
            "8",
            "--bp-epochs",
            "5",
            "--quiet",
        ];
        args.extend_from_slice(extra);
        qfi(&args)
    };
    let o = train(&ts, &kb, &["--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["kept_rules"].as_u64().unwrap() >= 1);
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&kb).unwrap()).unwrap();
    assert_eq!(doc["format"], "qfi-kb");
    let p = &doc["provenance"];
    assert!(p["teaching_signal"]["hash_fnv1a64"].as_str().unwrap().len() == 16);
    assert_eq!(p["seed"], 1);
    assert!(p["chain"]["history"]["ga1"].as_array().unwrap().len() == 3);
    // The same seed again gives the same bytes (no time or host in the file; the KB is named
    // after its file, so the same name in another directory).
    std::fs::create_dir(dir.path().join("again")).unwrap();
    let again = dir.path().join("again").join("kb.json");
    let o = train(&ts, &again, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(&kb).unwrap() == std::fs::read(&again).unwrap(), "the same train gave other bytes");
    // With a checkpoint, the same command resumes (here: from finished stages) to the same KB.
    let ck = dir.path().join("ck");
    let kb_a = dir.path().join("a.json");
    let kb_b = dir.path().join("b.json");
    let checkpointed =
        |ts: &std::path::Path, out: &std::path::Path| train(ts, out, &["--checkpoint", ck.to_str().unwrap()]);
    for out in [&kb_a, &kb_b] {
        let o = checkpointed(&ts, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // (The engine is named after its file.)
    let unnamed = |mut e: serde_json::Value| {
        e.as_object_mut().unwrap().remove("name");
        e
    };
    let engine = |p: &std::path::Path| {
        unnamed(
            serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(p).unwrap()).unwrap()["engine"].clone(),
        )
    };
    assert!(engine(&kb_a) == engine(&kb_b), "resuming changed the KB");
    assert!(engine(&kb_a) == unnamed(doc["engine"].clone()), "checkpointing changed the KB");
    for stage in ["ga1", "ga2", "ga3"] {
        assert!(ck.join(format!("{stage}.json")).exists(), "no {stage} checkpoint");
    }
    // Mamdani and Tsukamoto KBs from the same TS.
    for (model, kind) in [("mamdani", "Mamdani"), ("tsukamoto", "Tsukamoto")] {
        let out = dir.path().join(format!("{model}.json"));
        let o = qfi(&[
            "sco",
            "train",
            "--ts",
            ts.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--model",
            model,
            "--stage-generations",
            "1,1,1",
            "--population",
            "4",
            "--max-rows",
            "300",
            "--quiet",
        ]);
        assert!(o.status.success(), "{model}: {}", String::from_utf8_lossy(&o.stderr));
        let o = qfi(&["kb", "show", out.to_str().unwrap(), "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["engine_type"], kind);
        let o = qfi(&[
            "simulate",
            "--situation",
            "S1",
            "--controller",
            &format!("fc:{}", out.display()),
            "--duration",
            "1",
            "--json",
        ]);
        assert!(o.status.success(), "{model}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // The KB is a controller.
    let o = qfi(&[
        "simulate",
        "--situation",
        "S1",
        "--controller",
        &format!("fc:{}", kb.display()),
        "--duration",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // #15: the checkpoint of another teaching signal with the same rows and ranges (here the
    // same rows in the opposite order) was reused, exit 0; it is refused.
    let text = std::fs::read_to_string(&ts).unwrap();
    let (head, rows): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| l.starts_with('#') || l.starts_with('t'));
    let reversed = dir.path().join("reversed.csv");
    let body: Vec<&str> = rows.into_iter().rev().collect();
    std::fs::write(&reversed, format!("{}\n{}\n", head.join("\n"), body.join("\n"))).unwrap();
    let again = dir.path().join("again.json");
    let o = checkpointed(&reversed, &again);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("checkpoint of another problem"), "{err}");
    assert!(!again.exists());
    // Bad teaching signals and settings: one line, exit 2, no KB written.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,e,de,ie,kp,kd\n0,0,0,0,1,2\n").unwrap();
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, "t,e,de,ie,kp,kd,ki\n0,0,0,0,1,2,3\n0.005,0,nan,0,1,2,3\n").unwrap();
    let short = dir.path().join("short.csv");
    std::fs::write(&short, "t,e,de,ie,kp,kd,ki\n0,0,0,0,1,2,3\n").unwrap();
    let foreign = dir.path().join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("ga1.json"), "{\"format\": \"something else\"}").unwrap();
    let out = dir.path().join("never.json");
    for args in [
        vec!["--ts", bad.to_str().unwrap()],
        vec!["--ts", nan.to_str().unwrap()],
        vec!["--ts", short.to_str().unwrap()],
        vec!["--ts", ts.to_str().unwrap(), "--checkpoint", foreign.to_str().unwrap()],
        vec!["--ts", ts.to_str().unwrap(), "--max-mfs", "12"],
        vec!["--ts", ts.to_str().unwrap(), "--threshold", "1.5"],
        vec!["--ts", ts.to_str().unwrap(), "--model", "larsen"],
        vec!["--ts", ts.to_str().unwrap(), "--refine", "vibes"],
    ] {
        let mut full = vec!["sco", "train", "--out", out.to_str().unwrap(), "--quiet"];
        full.extend(args);
        let o = qfi(&full);
        assert_eq!(o.status.code(), Some(2), "{full:?}");
        assert_eq!(String::from_utf8_lossy(&o.stderr).lines().count(), 1);
        assert!(!out.exists());
    }
}

#[test]
fn an_interrupted_train_exits_1_and_leaves_only_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.csv");
    common::short_teaching_signal(&ts);
    let kb = dir.path().join("kb.json");
    let ck = dir.path().join("ck");
    // Far more generations than can run before the interrupt.
    let mut child = Command::new(env!("CARGO_BIN_EXE_qfi"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["sco", "train", "--stage-generations", "100000,10,10", "--population", "6", "--quiet", "--ts"])
        .arg(&ts)
        .arg("--out")
        .arg(&kb)
        .arg("--checkpoint")
        .arg(&ck)
        .spawn()
        .unwrap();
    // Wait until GA1 has checkpointed at least one generation, then Ctrl-C.
    let checkpoint = ck.join("ga1.json");
    let start = std::time::Instant::now();
    while !checkpoint.exists() && start.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(checkpoint.exists(), "no checkpoint appeared");
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1), "an interrupted train exits 1");
    assert!(!kb.exists(), "an interrupted train wrote a KB");
    let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&checkpoint).unwrap()).unwrap();
    assert!(saved["state"]["generation"].as_u64().unwrap() >= 1);
}

/// A TS whose gains are at least 5 everywhere but jump to 100 on a narrow band of e: the
/// least-squares consequents of a coarse triangular grid overshoot it and go below zero beside
/// the band (the hat functions' mass matrix has alternating signs).
fn spike_ts() -> TeachingSignal {
    let mut rows = Vec::new();
    for a in 0..401 {
        let e = -1.0 + a as f64 * 0.005;
        for b in 0..3 {
            let de = -1.0 + b as f64;
            let k = if (e - 0.1).abs() < 0.06 { 100.0 } else { 5.0 };
            rows.push([0.0, e, de, 0.0, k, 0.5 * k, 0.2 * k]);
        }
    }
    TeachingSignal { rows, meta: vec![] }
}

#[test]
fn bp_keeps_every_consequent_within_the_gain_bounds() {
    let data = Data::new(&spike_ts()).unwrap();
    assert_eq!(data.gain_bounds, [(0.0, 100.0), (0.0, 50.0), (0.0, 20.0)]);
    let mut g = Grid::uniform(&data, [7, 2, 2]);
    // The mean consequents are within the TS's range (5 … 100): nothing but BP can reach 0.
    assert!(g.z.iter().all(|z| z[0] >= 5.0 - 1e-9));
    let cells: Vec<usize> = (0..g.cells()).collect();
    backprop(&mut g, &cells, &data, 400);
    for z in &g.z {
        for (j, &(lo, hi)) in data.gain_bounds.iter().enumerate() {
            assert!(z[j] >= lo && z[j] <= hi, "consequent {j} = {} outside [{lo}, {hi}]", z[j]);
        }
    }
    // The bound was active: unconstrained, BP takes these consequents below zero.
    assert!(g.z.iter().any(|z| z[0] == 0.0), "{:?}", g.z.iter().map(|z| z[0]).collect::<Vec<_>>());
    // And the engine written from it outputs no gain outside the bounds anywhere.
    let reach = qfi::fuzzy::reach::sample(&to_engine(&g, "t"), 33);
    for (j, r) in reach.ranges.iter().enumerate() {
        let (lo, hi) = r.unwrap();
        assert!(lo >= 0.0 && hi <= data.gain_bounds[j].1, "output {j} attains [{lo}, {hi}]");
    }
    // A stated maximum replaces the TS's.
    let capped = Data::new(&spike_ts()).unwrap().with_gain_max([60.0, 50.0, 20.0]);
    let mut g = Grid::uniform(&capped, [7, 2, 2]);
    backprop(&mut g, &cells, &capped, 400);
    assert!(g.z.iter().all(|z| (0.0..=60.0).contains(&z[0])));
}

#[test]
fn sco_train_keeps_every_gain_in_zero_to_its_stated_maximum() {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("spike.csv");
    let mut csv = "t,e,de,ie,kp,kd,ki\n".to_string();
    for r in spike_ts().rows {
        csv += &(r.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",") + "\n");
    }
    std::fs::write(&ts, csv).unwrap();
    for (extra, max) in [(vec![], [100.0, 50.0, 20.0]), (vec!["--gain-max", "80,50,20"], [80.0, 50.0, 20.0])] {
        let kb = dir.path().join("kb.json");
        let mut args = vec!["sco", "train", "--signal", ts.to_str().unwrap(), "--complete", "--margin", "0.25"];
        args.extend(["--stage-generations", "5,5,5", "--population", "8", "--out", kb.to_str().unwrap()]);
        args.extend(&extra);
        let o = qfi(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = qfi(&["kb", "show", kb.to_str().unwrap(), "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for (j, out) in v["outputs"].as_array().unwrap().iter().enumerate() {
            let (lo, hi) = (out["attained"][0].as_f64().unwrap(), out["attained"][1].as_f64().unwrap());
            assert!(lo >= 0.0 && hi <= max[j] + 1e-9, "{extra:?}: output {j} attains [{lo}, {hi}]");
        }
        let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&kb).unwrap()).unwrap();
        assert_eq!(doc["provenance"]["settings"].get("gain_max").is_some(), !extra.is_empty());
    }
    // The bounds a signal records (`sco teach` writes the bounds its GA searched) are the
    // default; a malformed line is refused.
    for (line, ok) in [("# max_gains: 60,50,20\n", true), ("# max_gains: 60,50\n", false)] {
        let recorded = dir.path().join("recorded.csv");
        std::fs::write(&recorded, format!("{line}{}", std::fs::read_to_string(&ts).unwrap())).unwrap();
        let kb = dir.path().join("rec.json");
        let args = ["sco", "train", "--signal", recorded.to_str().unwrap(), "--stage-generations", "5,5,5"];
        let o = qfi(&[&args[..], &["--population", "8", "--out", kb.to_str().unwrap()]].concat());
        assert_eq!(o.status.success(), ok, "{line}: {}", String::from_utf8_lossy(&o.stderr));
        if ok {
            let o = qfi(&["kb", "show", kb.to_str().unwrap(), "--json"]);
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let kp = &v["outputs"][0]["attained"];
            assert!(kp[0].as_f64().unwrap() >= 0.0 && kp[1].as_f64().unwrap() <= 60.0 + 1e-9, "{kp}");
        } else {
            assert_eq!(o.status.code(), Some(2));
            assert!(String::from_utf8_lossy(&o.stderr).contains("max_gains"));
        }
    }
    for bad in ["1,2", "0,1,1", "5,nan,1"] {
        let kb = dir.path().join("bad.json");
        let o =
            qfi(&["sco", "train", "--signal", ts.to_str().unwrap(), "--gain-max", bad, "--out", kb.to_str().unwrap()]);
        common::assert_refused(&o, "--gain-max");
        assert!(!kb.exists());
    }
}
