//! Property tests: readers never panic; norms obey their axioms; memberships stay in [0, 1];
//! outputs stay in range; the grid fast path equals the general path; conversions between
//! formats preserve behaviour.

use crate::common;
use common::conversions::max_diff;

use proptest::prelude::*;
use qfi::fuzzy::format::dataset::{parse_csv, parse_fld};
use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, parse_engine};
use qfi::fuzzy::gallery::{RandomModel, grid_kb, random_engine, random_inputs, random_term};
use qfi::fuzzy::{Engine, Evaluator, SNorm, Shape, TNorm, Term};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Per parser property: arbitrary bytes and mutated files make 10,000 cases between them.
const CASES: u32 = 5_000;

fn sample_texts() -> Vec<(EngineFormat, String)> {
    let mut rng = StdRng::seed_from_u64(7);
    let mut out = Vec::new();
    for i in 0..6 {
        let model = if i % 2 == 0 { RandomModel::Mamdani } else { RandomModel::TakagiSugeno };
        let e = random_engine(&mut rng, model, i);
        for f in [EngineFormat::Fll, EngineFormat::Fis, EngineFormat::Json] {
            out.push((f, engine_to_string(&e, f)));
        }
    }
    out
}

/// Parse, and when that succeeds, evaluate: neither may panic.
fn parse_and_run(text: &str, format: EngineFormat) {
    if let Ok(engine) = parse_engine(text, format, ReadOptions::default()) {
        let mut ev = engine.evaluator();
        for x in [0.0, 0.5, -3.0, f64::NAN, 1e300] {
            let inputs = vec![x; engine.inputs.len()];
            let _ = ev.evaluate(&inputs);
        }
    }
}

fn mutate(text: &str, ops: &[(u8, usize, u8)]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for &(op, pos, b) in ops {
        if bytes.is_empty() {
            bytes.push(b);
            continue;
        }
        let p = pos % bytes.len();
        match op % 5 {
            0 => bytes[p] = b,
            1 => {
                bytes.remove(p);
            }
            2 => bytes.insert(p, b),
            3 => {
                // Duplicate or drop a whole line.
                let start = bytes[..p].iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1);
                let end = bytes[p..].iter().position(|&c| c == b'\n').map_or(bytes.len(), |i| p + i + 1);
                let line: Vec<u8> = bytes[start..end].to_vec();
                if b % 2 == 0 {
                    bytes.splice(start..start, line);
                } else {
                    bytes.drain(start..end);
                }
            }
            _ => {
                // Replace a digit run or word with a "dangerous" token.
                let tokens: [&[u8]; 8] = [b"nan", b"inf", b"-1e308", b"0", b"", b"(", b"))", b"\"x\""];
                let t = tokens[b as usize % tokens.len()];
                let end = (p + 1 + (b as usize % 6)).min(bytes.len());
                bytes.splice(p..end, t.iter().copied());
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn readers_never_panic_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        for f in [EngineFormat::Fll, EngineFormat::Fis, EngineFormat::Json] {
            parse_and_run(&text, f);
        }
        let _ = parse_fld(&text);
        let _ = parse_csv(&text);
    }

    #[test]
    fn readers_never_panic_on_mutated_files(
        which in 0usize..18,
        ops in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..6),
    ) {
        thread_local!(static SAMPLES: Vec<(EngineFormat, String)> = sample_texts());
        let (format, text) = SAMPLES.with(|s| s[which % s.len()].clone());
        let mutated = mutate(&text, &ops);
        parse_and_run(&mutated, format);
        let _ = parse_fld(&mutated);
    }

    #[test]
    fn tnorms_obey_their_axioms(a in 0u32..=64, b in 0u32..=64, c in 0u32..=64, d in 0u32..=64) {
        // Dyadic values: sums are exact, so the tolerant comparisons agree on every grouping.
        let (a, b, c, d) = (a as f64 / 64.0, b as f64 / 64.0, c as f64 / 64.0, d as f64 / 64.0);
        for t in TNorm::ALL {
            let v = t.compute(a, b);
            prop_assert!((0.0..=1.0).contains(&v), "{t} range");
            prop_assert!((v - t.compute(b, a)).abs() < 1e-12, "{t} commutative");
            prop_assert!((t.compute(t.compute(a, b), c) - t.compute(a, t.compute(b, c))).abs() < 1e-9, "{t} associative");
            prop_assert!((t.compute(a, 1.0) - a).abs() <= 1e-6, "{t} identity");
            prop_assert!(t.compute(a, 0.0) == 0.0, "{t} absorbing zero");
            if b <= d {
                prop_assert!(t.compute(a, b) <= t.compute(a, d) + 1e-12, "{t} monotone");
            }
        }
        for s in SNorm::ALL.iter().filter(|s| s.is_bounded()) {
            let v = s.compute(a, b);
            prop_assert!((0.0..=1.0).contains(&v), "{s} range");
            prop_assert!((v - s.compute(b, a)).abs() < 1e-12, "{s} commutative");
            prop_assert!((s.compute(s.compute(a, b), c) - s.compute(a, s.compute(b, c))).abs() < 1e-9, "{s} associative");
            prop_assert!((s.compute(a, 0.0) - a).abs() <= 1e-6, "{s} identity");
            prop_assert!(s.compute(a, 1.0) == 1.0, "{s} absorbing one");
            if b <= d {
                prop_assert!(s.compute(a, b) <= s.compute(a, d) + 1e-12, "{s} monotone");
            }
        }
    }

    #[test]
    fn memberships_stay_in_unit_interval(seed in any::<u64>(), x in -30.0f64..30.0) {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut term: Term = random_term(&mut rng, "t".into(), -10.0, 10.0);
        term.height = 1.0;
        // fuzzylite's tolerance makes a value within 1e-6 of a vertex count as on it, where a
        // linear piece can dip just below 0; the property holds away from the vertices.
        let near_vertex = term.params().iter().any(|p| (x - p).abs() < 1e-5);
        let m = term.membership(x);
        prop_assert!(near_vertex || (0.0..=1.0).contains(&m), "{term:?} at {x} = {m}");
    }

    #[test]
    fn outputs_stay_in_range(seed in any::<u64>(), mamdani in any::<bool>()) {
        let mut rng = StdRng::seed_from_u64(seed);
        let model = if mamdani { RandomModel::Mamdani } else { RandomModel::TakagiSugeno };
        let mut engine = random_engine(&mut rng, model, 0);
        if !mamdani {
            // Zero-order, weighted average of constants in range, positive weights: in range.
            for out in &mut engine.outputs {
                for t in &mut out.terms {
                    if let Shape::Linear(c) = &t.shape {
                        t.shape = Shape::Constant(c.last().copied().unwrap_or(0.0).clamp(out.min, out.max));
                    }
                }
                out.defuzzifier = Some(qfi::fuzzy::Defuzzifier::WeightedAverage(qfi::fuzzy::WeightedKind::TakagiSugeno));
            }
            // Hedged consequents can carry a degree of 0 (e.g. `extremely` of a tiny degree).
            for b in &mut engine.blocks {
                for r in &mut b.rules {
                    r.consequent.iter_mut().for_each(|c| c.hedges.clear());
                }
            }
        }
        let rows = random_inputs(&engine, 20, &mut rng);
        let mut ev = engine.evaluator();
        for x in &rows {
            for (y, out) in ev.evaluate(x).iter().zip(&engine.outputs) {
                prop_assert!(y.is_nan() || (out.min - 1e-9 <= *y && *y <= out.max + 1e-9), "{} = {y} outside [{}, {}]", out.name, out.min, out.max);
            }
        }
    }
}

#[test]
fn grid_fast_path_equals_general_path() {
    let mut rng = StdRng::seed_from_u64(11);
    for n in 2..=9 {
        let mut engine = grid_kb(n);
        let mut rows = random_inputs(&engine, 2_000, &mut rng);
        // The partition's vertices, just outside the range and NaN.
        rows.push(vec![-1.0, 0.0, 1.0]);
        rows.push(vec![-1.5, 2.0, 0.25]);
        rows.push(vec![f64::NAN, 0.0, 0.0]);
        assert!(engine.evaluator().uses_grid(), "grid{n} must take the fast path");
        assert!(max_diff(&engine, &engine, &rows, true) <= 1e-12, "grid{n}");
        // Other conjunctions, rule weights, a weighted sum and first-order consequents.
        for (k, t) in TNorm::ALL.iter().enumerate() {
            engine.blocks[0].conjunction = Some(*t);
            for (r, rule) in engine.blocks[0].rules.iter_mut().enumerate() {
                rule.weight = 0.25 + ((r * 7 + k) % 4) as f64 * 0.25;
            }
            if k % 2 == 1 {
                engine.outputs[1].defuzzifier =
                    Some(qfi::fuzzy::Defuzzifier::WeightedSum(qfi::fuzzy::WeightedKind::Automatic));
                engine.outputs[2].terms[0].shape = Shape::Linear(vec![0.5, -1.0, 2.0, 3.0]);
            }
            assert!(engine.evaluator().uses_grid());
            let d = max_diff(&engine, &engine, &rows, true);
            assert!(d <= 1e-12, "grid{n} with {t}: {d}");
        }
    }
    // Unbounded terms (every term covers every input) still agree.
    let mut engine = grid_kb(4);
    for v in &mut engine.inputs {
        for (i, t) in v.terms.iter_mut().enumerate() {
            t.shape = Shape::Gaussian { mean: -1.0 + i as f64 * 2.0 / 3.0, sd: 0.3 };
        }
    }
    let rows = random_inputs(&engine, 500, &mut rng);
    assert!(engine.evaluator().uses_grid());
    assert!(max_diff(&engine, &engine, &rows, true) <= 1e-12);
    // Not a grid: an `or`, or a missing input, sends it down the general path.
    let mut not_grid = grid_kb(3);
    not_grid.blocks[0].rules[0].antecedent = qfi::fuzzy::Antecedent::Or(
        Box::new(not_grid.blocks[0].rules[0].antecedent.clone()),
        Box::new(not_grid.blocks[0].rules[1].antecedent.clone()),
    );
    assert!(!not_grid.evaluator().uses_grid());
}

#[test]
fn conversions_preserve_behaviour() {
    // Random engines of both models; fuzzylite's examples go the same way in the `peers`
    // binary (`formats::fuzzylites_examples_survive_every_conversion`).
    let mut rng = StdRng::seed_from_u64(3);
    let engines: Vec<(String, Engine)> = (0..60)
        .map(|i| {
            let model = if i % 2 == 0 { RandomModel::Mamdani } else { RandomModel::TakagiSugeno };
            (format!("random{i}"), random_engine(&mut rng, model, i))
        })
        .collect();
    let via_fis = common::conversions::preserve_behaviour(&engines, &mut rng);
    // 22 of the 60 fit a .fis (one block, no chained rules, operators it can name).
    assert_eq!(via_fis, 22, "{via_fis} engines went through .fis unchanged");
}

#[test]
fn the_three_input_grid_path_is_the_grid_loop_to_the_bit() {
    // The specialisation for three-input grids with constant conclusions (what SCO builds)
    // must give the bits of the general grid loop, which the shipped results were made with:
    // the shipped KBs on random inputs (in range, beyond it, on vertices), and the gallery's
    // grids under every t-norm and with rule weights, under both semantics.
    let root = env!("CARGO_MANIFEST_DIR");
    let mut engines: Vec<Engine> = ["kb1", "kb2"]
        .iter()
        .map(|k| {
            qfi::fuzzy::format::read_engine(format!("{root}/kb/cartpole/{k}.json").as_ref(), ReadOptions::default())
                .unwrap()
        })
        .collect();
    for n in [2, 3, 5, 9] {
        for (k, t) in TNorm::ALL.iter().enumerate() {
            let mut e = grid_kb(n);
            e.blocks[0].conjunction = Some(*t);
            for (r, rule) in e.blocks[0].rules.iter_mut().enumerate() {
                rule.weight = 0.25 + ((r * 7 + k) % 4) as f64 * 0.25;
            }
            engines.push(e);
        }
    }
    let matlab: Vec<Engine> = engines.iter().map(|e| e.with_semantics(qfi::fuzzy::Semantics::Matlab)).collect();
    engines.extend(matlab);
    let mut rng = StdRng::seed_from_u64(18);
    for engine in &engines {
        let mut rows = random_inputs(engine, 3_000, &mut rng);
        // Every vertex combination of the first terms, and values beyond the ranges.
        for i in 0..engine.inputs.len() {
            for t in &engine.inputs[i].terms {
                if let Shape::Triangle { a, b, c } = t.shape {
                    for x in [a, b, c, b + 1e-7, b - 3e-7] {
                        let mut row: Vec<f64> = engine.inputs.iter().map(|v| 0.5 * (v.min + v.max)).collect();
                        row[i] = x;
                        rows.push(row);
                    }
                }
            }
        }
        rows.push(engine.inputs.iter().map(|v| v.max + 10.0).collect());
        let (mut fast, mut reference) = (engine.evaluator(), Evaluator::grid_loop(engine));
        assert!(fast.uses_fast3(), "{} must take the three-input path", engine.name);
        assert!(!reference.uses_fast3() && reference.uses_grid());
        for x in &rows {
            let a: Vec<u64> = fast.evaluate(x).iter().map(|v| v.to_bits()).collect();
            let b: Vec<u64> = reference.evaluate(x).iter().map(|v| v.to_bits()).collect();
            assert_eq!(a, b, "{} at {x:?}", engine.name);
            assert_eq!(fast.rule_fired(), reference.rule_fired());
        }
    }
}

#[test]
fn the_grid_paths_resolve_no_rule_and_lock_range_as_the_general_path() {
    // The grid paths finish their outputs with the policy resolved once (no previous value is
    // kept where none is read): the same bits as the general path's `finish_output` for every
    // policy but lock-previous, with and without lock-range, under both semantics, where rules
    // fire and where none does (inputs beyond every term).
    use qfi::fuzzy::NoRuleFired;
    let mut rng = StdRng::seed_from_u64(19);
    for semantics in [qfi::fuzzy::Semantics::Fuzzylite, qfi::fuzzy::Semantics::Matlab] {
        for (k, policy) in
            [NoRuleFired::Value(f64::NAN), NoRuleFired::Value(-7.25), NoRuleFired::MidRange].iter().enumerate()
        {
            for lock in [false, true] {
                let mut engine = grid_kb(3 + k).with_semantics(semantics);
                for o in &mut engine.outputs {
                    o.no_rule_fired = *policy;
                    o.lock_range = lock;
                    // A narrow range, so that lock-range clips the weighted averages.
                    o.max = 0.5 * (o.min + o.max);
                }
                for v in &mut engine.inputs {
                    v.lock_range = false;
                }
                let mut rows = random_inputs(&engine, 2_000, &mut rng);
                rows.push(engine.inputs.iter().map(|v| v.max + 10.0).collect());
                rows.push(engine.inputs.iter().map(|v| v.min - 10.0).collect());
                let (mut grid, mut general) = (engine.evaluator(), Evaluator::general(&engine));
                assert!(grid.uses_fast3());
                let mut unfired = 0;
                for x in &rows {
                    let a: Vec<u64> = grid.evaluate(x).iter().map(|v| v.to_bits()).collect();
                    let b: Vec<u64> = general.evaluate(x).iter().map(|v| v.to_bits()).collect();
                    assert_eq!(
                        grid.rule_fired(),
                        general.rule_fired(),
                        "{semantics:?} {policy:?} lock {lock} at {x:?}"
                    );
                    unfired += usize::from(!general.rule_fired());
                    // The paths sum in different orders: equal bits where no rule fired or the
                    // value is clipped, within rounding elsewhere.
                    for (p, q) in a.iter().zip(&b) {
                        let (p, q) = (f64::from_bits(*p), f64::from_bits(*q));
                        assert!(
                            p.to_bits() == q.to_bits() || (p - q).abs() <= 1e-12,
                            "{semantics:?} {policy:?} lock {lock} at {x:?}: {p} vs {q}"
                        );
                        if !general.rule_fired() {
                            assert_eq!(p.to_bits(), q.to_bits());
                        }
                    }
                }
                assert!(unfired >= 2, "the rows beyond every term fire no rule");
            }
        }
    }
}
