//! Load a knowledge base and evaluate it on one input vector.
//!
//! `cargo run --example evaluate -- kb/demo/gain-schedule.json 0.1 -0.5 0.02`

use qfi::fuzzy::format::{ReadOptions, read_engine};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: evaluate KB.json|KB.fll|KB.fis X1 X2 …");
        std::process::exit(2);
    };
    let engine = match read_engine(path.as_ref(), ReadOptions::default()) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let inputs: Vec<f64> = args[1..].iter().map(|a| a.parse().unwrap_or(f64::NAN)).collect();
    let mut ev = engine.evaluator();
    for (var, y) in engine.outputs.iter().zip(ev.evaluate(&inputs)) {
        println!("{} = {y}", var.name);
    }
}
