//! The PID core (DESIGN §4.2): the derivative filter, what the derivative acts on and the
//! anti-windup, stated in a `pid:` spec, a gains file, a KB, a gate config or a design step, and
//! what each does to a loop that saturates (the DC motor of `examples/plants/dcmotor.json`).

use std::path::{Path, PathBuf};

use crate::common::{assert_refused, qfi, stderr};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("pid-core-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn motor() -> String {
    root().join("examples/plants/dcmotor.json").display().to_string()
}

fn kb(name: &str) -> String {
    root().join("kb/cartpole").join(name).display().to_string()
}

/// `simulate --json`'s metrics of `spec` (extra arguments after it).
fn metrics(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = qfi(&all);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["metrics"].clone()
}

/// The motor's trace under `spec` in M1: (t, w, V) per sample.
fn motor_trace(spec: &str, dir: &Path, tag: &str) -> Vec<[f64; 3]> {
    let out = dir.join(format!("{tag}.csv"));
    let o = qfi(&[
        "simulate",
        "--plant",
        &motor(),
        "--situation",
        "M1",
        "--controller",
        spec,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{spec}: {}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, w, v) = (col("t"), col("w"), col("V"));
    lines
        .map(|l| {
            let r: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [r[t], r[w], r[v]]
        })
        .collect()
}

#[test]
fn an_anti_windup_cuts_the_overshoot_the_wound_up_integral_makes() {
    let dir = scratch("windup");
    // Gains that drive the voltage to its 12-V limit for most of the step.
    let overshoot = |spec: &str, tag: &str| {
        let tr = motor_trace(spec, &dir, tag);
        tr.iter().filter(|r| r[0] > 0.505).map(|r| r[1] - 1.0).fold(f64::NEG_INFINITY, f64::max)
    };
    let none = overshoot("pid:100,1,200", "none");
    let conditional = overshoot("pid:100,1,200,anti_windup=conditional", "conditional");
    let back = overshoot("pid:100,1,200,anti_windup=back-calculation,tt=0.05", "back");
    eprintln!("overshoot (rad/s): none {none:.4}, conditional {conditional:.4}, back-calculation {back:.4}");
    assert!(none > 0.15, "without an anti-windup the speed overshoots by {none}");
    assert!(conditional < 0.1 * none, "conditional integration: {conditional} against {none}");
    assert!(back < 0.1 * none, "back-calculation: {back} against {none}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_derivative_of_the_measurement_does_not_kick_when_the_set_point_steps() {
    let dir = scratch("kick");
    // The step is seen at t = 0.51 s (the first sample after 0.505 s), where w is still 0.
    let at_step = |spec: &str, tag: &str| {
        let tr = motor_trace(spec, &dir, tag);
        tr.iter().find(|r| r[0] > 0.505).unwrap()[2]
    };
    let on_error = at_step("pid:10,0.5,20", "error");
    let on_measurement = at_step("pid:10,0.5,20,derivative=measurement", "measurement");
    // kp·e + ki·Ts·e with e = 1; on the error kd·1/(Tf + Ts) more (8.3 V), to the limit.
    assert!((on_measurement - 10.2).abs() < 1e-9, "{on_measurement}");
    assert_eq!(on_error, 12.0, "the kick takes the command to the limit");
    // Before the step, and with a constant set-point, the two are the same numbers.
    let a = metrics(&["--situation", "S3", "--controller", "pid:kb/cartpole/pid-s1s2.json", "--seed", "7"]);
    let b = metrics(&[
        "--situation",
        "S3",
        "--controller",
        "pid:kb/cartpole/pid-s1s2.json,derivative=measurement",
        "--seed",
        "7",
    ]);
    assert_eq!(a, b);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_core_stated_in_a_gains_file_a_kb_or_a_gate_config_is_the_one_that_runs() {
    let dir = scratch("stated");
    let s1 = ["--situation", "S3", "--seed", "11"];
    let run = |spec: &str| {
        let mut a = s1.to_vec();
        a.extend(["--controller", spec]);
        metrics(&a)
    };
    // A gains file: its `tf` is the spec's, not ignored.
    let gains = dir.join("gains.json");
    std::fs::write(&gains, r#"{"kp": 120.0, "kd": 12.0, "ki": 3.0, "tf": 0.01, "anti_windup": "conditional"}"#)
        .unwrap();
    let from_file = run(&format!("pid:{}", gains.display()));
    assert_eq!(from_file, run("pid:120,12,3,tf=0.01,anti_windup=conditional"));
    assert_ne!(from_file, run("pid:120,12,3"));
    // Items after a file replace what it states.
    assert_eq!(run(&format!("pid:{},anti_windup=none,tf=0.05", gains.display())), run("pid:120,12,3"));

    // A KB's `pid`, for the fuzzy PID and for the fixed PID at its mean gains.
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(kb("kb2.json")).unwrap()).unwrap();
    doc["pid"] = serde_json::json!({"anti_windup": "conditional"});
    let kb2 = dir.join("kb2.json");
    std::fs::write(&kb2, doc.to_string()).unwrap();
    let fc = run(&format!("fc:{}", kb2.display()));
    assert_ne!(fc, run(&format!("fc:{}", kb("kb2.json"))));
    let g = &fc["gain_mean"];
    let at_mean = format!("pid:{},{},{},anti_windup=conditional", g["kp"], g["kd"], g["ki"]);
    assert_eq!(run(&format!("mean-gains:fc:{}", kb2.display()))["ise"], run(&at_mean)["ise"]);

    // The FCs' common core runs the QFI controller; a gate config's `pid` replaces it; FCs that
    // disagree need one.
    let config = kb("qfi.json");
    let both = run(&format!("qfi:{},{}@{config}", kb2.display(), kb2.display()));
    let mut cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&config).unwrap()).unwrap();
    cfg["pid"] = serde_json::json!({"anti_windup": "conditional"});
    let stated = dir.join("qfi.json");
    std::fs::write(&stated, cfg.to_string()).unwrap();
    assert_eq!(both, run(&format!("qfi:{},{}@{}", kb("kb2.json"), kb("kb2.json"), stated.display())));
    let o = qfi(&[
        "simulate",
        "--situation",
        "S3",
        "--controller",
        &format!("qfi:{},{}@{config}", kb2.display(), kb("kb1.json")),
    ]);
    assert_refused(&o, "the FCs state different PID cores");
    assert!(
        qfi(&[
            "simulate",
            "--situation",
            "S3",
            "--controller",
            &format!("qfi:{},{}@{}", kb2.display(), kb("kb1.json"), stated.display())
        ])
        .status
        .success()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unknown_keys_and_bad_settings_are_refused_by_name() {
    let dir = scratch("refused");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let sim = |spec: &str| qfi(&["simulate", "--situation", "S1", "--controller", spec]);
    // A gains file's key it does not know (the newcomer's `Tf`), and a bad value.
    let g = write("tf-typo.json", r#"{"kp": 1, "kd": 0, "ki": 0, "Tf": 0.02}"#);
    assert_refused(&sim(&format!("pid:{g}")), "unknown field `Tf`");
    let g = write("tf-negative.json", r#"{"kp": 1, "kd": 0, "ki": 0, "tf": -1}"#);
    assert_refused(&sim(&format!("pid:{g}")), "tf: expected a number of seconds");
    let g = write("tt-alone.json", r#"{"kp": 1, "kd": 0, "ki": 0, "tt": 0.1}"#);
    assert_refused(&sim(&format!("pid:{g}")), "tt: the back-calculation's tracking time constant");
    // The spec's items.
    assert_refused(&sim("pid:1,0,0,aw=conditional"), "unknown PID setting `aw`");
    assert_refused(&sim("pid:1,0,0,anti_windup=clamp"), "expected none, conditional or back-calculation");
    assert_refused(&sim("pid:1,0,0,anti_windup=back-calculation"), "needs its tracking time constant tt");
    assert_refused(&sim("pid:1,0,tf=0.1"), "expected pid:KP,KD,KI");
    // A KB's and a gate config's `pid`, and a key a KB or a gate config does not know.
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(kb("kb1.json")).unwrap()).unwrap();
    doc["pid"] = serde_json::json!({"derivative": "output"});
    let k = write("kb-derivative.json", &doc.to_string());
    assert_refused(&sim(&format!("fc:{k}")), "derivative: expected error or measurement, found `output`");
    doc["pid"] = serde_json::json!({});
    doc["gains"] = serde_json::json!({});
    let k = write("kb-extra.json", &doc.to_string());
    assert_refused(&sim(&format!("fc:{k}")), "unknown field `gains`");
    let mut cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(kb("qfi.json")).unwrap()).unwrap();
    cfg["pid"] = serde_json::json!({"tf": 0.01, "filter": 1});
    let c = write("qfi-bad-core.json", &cfg.to_string());
    assert_refused(&sim(&format!("qfi:{},{}@{c}", kb("kb1.json"), kb("kb2.json"))), "unknown field `filter`");
    // The arm's gains file.
    let arm = std::fs::read_to_string(root().join("kb/manipulator/arm-pid.json")).unwrap();
    let mut arm: serde_json::Value = serde_json::from_str(&arm).unwrap();
    arm["tf"] = serde_json::json!(0.01);
    let a = write("arm-tf.json", &arm.to_string());
    let o = qfi(&["simulate", "--plant", "manipulator", "--situation", "nominal", "--controller", &format!("pid:{a}")]);
    assert_refused(&o, "unknown key `tf` (expected joints, format, version, provenance or pid)");
    // Design steps and exports refuse a bad `--pid` before any run.
    let o = qfi(&["sco", "pid", "--situation", "S1", "--pid", "tf=fast", "--generations", "1", "--quiet"]);
    assert_refused(&o, "--pid: tf: expected a number of seconds");
    let out = dir.join("c");
    let o = qfi(&[
        "gate",
        "export-c",
        &kb("qfi.json"),
        "--kbs",
        &format!("{},{}", kb("kb1.json"), kb("kb2.json")),
        "--out",
        out.to_str().unwrap(),
        "--pid",
        "anti_windup=back-calculation,tt=-1",
    ]);
    assert_refused(&o, "--pid: tt: expected a number of seconds");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_design_step_runs_and_records_the_core_it_is_given() {
    let dir = scratch("design");
    let gains = dir.join("gains.json");
    let o = qfi(&[
        "sco",
        "pid",
        "--situation",
        "S1",
        "--noise-seeds",
        "1",
        "--population",
        "6",
        "--generations",
        "2",
        "--pid",
        "tf=0.02,anti_windup=conditional",
        "--quiet",
        "--out",
        gains.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&gains).unwrap()).unwrap();
    assert_eq!(doc["tf"], 0.02);
    assert_eq!(doc["anti_windup"], "conditional");
    // The file's fitness is its gains' criterion under that core (the design ran with it).
    let m = metrics(&["--situation", "S1", "--seed", "1", "--controller", &format!("pid:{}", gains.display())]);
    let fitness = doc["provenance"]["fitness"].as_f64().unwrap();
    assert!((m["ise"].as_f64().unwrap() - fitness).abs() <= 1e-12 * fitness, "{} against {fitness}", m["ise"]);
    // The teaching signal records its core, and the KB the chain builds from it states it.
    let ts = dir.join("ts.csv");
    let o = qfi(&[
        "sco",
        "teach",
        "--situation",
        "S1",
        "--segments",
        "2",
        "--noise-seeds",
        "1",
        "--population",
        "4",
        "--generations",
        "1",
        "--pid",
        "anti_windup=back-calculation,tt=0.2",
        "--quiet",
        "--out",
        ts.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&ts).unwrap();
    assert!(text.contains("# pid: anti_windup=back-calculation,tt=0.2\n"), "{}", &text[..600.min(text.len())]);
    let kb_out = dir.join("kb.json");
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
        "--quiet",
        "--out",
        kb_out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let kbdoc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&kb_out).unwrap()).unwrap();
    assert_eq!(kbdoc["pid"], serde_json::json!({"anti_windup": "back-calculation", "tt": 0.2}));
    // Its schedule, replayed, runs under that core: without the line it is another run.
    let bare = dir.join("ts-without-core.csv");
    std::fs::write(&bare, text.replace("# pid: anti_windup=back-calculation,tt=0.2\n", "")).unwrap();
    let s1 = ["--situation", "S1", "--set", "plant.u_max=3.5", "--controller"];
    let run = |spec: String| metrics(&[&s1[..], &[spec.as_str()]].concat());
    assert_ne!(run(format!("schedule:{}", ts.display())), run(format!("schedule:{}", bare.display())));
    std::fs::remove_dir_all(&dir).ok();
}
