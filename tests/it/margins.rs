//! Robustness margins (issue #34): the margin a search finds is confirmed by a direct report on
//! the same seeds — one step inside holds the level, one step outside does not.

use super::common::{qfi, stderr, stdout};

fn ok(args: &[&str]) -> String {
    let o = qfi(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stdout(&o)
}

#[test]
fn a_delay_margin_is_where_a_direct_report_holds_and_one_step_further_fails() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("margins.svg");
    let pid = "pid:kb/cartpole/pid-s1.json";
    let args = ["margins", "--situation", "S1", "--controllers", pid, "--field", "delay:up:0.005", "--seeds", "40"];
    let v: serde_json::Value =
        serde_json::from_str(&ok(&[&args[..], &["--json", "--quiet", "--plot", svg.to_str().unwrap()]].concat()))
            .unwrap();
    let m = &v["rows"][0]["margins"][0];
    assert_eq!(m["stopped"], "exceeded", "{m}");
    let delay = m["value"].as_f64().unwrap();
    assert!(delay > 0.0, "{m}");
    let failures = |d: f64| -> u64 {
        let set = format!("delay={d}");
        let out = ok(&[
            "report",
            "--situations",
            "S1",
            "--controllers",
            pid,
            "--seeds",
            "40",
            "--set",
            &set,
            "--json",
            "--quiet",
        ]);
        let r: serde_json::Value = serde_json::from_str(&out).unwrap();
        r["rows"][0]["failures"].as_u64().unwrap()
    };
    // 5 % of 40 seeds: at most 2 failures at the margin, more one step further.
    assert!(failures(delay) <= 2, "at {delay}");
    let next = ((delay + 0.005) * 1e12).round() / 1e12;
    assert!(failures(next) > 2, "at {next}");
    // The search's own points agree, and the interval the seeds allow brackets the margin.
    let probes = m["probes"].as_array().unwrap();
    let at = |d: f64| {
        probes.iter().find(|p| (p["value"].as_f64().unwrap() - d).abs() < 1e-12).unwrap()["failures"].as_u64().unwrap()
    };
    assert_eq!((at(delay), at(next)), (failures(delay), failures(next)));
    let change = m["margin"].as_f64().unwrap();
    // (With 40 seeds no rate's interval lies wholly below 5 %: even 0/40 allows 8.8 %.)
    assert!(m["surely_holds"].as_f64().is_none_or(|h| h <= change), "{m}");
    assert!(change < m["surely_fails"].as_f64().unwrap(), "{m}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    // The Markdown names the field and the margin.
    let md = ok(&[&args[..], &["--quiet"]].concat());
    assert!(md.contains(&format!("| delay from 0 (up, step 0.005) | {change} (→ {delay})")), "{md}");
}

#[test]
fn margins_refuse_a_field_they_cannot_search() {
    for (field, expected) in [
        ("delay:sideways", "expected KEY[:up|down][:STEP]"),
        ("delay:up:-1", "expected KEY[:up|down][:STEP]"),
        ("plant.mass", "not a number of the situation"),
    ] {
        let o = qfi(&["margins", "--controllers", "pid:60,8,1", "--field", field, "--seeds", "2", "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{field}");
        assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{field}: {}", stderr(&o));
    }
    // A controller that fails at the situation itself has no margin, said as such.
    let o = ok(&[
        "margins",
        "--controllers",
        "pid:1,0,0",
        "--field",
        "delay:up:0.005",
        "--seeds",
        "4",
        "--json",
        "--quiet",
    ]);
    let v: serde_json::Value = serde_json::from_str(&o).unwrap();
    assert!(v["rows"][0]["margins"][0]["margin"].is_null(), "{v}");
}
