//! Differential test against the live reference: random engines evaluated by qfi and by
//! Debian's `fuzzylite` command on the same inputs.

use crate::common;

use qfi::fuzzy::format::dataset::{parse_fld, to_fld};
use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, fll, parse_engine};
use qfi::fuzzy::gallery::{RandomModel, random_engine, random_inputs};
use rand::SeedableRng;
use rand::rngs::StdRng;

const ENGINES: usize = 400;
const ROWS: usize = 40;
const SEED: u64 = 20_261_214;

/// Needs the fuzzylite command.
pub fn random_engines_agree_with_fuzzylite() {
    // QFI_DIFF_DIR keeps the engines and datasets for inspection.
    let tmp = tempfile::tempdir().unwrap();
    let dir_path =
        std::env::var_os("QFI_DIFF_DIR").map(std::path::PathBuf::from).unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&dir_path).unwrap();
    // QFI_DIFF_SEED explores other engines; CI uses the fixed seed.
    let seed = std::env::var("QFI_DIFF_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(SEED);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut failures = Vec::new();
    let mut compared = 0usize;
    for i in 0..ENGINES {
        let model = if i % 2 == 0 { RandomModel::Mamdani } else { RandomModel::TakagiSugeno };
        let generated = random_engine(&mut rng, model, i);
        generated.validate().unwrap_or_else(|e| panic!("engine {i} is invalid: {e}"));
        // Evaluate what fuzzylite will read: the .fll text, parsed back.
        let text = engine_to_string(&generated, EngineFormat::Fll);
        let engine = parse_engine(&text, EngineFormat::Fll, ReadOptions::default()).unwrap();
        let fll_path = dir_path.join(format!("e{i}.fll"));
        std::fs::write(&fll_path, &text).unwrap();
        let mut rows = random_inputs(&engine, ROWS, &mut rng);
        // Some inputs outside the range, to exercise lock-range.
        for row in rows.iter_mut().step_by(7) {
            for (x, v) in row.iter_mut().zip(&engine.inputs) {
                *x = v.max + 0.5 * (v.max - v.min);
            }
        }
        let names: Vec<String> = engine.inputs.iter().map(|v| v.name.clone()).collect();
        let inputs_text = to_fld(&names, &rows, 9);
        let in_path = dir_path.join(format!("e{i}-in.fld"));
        std::fs::write(&in_path, &inputs_text).unwrap();
        let out_path = dir_path.join(format!("e{i}-out.fld"));
        common::peers::fuzzylite_eval(&fll_path, &in_path, &out_path);
        let reference = parse_fld(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
        assert_eq!(reference.rows.len(), ROWS, "engine {i}: fuzzylite wrote {} rows", reference.rows.len());
        // The inputs as written with 9 decimals, which is what fuzzylite evaluated.
        let report = qfi::fuzzy::batch::check(&engine, &reference, 1e-6).unwrap();
        compared += report.rows * engine.outputs.len();
        if let Some(m) = report.mismatches.first() {
            failures.push(format!(
                "engine {i} ({model:?}): {} mismatches, first row {} {} expected {} got {}\n{}",
                report.mismatches.len(),
                m.row + 1,
                m.output,
                m.expected,
                m.actual,
                fll::to_string(&engine)
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {ENGINES} engines differ from fuzzylite:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(compared >= ENGINES * ROWS, "compared only {compared} values");
}
