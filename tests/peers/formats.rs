//! fuzzylite's examples through qfi's formats and commands.

use std::path::Path;

use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::common;
use qfi::fuzzy::Semantics;
use qfi::fuzzy::format::{ReadOptions, read_engine};

/// Needs Debian's fuzzylite examples: each through `.json`, `.fll` and, where a `.fis` holds
/// it, `.fis`, printing and evaluating as before.
pub fn fuzzylites_examples_survive_every_conversion() {
    let engines: Vec<(String, qfi::fuzzy::Engine)> = common::fll_with_fld(Path::new(common::DEBIAN_EXAMPLES))
        .into_iter()
        .map(|p| (p.display().to_string(), read_engine(&p, ReadOptions::default()).unwrap()))
        .collect();
    assert_eq!(engines.len(), 18);
    let via_fis = common::conversions::preserve_behaviour(&engines, &mut StdRng::seed_from_u64(3));
    // The ones with one rule block, no chained rules and operators a .fis names.
    assert!(via_fis >= 8, "only {via_fis} of fuzzylite's examples went through .fis unchanged");
}

/// Needs Debian's fuzzylite examples: `qfi kb check` on a chained Mamdani engine.
pub fn kb_check_against_a_debian_example() {
    let root = Path::new(common::DEBIAN_EXAMPLES);
    let fll = root.join("mamdani/Laundry.fll");
    let fld = root.join("mamdani/Laundry.fld");
    let o = common::qfi(&["kb", "check", fll.to_str().unwrap(), "--against", fld.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", common::stdout(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    assert_eq!(v["rows"], 1024);
    assert!(v["max_abs_error"].as_f64().unwrap() < 1e-6);
}

/// Needs Debian's fuzzylite examples: `.fll` → `.fis` converts to MATLAB's semantics, says what
/// changes with measured differences, and the `.fis` reads back to the converted engine's
/// numbers; `.fis` → `.json` keeps the semantics.
pub fn converting_a_fuzzylite_example_to_fis_changes_its_semantics_and_says_so() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("matlab-cli-dimmer");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let fll = Path::new(common::DEBIAN_EXAMPLES).join("mamdani/SimpleDimmer.fll");
    {
        let fis = dir.join("dimmer.fis");
        let o = common::qfi(&["kb", "convert", fll.to_str().unwrap(), fis.to_str().unwrap()]);
        assert!(o.status.success());
        let err = common::stderr(&o);
        assert!(
            err.starts_with("qfi: warning: ")
                && err.contains("Centroid at 201 points (was 200 cells)")
                && err.contains("differ: Power by up to"),
            "{err}"
        );
        let source = read_engine(&fll, ReadOptions::default()).unwrap();
        let back = read_engine(&fis, ReadOptions::default()).unwrap();
        assert_eq!(back.semantics, Semantics::Matlab);
        let converted = source.with_semantics(Semantics::Matlab);
        let (mut a, mut b, mut c) = (converted.evaluator(), back.evaluator(), source.evaluator());
        let mut differ = 0;
        for i in 0..=1000 {
            let x = [i as f64 / 1000.0];
            let (p, q, r) = (a.evaluate(&x)[0], b.evaluate(&x)[0], c.evaluate(&x)[0]);
            assert_eq!(p.to_bits(), q.to_bits(), "{x:?}");
            differ += usize::from(!(p == r));
        }
        assert!(differ > 500, "{differ}");
        let json = dir.join("dimmer.json");
        let o = common::qfi(&["kb", "convert", fis.to_str().unwrap(), json.to_str().unwrap()]);
        assert!(o.status.success() && common::stderr(&o).is_empty(), "{}", common::stderr(&o));
        assert!(std::fs::read_to_string(&json).unwrap().contains(r#""semantics": "matlab""#));
        assert_eq!(read_engine(&json, ReadOptions::default()).unwrap(), back);
        // And back to .fll: fuzzylite's semantics again, warned.
        let o = common::qfi(&["kb", "convert", json.to_str().unwrap(), dir.join("dimmer.fll").to_str().unwrap()]);
        assert!(common::stderr(&o).contains("as fuzzylite does it"), "{}", common::stderr(&o));
    }
}
