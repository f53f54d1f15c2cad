//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

use qfi::fuzzy::Engine;
use qfi::fuzzy::format::dataset::Dataset;

pub mod c;
pub mod conversions;
pub mod fis_gen;
pub mod matlab;
pub mod peers;

#[allow(unused_imports)]
pub use peers::{DEBIAN_EXAMPLES, fll_with_fld};

/// Per output column: how many rows differ from the dataset by more than `tol` (NaN matches
/// NaN, infinities match themselves), and the largest finite difference.
pub fn mismatches(engine: &Engine, ds: &Dataset, tol: f64, grid: bool) -> Vec<(String, usize, f64)> {
    let ins = ds.input_columns(engine).unwrap();
    let outs = ds.output_columns(engine).unwrap();
    let mut ev = if grid { engine.evaluator() } else { qfi::fuzzy::Evaluator::general(engine) };
    let mut counts = vec![(0usize, 0.0f64); outs.len()];
    let mut x = vec![0.0; ins.len()];
    for row in &ds.rows {
        for (k, &c) in ins.iter().enumerate() {
            x[k] = row[c];
        }
        let y = ev.evaluate(&x);
        for (j, &c) in outs.iter().enumerate() {
            let (a, b) = (y[j], row[c]);
            let same = (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= tol;
            if !same {
                counts[j].0 += 1;
            }
            if a.is_finite() && b.is_finite() {
                counts[j].1 = counts[j].1.max((a - b).abs());
            }
        }
    }
    engine.outputs.iter().zip(counts).map(|(o, (n, m))| (o.name.clone(), n, m)).collect()
}

/// Runs the built `qfi` in the repository root.
pub fn qfi(args: &[&str]) -> Output {
    qfi_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// Runs the binary with `args` from the directory `dir`.
pub fn qfi_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qfi")).args(args).current_dir(dir).output().unwrap()
}

/// A short teaching signal (S1, two segments, one generation of four) written to `out`.
pub fn short_teaching_signal(out: &Path) {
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
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "sco teach: {}", stderr(&o));
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts a refusal as the project makes them: exit 2 and one line on stderr naming `expected`.
pub fn assert_refused(o: &Output, expected: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains(expected), "expected `{expected}` in `{err}`");
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
