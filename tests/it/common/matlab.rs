//! The MATLAB suite (`tests/matlab/engines`: `.fis` engines with inputs and outputs that GNU
//! Octave's fuzzy-logic-toolkit computed) and how its rows are read, written and compared.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use qfi::fuzzy::Engine;

pub const TOLERANCE: f64 = 1e-9;

pub fn suite_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/matlab/engines")
}

pub fn suite() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(suite_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fis"))
        .collect();
    v.sort();
    v
}

pub fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|x| x.trim().parse::<f64>().unwrap()).collect())
        .collect()
}

pub fn write_rows(path: &Path, rows: &[Vec<f64>]) {
    let mut s = String::new();
    for r in rows {
        let cells: Vec<String> = r.iter().map(|x| format!("{x:?}")).collect();
        let _ = writeln!(s, "{}", cells.join(","));
    }
    std::fs::write(path, s).unwrap();
}

/// Per (row, output), 0-based, whose reference the script found decided by rounding
/// (`ENGINE.ties.csv` beside the outputs, 1-based): the interval of results it accepts there.
pub type Ties = BTreeMap<(usize, usize), (f64, f64)>;

pub fn ties(out: &Path) -> Ties {
    let path = out.with_file_name(out.file_name().unwrap().to_string_lossy().replace(".out.csv", ".ties.csv"));
    if !path.exists() {
        return Ties::new();
    }
    read_rows(&path).iter().map(|r| ((r[0] as usize - 1, r[1] as usize - 1), (r[2], r[3]))).collect()
}

/// The largest |qfi − reference| over the rows (at a tie, the distance to the accepted
/// interval), and the first row beyond the tolerance.
pub fn compare(engine: &Engine, inputs: &[Vec<f64>], reference: &[Vec<f64>], ties: &Ties) -> (f64, Option<String>) {
    assert_eq!(inputs.len(), reference.len(), "{}: rows", engine.name);
    let mut ev = engine.evaluator();
    let (mut worst, mut first) = (0.0f64, None);
    for (row, (x, want)) in inputs.iter().zip(reference).enumerate() {
        let got = ev.evaluate(x);
        for (j, (g, w)) in got.iter().zip(want).enumerate() {
            let (lo, hi) = ties.get(&(row, j)).copied().unwrap_or((*w, *w));
            let d = if g.is_nan() || w.is_nan() {
                f64::INFINITY
            } else if (lo..=hi).contains(g) {
                0.0
            } else {
                (g - w).abs().min((g - lo).abs()).min((g - hi).abs())
            };
            worst = worst.max(d);
            if d > TOLERANCE && first.is_none() {
                first = Some(format!("row {} {x:?}: output {j} qfi {g} reference {w}", row + 1));
            }
        }
    }
    (worst, first)
}
