//! Building the C module `qfi kb export-c` writes, and comparing it with `qfi kb eval`.

use std::path::{Path, PathBuf};
use std::process::Command;

use qfi::fuzzy::format::{ReadOptions, read_engine};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::{qfi, stderr};

/// A driver: rows of `N_INPUTS` numbers on stdin, `N_OUTPUTS` numbers out per row.
pub fn driver(name: &str) -> String {
    format!(
        r#"#include <stdio.h>
#include <stdlib.h>
#include "{name}.h"
int main(void) {{
    double in[{name}_INPUTS], out[{name}_OUTPUTS];
    char word[64];
    int i;
    for (;;) {{
        for (i = 0; i < {name}_INPUTS; i++) {{
            if (scanf("%63s", word) != 1) return 0;
            in[i] = strtod(word, NULL);
        }}
        {name}_eval(in, out);
        for (i = 0; i < {name}_OUTPUTS; i++) printf(i ? " %.17g" : "%.17g", out[i]);
        printf("\n");
    }}
}}
"#
    )
}

pub fn cc(dir: &Path, name: &str) -> PathBuf {
    std::fs::write(dir.join("driver.c"), driver(name)).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let exe = dir.join("driver");
    let o = Command::new(&cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-o"])
        .arg(&exe)
        .arg("driver.c")
        .arg(format!("{name}.c"))
        .arg("-lm")
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
    assert!(o.status.success(), "{name}.c does not build:\n{}", String::from_utf8_lossy(&o.stderr));
    exe
}

/// 10⁴ inputs over each input's range and a tenth beyond it, some on term vertices, and NaN.
pub fn inputs(kb: &Path, n: usize, seed: u64) -> (Vec<String>, Vec<Vec<f64>>) {
    let engine = read_engine(kb, ReadOptions::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let names = engine.inputs.iter().map(|v| v.name.clone()).collect();
    let rows = (0..n)
        .map(|k| {
            engine
                .inputs
                .iter()
                .map(|v| {
                    let (lo, hi) = if v.min.is_finite() && v.max.is_finite() { (v.min, v.max) } else { (-10.0, 10.0) };
                    let span = hi - lo;
                    match k % 50 {
                        0 => f64::NAN,
                        25 if rng.random_bool(0.5) => f64::NAN,
                        1..=5 => {
                            // A vertex of one of the terms, where fuzzylite's tolerant comparisons decide.
                            let params: Vec<f64> =
                                v.terms.iter().flat_map(|t| t.params()).filter(|p| p.is_finite()).collect();
                            if params.is_empty() { lo } else { params[rng.random_range(0..params.len())] }
                        }
                        _ => lo - 0.1 * span + 1.2 * span * rng.random::<f64>(),
                    }
                })
                .collect()
        })
        .collect();
    (names, rows)
}

/// Largest relative difference (to max(1, |y|)) between the C module and `qfi kb eval` on
/// `n` inputs; NaN must meet NaN.
pub fn max_difference(kb: &Path, real: &str, n: usize) -> f64 {
    let dir = tempfile_dir(kb, real);
    let name = "kb";
    let o =
        qfi(&["kb", "export-c", kb.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--name", name, "--real", real]);
    assert!(o.status.success(), "{}: {}", kb.display(), stderr(&o));
    let exe = cc(&dir, name);
    let (names, rows) = inputs(kb, n, 19);
    let mut text = names.join(" ") + "\n";
    for r in &rows {
        text += &r.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" ");
        text += "\n";
    }
    let fld = dir.join("inputs.fld");
    std::fs::write(&fld, &text).unwrap();
    let o = qfi(&["kb", "eval", kb.to_str().unwrap(), "--input", fld.to_str().unwrap(), "--decimals", "17"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let expected: Vec<Vec<f64>> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().skip(names.len()).map(|w| w.parse::<f64>().unwrap()).collect())
        .collect();
    let body: String = text.lines().skip(1).collect::<Vec<_>>().join("\n") + "\n";
    let rows_file = dir.join("rows.txt");
    std::fs::write(&rows_file, body).unwrap();
    let out = Command::new(&exe).stdin(std::fs::File::open(&rows_file).unwrap()).output().unwrap();
    assert!(out.status.success());
    let got: Vec<Vec<f64>> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().map(|w| w.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(got.len(), rows.len(), "{}: the C module answered {} of {} rows", kb.display(), got.len(), rows.len());
    let mut worst = 0.0f64;
    for (k, (e, g)) in expected.iter().zip(&got).enumerate() {
        assert_eq!(e.len(), g.len());
        for (j, (a, b)) in e.iter().zip(g).enumerate() {
            if a.is_nan() || b.is_nan() {
                assert!(
                    a.is_nan() && b.is_nan(),
                    "{}: row {k} {:?}, output {j}: kb eval {a}, C {b}",
                    kb.display(),
                    rows[k]
                );
                continue;
            }
            let d = (a - b).abs() / a.abs().max(1.0);
            assert!(d.is_finite() || a == b, "{}: row {k}, output {j}: kb eval {a}, C {b}", kb.display());
            if a != b {
                worst = worst.max(d);
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    worst
}

pub fn tempfile_dir(kb: &Path, real: &str) -> PathBuf {
    let stem = kb.file_stem().unwrap().to_string_lossy().replace(|c: char| !c.is_ascii_alphanumeric(), "_");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-c-{stem}-{real}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
