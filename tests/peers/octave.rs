//! The round trip through GNU Octave's fuzzy-logic-toolkit of every kind of engine qfi writes
//! as `.fis`: Octave reads the file and evaluates it, and its numbers are qfi's.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::common;
use common::fis_gen;
use common::matlab::{compare, read_rows, suite, ties, write_rows};
use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, parse_engine, read_engine};
use qfi::fuzzy::{Antecedent, Defuzzifier, Engine, Hedge, NoRuleFired, SNorm, Semantics, Shape, TNorm, WeightedKind};

/// Why Octave's toolkit (or MATLAB) cannot evaluate an engine as qfi does, if it cannot.
fn octave_cannot(e: &Engine) -> Option<String> {
    if e.blocks.len() != 1 || e.blocks[0].activation != qfi::fuzzy::Activation::General {
        return Some("not one rule block of General activation".into());
    }
    let b = &e.blocks[0];
    let matlab_and = [TNorm::Minimum, TNorm::AlgebraicProduct];
    let matlab_or = [SNorm::Maximum, SNorm::AlgebraicSum];
    if b.conjunction.is_some_and(|t| !matlab_and.contains(&t))
        || b.disjunction.is_some_and(|s| !matlab_or.contains(&s))
        || b.implication.is_some_and(|t| !matlab_and.contains(&t))
    {
        return Some("an operator MATLAB does not have".into());
    }
    for r in &b.rules {
        let (and, or) = r.antecedent.uses();
        if and && or {
            return Some("a rule mixing and/or".into());
        }
        let mut stack = vec![&r.antecedent];
        while let Some(a) = stack.pop() {
            match a {
                Antecedent::Is(p) => {
                    if !matches!(p.var, qfi::fuzzy::VarRef::Input(_))
                        || p.term.is_none()
                        || !(p.hedges.is_empty() || p.hedges == [Hedge::Not])
                    {
                        return Some("a hedge, `any` or an output in an antecedent".into());
                    }
                }
                Antecedent::And(l, r) | Antecedent::Or(l, r) => stack.extend([&**l, &**r]),
            }
        }
        // A NOT of a Mamdani output is MATLAB's complemented set; any other hedge is not MATLAB's.
        let integral = |o: usize| e.outputs[o].defuzzifier.is_some_and(|d| d.is_integral());
        if r.consequent.iter().any(|c| !(c.hedges.is_empty() || (c.hedges == [Hedge::Not] && integral(c.output)))) {
            return Some("a hedge in a conclusion".into());
        }
    }
    let mut kinds = std::collections::BTreeSet::new();
    for o in &e.outputs {
        let integral = o.defuzzifier.is_some_and(|d| d.is_integral());
        kinds.insert(integral);
        // MATLAB does not lock an output to its range; a centroid or an average of constants
        // in the range never leaves it.
        let inside = integral
            || (matches!(o.defuzzifier, Some(Defuzzifier::WeightedAverage(_)))
                && o.terms.iter().all(|t| matches!(t.shape, Shape::Constant(c) if (o.min..=o.max).contains(&c))));
        if o.lock_range && !inside {
            return Some("an output locked to its range".into());
        }
        if matches!(o.no_rule_fired, NoRuleFired::HoldPrevious(_)) {
            return Some("an output that holds its previous value".into());
        }
        if integral
            && !o.aggregation.is_some_and(|a| [SNorm::Maximum, SNorm::AlgebraicSum, SNorm::UnboundedSum].contains(&a))
        {
            return Some("an aggregation MATLAB does not have".into());
        }
        if let Some(
            Defuzzifier::WeightedAverage(WeightedKind::Tsukamoto) | Defuzzifier::WeightedSum(WeightedKind::Tsukamoto),
        ) = o.defuzzifier
        {
            return Some("a Tsukamoto output".into());
        }
    }
    if kinds.len() > 1 {
        return Some("Mamdani and Sugeno outputs in one engine".into());
    }
    let mut shapes = e.inputs.iter().flat_map(|v| &v.terms).chain(e.outputs.iter().flat_map(|v| &v.terms));
    shapes.find_map(|t| {
        let ok = t.height == 1.0
            && match &t.shape {
                // The toolkit refuses shoulders (a = b), which MATLAB accepts.
                Shape::Triangle { a, b, c } => a < b && b < c,
                Shape::Trapezoid { a, b, c, d } => a < b && b <= c && c < d,
                Shape::Gaussian { .. }
                | Shape::GaussianProduct { .. }
                | Shape::Bell { .. }
                | Shape::Sigmoid { .. }
                | Shape::SigmoidDifference { .. }
                | Shape::SigmoidProduct { .. }
                | Shape::PiShape { .. }
                | Shape::SShape { .. }
                | Shape::ZShape { .. }
                | Shape::Constant(_) => true,
                Shape::Linear(c) => c.len() == e.inputs.len() + 1,
                _ => false,
            };
        (!ok).then(|| format!("term `{}` ({}) that the toolkit does not evaluate", t.name, t.kind()))
    })
}

/// A random engine with MATLAB's features only, as `.fis` text: 1–3 inputs of 2–4 terms of the
/// eleven MATLAB shapes, Mamdani (the five defuzzifiers, max/sum/probor, min/prod) or Sugeno
/// (constant and linear, wtaver/wtsum); rules with NOT (in Mamdani conclusions too), index 0,
/// OR, weights, conclusions on some outputs only; every fourth with names that are no
/// identifiers.
fn random_fis(rng: &mut StdRng, index: usize) -> String {
    // Every fourth engine is named as MATLAB users name things (what Octave's toolkit reads:
    // no spaces, `:` or `,`): names qfi must give identifiers and write back as they were.
    let hostile = index % 4 == 1;
    let n_in = rng.random_range(1..=3usize);
    let n_out = rng.random_range(1..=2usize);
    let mamdani = rng.random_bool(0.6);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "[System]\nName='random{index}'\nType='{}'\nVersion=2.0",
        if mamdani { "mamdani" } else { "sugeno" }
    );
    let n_rules = rng.random_range(3..=8usize);
    let _ = writeln!(s, "NumInputs={n_in}\nNumOutputs={n_out}\nNumRules={n_rules}");
    let _ = writeln!(s, "{}", fis_gen::methods(rng, mamdani));
    let mut terms_in = Vec::new();
    for i in 0..n_in {
        let lo = rng.random_range(-10..=5) as f64;
        let hi = lo + rng.random_range(1..=10) as f64;
        let n = rng.random_range(2..=4usize);
        let name = if hostile { ["dV", "dV*", "Posição"][i].to_string() } else { format!("in{i}") };
        let _ = writeln!(s, "\n[Input{}]\nName='{name}'\nRange=[{lo} {hi}]\nNumMFs={n}", i + 1);
        for k in 0..n {
            let term = if hostile {
                ["-ve_{soft}", "+ve_{soft}", "ve_soft", "zéro*"][k].to_string()
            } else {
                format!("A{k}")
            };
            let _ = writeln!(s, "MF{}='{term}':{}", k + 1, fis_gen::mf(rng, lo, hi));
        }
        terms_in.push(n);
    }
    let mut terms_out = Vec::new();
    for o in 0..n_out {
        let (lo, hi) = (rng.random_range(-10..=0) as f64, rng.random_range(1..=20) as f64);
        let n = rng.random_range(2..=4usize);
        let name = if hostile { ["força", "Größe"][o].to_string() } else { format!("out{o}") };
        let _ = writeln!(s, "\n[Output{}]\nName='{name}'\nRange=[{lo} {hi}]\nNumMFs={n}", o + 1);
        for k in 0..n {
            let shape = if mamdani {
                fis_gen::mf(rng, lo, hi)
            } else if rng.random_bool(0.5) {
                format!("'constant',[{}]", (lo + (hi - lo) * rng.random::<f64>() * 1000.0).round() / 1000.0)
            } else {
                let c: Vec<String> = (0..=n_in)
                    .map(|_| format!("{}", ((rng.random::<f64>() * 4.0 - 2.0) * 100.0).round() / 100.0))
                    .collect();
                format!("'linear',[{}]", c.join(" "))
            };
            let _ = writeln!(s, "MF{}='B{k}':{shape}", k + 1);
        }
        terms_out.push(n);
    }
    s.push_str("\n[Rules]\n");
    let mut signs: Vec<Vec<Option<bool>>> = terms_out.iter().map(|&n| vec![None; n]).collect();
    for _ in 0..n_rules {
        let mut ins: Vec<i64> = terms_in
            .iter()
            .map(|&n| {
                if rng.random_bool(0.2) {
                    0
                } else {
                    rng.random_range(1..=n as i64) * if rng.random_bool(0.15) { -1 } else { 1 }
                }
            })
            .collect();
        if ins.iter().all(|&x| x == 0) {
            ins[0] = 1;
        }
        // NOT (a negative index) concludes the complemented set of a Mamdani output. A term is
        // concluded either plainly or negated throughout: both, summed, make 1 − μ + μ, a flat
        // maximum whose points rounding decides, which the reference's ties cannot see.
        let mut outs: Vec<i64> = Vec::new();
        for (o, &n) in terms_out.iter().enumerate() {
            if rng.random_bool(0.25) {
                outs.push(0);
                continue;
            }
            let t = rng.random_range(1..=n);
            let negated = *signs[o][t - 1].get_or_insert_with(|| mamdani && rng.random_bool(0.15));
            outs.push(t as i64 * if negated { -1 } else { 1 });
        }
        if outs.iter().all(|&x| x == 0) {
            outs[0] = 1;
        }
        let weight = if rng.random_bool(0.7) { 1.0 } else { (rng.random::<f64>() * 100.0).round() / 100.0 + 0.01 };
        let join = |v: &[i64]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ");
        let _ =
            writeln!(s, "{}, {} ({weight}) : {}", join(&ins), join(&outs), if rng.random_bool(0.3) { 2 } else { 1 });
    }
    s
}

/// Inputs inside the ranges: the corners and centre, then seeded uniform points.
fn inputs_for(e: &Engine, rng: &mut StdRng, n: usize) -> Vec<Vec<f64>> {
    let mut rows = vec![
        e.inputs.iter().map(|v| v.min).collect::<Vec<_>>(),
        e.inputs.iter().map(|v| v.max).collect(),
        e.inputs.iter().map(|v| 0.5 * (v.min + v.max)).collect(),
    ];
    while rows.len() < n {
        rows.push(e.inputs.iter().map(|v| v.min + (v.max - v.min) * rng.random::<f64>()).collect());
    }
    rows
}

/// Needs Octave: the MATLAB suite, 40 random engines and the two cartpole KBs.
pub fn octave_reads_every_engine_qfi_writes_as_fis_and_gives_its_numbers() {
    round_trip(false);
}

/// Needs Octave and Debian's fuzzylite examples: those a `.fis` can hold, converted to
/// MATLAB's semantics.
pub fn octave_reads_fuzzylites_examples_as_qfi_converts_them() {
    round_trip(true);
}

/// Writes engines as `.fis`, has Octave evaluate them (`tests/matlab/reference.m`), and
/// compares with qfi: its own engines, or (`fuzzylite`) Debian's fuzzylite examples.
fn round_trip(fuzzylite: bool) {
    let tag = if fuzzylite { "fuzzylite" } else { "own" };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("octave-round-trip-{tag}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = StdRng::seed_from_u64(16);
    // (label, engine as qfi converts it to MATLAB's semantics, whether it must be evaluable)
    let mut engines: Vec<(String, Engine, bool)> = Vec::new();
    if fuzzylite {
        let debian = Path::new(common::DEBIAN_EXAMPLES);
        for fll in common::fll_with_fld(debian) {
            let e = read_engine(&fll, ReadOptions::default()).unwrap();
            let label = fll.strip_prefix(debian).unwrap().with_extension("").display().to_string();
            engines.push((format!("fuzzylite/{label}"), e.with_semantics(Semantics::Matlab), false));
        }
    } else {
        for fis in suite() {
            let e = read_engine(&fis, ReadOptions::default()).unwrap();
            engines.push((format!("suite/{}", fis.file_stem().unwrap().to_string_lossy()), e, true));
        }
        for i in 0..40 {
            let text = random_fis(&mut rng, i);
            let e = parse_engine(&text, EngineFormat::Fis, ReadOptions::default())
                .unwrap_or_else(|err| panic!("{text}\n{err}"));
            engines.push((format!("random/{i}"), e, true));
        }
        for kb in ["kb/cartpole/kb1.json", "kb/cartpole/kb2.json"] {
            let e = read_engine(&root.join(kb), ReadOptions::default()).unwrap();
            engines.push((kb.into(), e.with_semantics(Semantics::Matlab), true));
        }
    }
    let mut list = String::new();
    let mut skipped: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut cases = Vec::new();
    // Engines with a NOT conclusion (MATLAB's complemented output set).
    let mut negated = 0;
    // Engines with names that are no identifiers (written back as the file had them).
    let mut renamed = 0;
    for (k, (label, e, must)) in engines.into_iter().enumerate() {
        if let Some(why) = octave_cannot(&e) {
            assert!(!must, "{label}: {why}");
            skipped.entry(why).or_default().push(label);
            continue;
        }
        // What a user does: write the .fis, and read it back as MATLAB would.
        let fis = dir.join(format!("e{k}.fis"));
        std::fs::write(&fis, engine_to_string(&e, EngineFormat::Fis)).unwrap();
        let back = read_engine(&fis, ReadOptions::default()).unwrap();
        assert_eq!(back.semantics, Semantics::Matlab, "{label}");
        let rows = inputs_for(&back, &mut rng, if back.rule_count() > 100 { 12 } else { 40 });
        let csv = dir.join(format!("e{k}.in.csv"));
        write_rows(&csv, &rows);
        let _ = writeln!(list, "{} {}", fis.display(), csv.display());
        negated += back.blocks[0].rules.iter().any(|r| r.consequent.iter().any(|c| c.hedges == [Hedge::Not])) as usize;
        renamed += !qfi::fuzzy::names::renamed(&back).is_empty() as usize;
        assert_eq!(qfi::fuzzy::names::renamed(&back), qfi::fuzzy::names::renamed(&e), "{label}: names written back");
        cases.push((label, back, rows, dir.join(format!("e{k}.out.csv"))));
    }
    std::fs::write(dir.join("list.txt"), &list).unwrap();
    let script = root.join("tests/matlab");
    let o = Command::new("octave")
        .args(["--no-gui", "--quiet", "--eval"])
        .arg(format!(
            "addpath('{}'); reference('{}', '{}')",
            script.display(),
            dir.join("list.txt").display(),
            dir.display()
        ))
        .output()
        .unwrap();
    let out = common::stdout(&o);
    assert!(o.status.success() && !out.contains("FAILED"), "octave: {out}\n{}", common::stderr(&o));
    let mut problems = Vec::new();
    let (mut values, mut tie_count) = (0, 0);
    for (label, engine, rows, out) in &cases {
        let reference = read_rows(out);
        let tied = ties(out);
        tie_count += tied.len();
        values += rows.len() * engine.outputs.len();
        let (worst, first) = compare(engine, rows, &reference, &tied);
        if let Some(f) = first {
            problems.push(format!("{label}: max |Δ| {worst:.3e}; {f}"));
        }
    }
    eprintln!(
        "octave round trip: {} engines, {values} values ({tie_count} decided by rounding); skipped {skipped:?}",
        cases.len()
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(tie_count * 20 <= values, "{tie_count} of {values} values decided by rounding");
    // The suite, the random engines and two KBs; or six of fuzzylite's examples.
    assert!(cases.len() >= if fuzzylite { 6 } else { 50 }, "{} engines round-tripped", cases.len());
    assert!(fuzzylite || negated >= 10, "{negated} engines with a NOT conclusion round-tripped");
    assert!(fuzzylite || renamed >= 10, "{renamed} engines with names that are no identifiers round-tripped");
}
