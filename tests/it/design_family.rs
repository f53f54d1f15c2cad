//! Design for a stated uncertainty (DESIGN §3.2): a design family's first draws as the design
//! situations of every design step, recorded in what it writes, and a report that will not test
//! on them.

use std::path::{Path, PathBuf};

use crate::common::{assert_refused, qfi, stderr};

const DESIGN: &str = "kb/families/cartpole-moderate-design.json";
const TEST: &str = "kb/families/cartpole-moderate.json";

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("design-family-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A short GA-PID on the first `count` draws of the design family, written to `out`.
fn pid_on_draws(out: &Path, count: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "sco",
        "pid",
        "--design-family",
        DESIGN,
        "--count",
        count,
        "--noise-seeds",
        "2",
        "--population",
        "6",
        "--generations",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    qfi(&args)
}

#[test]
fn a_design_on_a_familys_draws_is_judged_on_them_and_records_them() {
    let dir = scratch("pid");
    let gains = dir.join("gains.json");
    let o = pid_on_draws(&gains, "3", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc = json(&gains);
    let p = &doc["provenance"];
    assert_eq!(p["design_family"]["name"], "cartpole-moderate-design");
    assert_eq!(p["design_family"]["seed"], 4801);
    assert_eq!(p["design_family"]["count"], 3);
    assert_eq!(
        p["situations"],
        serde_json::json!(["cartpole-moderate-design#1", "cartpole-moderate-design#2", "cartpole-moderate-design#3"])
    );
    // Its fitness is the mean ISE of its gains over the three draws × noise seeds 1, 2 (what
    // `simulate` gives on the draws `situation family` writes).
    let drawn = dir.join("draws");
    std::fs::create_dir_all(&drawn).unwrap();
    let o = qfi(&["situation", "family", DESIGN, "--count", "3", "--out", drawn.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let spec = format!("pid:{}", gains.display());
    let mut sum = 0.0;
    for k in 1..=3 {
        let situation = drawn.join(format!("cartpole-moderate-design-{k}.json"));
        for seed in ["1", "2"] {
            let o = qfi(&[
                "simulate",
                "--situation",
                situation.to_str().unwrap(),
                "--controller",
                &spec,
                "--seed",
                seed,
                "--json",
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let m = &v["metrics"];
            sum += if m["failed"] == true {
                1e3 + 1e3 * (20.0 - m["t_end"].as_f64().unwrap())
            } else {
                m["ise"].as_f64().unwrap()
            };
        }
    }
    let fitness = p["fitness"].as_f64().unwrap();
    assert!((sum / 6.0 - fitness).abs() <= 1e-12 * fitness, "{} against {fitness}", sum / 6.0);
    // Beside a named situation: both.
    let both = dir.join("both.json");
    let o = pid_on_draws(&both, "2", &["--situations", "S1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        json(&both)["provenance"]["situations"],
        serde_json::json!(["S1", "cartpole-moderate-design#1", "cartpole-moderate-design#2"])
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_report_refuses_to_test_on_a_design_family_and_warns_of_design_draws() {
    let dir = scratch("report");
    let gains = dir.join("gains.json");
    let o = pid_on_draws(&gains, "4", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let spec = format!("pid:{}", gains.display());
    let report = |args: &[&str]| {
        let mut all = vec!["report", "--controllers", &spec, "--seeds", "2"];
        all.extend_from_slice(args);
        qfi(&all)
    };
    // The design family itself, and a copy of it under another name and role.
    assert_refused(&report(&["--family", DESIGN, "--count", "2"]), "is a design family");
    let mut copy = json(Path::new(DESIGN));
    copy["name"] = "looks-like-a-test".into();
    copy.as_object_mut().unwrap().remove("role");
    let disguised = dir.join("disguised.json");
    std::fs::write(&disguised, copy.to_string()).unwrap();
    let o = report(&["--family", disguised.to_str().unwrap(), "--count", "2"]);
    assert_refused(&o, &format!("designed {spec} (its first 4 draws; seed 4801)"));
    // The test family, drawn with another seed, is a test.
    let o = report(&["--family", TEST, "--count", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    // A design draw run as a situation: warned of, and a draw past the design's count is not.
    let drawn = dir.join("draws");
    std::fs::create_dir_all(&drawn).unwrap();
    let o = qfi(&["situation", "family", DESIGN, "--count", "5", "--out", drawn.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (third, fifth) = (drawn.join("cartpole-moderate-design-3.json"), drawn.join("cartpole-moderate-design-5.json"));
    let list = format!("{},{}", third.display(), fifth.display());
    let o = report(&["--situations", &list]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("warning: cartpole-moderate-design#3 is one of"), "{err}");
    assert!(!err.contains("cartpole-moderate-design#5 is"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn what_a_design_family_cannot_be_is_refused_before_any_run() {
    let dir = scratch("refused");
    let out = dir.join("x.json");
    let sco = |family: &str, count: &str, plant: &str| {
        qfi(&[
            "sco",
            "pid",
            "--plant",
            plant,
            "--design-family",
            family,
            "--count",
            count,
            "--generations",
            "1",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    assert_refused(&sco(TEST, "3", "cartpole"), "is a test family (role contingency)");
    assert_refused(&sco("kb/families/cartpole-wide.json", "3", "cartpole"), "is a test family");
    assert_refused(&sco(DESIGN, "1001", "cartpole"), "--count: expected 1..=1000 design draws");
    assert_refused(&sco(DESIGN, "0", "cartpole"), "--count: expected 1..=1000 design draws");
    assert_refused(&sco(DESIGN, "3", "wip"), "a family of the cartpole plant");
    // A field the plant does not have, in a branch the seed may never draw.
    let mut bad = json(Path::new(DESIGN));
    bad["draws"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"one_of": [[], [{"set": "plant.gears", "uniform": [1, 2]}]]}));
    let lacking = dir.join("lacking.json");
    std::fs::write(&lacking, bad.to_string()).unwrap();
    let o = sco(lacking.to_str().unwrap(), "3", "cartpole");
    assert_refused(&o, "plant.gears");
    // The sample period is the design's: a family that draws it is refused.
    let mut ts = json(Path::new(DESIGN));
    ts["draws"].as_array_mut().unwrap().insert(0, serde_json::json!({"set": "ts", "choice": [0.005, 0.01]}));
    let periods = dir.join("periods.json");
    std::fs::write(&periods, ts.to_string()).unwrap();
    assert_refused(&sco(periods.to_str().unwrap(), "20", "cartpole"), "one PID has one sample period");
    let arm = dir.join("arm");
    let o = qfi(&[
        "sco",
        "manipulator",
        "--design-family",
        "kb/families/manipulator-moderate.json",
        "--out",
        arm.to_str().unwrap(),
    ]);
    assert_refused(&o, "is a test family (role contingency)");
    assert!(!out.exists() && !arm.exists(), "a refused design wrote its file");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_teaching_signal_the_kb_and_the_gate_carry_the_design_family() {
    let dir = scratch("chain");
    let ts = dir.join("ts.csv");
    let o = qfi(&[
        "sco",
        "teach",
        "--design-family",
        DESIGN,
        "--count",
        "2",
        "--coding",
        "state",
        "--noise-seeds",
        "1",
        "--population",
        "4",
        "--generations",
        "1",
        "--quiet",
        "--out",
        ts.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&ts).unwrap();
    assert!(text.contains("# design_family: {\"name\":\"cartpole-moderate-design\",\"seed\":4801"), "{}", &text[..800]);
    assert!(text.contains("# variants: 2"), "both draws' runs are in the signal");
    let kb = dir.join("kb.json");
    let o = qfi(&[
        "sco",
        "train",
        "--signal",
        ts.to_str().unwrap(),
        "--stage-generations",
        "1,1,1",
        "--population",
        "4",
        "--bp-epochs",
        "1",
        "--complete",
        "--quiet",
        "--out",
        kb.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let config = dir.join("qfi.json");
    let kbs = format!("{},{}", kb.display(), kb.display());
    let o = qfi(&[
        "sco",
        "qfi",
        "--kbs",
        &kbs,
        "--design-family",
        DESIGN,
        "--count",
        "2",
        "--correlation",
        "spatial",
        "--noise-seeds",
        "1",
        "--population",
        "4",
        "--generations",
        "1",
        "--quiet",
        "--out",
        config.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let prov = json(&config.with_extension("provenance.json"));
    assert_eq!(prov["design_family"]["name"], "cartpole-moderate-design");
    assert_eq!(prov["situations"], serde_json::json!(["cartpole-moderate-design#1", "cartpole-moderate-design#2"]));
    // Each controller is known as designed on the family: the FC through its KB's signal.
    let mut copy = json(Path::new(DESIGN));
    copy["name"] = "renamed".into();
    copy.as_object_mut().unwrap().remove("role");
    let disguised = dir.join("disguised.json");
    std::fs::write(&disguised, copy.to_string()).unwrap();
    for spec in [format!("fc:{}", kb.display()), format!("qfi:{kbs}@{}", config.display())] {
        let o = qfi(&[
            "report",
            "--family",
            disguised.to_str().unwrap(),
            "--count",
            "2",
            "--controllers",
            &spec,
            "--seeds",
            "1",
        ]);
        assert_refused(&o, "designed");
    }
    std::fs::remove_dir_all(&dir).ok();
}
