//! Situation families (issue #34): a declared distribution over situation fields draws the same
//! test situations from the same seed, refuses what the plant does not have before it runs, and a
//! report over a family summarises every controller across it — sharded as any report.

use super::common::{qfi, stderr, stdout};

fn ok(args: &[&str]) -> String {
    let o = qfi(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stdout(&o)
}

fn family(dir: &std::path::Path, name: &str, seed: u64, draws: serde_json::Value) -> String {
    let doc = serde_json::json!({"format": "qfi-family", "version": 1, "name": name, "plant": "cartpole",
        "base": "S1", "seed": seed, "draws": draws});
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, doc.to_string()).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn a_family_draws_the_same_situations_from_the_same_seed() {
    let wide = "kb/families/cartpole-wide.json";
    let five = ok(&["situation", "family", wide, "--count", "5", "--json"]);
    assert_eq!(ok(&["situation", "family", wide, "--count", "5", "--json"]), five);
    let drawn: Vec<serde_json::Value> = serde_json::from_str(&five).unwrap();
    // The first five of a larger draw are these five.
    let ten: Vec<serde_json::Value> =
        serde_json::from_str(&ok(&["situation", "family", wide, "--count", "10", "--json"])).unwrap();
    assert_eq!(ten[..5], drawn[..]);
    for (k, s) in drawn.iter().enumerate() {
        assert_eq!(s["name"], format!("cartpole-wide#{}", k + 1));
        assert_eq!(s["role"], "contingency");
        assert!(s["description"].as_str().unwrap().contains("seed 20261220"), "{s}");
    }
    // The situations differ from one another and from the base in the fields drawn.
    let l: Vec<f64> = ten.iter().map(|s| s["plant"]["l"].as_f64().unwrap()).collect();
    assert!(l.iter().all(|&x| (0.6 * 0.54 - 1e-9..=1.8 * 0.54 + 1e-9).contains(&x)), "{l:?}");
    assert!(l.windows(2).all(|w| w[0] != w[1]), "{l:?}");
    // Delays are whole samples of each situation's own sample period.
    for s in &ten {
        let (delay, ts) = (s["delay"].as_f64().unwrap(), s["ts"].as_f64().unwrap());
        assert!(((delay / ts) - (delay / ts).round()).abs() < 1e-9, "{delay} / {ts}");
    }
    // Another seed draws other situations; a written situation reads back as it was drawn.
    let dir = tempfile::tempdir().unwrap();
    let draws = serde_json::json!([{"set": "plant.l", "relative": [0.5, 2.0]}]);
    let a = family(dir.path(), "a", 1, draws.clone());
    let b = family(dir.path(), "b", 2, draws);
    let la = ok(&["situation", "family", &a, "--count", "3", "--json"]);
    let lb = ok(&["situation", "family", &b, "--count", "3", "--json"]);
    let pick = |t: &str| -> Vec<f64> {
        serde_json::from_str::<Vec<serde_json::Value>>(t)
            .unwrap()
            .iter()
            .map(|s| s["plant"]["l"].as_f64().unwrap())
            .collect()
    };
    assert_ne!(pick(&la), pick(&lb));
    let out = dir.path().join("drawn");
    std::fs::create_dir(&out).unwrap();
    ok(&["situation", "family", &a, "--count", "3", "--out", out.to_str().unwrap()]);
    let second = out.join("a-2.json");
    let shown = ok(&["situation", "show", second.to_str().unwrap(), "--json"]);
    let drawn_a: Vec<serde_json::Value> = serde_json::from_str(&la).unwrap();
    assert_eq!(serde_json::from_str::<serde_json::Value>(&shown).unwrap(), drawn_a[1]);
}

#[test]
fn a_family_refuses_a_field_the_plant_does_not_have_in_any_branch() {
    let dir = tempfile::tempdir().unwrap();
    // The unknown field is in the second branch of a `one_of`: refused whatever the seed draws.
    let draws = serde_json::json!([
        {"set": "plant.l", "relative": [0.5, 2.0]},
        {"one_of": [[{"set": "disturbance.kind", "value": "none"}],
                    [{"set": "disturbance.kind", "value": "gaussian"}, {"set": "disturbance.sigmaa", "uniform": [0, 1]}]]}
    ]);
    let bad = family(dir.path(), "typo", 1, draws);
    for args in [vec!["situation", "family", &bad], vec!["report", "--family", &bad, "--seeds", "2", "--quiet"]] {
        let o = qfi(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("draws[1].one_of[1][1]") && err.contains("disturbance.sigmaa"), "{err}");
    }
    // A shape it does not know, a value the field refuses, and a family of another plant.
    for (draws, expected) in [
        (serde_json::json!([{"set": "plant.l", "normal": [0, 1]}]), "draws[0]: expected \"set\" with one of"),
        (serde_json::json!([{"set": "plant.l", "uniform": [2, 1]}]), "draws[0].uniform: expected [LO, HI]"),
        (serde_json::json!([{"set": "delay", "uniform": [0.0001, 0.0002]}]), "draws[0]: delay="),
    ] {
        let path = family(dir.path(), "bad", 1, draws);
        let o = qfi(&["situation", "family", &path]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(expected), "expected `{expected}` in {}", stderr(&o));
    }
    let o = qfi(&["report", "--plant", "wip", "--family", "kb/families/cartpole-wide.json", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("a family of the cartpole plant; add --plant cartpole"), "{}", stderr(&o));
}

#[test]
fn a_family_report_summarises_each_controller_and_shards_like_any_report() {
    let dir = tempfile::tempdir().unwrap();
    let work = [
        "report",
        "--family",
        "kb/families/cartpole-wide.json",
        "--count",
        "4",
        "--seeds",
        "6",
        "--controllers",
        "pid:kb/cartpole/pid-s1.json",
        "fc:kb/cartpole/kb1.json",
        "--reference",
        "pid:kb/cartpole/pid-s1s2.json",
        "--quiet",
    ];
    let md = ok(&work);
    assert!(md.contains("| cartpole-wide#4 | fc:kb/cartpole/kb1.json |"), "{md}");
    assert!(md.contains("## Family cartpole-wide (4 situations drawn with seed 20261220)"), "{md}");
    let parts: Vec<String> = (0..2)
        .map(|k| {
            let p = dir.path().join(format!("p{k}.json")).to_str().unwrap().to_string();
            ok(&[&work[..], &["--shard", &format!("{k}/2"), "--out", &p]].concat());
            p
        })
        .collect();
    assert_eq!(ok(&["report", "merge", &parts[1], &parts[0]]), md);
    // The family rows count what the situation rows hold.
    let v: serde_json::Value = serde_json::from_str(&ok(&[&work[..], &["--json"]].concat())).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let family = v["family"]["rows"].as_array().unwrap();
    assert_eq!(family.len(), 3);
    for f in family {
        let mine: Vec<&serde_json::Value> = rows.iter().filter(|r| r["controller"] == f["controller"]).collect();
        assert_eq!(mine.len(), 4);
        let failures: u64 = mine.iter().map(|r| r["failures"].as_u64().unwrap()).sum();
        assert_eq!(f["failures"].as_u64().unwrap(), failures);
        assert_eq!(f["runs"], 24);
        assert_eq!(
            f["situations_failing"].as_u64().unwrap(),
            mine.iter().filter(|r| r["failures"] != 0).count() as u64
        );
        if f["controller"] == "pid:kb/cartpole/pid-s1s2.json" {
            assert!(f.get("versus").is_none());
            continue;
        }
        let worse = mine.iter().filter(|r| r["reference"]["failures"]["verdict"] == "worse").count() as u64;
        let better = mine.iter().filter(|r| r["reference"]["failures"]["verdict"] == "better").count() as u64;
        assert_eq!(
            (f["versus"]["failures"]["worse"].as_u64().unwrap(), f["versus"]["failures"]["better"].as_u64().unwrap()),
            (worse, better)
        );
        assert!(f["versus"]["failures"]["worse_holm"].as_u64().unwrap() <= worse);
    }
    // A part of another family's report does not merge with these.
    let other = dir.path().join("other.json").to_str().unwrap().to_string();
    let mut changed = work.to_vec();
    changed[4] = "5";
    ok(&[&changed[..], &["--shard", "0/2", "--out", &other]].concat());
    let o = qfi(&["report", "merge", &other, &parts[1]]);
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
}
