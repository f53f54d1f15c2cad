//! Writes the benchmark grid knowledge base and its inputs as files, for peers to read:
//! `DIR/gridM.fll` (fuzzylite's language; `M = n³` rules) and `DIR/gridM-inputs.fld` (a header
//! line, then one row of inputs per line).
//!
//! `cargo run --release --example grid_kb -- [N [ROWS [SEED [DIR]]]]` (default 9 10000 1 .):
//! the 729-rule KB of `benches/` and the 10⁴ rows its speed figures use.

use std::path::PathBuf;

use qfi::fuzzy::format::dataset::to_fld;
use qfi::fuzzy::format::{EngineFormat, engine_to_string, write_atomic};
use qfi::fuzzy::gallery::{grid_inputs, grid_kb};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |k: usize, default: u64, what: &str| -> u64 {
        args.get(k).map_or(default, |a| {
            a.parse().unwrap_or_else(|_| {
                eprintln!("grid_kb: {what}: expected a whole number, got `{a}`");
                std::process::exit(2)
            })
        })
    };
    let n = number(0, 9, "N (terms per input)");
    let rows = number(1, 10_000, "ROWS");
    let seed = number(2, 1, "SEED");
    if !(2..=20).contains(&n) || rows > 10_000_000 {
        eprintln!("grid_kb: expected 2 ≤ N ≤ 20 and ROWS ≤ 10^7");
        std::process::exit(2);
    }
    let dir = PathBuf::from(args.get(3).map_or(".", String::as_str));
    let engine = grid_kb(n as usize);
    let names: Vec<String> = engine.inputs.iter().map(|v| v.name.clone()).collect();
    let inputs = grid_inputs(&engine, rows as usize, seed);
    let fll = dir.join(format!("{}.fll", engine.name));
    let fld = dir.join(format!("{}-inputs.fld", engine.name));
    for (path, text) in [(&fll, engine_to_string(&engine, EngineFormat::Fll)), (&fld, to_fld(&names, &inputs, 9))] {
        if let Err(e) = write_atomic(path, text.as_bytes()) {
            eprintln!("grid_kb: {}: {e}", path.display());
            std::process::exit(1);
        }
    }
    println!("{} {}", fll.display(), fld.display());
}
