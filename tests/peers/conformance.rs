//! Conformance with fuzzylite's reference data: every example engine that Debian's `fuzzylite`
//! package installs with a `.fld` reproduces it to 1e-6, on the general path and on whatever
//! path `Engine::evaluator` picks. A case that cannot match is pinned to its exact mismatch
//! counts, with the reason. The one case fuzzylite 7 regenerated comes from pyfuzzylite's wheel,
//! and the benchmark grid KB is evaluated by the `fuzzylite` command itself.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use qfi::fuzzy::Semantics;
use qfi::fuzzy::format::dataset::{read_dataset, to_fld};
use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, read_engine};

const TOLERANCE: f64 = 1e-6;

/// (case, output) → mismatching rows that are expected, and why.
fn pinned() -> BTreeMap<(&'static str, &'static str), (usize, &'static str)> {
    // Debian ships fuzzylite 6.0, whose Tsukamoto inverses of Sigmoid, SShape/ZShape and
    // Concave were wrong (fixed in fuzzylite 7, commit 06f346b7 "Fix: Bugs in Tsukamoto
    // terms", Oct 2024). qfi implements the fixed inverses: the fuzzylite-7 copy of this case,
    // which pyfuzzylite 8 ships, matches every row (`tsukamoto_reproduces_fuzzylite_7`). Ramps
    // is unaffected.
    const WHY: &str = "fuzzylite 6.0 Tsukamoto inverse bug, fixed in fuzzylite 7";
    BTreeMap::from([
        (("tsukamoto/tsukamoto", "Sigmoids"), (104, WHY)),
        (("tsukamoto/tsukamoto", "ZSShapes"), (512, WHY)),
        (("tsukamoto/tsukamoto", "Concaves"), (1024, WHY)),
    ])
}

fn case_name(root: &Path, fll: &Path) -> String {
    fll.strip_prefix(root).unwrap().with_extension("").to_string_lossy().into_owned()
}

fn check_dir(root: &Path, pins: &BTreeMap<(&str, &str), (usize, &str)>) -> Vec<String> {
    let cases: Vec<PathBuf> = common::fll_with_fld(root);
    assert!(!cases.is_empty(), "no .fll/.fld pairs under {}", root.display());
    let mut problems = Vec::new();
    for fll in &cases {
        let name = case_name(root, fll);
        let engine = match read_engine(fll, ReadOptions::default()) {
            Ok(e) => e,
            Err(e) => {
                problems.push(format!("{name}: cannot load: {e}"));
                continue;
            }
        };
        let ds = read_dataset(&fll.with_extension("fld")).unwrap();
        for grid in [false, true] {
            for (output, count, max_err) in common::mismatches(&engine, &ds, TOLERANCE, grid) {
                let expected = pins.get(&(name.as_str(), output.as_str())).map_or(0, |p| p.0);
                if count != expected {
                    problems.push(format!(
                        "{name} / {output} ({} path): {count} mismatching rows, expected {expected} (max |Δ| {max_err:.2e})",
                        if grid { "chosen" } else { "general" }
                    ));
                }
            }
        }
    }
    problems
}

/// Needs Debian's fuzzylite examples.
pub fn debian_fuzzylite_examples_reproduce_their_fld() {
    let root = Path::new(common::DEBIAN_EXAMPLES);
    let cases = common::fll_with_fld(root);
    assert_eq!(cases.len(), 18, "Debian's fuzzylite 6.0 package installs 18 engines with reference data");
    let problems = check_dir(root, &pinned());
    assert!(problems.is_empty(), "conformance failures:\n{}", problems.join("\n"));
}

/// Needs pyfuzzylite's examples: its Tsukamoto case is fuzzylite 7's, made after the fix of
/// the inverses, and every row of it matches.
pub fn tsukamoto_reproduces_fuzzylite_7() {
    let root = common::peers::pyfuzzylite_examples().expect("pyfuzzylite's examples");
    let fll = root.join("tsukamoto/tsukamoto.fll");
    let engine = read_engine(&fll, ReadOptions::default()).unwrap();
    let ds = read_dataset(&fll.with_extension("fld")).unwrap();
    assert_eq!(ds.rows.len(), 1024);
    for grid in [false, true] {
        for (output, count, max_err) in common::mismatches(&engine, &ds, TOLERANCE, grid) {
            assert_eq!(count, 0, "tsukamoto / {output} (grid {grid}): {count} rows differ (max |Δ| {max_err:.2e})");
        }
    }
}

/// Needs Debian's fuzzylite examples. The .fld files were generated from the .fll; a .fis
/// cannot hold the resolution of an integral defuzzifier, so it is supplied from the .fll.
pub fn fis_copies_match_when_given_the_resolution() {
    let root = Path::new(common::DEBIAN_EXAMPLES);
    // Cases a .fis cannot express, with the reason.
    let unsupported: BTreeMap<&str, &str> = BTreeMap::from([
        ("mamdani/Laundry", "rules read output variables (chained engine)"),
        ("mamdani/SimpleDimmerChained", "rules read output variables (chained engine)"),
        ("mamdani/SimpleDimmerInverse", "two outputs with different resolutions (Centroid 200 and 500)"),
        ("takagi-sugeno/approximation", "lock-previous and Function terms"),
    ]);
    let mut problems = Vec::new();
    let mut checked = 0;
    for fll in common::fll_with_fld(root) {
        let fis = fll.with_extension("fis");
        let name = case_name(root, &fll);
        if !fis.exists() {
            continue;
        }
        let from_fll = read_engine(&fll, ReadOptions::default()).unwrap();
        let resolution = from_fll.outputs.iter().find_map(|o| o.defuzzifier.and_then(|d| d.resolution()));
        // fuzzylite's .fis cases hold fuzzylite's numbers: read as fuzzylite reads a .fis.
        let result = read_engine(&fis, ReadOptions { resolution, semantics: Some(Semantics::Fuzzylite) });
        let ds = read_dataset(&fll.with_extension("fld")).unwrap();
        let bad: Vec<String> = match &result {
            Ok(engine) => common::mismatches(engine, &ds, TOLERANCE, true)
                .into_iter()
                .filter(|(output, count, _)| {
                    let pinned = pinned().get(&(name.as_str(), output.as_str())).map_or(0, |p| p.0);
                    *count != pinned
                })
                .map(|(o, c, m)| format!("{o}: {c} rows (max |Δ| {m:.2e})"))
                .collect(),
            Err(e) => vec![format!("cannot load: {e}")],
        };
        match (unsupported.get(name.as_str()), bad.is_empty()) {
            (None, true) => checked += 1,
            (None, false) => problems.push(format!("{name}.fis: {}", bad.join("; "))),
            (Some(_), false) => {}
            (Some(why), true) => {
                problems.push(format!("{name}.fis now matches; remove it from the unsupported list ({why})"))
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(checked >= 12, "only {checked} .fis cases checked");
}

/// Needs the fuzzylite command: the benchmark grid KB (`gallery::grid_kb(9)`, the engine of
/// `benches/README.md`'s speed figures), written as `.fll`, and 10⁴ random inputs of
/// `gallery::grid_inputs`, evaluated by fuzzylite and by qfi's grid path.
pub fn the_benchmark_grid_kb_evaluates_as_fuzzylite_does() {
    let dir = tempfile::tempdir().unwrap();
    let engine = qfi::fuzzy::gallery::grid_kb(9);
    assert!(engine.evaluator().uses_grid());
    assert_eq!(engine.rule_count(), 729);
    let fll = dir.path().join("grid729.fll");
    std::fs::write(&fll, engine_to_string(&engine, EngineFormat::Fll)).unwrap();
    let inputs = dir.path().join("grid729-inputs.fld");
    let rows = qfi::fuzzy::gallery::grid_inputs(&engine, 10_000, 1);
    let names: Vec<String> = engine.inputs.iter().map(|v| v.name.clone()).collect();
    std::fs::write(&inputs, to_fld(&names, &rows, 9)).unwrap();
    let out = dir.path().join("grid729.fld");
    common::peers::fuzzylite_eval(&fll, &inputs, &out);
    let ds = read_dataset(&out).unwrap();
    let report = qfi::fuzzy::batch::check(&engine, &ds, TOLERANCE).unwrap();
    assert_eq!(report.rows, 10_000);
    assert!(report.mismatches.is_empty(), "{} mismatches, max |Δ| {}", report.mismatches.len(), report.max_abs_error);
}
