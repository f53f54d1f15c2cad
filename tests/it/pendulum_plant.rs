//! The built-in plant of the "adding a plant" recipe (docs/ARCHITECTURE.md): the pendulum
//! (`src/sim/pendulum.rs`, one variant of `PlantName`, one line in `sim/mod.rs`) reaches every
//! command written over the seam — simulate, sco pid, sco teach (and sco train on its signal),
//! sco qfi,
//! report with shards and a reference, map, situation list — with no line of the binary
//! written for it.

use super::common::{qfi, stderr, stdout};

fn ok(args: &[&str]) -> String {
    let o = qfi(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stdout(&o)
}

#[test]
fn the_pendulum_reaches_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let listed = ok(&["situation", "list", "--plant", "pendulum", "--json"]);
    assert!(listed.contains(r#""name":"P1","role":"design""#) && listed.contains(r#""name":"P2""#), "{listed}");

    // A weak PID cannot hold the pole (m·g·l ≈ 4.9 N·m/rad against kp = 2); a designed one can.
    let weak = ok(&["simulate", "--plant", "pendulum", "--controller", "pid:2,0.2,0", "--json"]);
    let weak: serde_json::Value = serde_json::from_str(&weak).unwrap();
    assert_eq!(weak["metrics"]["failed"], true);
    let gains = path("pid.json");
    let designed = ok(&[
        "sco",
        "pid",
        "--plant",
        "pendulum",
        "--max-gains",
        "100,20,20",
        "--population",
        "8",
        "--generations",
        "3",
        "--quiet",
        "--out",
        &gains,
        "--json",
    ]);
    let designed: serde_json::Value = serde_json::from_str(&designed).unwrap();
    assert_eq!(designed["format"], "qfi-gains");
    assert_eq!(designed["provenance"]["situations"], serde_json::json!(["P1"]));
    let spec = format!("pid:{gains}");
    let run = ok(&["simulate", "--plant", "pendulum", "--controller", &spec, "--json", "--out", &path("run.csv")]);
    let run: serde_json::Value = serde_json::from_str(&run).unwrap();
    assert_eq!(run["metrics"]["failed"], false);
    let csv = std::fs::read_to_string(path("run.csv")).unwrap();
    assert!(csv.lines().find(|l| !l.starts_with('#')).unwrap().starts_with("t,theta,dtheta,u,kp,kd,ki"));

    // The report, its shards merged back to the same bytes, and the reference tests.
    let mean = format!("mean-gains:{spec}");
    let work = [
        "report",
        "--plant",
        "pendulum",
        "--controllers",
        &spec,
        "pid:2,0.2,0",
        &mean,
        "--reference",
        "pid:2,0.2,0",
        "--sweep",
        "disturbance=0:1:0.5",
        "--seeds",
        "12",
        "--quiet",
    ];
    let md = ok(&work);
    assert!(md.contains("| 1 | P2 | mean-gains:") && md.contains("failures: better (p < 0.001)"), "{md}");
    let parts: Vec<String> = (0..3)
        .map(|k| {
            let p = path(&format!("part{k}.json"));
            ok(&[&work[..], &["--shard", &format!("{k}/3"), "--out", &p]].concat());
            p
        })
        .collect();
    assert_eq!(ok(&["report", "merge", &parts[2], &parts[0], &parts[1]]), md);

    // The map, with the design situation marked where it falls.
    let svg = path("map.svg");
    let map = ok(&[
        "map",
        "--plant",
        "pendulum",
        "--situation",
        "P1",
        "--controller",
        &spec,
        "--x",
        "disturbance=0:0.4:0.2",
        "--y",
        "plant.m=1:2:1",
        "--seeds",
        "4",
        "--plot",
        &svg,
        "--quiet",
    ]);
    assert!(map.contains("| plant.m \\ disturbance | 0 | 0.2 | 0.4 |"), "{map}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("P1"));
    // The fuzzy controller's design: a teaching signal on the pendulum, a KB from it, the KB
    // driving the pendulum.
    let ts = path("ts.csv");
    ok(&[
        "sco",
        "teach",
        "--plant",
        "pendulum",
        "--segments",
        "4",
        "--population",
        "6",
        "--generations",
        "2",
        "--quiet",
        "--out",
        &ts,
    ]);
    assert!(std::fs::read_to_string(&ts).unwrap().contains("# plant: pendulum"));
    let kb = path("kb.json");
    ok(&[
        "sco",
        "train",
        "--signal",
        &ts,
        "--stage-generations",
        "2,2,2",
        "--population",
        "6",
        "--bp-epochs",
        "5",
        "--quiet",
        "--out",
        &kb,
    ]);
    let fc = ok(&["simulate", "--plant", "pendulum", "--controller", &format!("fc:{kb}"), "--json"]);
    let fc: serde_json::Value = serde_json::from_str(&fc).unwrap();
    assert_eq!(fc["metrics"]["failed"], false, "{fc}");
    // The QFI gate over two FCs: its settings by GA on P1, and what `simulate` makes of them
    // scores what the GA said.
    let config = path("qfi.json");
    let kbs = format!("{kb},{kb}");
    let mut args = vec!["sco", "qfi", "--plant", "pendulum", "--kbs", &kbs, "--correlation", "spatial"];
    args.extend([
        "--population",
        "4",
        "--generations",
        "1",
        "--noise-seeds",
        "1",
        "--quiet",
        "--out",
        &config,
        "--json",
    ]);
    let designed: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&config).unwrap()).unwrap();
    assert_eq!(written, designed["config"]);
    let about = std::fs::read_to_string(path("qfi.provenance.json")).unwrap();
    let about: serde_json::Value = serde_json::from_str(&about).unwrap();
    assert_eq!((&about["situations"], &about["criterion"]), (&serde_json::json!(["P1"]), &serde_json::json!("ise")));
    let qfi_spec = format!("qfi:{kbs}@{config}");
    let run = ok(&["simulate", "--plant", "pendulum", "--controller", &qfi_spec, "--seed", "1", "--json"]);
    let run: serde_json::Value = serde_json::from_str(&run).unwrap();
    assert_eq!(run["metrics"]["failed"], false, "{run}");
    assert_eq!(run["metrics"]["ise"].as_f64().unwrap(), designed["fitness"].as_f64().unwrap());
    // What it cannot do is one line.
    let o = qfi(&["simulate", "--plant", "pendulum", "--controller", &spec, "--integrator", "rk45"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("the pendulum runs with the rk4 integrator only"), "{}", stderr(&o));
}
