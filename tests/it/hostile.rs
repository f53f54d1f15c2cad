//! Hostile inputs (#15): each case a tester found accepted, crashing or hanging is refused
//! here with one line naming the place and what was expected.

use qfi::fuzzy::format::{EngineFormat, ReadOptions, parse_engine};

const KB: &str = r#"{"format": "qfi-kb", "version": 1, "engine": {"name": "t",
  "inputs": [{"name": "x", "range": [0, 1], "terms": [TERM]}],
  "outputs": [{"name": "y", "range": [0, 1], "aggregation": "Maximum", "defuzzifier": "Centroid 100",
    "no_rule_fired": "nan",
    "terms": [{"name": "a", "shape": "Triangle", "params": [0, 0.5, 1]}]}],
  "blocks": [{"conjunction": "Minimum", "implication": "Minimum", "rules": ["if x is t then y is a"]}]}}"#;

fn kb(term: &str) -> String {
    KB.replace("TERM", term)
}

fn refused(text: &str, format: EngineFormat, opts: ReadOptions) -> String {
    match parse_engine(text, format, opts) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_good_kb_reads() {
    parse_engine(
        &kb(r#"{"name": "t", "shape": "Triangle", "params": [0, 0.5, 1]}"#),
        EngineFormat::Json,
        ReadOptions::default(),
    )
    .unwrap();
}

#[test]
fn terms_that_cannot_be_evaluated_are_refused() {
    let json = |term: &str| refused(&kb(term), EngineFormat::Json, ReadOptions::default());
    let cases = [
        (r#"{"name": "t", "shape": "Triangle", "params": ["nan", 0.5, 1]}"#, "term `t`: parameter 0 is NaN"),
        (r#"{"name": "t", "shape": "Triangle", "params": [0, 0.5, "inf"]}"#, "parameter 2 is inf"),
        (r#"{"name": "t", "shape": "Triangle", "params": [1, 0.5, 0]}"#, "out of order (expected a <= b <= c)"),
        (r#"{"name": "t", "shape": "Trapezoid", "params": [0, 0.6, 0.4, 1]}"#, "expected a <= b <= c <= d"),
        (r#"{"name": "t", "shape": "Gaussian", "params": [0.5, 0]}"#, "the standard deviation is 0"),
        (r#"{"name": "t", "shape": "Discrete", "params": [0, 1, 2]}"#, "Discrete takes (x, y) pairs, found 3 values"),
        (r#"{"name": "t", "shape": "Triangle", "params": [0, 0.5, 1], "height": 2}"#, "height 2 is outside [0, 1]"),
        (r#"{"name": "t", "shape": "Function", "formula": "sin(nosuch)"}"#, "reads `nosuch`, which is no variable"),
    ];
    for (term, want) in cases {
        let e = json(term);
        assert!(e.contains(want), "{term}: {e}");
        assert!(e.contains("variable `x`") || e.contains("engine.inputs[0].terms[0]"), "{e}");
    }
    // A Function of the engine's own variables is fine.
    parse_engine(
        &kb(r#"{"name": "t", "shape": "Function", "formula": "x * y"}"#),
        EngineFormat::Json,
        ReadOptions::default(),
    )
    .unwrap();
}

#[test]
fn ranges_must_be_finite_intervals() {
    let good = r#"{"name": "t", "shape": "Triangle", "params": [0, 0.5, 1]}"#;
    for (range, shown) in
        [(r#"[0, "inf"]"#, "[0, inf]"), ("[1, 1]", "[1, 1]"), (r#"["nan", 1]"#, "[NaN, 1]"), ("[2, 1]", "[2, 1]")]
    {
        let text = kb(good).replacen("[0, 1]", range, 1);
        let e = refused(&text, EngineFormat::Json, ReadOptions::default());
        assert!(e.contains(&format!("variable `x`: range {shown} is not an interval")), "{e}");
    }
}

#[test]
fn resolutions_are_bounded_before_anything_is_allocated() {
    let good = kb(r#"{"name": "t", "shape": "Triangle", "params": [0, 0.5, 1]}"#);
    let e = refused(
        &good,
        EngineFormat::Json,
        ReadOptions { resolution: Some(10_000_000_000_000), ..ReadOptions::default() },
    );
    assert!(e.contains("output `y`: resolution 10000000000000 is outside 1..=1000000"), "{e}");
    let text = good.replace("Centroid 100", "MeanOfMaximum 4294967296");
    assert!(refused(&text, EngineFormat::Json, ReadOptions::default()).contains("resolution 4294967296"));
}

const FIS: &str = "[System]
Name='t'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=1
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 1]
NumMFs=1
MF1='t':'trimf',[0 0.5 1]

[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='a':'trimf',[0 0.5 1]

[Rules]
1, 1 (1) : 1
";

#[test]
fn fis_counts_must_match_the_sections() {
    parse_engine(FIS, EngineFormat::Fis, ReadOptions::default()).unwrap();
    let fis = |from: &str, to: &str| {
        assert_eq!(FIS.matches(from).count(), 1, "{from}");
        refused(&FIS.replace(from, to), EngineFormat::Fis, ReadOptions::default())
    };
    assert_eq!(fis("NumInputs=1", "NumInputs=3"), "4: NumInputs=3, but the file has 1 inputs");
    assert_eq!(fis("NumOutputs=1", "NumOutputs=0"), "5: NumOutputs=0, but the file has 1 outputs");
    assert_eq!(fis("NumRules=1", "NumRules=2"), "6: NumRules=2, but the file has 1 rules");
    assert_eq!(fis("NumMFs=1\nMF1='t'", "NumMFs=4\nMF1='t'"), "16: NumMFs=4, but the file has 1 MFs");
    assert_eq!(fis("1, 1 (1) : 1\n", ""), "6: NumRules=1, but the file has 0 rules");
    let no_rules = FIS.replace("NumRules=1\n", "").replace("[Rules]\n1, 1 (1) : 1\n", "");
    assert_eq!(refused(&no_rules, EngineFormat::Fis, ReadOptions::default()), "no [Rules] section");
}

/// Deep nesting and long chains were stack overflows (exit 134); they are refused before
/// parsing, in a child process so a crash would show as one.
#[test]
fn nesting_and_chains_are_bounded_not_stack_overflows() {
    use crate::common::{qfi, stderr};
    let dir = tempfile::tempdir().unwrap();
    let n = 100_000;
    let function = |formula: String| kb(&format!(r#"{{"name": "t", "shape": "Function", "formula": "{formula}"}}"#));
    let rule = |antecedent: String| {
        kb(r#"{"name": "t", "shape": "Triangle", "params": [0, 0.5, 1]}"#)
            .replace("if x is t then y is a", &format!("if {antecedent} then y is a"))
    };
    let cases = [
        (
            function(format!("{}x{}", "(".repeat(10_000), ")".repeat(10_000))),
            "formula has 20001 tokens, over the limit of 1024",
        ),
        (function(vec!["x"; n].join("+")), "formula has 199999 tokens"),
        (function(format!("{}x", "-".repeat(n))), "formula has 100001 tokens"),
        (rule(vec!["x is t"; n].join(" and ")), "propositions in a rule: 100000, over the limit of 256"),
        (
            rule(format!("{}x is t{}", "(".repeat(n), ")".repeat(n))),
            "nesting of parentheses: 100000, over the limit of 64",
        ),
    ];
    for (k, (text, want)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("k{k}.json"));
        std::fs::write(&path, text).unwrap();
        for args in [vec!["kb", "show"], vec!["kb", "convert"]] {
            let mut a = args.clone();
            a.push(path.to_str().unwrap());
            let out = dir.path().join(format!("k{k}.fll"));
            if args[1] == "convert" {
                a.push(out.to_str().unwrap());
            }
            let o = qfi(&a);
            assert_eq!(o.status.code(), Some(2), "{args:?} {k}: {}", stderr(&o));
            assert!(stderr(&o).contains(want), "{}", stderr(&o));
            assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
            assert!(!out.exists());
        }
    }
    // Within the limits a rule of many propositions and a nested formula still read.
    let many = rule(vec!["x is t"; 200].join(" and "));
    parse_engine(&many, EngineFormat::Json, ReadOptions::default()).unwrap();
    let nested = function(format!("{}x{}", "(".repeat(60), ")".repeat(60)));
    parse_engine(&nested, EngineFormat::Json, ReadOptions::default()).unwrap();
}

/// Sizes and periods that crashed, aborted on allocation, ran for hours or panicked: refused
/// in one line, exit 2, before anything runs.
#[test]
fn unbounded_sizes_and_bad_periods_are_refused_up_front() {
    use crate::common::{qfi, stderr};
    let dir = tempfile::tempdir().unwrap();
    let gate_csv = dir.path().join("g.csv");
    std::fs::write(&gate_csv, "kp1,kd1,ki1,kp2,kd2,ki2\n1,2,3,4,5,6\n").unwrap();
    let gate_nan = dir.path().join("g2.csv");
    std::fs::write(&gate_nan, "kp1,kd1,ki1,kp2,kd2,ki2\n1,2,3,4,5,6\nnan,inf,3,4,5,6\n").unwrap();
    let ts = dir.path().join("ts.csv");
    let mut text = String::from("t,e,de,ie,kp,kd,ki\n");
    for k in 0..20 {
        text.push_str(&format!("{},{},0.1,0,{},1,1\n", k as f64 * 0.01, 0.01 * k as f64, 10 + k));
    }
    std::fs::write(&ts, text).unwrap();
    let (g, g2, t) = (gate_csv.to_str().unwrap(), gate_nan.to_str().unwrap(), ts.to_str().unwrap());
    let out = dir.path().join("o.json");
    let o = out.to_str().unwrap();
    let pid = ["simulate", "--controller", "pid:120,12,30", "--set"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        ([&pid[..], &["delay=1e9"]].concat(), "delay: 1000000000 s is not shorter than the run (20 s)"),
        ([&pid[..], &["delay=1e5"]].concat(), "delay: 100000 s is not shorter than the run"),
        ([&pid[..], &["duration=1e9"]].concat(), "over the limit of 2000000 samples or 100000000 steps per run"),
        ([&pid[..], &["dt=1e-12"]].concat(), "20000000000000 integration steps, over the limit"),
        ([&pid[..], &["duration=0.004"]].concat(), "duration: 0.004 s is shorter than one control sample"),
        (vec!["gate", "--input", g, "--ts", "0"], "ts: expected a sample period in (0, 3600] s, found 0.0"),
        (vec!["gate", "--input", g, "--ts", "nan"], "found NaN"),
        (vec!["gate", "--input", g, "--ts", "1e-12"], "dt / ts: 50000000000 samples, over the limit of 100000"),
        (vec!["gate", "--input", g2], "g2.csv: data row 2: `kp1` is NaN (expected finite FC outputs)"),
        (vec!["sco", "train", "--ts", t, "--levels", "100000000", "--out", o], "--levels: expected 2..=1000"),
        (vec!["kb", "eval", "kb/cartpole/kb1.json", "--values", "100000000000"], "--values: expected 1..=10000000"),
        (
            vec![
                "quantum",
                "grover",
                "--qubits",
                "10",
                "--marked",
                "1",
                "--method",
                "reduced",
                "--iterations",
                "1000000000000",
            ],
            "--iterations: expected at most 10000000",
        ),
    ];
    for (args, want) in cases {
        let r = qfi(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", stderr(&r));
        assert!(stderr(&r).contains(want), "{args:?}: {}", stderr(&r));
        assert_eq!(stderr(&r).lines().count(), 1, "{}", stderr(&r));
    }
    assert!(!out.exists());
}

/// Untidy edges (#15): an output that cannot be written is refused before the run, not after
/// it; nothing already there is replaced first; converting a file onto itself is refused; a
/// link stays a link; a killed writer's temporary file is cleaned up by the next write.
#[test]
fn outputs_are_checked_first_and_written_tidily() {
    use crate::common::{qfi, stderr};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run_csv = d.join("run.csv");
    std::fs::write(&run_csv, "kept\n").unwrap();
    let missing = d.join("no/such/dir/x.json");
    let (m, r) = (missing.to_str().unwrap(), run_csv.to_str().unwrap());
    let bad_plot = d.join("no/p.png");
    let cases: Vec<(Vec<&str>, String)> = vec![
        (vec!["sco", "pid", "--situations", "S1", "--out", m], format!("--out: {m}: no directory")),
        (vec!["sco", "train", "--ts", "x.csv", "--out", m], format!("--out: {m}: no directory")),
        (
            vec!["simulate", "--controller", "pid:120,12,30", "--out", r, "--plot", bad_plot.to_str().unwrap()],
            "--plot:".to_string(),
        ),
        (vec!["sco", "train", "--ts", "x.csv", "--out", d.to_str().unwrap()], "is a directory".to_string()),
    ];
    for (args, want) in cases {
        let o = qfi(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(&want), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(std::fs::read_to_string(&run_csv).unwrap(), "kept\n", "simulate replaced its --out before failing");

    let kb = d.join("k.json");
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/kb/cartpole/kb1.json"), &kb).unwrap();
    let before = std::fs::read(&kb).unwrap();
    let link = d.join("same.json");
    std::os::unix::fs::symlink(&kb, &link).unwrap();
    for out in [&kb, &link] {
        let o = qfi(&["kb", "convert", kb.to_str().unwrap(), out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("is the file INPUT"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(&kb).unwrap(), before);

    let real = d.join("real.fll");
    let via = d.join("via.fll");
    std::os::unix::fs::symlink("real.fll", &via).unwrap();
    let stale = d.join(".real.fll.qfi-999999999-0123456789abcdef.tmp");
    std::fs::write(&stale, "half").unwrap();
    let o = qfi(&["kb", "convert", kb.to_str().unwrap(), via.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&via).unwrap().file_type().is_symlink(), "the link was replaced");
    assert!(std::fs::read_to_string(&real).unwrap().starts_with("Engine:"));
    assert!(!stale.exists(), "a dead writer's temporary file was left");
}

/// A 20-MB line was echoed whole in the error; a UTF-8 byte-order mark was accepted in a CSV
/// but refused elsewhere.
#[test]
fn long_lines_are_elided_and_a_byte_order_mark_is_read_past() {
    use crate::common::{qfi, stderr};
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.fll");
    std::fs::write(&big, format!("Engine: x\nInputVariable: {}\n", "a".repeat(20_000_000))).unwrap();
    let o = qfi(&["kb", "show", big.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.len() < 1000 && e.trim_end().lines().count() == 1, "{} bytes", e.len());
    assert!(e.contains("characters left out"), "{e}");
    let bom = dir.path().join("bom.json");
    let kb = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/kb/cartpole/kb1.json")).unwrap();
    std::fs::write(&bom, [b"\xef\xbb\xbf".as_slice(), &kb].concat()).unwrap();
    let o = qfi(&["kb", "show", bom.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}
