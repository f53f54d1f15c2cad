//! A QFI that can fall back (DESIGN §7, step 9): the fused gains held within a band δ of a fixed
//! PID's — δ = 0 is that PID, bit for bit — and `sco qfi --anchor`, whose GA starts from it.

use std::path::{Path, PathBuf};

use crate::common::{assert_refused, qfi, stderr};

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("anchored-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn kb(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/cartpole").join(name).display().to_string()
}

/// The shipped gate config with an anchor at `gains` and `delta`, written to `dir/name`.
fn anchored(dir: &Path, name: &str, gains: [f64; 3], delta: [f64; 3]) -> PathBuf {
    let mut cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(kb("qfi.json")).unwrap()).unwrap();
    cfg["anchor"] = serde_json::json!({"gains": gains, "delta_max": delta});
    let p = dir.join(name);
    std::fs::write(&p, cfg.to_string()).unwrap();
    p
}

fn run(situation: &str, spec: &str, seed: &str) -> serde_json::Value {
    let o = qfi(&["simulate", "--situation", situation, "--controller", spec, "--seed", seed, "--json"]);
    assert!(o.status.success(), "{spec}: {}", stderr(&o));
    serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["metrics"].clone()
}

#[test]
fn an_anchor_of_zero_width_is_the_fixed_pid_and_a_wider_one_holds_the_gains_in_it() {
    let dir = scratch("zero");
    let g: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(kb("pid-s1s2.json")).unwrap()).unwrap();
    let gains = [g["kp"].as_f64().unwrap(), g["kd"].as_f64().unwrap(), g["ki"].as_f64().unwrap()];
    let kbs = format!("{},{}", kb("kb1.json"), kb("kb2.json"));
    let zero = anchored(&dir, "zero.json", gains, [0.0; 3]);
    let pid = format!("pid:{}", kb("pid-s1s2.json"));
    for (situation, seed) in [("S3", "100001"), ("S4", "100002"), ("S1", "7")] {
        let q = run(situation, &format!("qfi:{kbs}@{}", zero.display()), seed);
        let p = run(situation, &pid, seed);
        for key in ["ise", "iae", "failed", "t_end", "control_effort", "entropy_controller", "entropy_plant"] {
            assert_eq!(q[key], p[key], "{situation}: {key}");
        }
    }
    // A 20 % band: every applied gain within it, and the run is not the PID's.
    let band = anchored(&dir, "band.json", gains, [0.2; 3]);
    let trace = dir.join("band.csv");
    let spec = format!("qfi:{kbs}@{}", band.display());
    let o = qfi(&[
        "simulate",
        "--situation",
        "S3",
        "--controller",
        &spec,
        "--seed",
        "100001",
        "--out",
        trace.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cols: Vec<usize> = ["kp", "kd", "ki"].iter().map(|n| header.iter().position(|h| h == n).unwrap()).collect();
    let mut moved = 0;
    for l in lines {
        let r: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        for (g, &c) in cols.iter().enumerate() {
            assert!((0.8 * gains[g]..=1.2 * gains[g]).contains(&r[c]), "gain {g}: {} outside the band", r[c]);
            moved += usize::from(r[c] != gains[g]);
        }
    }
    assert!(moved > 1000, "the gains moved within the band at {moved} samples");
    assert_ne!(run("S3", &spec, "100001")["ise"], run("S3", &pid, "100001")["ise"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sco_qfi_with_an_anchor_is_never_worse_than_the_pid_on_its_own_criterion() {
    let dir = scratch("design");
    let out = dir.join("qfi.json");
    let kbs = format!("{},{}", kb("kb1.json"), kb("kb2.json"));
    let o = qfi(&[
        "sco",
        "qfi",
        "--kbs",
        &kbs,
        "--anchor",
        &kb("pid-s1s2.json"),
        "--delta-max",
        "0.3",
        "--gain-filters",
        "0,0.1",
        "--noise-seeds",
        "2",
        "--population",
        "6",
        "--generations",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let delta: Vec<f64> = cfg["anchor"]["delta_max"].as_array().unwrap().iter().map(|d| d.as_f64().unwrap()).collect();
    assert!(delta.iter().all(|d| (0.0..=0.3).contains(d)), "{delta:?}");
    let prov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("provenance.json")).unwrap()).unwrap();
    assert_eq!(prov["anchor"]["max_delta"], 0.3);
    // The PID alone on the design's situations and seeds (S1, S2 × 1, 2): its mean ISE.
    let pid = format!("pid:{}", kb("pid-s1s2.json"));
    let mut sum = 0.0;
    for s in ["S1", "S2"] {
        for seed in ["1", "2"] {
            sum += run(s, &pid, seed)["ise"].as_f64().unwrap();
        }
    }
    let fitness = prov["fitness"].as_f64().unwrap();
    assert!(fitness <= sum / 4.0 * (1.0 + 1e-12), "the design's {fitness} against its PID's {}", sum / 4.0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_anchor_that_cannot_be_is_refused() {
    let dir = scratch("refused");
    let kbs = format!("{},{}", kb("kb1.json"), kb("kb2.json"));
    let bad = anchored(&dir, "wide.json", [100.0, 10.0, 1.0], [0.1, 11.0, 0.1]);
    let o = qfi(&["simulate", "--situation", "S1", "--controller", &format!("qfi:{kbs}@{}", bad.display())]);
    assert_refused(&o, "anchor: expected finite gains and each delta_max in [0, 10]");
    let sco = |extra: &[&str]| {
        let mut a = vec!["sco", "qfi", "--kbs", &kbs, "--generations", "1", "--population", "4", "--quiet"];
        a.extend_from_slice(extra);
        qfi(&a)
    };
    let pid = kb("pid-s1s2.json");
    assert_refused(&sco(&["--anchor", &pid, "--delta-max=-0.1"]), "--delta-max: expected a fraction in [0, 10]");
    let conditional = dir.join("conditional.json");
    let mut g: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&pid).unwrap()).unwrap();
    g["anti_windup"] = "conditional".into();
    std::fs::write(&conditional, g.to_string()).unwrap();
    assert_refused(&sco(&["--anchor", conditional.to_str().unwrap()]), "at δ = 0 the QFI would not be that PID");
    let arm = dir.join("arm");
    let o = qfi(&["sco", "manipulator", "--anchor-delta-max", "11", "--out", arm.to_str().unwrap()]);
    assert_refused(&o, "--anchor-delta-max: expected a fraction in [0, 10]");
    // With the core stated for the QFI controller too, it runs.
    let o = sco(&["--anchor", conditional.to_str().unwrap(), "--pid", "anti_windup=conditional", "--noise-seeds", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).ok();
}
