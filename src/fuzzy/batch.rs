//! Whole-dataset operations behind `qfi kb eval | check | bench`: evaluate rows, compare with
//! expected outputs, time evaluation alone.

use std::time::Instant;

use super::engine::{Engine, Evaluator};
use super::format::FormatError;
use super::format::dataset::Dataset;

/// The input values of each row, in engine input order.
pub fn input_rows(engine: &Engine, ds: &Dataset) -> Result<Vec<Vec<f64>>, FormatError> {
    let cols = ds.input_columns(engine)?;
    Ok(ds.rows.iter().map(|r| cols.iter().map(|&c| r[c]).collect()).collect())
}

/// Evaluates each row of inputs; returns rows of inputs followed by outputs.
pub fn evaluate_rows(engine: &Engine, rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut ev = engine.evaluator();
    rows.iter()
        .map(|x| {
            let y = ev.evaluate(x);
            x.iter().chain(y.iter()).copied().collect()
        })
        .collect()
}

/// One output value that differs from the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// 0-based data row.
    pub row: usize,
    pub output: String,
    pub expected: f64,
    pub actual: f64,
}

/// The outcome of comparing an engine with a reference dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    pub rows: usize,
    pub tolerance: f64,
    /// Largest absolute difference over the values that are finite on both sides.
    pub max_abs_error: f64,
    pub mismatches: Vec<Mismatch>,
}

/// Whether two values agree: NaN with NaN, an infinity with itself, else within `tol`.
pub fn agrees(actual: f64, expected: f64, tol: f64) -> bool {
    (actual.is_nan() && expected.is_nan()) || actual == expected || (actual - expected).abs() <= tol
}

/// Evaluates the dataset's inputs and compares with its outputs.
pub fn check(engine: &Engine, ds: &Dataset, tolerance: f64) -> Result<CheckReport, FormatError> {
    check_with(engine.evaluator(), ds, tolerance)
}

/// [`check`] with a given evaluator (e.g. the general path).
pub fn check_with(mut ev: Evaluator<'_>, ds: &Dataset, tolerance: f64) -> Result<CheckReport, FormatError> {
    let engine = ev.engine();
    let ins = ds.input_columns(engine)?;
    let outs = ds.output_columns(engine)?;
    let mut report = CheckReport { rows: ds.rows.len(), tolerance, max_abs_error: 0.0, mismatches: Vec::new() };
    let mut x = vec![0.0; ins.len()];
    for (r, row) in ds.rows.iter().enumerate() {
        for (k, &c) in ins.iter().enumerate() {
            x[k] = row[c];
        }
        let y = ev.evaluate(&x);
        for (j, &c) in outs.iter().enumerate() {
            let (actual, expected) = (y[j], row[c]);
            if actual.is_finite() && expected.is_finite() {
                report.max_abs_error = report.max_abs_error.max((actual - expected).abs());
            }
            if !agrees(actual, expected, tolerance) {
                report.mismatches.push(Mismatch { row: r, output: engine.outputs[j].name.clone(), expected, actual });
            }
        }
    }
    Ok(report)
}

/// Timing of evaluation alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchReport {
    pub evaluations: usize,
    pub seconds: f64,
    pub ns_per_eval: f64,
    pub grid_fast_path: bool,
}

/// Evaluates every row `runs` times and times the loop (no parsing, no printing).
pub fn bench(mut ev: Evaluator<'_>, rows: &[Vec<f64>], runs: usize) -> BenchReport {
    let mut sink = 0.0;
    let start = Instant::now();
    for _ in 0..runs {
        for x in rows {
            let y = ev.evaluate(x);
            sink += y.first().copied().unwrap_or(0.0);
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    let evaluations = runs * rows.len();
    BenchReport {
        evaluations,
        seconds,
        ns_per_eval: if evaluations == 0 { 0.0 } else { seconds * 1e9 / evaluations as f64 },
        grid_fast_path: ev.uses_grid(),
    }
}
