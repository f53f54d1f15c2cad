//! Fuzzy engine speed: the 729-rule grid KB (fast path and general path) and the five of
//! fuzzylite's examples that issue #18 compares with fuzzylite itself
//! (`benches/vs_fuzzylite.sh`, on the same engines).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use qfi::fuzzy::format::{ReadOptions, read_engine};
use qfi::fuzzy::gallery::{grid_inputs, grid_kb, random_inputs};
use qfi::fuzzy::{Engine, Evaluator, Semantics};
use rand::SeedableRng;
use rand::rngs::StdRng;

const EXAMPLES: &str = "/usr/share/doc/fuzzylite/examples";

fn per_eval(c: &mut Criterion, name: &str, mut ev: Evaluator<'_>, rows: &[Vec<f64>]) {
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % rows.len();
            black_box(ev.evaluate(black_box(&rows[k]))[0])
        })
    });
}

fn grid(c: &mut Criterion) {
    let engine = grid_kb(9);
    let rows = grid_inputs(&engine, 10_000, 1);
    per_eval(c, "grid729/fast_path", engine.evaluator(), &rows);
    per_eval(c, "grid729/general_path", Evaluator::general(&engine), &rows);
    // The same KB under MATLAB's semantics (rules fire above 0, mid-range when none does).
    let matlab = engine.with_semantics(Semantics::Matlab);
    per_eval(c, "grid729/fast_path_matlab", matlab.evaluator(), &rows);
}

fn examples(c: &mut Criterion) {
    let cases = [
        "mamdani/SimpleDimmer",
        "mamdani/octave/mamdani_tip_calculator",
        "hybrid/tipper",
        "mamdani/octave/investment_portfolio",
        "mamdani/Laundry",
    ];
    for case in cases {
        let path = Path::new(EXAMPLES).join(format!("{case}.fll"));
        let engine: Engine = match read_engine(&path, ReadOptions::default()) {
            Ok(e) => e,
            Err(e) => {
                eprintln!("skipping {case}: {e} (apt-get install fuzzylite)");
                continue;
            }
        };
        let rows = random_inputs(&engine, 1_000, &mut StdRng::seed_from_u64(2));
        per_eval(c, case, engine.evaluator(), &rows);
        if case == "mamdani/SimpleDimmer" {
            // As a .fis evaluates: 201 points with both ends, MATLAB's defuzzifier.
            let matlab = engine.with_semantics(Semantics::Matlab);
            per_eval(c, "mamdani/SimpleDimmer_matlab", matlab.evaluator(), &rows);
        }
    }
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion would draw them with this crate's plotters build, whose text
    // needs a registered font.
    config = Criterion::default().without_plots();
    targets = grid, examples
}
criterion_main!(benches);
