//! Conversions between the three engine formats, and how far two engines' outputs differ.

use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, parse_engine};
use qfi::fuzzy::gallery::random_inputs;
use qfi::fuzzy::{Engine, Evaluator};
use rand::Rng;

pub fn max_diff(a: &Engine, b: &Engine, rows: &[Vec<f64>], grid: bool) -> f64 {
    let mut ea = if grid { a.evaluator() } else { Evaluator::general(a) };
    let mut eb = Evaluator::general(b);
    let mut worst = 0.0f64;
    for x in rows {
        let ya = ea.evaluate(x).to_vec();
        let yb = eb.evaluate(x);
        for (p, q) in ya.iter().zip(yb) {
            if p.is_nan() != q.is_nan() {
                return f64::INFINITY;
            }
            if p.is_finite() && q.is_finite() {
                worst = worst.max((p - q).abs());
            } else if p != q && !(p.is_nan() && q.is_nan()) {
                return f64::INFINITY;
            }
        }
    }
    worst
}

/// Each engine through `.json`, `.fll` and (where a `.fis` can hold it) `.fis`, checked to
/// print and evaluate as the original on 100 random inputs; how many went through `.fis`.
pub fn preserve_behaviour(engines: &[(String, Engine)], rng: &mut impl Rng) -> usize {
    let through = |e: &Engine, f: EngineFormat| -> Engine {
        parse_engine(&engine_to_string(e, f), f, ReadOptions::default()).unwrap_or_else(|err| panic!("{f:?}: {err}"))
    };
    let mut via_fis = 0;
    for (name, original) in engines {
        let rows = random_inputs(original, 100, rng);
        let json = through(original, EngineFormat::Json);
        // (NaN defaults make `==` on engines useless; the .fll text is a faithful print.)
        assert_eq!(
            engine_to_string(&json, EngineFormat::Fll),
            engine_to_string(original, EngineFormat::Fll),
            "{name}: json round trip"
        );
        let fll = through(&json, EngineFormat::Fll);
        assert_eq!(max_diff(&fll, original, &rows, false), 0.0, "{name}: fll → json → fll");
        // .fis holds one block's operators and no chained rules; where it can hold the
        // engine, fll → json → fis → fll evaluates identically.
        let fis_text = engine_to_string(&json, EngineFormat::Fis);
        if fis_text.contains("not expressible") {
            continue;
        }
        // Every method named (#16: Octave refuses `ImpMethod=''`), and the same operators read back.
        assert!(!fis_text.contains("Method=''"), "{name}: a method left empty\n{fis_text}");
        let from_fis = through(&json, EngineFormat::Fis);
        if let ([a], [b]) = (from_fis.blocks.as_slice(), json.blocks.as_slice()) {
            let ops = |r: &qfi::fuzzy::RuleBlock| (r.conjunction, r.disjunction, r.implication);
            assert_eq!(ops(a), ops(b), "{name}: the .fis changed the block's operators\n{fis_text}");
        }
        let back = through(&from_fis, EngineFormat::Fll);
        let d = max_diff(&back, original, &rows, false);
        assert_eq!(d, 0.0, "{name}: fll → json → fis → fll differs by {d}\n{fis_text}");
        via_fis += 1;
    }
    via_fis
}
