//! Teaching signals that carry state (issue 13 item 5): the state-coded schedule, situation
//! variants, merged teaching signals, and KBs whose behaviour where no rated rule covers the
//! input is explicit (a completed grid) rather than a silent constant.

use crate::common;

use common::{qfi, stderr, stdout};
use qfi::control::{Gains, StateSchedule};
use qfi::fuzzy::format::{ReadOptions, read_engine};
use qfi::sco::teach::TeachingSignal;

fn gains(kp: f64, kd: f64, ki: f64) -> Gains {
    Gains { kp, kd, ki }
}

#[test]
fn a_state_schedule_interpolates_between_its_nodes() {
    // 2 × 2 nodes: |e| ∈ {0, 1}, |ė| ∈ {0, 2}.
    let s = StateSchedule::new(
        vec![0.0, 1.0],
        vec![0.0, 2.0],
        vec![gains(10.0, 1.0, 0.0), gains(20.0, 2.0, 0.0), gains(30.0, 3.0, 1.0), gains(40.0, 4.0, 1.0)],
    )
    .unwrap();
    assert_eq!(s.at(0.0, 0.0), gains(10.0, 1.0, 0.0));
    assert_eq!(s.at(1.0, 2.0), gains(40.0, 4.0, 1.0));
    // Symmetric in the sign of e and ė; bilinear inside; the edge values beyond.
    assert_eq!(s.at(-0.5, 1.0), s.at(0.5, -1.0));
    assert_eq!(s.at(0.5, 1.0), gains(25.0, 2.5, 0.5));
    assert_eq!(s.at(7.0, 9.0), gains(40.0, 4.0, 1.0));
    assert_eq!(s.at(0.25, 0.0).kp, 15.0);
    assert!(StateSchedule::new(vec![0.0, 0.0], vec![0.0, 1.0], vec![gains(1.0, 1.0, 1.0); 4]).is_err());
    assert!(StateSchedule::new(vec![0.0, 1.0], vec![0.0, 1.0], vec![gains(1.0, 1.0, 1.0); 3]).is_err());
}

/// The TS of a state-coded schedule: at the same time t, runs from different initial states
/// apply different gains, and every row's gains are the schedule's at that row's (e, ė).
#[test]
fn a_state_coded_teaching_signal_varies_with_the_state_at_fixed_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ts.csv");
    let o = qfi(&[
        "sco",
        "teach",
        "--situation",
        "S1",
        "--criterion",
        "ise+ise_dtheta",
        "--coding",
        "state",
        "--variants",
        "init.theta0_deg=5,15",
        "--noise-seeds",
        "1",
        "--population",
        "6",
        "--generations",
        "2",
        "--start-from",
        "kb/cartpole/pid-s1.json",
        "--quiet",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["variants"], 2);
    let ts = TeachingSignal::read(&out, 100).unwrap();
    // Two variants × one seed × 4000 samples (neither fails: started from the S1 GA-PID).
    assert_eq!(ts.rows.len(), 8000);
    let (a, b) = ts.rows.split_at(4000);
    let differ = a.iter().zip(b).filter(|(x, y)| x[0] == y[0] && x[4] != y[4]).count();
    assert!(differ >= 100, "gains differ at the same t in only {differ} of 4000 samples");
    // A time-coded schedule applies the same gains at the same t in every run.
    let time_ts = dir.path().join("time.csv");
    let o = qfi(&[
        "sco",
        "teach",
        "--situation",
        "S1",
        "--variants",
        "init.theta0_deg=5,15",
        "--noise-seeds",
        "1",
        "--population",
        "6",
        "--generations",
        "2",
        "--quiet",
        "--out",
        time_ts.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = TeachingSignal::read(&time_ts, 100).unwrap();
    let n = t.rows.len() / 2;
    let (c, d) = t.rows.split_at(n);
    assert!(c.iter().zip(d).all(|(x, y)| x[0] != y[0] || x[4..] == y[4..]));
    // The schedule is in the metadata, and it is what the rows applied.
    let json = &ts.meta.iter().find(|(k, _)| k == "state_schedule").expect("state_schedule").1;
    let s: StateSchedule = serde_json::from_str(json).unwrap();
    for r in &ts.rows {
        let g = s.at(r[1], r[2]);
        assert_eq!([g.kp, g.kd, g.ki], [r[4], r[5], r[6]]);
    }
    // `schedule:TS.csv` replays it: the first variant's run is the S1 run at 5°.
    let replay = qfi(&[
        "simulate",
        "--situation",
        "S1",
        "--set",
        "init.theta0_deg=5",
        "--controller",
        &format!("schedule:{}", out.display()),
        "--seed",
        "1",
        "--out",
        dir.path().join("run.csv").to_str().unwrap(),
    ]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    let run = std::fs::read_to_string(dir.path().join("run.csv")).unwrap();
    let kp: Vec<f64> = run.lines().skip(1).take(4000).map(|l| l.split(',').nth(6).unwrap().parse().unwrap()).collect();
    assert!(kp.iter().zip(a).all(|(k, r)| *k == r[4]));
}

#[test]
fn variants_and_codings_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ts.csv");
    for (args, want) in [
        (vec!["--variants", "init.theta0_deg"], "expected KEY=V1,V2"),
        (vec!["--variants", "nosuch=1,2"], "--variants"),
        (vec!["--coding", "clock"], "expected time or state"),
        (vec!["--coding", "state", "--e-nodes", "0,0"], "increasing"),
    ] {
        let mut a = vec!["sco", "teach", "--quiet", "--out", out.to_str().unwrap()];
        a.extend(args.iter());
        let o = qfi(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let e = stderr(&o);
        assert!(e.contains(want) && e.trim_end().lines().count() == 1, "{a:?}: {e}");
        assert!(!out.exists());
    }
}

/// Where no rated rule covers the input the paper's KB returns the TS's mean gains (a silent
/// constant, counted by `no_rule_fraction`); a completed grid has a rule for every cell, so a
/// rule fires for every input, inside the range or beyond it (inputs are locked).
#[test]
fn completed_grids_fire_everywhere_and_plain_ones_fall_back_to_the_mean() {
    let dir = tempfile::tempdir().unwrap();
    // A TS along one path only: e and ė tied together, ∫e fixed in sign.
    let mut text = String::from("t,e,de,ie,kp,kd,ki\n");
    for k in 0..400 {
        let t = k as f64 * 0.005;
        let e = 0.2 * (-(t / 0.5)).exp();
        text.push_str(&format!("{t},{e},{},{},{},{},{}\n", -e / 0.5, 0.1 * t, 50.0 + 200.0 * e, 10.0 + 20.0 * e, 1.0));
    }
    let ts = dir.path().join("ts.csv");
    std::fs::write(&ts, text).unwrap();
    let train = |extra: &[&str], out: &str| {
        let path = dir.path().join(out);
        let mut a = vec!["sco", "train", "--ts", ts.to_str().unwrap(), "--stage-generations", "3,3,3", "--quiet"];
        a.extend_from_slice(extra);
        a.extend(["--out", path.to_str().unwrap()]);
        let o = qfi(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        read_engine(&path, ReadOptions::default()).unwrap()
    };
    let plain = train(&[], "plain.json");
    let full = train(&["--complete", "--margin", "0.5"], "full.json");
    let data = TeachingSignal::read(&ts, 10).unwrap();
    let mean = |j: usize| data.rows.iter().map(|r| r[4 + j]).sum::<f64>() / data.rows.len() as f64;
    // Off the teaching path: large e with ė of the same sign, ∫e negative.
    let probes: Vec<[f64; 3]> = (0..200)
        .map(|k| {
            let x = k as f64 / 199.0;
            [-0.3 + 0.6 * x, 0.8 - 1.6 * ((x * 7.0) % 1.0), -0.3 + 0.5 * ((x * 3.0) % 1.0)]
        })
        .collect();
    let mut ev = plain.evaluator();
    let mut silent = 0;
    for p in &probes {
        let y = ev.evaluate(p).to_vec();
        if !ev.rule_fired() {
            silent += 1;
            for (j, v) in y.iter().enumerate() {
                assert!((v - mean(j)).abs() < 1e-9, "no rule fired: output {j} is {v} not the mean {}", mean(j));
            }
        }
    }
    assert!(silent > 0, "the plain KB fired everywhere; the probe does not leave the teaching path");
    let mut ev = full.evaluator();
    for p in &probes {
        ev.evaluate(p);
        assert!(ev.rule_fired(), "the completed KB fired no rule at {p:?}");
    }
    assert!(full.rule_count() > plain.rule_count());
    // Its provenance says so.
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("full.json")).unwrap()).unwrap();
    assert_eq!(doc["provenance"]["settings"]["complete"], "nearest rated rule");
    assert!(doc["provenance"]["chain"]["completed_cells"].as_u64().unwrap() > 0);
    // Merged teaching signals: the rows of both, in order.
    let merged = dir.path().join("merged.json");
    let o = qfi(&[
        "sco",
        "train",
        "--ts",
        &format!("{},{}", ts.display(), ts.display()),
        "--stage-generations",
        "2,2,2",
        "--quiet",
        "--json",
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(doc["provenance"]["teaching_signal"]["rows"], 800);
    let from = doc["provenance"]["teaching_signal"]["meta"]["merged_from"].as_str().unwrap();
    assert_eq!(from.split(' ').count(), 2);
}

#[test]
fn a_teaching_problem_refuses_bad_state_nodes_instead_of_panicking_later() {
    use qfi::plant::CartPoleModel;
    use qfi::sco::pid::GainCoding;
    use qfi::sco::teach::{Coding, Teaching};
    use qfi::sim::BalanceSituation;
    use qfi::sim::balance::BalanceLoop;
    let make = |e: Vec<f64>| {
        Teaching::new(
            BalanceLoop { model: CartPoleModel::Paper },
            vec![BalanceSituation::preset("S1").unwrap()],
            "ise".parse().unwrap(),
            vec![1],
            Coding::State { e, de: vec![0.0, 1.0] },
            [100.0, 10.0, 10.0],
            GainCoding::Linear,
        )
    };
    let err = make(vec![0.5, 0.1]).err().expect("decreasing |e| nodes are refused").to_string();
    assert!(err.contains("e nodes must be at least two finite, increasing numbers"), "{err}");
    assert!(make(vec![f64::NAN, 1.0]).is_err());
    let ok = make(vec![0.0, 0.1, 0.5]).expect("good nodes");
    assert_eq!(qfi::sco::Fitness::genes(&ok).len(), 3 * 3 * 2);
}
