//! `.fis` files as MATLAB users have them: NOT conclusions, names qfi's identifiers cannot
//! hold, files in Windows-1252. Each case is a small file of the project's own; the MATLAB
//! value is computed here from MATLAB's definition.

use std::path::{Path, PathBuf};

use super::common;
use qfi::fuzzy::format::{ReadOptions, read_engine};
use qfi::fuzzy::{Engine, Semantics};

/// One input `x` on [0, 1] (`hi` = trimf [0 1 2], `never` = trimf [5 6 7]), one output `y` on
/// [0, 1] (`lo` = trimf [−1 0 1]); `1, -1 (1) : 1` (x is hi → y is NOT lo) and `2, 1 (1) : 1`.
const NOT_LO: &str = "[System]
Name='t'
Type='mamdani'
Version=2.0
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 1]
NumMFs=2
MF1='hi':'trimf',[0 1 2]
MF2='never':'trimf',[5 6 7]

[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='lo':'trimf',[-1 0 1]

[Rules]
1, -1 (1) : 1
2, 1 (1) : 1
";

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn eval_rows(engine: &Engine, xs: &[f64]) -> Vec<f64> {
    let mut ev = engine.evaluator();
    xs.iter().map(|&x| ev.evaluate(&[x])[0]).collect()
}

/// MATLAB's value of [`NOT_LO`] at `x`: the set min(μ_hi(x), 1 − μ_lo(y)) at 101 points of
/// [0, 1], its centroid Σμy/Σμ (MATLAB's middle of the range if empty).
fn matlab_not_lo(x: f64) -> f64 {
    let tri = |v: f64, a: f64, b: f64, c: f64| ((v - a) / (b - a)).min((c - v) / (c - b)).max(0.0);
    let w = tri(x, 0.0, 1.0, 2.0);
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..=100 {
        let y = i as f64 / 100.0;
        let mu = w.min(1.0 - tri(y, -1.0, 0.0, 1.0));
        num += mu * y;
        den += mu;
    }
    if den == 0.0 { 0.5 } else { num / den }
}

#[test]
fn a_not_conclusion_of_a_mamdani_rule_implies_the_complemented_output_set() {
    let dir = tempfile::tempdir().unwrap();
    let fis = write(dir.path(), "t.fis", NOT_LO.as_bytes());
    let engine = read_engine(&fis, ReadOptions::default()).unwrap();
    assert_eq!(engine.semantics, Semantics::Matlab);
    // The number, and MATLAB's definition over the range (x = 0: no rule fires).
    assert!((matlab_not_lo(0.6) - 0.631229).abs() < 5e-7, "{}", matlab_not_lo(0.6));
    let xs: Vec<f64> = (0..=40).map(|k| k as f64 / 40.0).collect();
    let got = eval_rows(&engine, &xs);
    for (x, g) in xs.iter().zip(&got) {
        let want = matlab_not_lo(*x);
        assert!((g - want).abs() <= 1e-12, "x = {x}: qfi {g}, MATLAB {want}");
    }
    // fuzzylite's reading of the same file applies NOT to the degree instead: 1 − 0.6 = 0.4
    // implied on `lo`, another number.
    let fl =
        read_engine(&fis, ReadOptions { semantics: Some(Semantics::Fuzzylite), ..ReadOptions::default() }).unwrap();
    let y = fl.evaluator().evaluate(&[0.6])[0];
    assert!((y - matlab_not_lo(0.6)).abs() > 0.1, "fuzzylite's reading {y}");

    // `kb eval` says the same.
    let inputs = write(dir.path(), "x.csv", b"x\n0.6\n");
    let o = common::qfi(&["kb", "eval", fis.to_str().unwrap(), "--input", inputs.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(common::stdout(&o), "x y\n0.600000000 0.631229314\n");

    // Through every format and back, and into C: the same numbers. `.json` and `.fis` keep
    // MATLAB's semantics; `.fll` is fuzzylite's, so the conversion says the outputs change
    // and the way back restores them.
    let convert = |from: &Path, to: &str| -> (PathBuf, String) {
        let out = dir.path().join(to);
        let o = common::qfi(&["kb", "convert", from.to_str().unwrap(), out.to_str().unwrap()]);
        assert!(o.status.success(), "{to}: {}", common::stderr(&o));
        (out, common::stderr(&o))
    };
    let (json, said) = convert(&fis, "t.json");
    assert!(said.is_empty(), "{said}");
    let (back, said) = convert(&json, "back.fis");
    assert!(said.is_empty(), "{said}");
    let (fll, said) = convert(&fis, "t.fll");
    assert!(said.contains("a hedge in a conclusion modifies the degree (modified the output set)"), "{said}");
    assert!(said.contains("the outputs differ"), "{said}");
    let (again, _) = convert(&fll, "again.fis");
    for p in [&json, &back, &again] {
        let e = read_engine(p, ReadOptions::default()).unwrap();
        assert_eq!(eval_rows(&e, &xs), got, "{}", p.display());
    }
    assert!(std::fs::read_to_string(&back).unwrap().contains("1.00, -1.00 (1) : 1"));
    let json_text = std::fs::read_to_string(&json).unwrap();
    assert!(json_text.contains("then y is not lo"), "{json_text}");
    assert!(common::c::max_difference(&json, "double", 400) == 0.0, "the C module differs from kb eval");
}

#[test]
fn conclusions_under_matlab_semantics_are_independent_and_a_sugeno_not_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Two Mamdani outputs, one rule concluding NOT on the first and plainly on the second:
    // fuzzylite would carry the NOT's 1 − w into the second conclusion; MATLAB does not.
    let two = NOT_LO
        .replace("NumOutputs=1", "NumOutputs=2")
        .replace("[Rules]", "[Output2]\nName='z'\nRange=[0 1]\nNumMFs=1\nMF1='lo':'trimf',[-1 0 1]\n\n[Rules]")
        .replace("1, -1 (1) : 1", "1, -1 1 (1) : 1")
        .replace("2, 1 (1) : 1", "2, 1 1 (1) : 1");
    let fis = write(dir.path(), "two.fis", two.as_bytes());
    let e = read_engine(&fis, ReadOptions::default()).unwrap();
    let one = read_engine(&write(dir.path(), "one.fis", NOT_LO.as_bytes()), ReadOptions::default()).unwrap();
    // z is `lo` at degree μ_hi(x): min(w, 1 − y) over the points.
    let plain = |x: f64| {
        let w = (1.0 - (x - 1.0).abs()).max(0.0);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..=100 {
            let y = i as f64 / 100.0;
            let mu = w.min(1.0 - y);
            num += mu * y;
            den += mu;
        }
        num / den
    };
    let mut ev = e.evaluator();
    let mut ev1 = one.evaluator();
    for x in [0.2, 0.5, 0.6, 0.9, 1.0] {
        let out = ev.evaluate(&[x]).to_vec();
        assert_eq!(out[0], ev1.evaluate(&[x])[0], "x = {x}");
        assert!((out[1] - plain(x)).abs() < 1e-12, "x = {x}: z {} MATLAB {}", out[1], plain(x));
    }
    // A NOT conclusion of a Sugeno output: MATLAB refuses it, and so does qfi (exit 2, the
    // line named); fuzzylite's reading (`--semantics fuzzylite`) takes it as a hedge.
    let sugeno = "[System]\nName='s'\nType='sugeno'\nNumInputs=1\nNumOutputs=1\nNumRules=1\nAndMethod='min'\nOrMethod='max'\nImpMethod='prod'\nAggMethod='sum'\nDefuzzMethod='wtaver'\n\n[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\nMF1='hi':'trimf',[0 1 2]\n\n[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='c':'constant',[0.3]\n\n[Rules]\n1, -1 (1) : 1\n";
    let s = write(dir.path(), "s.fis", sugeno.as_bytes());
    let o = common::qfi(&["kb", "show", s.to_str().unwrap()]);
    common::assert_refused(&o, "s.fis:26: rule: output index `-1` of `y`");
    assert!(common::stderr(&o).contains("a NOT consequent in a Sugeno rule"), "{}", common::stderr(&o));
    let o = common::qfi(&["kb", "show", s.to_str().unwrap(), "--semantics", "fuzzylite"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // `any` (.99) concludes nothing.
    let any = write(dir.path(), "any.fis", NOT_LO.replace("1, -1 (1)", "1, 1.99 (1)").as_bytes());
    let o = common::qfi(&["kb", "show", any.to_str().unwrap()]);
    common::assert_refused(&o, "`any` (.99) is no conclusion");
}
