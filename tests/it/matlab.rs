//! MATLAB semantics: the `.fis` engines of `tests/matlab/engines` against reference outputs
//! made outside qfi with GNU Octave's fuzzy-logic-toolkit (how: `tests/matlab/README.md`).
//! The round trip of every kind of engine qfi writes as `.fis` through Octave itself needs
//! Octave: it is in the `peers` test binary (`tests/peers/octave.rs`).

use std::fmt::Write as _;
use std::path::Path;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::common;
use common::matlab::{Ties, compare, read_rows, suite, suite_dir, ties};
use qfi::fuzzy::format::{ReadOptions, read_engine};
use qfi::fuzzy::{NoRuleFired, Semantics};

#[test]
fn fis_engines_evaluate_as_matlab_does() {
    let mut problems = Vec::new();
    let (mut engines, mut rows, mut differ_under_fuzzylite, mut tie_count) = (0, 0, Vec::new(), 0);
    for fis in suite() {
        let name = fis.file_stem().unwrap().to_string_lossy().into_owned();
        let engine = read_engine(&fis, ReadOptions::default()).unwrap();
        assert_eq!(engine.semantics, Semantics::Matlab, "{name}: a .fis is read with MATLAB's semantics");
        let inputs = read_rows(&fis.with_extension("in.csv"));
        let reference = read_rows(&fis.with_extension("out.csv"));
        let tied = ties(&fis.with_extension("out.csv"));
        tie_count += tied.len();
        // Held to the reference exactly, even where rounding decides (qfi computes the
        // aggregated set as the toolkit does, to the bit, and samples its linspace).
        let (worst, first) = compare(&engine, &inputs, &reference, &Ties::new());
        if let Some(f) = first {
            problems.push(format!("{name}: max |Δ| {worst:.3e}; {f}"));
        }
        // The grid fast path and the general one agree here too (the Sugeno engines are not
        // grids, so this holds the general path; the grid is compared in the next test).
        let fl =
            read_engine(&fis, ReadOptions { semantics: Some(Semantics::Fuzzylite), ..ReadOptions::default() }).unwrap();
        assert_eq!(fl.semantics, Semantics::Fuzzylite);
        if compare(&fl, &inputs, &reference, &tied).1.is_some() {
            differ_under_fuzzylite.push(name);
        }
        engines += 1;
        rows += inputs.len();
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(engines >= 8 && rows >= 3000, "{engines} engines, {rows} rows");
    assert!(tie_count * 20 <= rows, "{tie_count} of {rows} rows decided by rounding");
    // The reason for the semantics: under fuzzylite's conventions most of these differ.
    assert!(differ_under_fuzzylite.len() >= 6, "only {differ_under_fuzzylite:?} differ under fuzzylite semantics");
}

#[test]
fn matlab_semantics_on_the_grid_path_equals_the_general_path() {
    // A shipped grid KB under MATLAB's semantics: the fast path and the scan of every rule.
    // Its inputs unlocked and its outputs with MATLAB's default, so that past the ranges no
    // rule fires and the middle of the range is taken.
    let kb = Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/cartpole/kb1.json");
    let mut engine =
        read_engine(&kb, ReadOptions { semantics: Some(Semantics::Matlab), ..ReadOptions::default() }).unwrap();
    engine.inputs.iter_mut().for_each(|v| v.lock_range = false);
    engine.outputs.iter_mut().for_each(|o| o.no_rule_fired = NoRuleFired::MidRange);
    let mut fast = engine.evaluator();
    let mut general = qfi::fuzzy::Evaluator::general(&engine);
    assert!(fast.uses_grid());
    let mut rng = StdRng::seed_from_u64(16);
    let mut no_rule = 0;
    for _ in 0..20_000 {
        // Past the ranges too, where no rule fires and MATLAB's middle of the range is taken.
        let x: Vec<f64> =
            engine.inputs.iter().map(|v| v.min + (v.max - v.min) * (rng.random::<f64>() * 3.0 - 1.0)).collect();
        let (a, b) = (fast.evaluate(&x).to_vec(), general.evaluate(&x).to_vec());
        if !fast.rule_fired() {
            no_rule += 1;
            for (o, v) in engine.outputs.iter().zip(&a) {
                assert_eq!(*v, 0.5 * (o.min + o.max));
            }
        }
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() <= 1e-12 * p.abs().max(1.0), "{x:?}: {p} vs {q}");
        }
    }
    assert!(no_rule > 100, "{no_rule} inputs where no rule fired");
}

#[test]
fn kb_commands_name_honour_and_convert_the_semantics() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("matlab-cli");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tipper = suite_dir().join("tipper.fis");
    let t = tipper.to_str().unwrap();
    let show = common::qfi(&["kb", "show", t]);
    assert!(common::stdout(&show).contains("semantics: matlab"), "{}", common::stdout(&show));
    assert!(common::stdout(&show).contains("Centroid at 101 points"));
    let show = common::qfi(&["kb", "show", t, "--semantics", "fuzzylite", "--json"]);
    assert!(common::stdout(&show).contains(r#""semantics":"fuzzylite""#), "{}", common::stdout(&show));
    let bad = common::qfi(&["kb", "show", t, "--semantics", "octave"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(common::stderr(&bad).contains("expected fuzzylite or matlab"), "{}", common::stderr(&bad));

    // kb check against the Octave-made reference: passes as MATLAB, fails as fuzzylite.
    let inputs = read_rows(&tipper.with_extension("in.csv"));
    let outputs = read_rows(&tipper.with_extension("out.csv"));
    let mut fld = String::from("service food tip\n");
    for (x, y) in inputs.iter().zip(&outputs) {
        let _ = writeln!(fld, "{:?} {:?} {:?}", x[0], x[1], y[0]);
    }
    let against = dir.join("tipper.fld");
    std::fs::write(&against, fld).unwrap();
    let a = against.to_str().unwrap();
    let ok = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9"]);
    assert!(ok.status.success(), "{}{}", common::stdout(&ok), common::stderr(&ok));
    let off = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9", "--semantics", "fuzzylite"]);
    assert_eq!(off.status.code(), Some(1), "{}", common::stdout(&off));
    // --resolution counts points under MATLAB's semantics: 101 is the default.
    let same = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9", "--resolution", "101"]);
    assert!(same.status.success());
    let other = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9", "--resolution", "100"]);
    assert_eq!(other.status.code(), Some(1));

    // A `NumPoints=` key in [System] (some writers add it) is the number of points.
    let text = std::fs::read_to_string(&tipper).unwrap();
    for (value, ok) in [("51", true), ("1", false), ("many", false)] {
        let f = dir.join(format!("points{value}.fis"));
        std::fs::write(&f, text.replacen("NumRules=4", &format!("NumRules=4\nNumPoints={value}"), 1)).unwrap();
        let o = common::qfi(&["kb", "show", f.to_str().unwrap()]);
        if ok {
            assert!(common::stdout(&o).contains("Centroid at 51 points"), "{}", common::stdout(&o));
        } else {
            assert_eq!(o.status.code(), Some(2));
            assert!(
                common::stderr(&o).contains(":10: NumPoints: expected a count of at least 2"),
                "{}",
                common::stderr(&o)
            );
        }
    }

    // A native KB with a semantics it does not know is refused, naming the field.
    let kb = Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/demo/gain-schedule.json");
    let text =
        std::fs::read_to_string(&kb).unwrap().replacen(r#""engine": {"#, r#""engine": { "semantics": "octave","#, 1);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, text).unwrap();
    let o = common::qfi(&["kb", "show", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("engine.semantics") && common::stderr(&o).contains("octave"),
        "{}",
        common::stderr(&o)
    );
}

#[test]
fn a_controller_built_from_a_kb_evaluates_it_by_its_semantics() {
    // KB1 as MATLAB evaluates it (a .fis, and the same engine as JSON with "semantics":
    // "matlab") and as fuzzylite does, in one closed-loop run each: the two MATLAB forms give
    // the same run to the bit; the rules that fire below 1e-6 make the fuzzylite run differ.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("matlab-controller");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (fis, json) = (dir.join("kb1.fis"), dir.join("kb1-matlab.json"));
    assert!(common::qfi(&["kb", "convert", "kb/cartpole/kb1.json", fis.to_str().unwrap()]).status.success());
    assert!(common::qfi(&["kb", "convert", fis.to_str().unwrap(), json.to_str().unwrap()]).status.success());
    let run = |kb: &str| -> serde_json::Value {
        let c = format!("fc:{kb}");
        let o = common::qfi(&["simulate", "--situation", "S1", "--controller", &c, "--seed", "7", "--json"]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        serde_json::from_str::<serde_json::Value>(&common::stdout(&o)).unwrap()["metrics"].clone()
    };
    let (a, b, c) = (run(fis.to_str().unwrap()), run(json.to_str().unwrap()), run("kb/cartpole/kb1.json"));
    assert_eq!(a, b);
    assert_ne!(a["ise"], c["ise"]);
    let (x, y) = (a["ise"].as_f64().unwrap(), c["ise"].as_f64().unwrap());
    assert!((x - y).abs() < 1e-6 * y, "{x} vs {y}");
}

/// #36 item 4: `kb convert t.fll back.fis` warned, for every file converted that way, that
/// `back.fis` holds "a value where no rule fires other than the middle of the range" when the
/// value it wrote is the middle (`default: 15` for a range [0, 30]). Another value still warns.
#[test]
fn a_no_rule_value_at_the_middle_of_the_range_is_not_a_gap() {
    let dir = tempfile::tempdir().unwrap();
    let fll = |default: &str| {
        format!(
            "Engine: t\nInputVariable: x\n  enabled: true\n  range: 0.000 30.000\n  term: lo Triangle 0.000 0.000 30.000\n  term: hi Triangle 0.000 30.000 30.000\nOutputVariable: y\n  enabled: true\n  range: 0.000 30.000\n  aggregation: Maximum\n  defuzzifier: Centroid 100\n  default: {default}\n  lock-previous: false\n  term: a Triangle 0.000 0.000 30.000\n  term: b Triangle 0.000 30.000 30.000\nRuleBlock: r\n  enabled: true\n  conjunction: Minimum\n  disjunction: Maximum\n  implication: Minimum\n  activation: General\n  rule: if x is lo then y is a\n  rule: if x is hi then y is b\n"
        )
    };
    let gap = "a value where no rule fires other than the middle of the range";
    // NaN (fuzzylite's default) becomes MATLAB's mid-range in the conversion, which the
    // semantics warning says; it is no gap of the written file.
    for (default, warned) in [("15.000", false), ("12.000", true), ("nan", false)] {
        let src = dir.path().join("t.fll");
        std::fs::write(&src, fll(default)).unwrap();
        let out = dir.path().join("back.fis");
        let _ = std::fs::remove_file(&out);
        let o = common::qfi(&["kb", "convert", src.to_str().unwrap(), out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        assert_eq!(common::stderr(&o).contains(gap), warned, "default {default}: {}", common::stderr(&o));
        let nan_said = common::stderr(&o).contains("mid-range where no rule fires (was NaN)");
        assert_eq!(nan_said, default == "nan", "{}", common::stderr(&o));
    }
}
