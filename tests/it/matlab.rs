//! MATLAB semantics: the `.fis` engines of `tests/matlab/engines` against reference outputs
//! made outside qfi with GNU Octave's fuzzy-logic-toolkit (how: `tests/matlab/README.md`), and
//! the round trip through Octave of every kind of engine qfi writes as `.fis`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::common;
use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, parse_engine, read_engine};
use qfi::fuzzy::{Antecedent, Defuzzifier, Engine, Hedge, NoRuleFired, SNorm, Semantics, Shape, TNorm, WeightedKind};

const TOLERANCE: f64 = 1e-9;

fn suite_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/matlab/engines")
}

fn suite() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(suite_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fis"))
        .collect();
    v.sort();
    v
}

fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|x| x.trim().parse::<f64>().unwrap()).collect())
        .collect()
}

fn write_rows(path: &Path, rows: &[Vec<f64>]) {
    let mut s = String::new();
    for r in rows {
        let cells: Vec<String> = r.iter().map(|x| format!("{x:?}")).collect();
        let _ = writeln!(s, "{}", cells.join(","));
    }
    std::fs::write(path, s).unwrap();
}

/// Per (row, output), 0-based, whose reference the script found decided by rounding
/// (`ENGINE.ties.csv` beside the outputs, 1-based): the interval of results it accepts there.
type Ties = BTreeMap<(usize, usize), (f64, f64)>;

fn ties(out: &Path) -> Ties {
    let path = out.with_file_name(out.file_name().unwrap().to_string_lossy().replace(".out.csv", ".ties.csv"));
    if !path.exists() {
        return Ties::new();
    }
    read_rows(&path).iter().map(|r| ((r[0] as usize - 1, r[1] as usize - 1), (r[2], r[3]))).collect()
}

/// The largest |qfi − reference| over the rows (at a tie, the distance to the accepted
/// interval), and the first row beyond the tolerance.
fn compare(engine: &Engine, inputs: &[Vec<f64>], reference: &[Vec<f64>], ties: &Ties) -> (f64, Option<String>) {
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

#[test]
fn fis_engines_evaluate_as_matlab_does() {
    let mut problems = Vec::new();
    let (mut engines, mut rows, mut differ_under_fuzzylite, mut tie_count) = (0, 0, Vec::new(), 0);
    for fis in suite() {
        let name = fis.file_stem().unwrap().to_string_lossy().into_owned();
        let engine = read_engine(&fis, ReadOptions::default()).unwrap();
        assert_eq!(engine.semantics, Semantics::Matlab, "{name}: a .fis is read with MATLAB's semantics");
        let inputs = read_rows(&fis.with_extension("in.csv"));
        let reference = read_rows(&fis.with_extension("out.csv"));
        let tied = ties(&fis.with_extension("out.csv"));
        tie_count += tied.len();
        // Held to the reference exactly, even where rounding decides (qfi computes the
        // aggregated set as the toolkit does, to the bit, and samples its linspace).
        let (worst, first) = compare(&engine, &inputs, &reference, &Ties::new());
        if let Some(f) = first {
            problems.push(format!("{name}: max |Δ| {worst:.3e}; {f}"));
        }
        // The grid fast path and the general one agree here too (the Sugeno engines are not
        // grids, so this holds the general path; the grid is compared in the next test).
        let fl =
            read_engine(&fis, ReadOptions { semantics: Some(Semantics::Fuzzylite), ..ReadOptions::default() }).unwrap();
        assert_eq!(fl.semantics, Semantics::Fuzzylite);
        if compare(&fl, &inputs, &reference, &tied).1.is_some() {
            differ_under_fuzzylite.push(name);
        }
        engines += 1;
        rows += inputs.len();
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(engines >= 8 && rows >= 3000, "{engines} engines, {rows} rows");
    assert!(tie_count * 20 <= rows, "{tie_count} of {rows} rows decided by rounding");
    // The reason for the semantics: under fuzzylite's conventions most of these differ.
    assert!(differ_under_fuzzylite.len() >= 6, "only {differ_under_fuzzylite:?} differ under fuzzylite semantics");
}

#[test]
fn matlab_semantics_on_the_grid_path_equals_the_general_path() {
    // A shipped grid KB under MATLAB's semantics: the fast path and the scan of every rule.
    // Its inputs unlocked and its outputs with MATLAB's default, so that past the ranges no
    // rule fires and the middle of the range is taken.
    let kb = Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/cartpole/kb1.json");
    let mut engine =
        read_engine(&kb, ReadOptions { semantics: Some(Semantics::Matlab), ..ReadOptions::default() }).unwrap();
    engine.inputs.iter_mut().for_each(|v| v.lock_range = false);
    engine.outputs.iter_mut().for_each(|o| o.no_rule_fired = NoRuleFired::MidRange);
    let mut fast = engine.evaluator();
    let mut general = qfi::fuzzy::Evaluator::general(&engine);
    assert!(fast.uses_grid());
    let mut rng = StdRng::seed_from_u64(16);
    let mut no_rule = 0;
    for _ in 0..20_000 {
        // Past the ranges too, where no rule fires and MATLAB's middle of the range is taken.
        let x: Vec<f64> =
            engine.inputs.iter().map(|v| v.min + (v.max - v.min) * (rng.random::<f64>() * 3.0 - 1.0)).collect();
        let (a, b) = (fast.evaluate(&x).to_vec(), general.evaluate(&x).to_vec());
        if !fast.rule_fired() {
            no_rule += 1;
            for (o, v) in engine.outputs.iter().zip(&a) {
                assert_eq!(*v, 0.5 * (o.min + o.max));
            }
        }
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() <= 1e-12 * p.abs().max(1.0), "{x:?}: {p} vs {q}");
        }
    }
    assert!(no_rule > 100, "{no_rule} inputs where no rule fired");
}

// ---- The Octave round trip ------------------------------------------------------------------

/// Whether GNU Octave with the fuzzy-logic-toolkit can run here (a failure when CI is set).
fn octave_available() -> bool {
    let ok = Command::new("octave")
        .args(["--no-gui", "--quiet", "--eval", "pkg load fuzzy-logic-toolkit"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return true;
    }
    let msg = "MISSING: GNU Octave with the fuzzy-logic-toolkit (apt-get install octave octave-fuzzy-logic-toolkit)";
    if std::env::var_os("CI").is_some() {
        panic!("{msg} (CI is set, so this is a failure)");
    }
    eprintln!("\n!!!!!!!! {msg}: test NOT run !!!!!!!!\n");
    false
}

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
        if r.consequent.iter().any(|c| !c.hedges.is_empty()) {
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
/// (constant and linear, wtaver/wtsum); rules with NOT, index 0, OR, weights, conclusions on
/// some outputs only.
fn random_fis(rng: &mut StdRng, index: usize) -> String {
    let pick = |rng: &mut StdRng, xs: &[&'static str]| xs[rng.random_range(0..xs.len())];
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
    let _ = writeln!(
        s,
        "AndMethod='{}'\nOrMethod='{}'\nImpMethod='{}'\nAggMethod='{}'\nDefuzzMethod='{}'",
        pick(rng, &["min", "prod"]),
        pick(rng, &["max", "probor"]),
        pick(rng, &["min", "prod"]),
        if mamdani { pick(rng, &["max", "sum", "probor"]) } else { "sum" },
        if mamdani {
            pick(rng, &["centroid", "bisector", "mom", "som", "lom"])
        } else {
            pick(rng, &["wtaver", "wtsum"])
        }
    );
    let mf = |rng: &mut StdRng, lo: f64, hi: f64| -> String {
        let w = hi - lo;
        let mut p: Vec<f64> = (0..4).map(|_| lo - 0.1 * w + 1.2 * w * rng.random::<f64>()).collect();
        p.sort_by(f64::total_cmp);
        let r = |x: f64| (x * 1000.0).round() / 1000.0;
        let (a, b, c, d) = (r(p[0]), r(p[1]) + 0.001, r(p[2]) + 0.002, r(p[3]) + 0.003);
        let sd = r(0.05 * w + 0.2 * w * rng.random::<f64>());
        let slope = r((4.0 + 20.0 * rng.random::<f64>()) / w);
        match rng.random_range(0..11) {
            0 => format!("'trimf',[{a} {b} {c}]"),
            1 => format!("'trapmf',[{a} {b} {c} {d}]"),
            2 => format!("'gaussmf',[{sd} {b}]"),
            3 => format!("'gauss2mf',[{sd} {b} {} {c}]", r(sd * 1.5)),
            4 => format!("'gbellmf',[{} {} {b}]", r(0.1 * w + 0.2 * w * rng.random::<f64>()), rng.random_range(1..=4)),
            5 => format!("'sigmf',[{} {b}]", if rng.random_bool(0.5) { slope } else { -slope }),
            6 => format!("'dsigmf',[{slope} {a} {slope} {d}]"),
            7 => format!("'psigmf',[{slope} {a} {} {d}]", -slope),
            8 => format!("'pimf',[{a} {b} {c} {d}]"),
            9 => format!("'smf',[{a} {c}]"),
            _ => format!("'zmf',[{b} {d}]"),
        }
    };
    let mut terms_in = Vec::new();
    for i in 0..n_in {
        let lo = rng.random_range(-10..=5) as f64;
        let hi = lo + rng.random_range(1..=10) as f64;
        let n = rng.random_range(2..=4usize);
        let _ = writeln!(s, "\n[Input{}]\nName='in{i}'\nRange=[{lo} {hi}]\nNumMFs={n}", i + 1);
        for k in 0..n {
            let _ = writeln!(s, "MF{}='A{k}':{}", k + 1, mf(rng, lo, hi));
        }
        terms_in.push(n);
    }
    let mut terms_out = Vec::new();
    for o in 0..n_out {
        let (lo, hi) = (rng.random_range(-10..=0) as f64, rng.random_range(1..=20) as f64);
        let n = rng.random_range(2..=4usize);
        let _ = writeln!(s, "\n[Output{}]\nName='out{o}'\nRange=[{lo} {hi}]\nNumMFs={n}", o + 1);
        for k in 0..n {
            let shape = if mamdani {
                mf(rng, lo, hi)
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
        let mut outs: Vec<i64> =
            terms_out.iter().map(|&n| if rng.random_bool(0.25) { 0 } else { rng.random_range(1..=n as i64) }).collect();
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

#[test]
fn octave_reads_every_engine_qfi_writes_as_fis_and_gives_its_numbers() {
    if !octave_available() {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("octave-round-trip");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = StdRng::seed_from_u64(16);
    // (label, engine as qfi converts it to MATLAB's semantics, whether it must be evaluable)
    let mut engines: Vec<(String, Engine, bool)> = Vec::new();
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
    let debian = Path::new(common::DEBIAN_EXAMPLES);
    let with_debian = common::require(debian, "Debian's fuzzylite examples (apt-get install fuzzylite)");
    if with_debian {
        for fll in common::fll_with_fld(debian) {
            let e = read_engine(&fll, ReadOptions::default()).unwrap();
            let label = fll.strip_prefix(debian).unwrap().with_extension("").display().to_string();
            engines.push((format!("fuzzylite/{label}"), e.with_semantics(Semantics::Matlab), false));
        }
    }
    let mut list = String::new();
    let mut skipped: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut cases = Vec::new();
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
    // The suite, the random engines, two KBs and (with Debian's package) six fuzzylite examples.
    assert!(cases.len() >= if with_debian { 56 } else { 50 }, "{} engines round-tripped", cases.len());
}

#[test]
fn kb_commands_name_honour_and_convert_the_semantics() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("matlab-cli");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tipper = suite_dir().join("tipper.fis");
    let t = tipper.to_str().unwrap();
    let show = common::qfi(&["kb", "show", t]);
    assert!(common::stdout(&show).contains("semantics: matlab"), "{}", common::stdout(&show));
    assert!(common::stdout(&show).contains("Centroid at 101 points"));
    let show = common::qfi(&["kb", "show", t, "--semantics", "fuzzylite", "--json"]);
    assert!(common::stdout(&show).contains(r#""semantics":"fuzzylite""#), "{}", common::stdout(&show));
    let bad = common::qfi(&["kb", "show", t, "--semantics", "octave"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(common::stderr(&bad).contains("expected fuzzylite or matlab"), "{}", common::stderr(&bad));

    // kb check against the Octave-made reference: passes as MATLAB, fails as fuzzylite.
    let inputs = read_rows(&tipper.with_extension("in.csv"));
    let outputs = read_rows(&tipper.with_extension("out.csv"));
    let mut fld = String::from("service food tip\n");
    for (x, y) in inputs.iter().zip(&outputs) {
        let _ = writeln!(fld, "{:?} {:?} {:?}", x[0], x[1], y[0]);
    }
    let against = dir.join("tipper.fld");
    std::fs::write(&against, fld).unwrap();
    let a = against.to_str().unwrap();
    let ok = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9"]);
    assert!(ok.status.success(), "{}{}", common::stdout(&ok), common::stderr(&ok));
    let off = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9", "--semantics", "fuzzylite"]);
    assert_eq!(off.status.code(), Some(1), "{}", common::stdout(&off));
    // --resolution counts points under MATLAB's semantics: 101 is the default.
    let same = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9", "--resolution", "101"]);
    assert!(same.status.success());
    let other = common::qfi(&["kb", "check", t, "--against", a, "--tolerance", "1e-9", "--resolution", "100"]);
    assert_eq!(other.status.code(), Some(1));

    // .fll → .fis converts to MATLAB's semantics, says what changes with measured
    // differences, and the .fis reads back to the converted engine's numbers; .fis → .json
    // keeps the semantics.
    let fll = Path::new(common::DEBIAN_EXAMPLES).join("mamdani/SimpleDimmer.fll");
    if common::require(&fll, "Debian's fuzzylite examples (apt-get install fuzzylite)") {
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

    // A `NumPoints=` key in [System] (some writers add it) is the number of points.
    let text = std::fs::read_to_string(&tipper).unwrap();
    for (value, ok) in [("51", true), ("1", false), ("many", false)] {
        let f = dir.join(format!("points{value}.fis"));
        std::fs::write(&f, text.replacen("NumRules=4", &format!("NumRules=4\nNumPoints={value}"), 1)).unwrap();
        let o = common::qfi(&["kb", "show", f.to_str().unwrap()]);
        if ok {
            assert!(common::stdout(&o).contains("Centroid at 51 points"), "{}", common::stdout(&o));
        } else {
            assert_eq!(o.status.code(), Some(2));
            assert!(
                common::stderr(&o).contains(":10: NumPoints: expected a count of at least 2"),
                "{}",
                common::stderr(&o)
            );
        }
    }

    // A native KB with a semantics it does not know is refused, naming the field.
    let kb = Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/demo/gain-schedule.json");
    let text =
        std::fs::read_to_string(&kb).unwrap().replacen(r#""engine": {"#, r#""engine": { "semantics": "octave","#, 1);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, text).unwrap();
    let o = common::qfi(&["kb", "show", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("engine.semantics") && common::stderr(&o).contains("octave"),
        "{}",
        common::stderr(&o)
    );
}

#[test]
fn a_controller_built_from_a_kb_evaluates_it_by_its_semantics() {
    // KB1 as MATLAB evaluates it (a .fis, and the same engine as JSON with "semantics":
    // "matlab") and as fuzzylite does, in one closed-loop run each: the two MATLAB forms give
    // the same run to the bit; the rules that fire below 1e-6 make the fuzzylite run differ.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("matlab-controller");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (fis, json) = (dir.join("kb1.fis"), dir.join("kb1-matlab.json"));
    assert!(common::qfi(&["kb", "convert", "kb/cartpole/kb1.json", fis.to_str().unwrap()]).status.success());
    assert!(common::qfi(&["kb", "convert", fis.to_str().unwrap(), json.to_str().unwrap()]).status.success());
    let run = |kb: &str| -> serde_json::Value {
        let c = format!("fc:{kb}");
        let o = common::qfi(&["simulate", "--situation", "S1", "--controller", &c, "--seed", "7", "--json"]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        serde_json::from_str::<serde_json::Value>(&common::stdout(&o)).unwrap()["metrics"].clone()
    };
    let (a, b, c) = (run(fis.to_str().unwrap()), run(json.to_str().unwrap()), run("kb/cartpole/kb1.json"));
    assert_eq!(a, b);
    assert_ne!(a["ise"], c["ise"]);
    let (x, y) = (a["ise"].as_f64().unwrap(), c["ise"].as_f64().unwrap());
    assert!((x - y).abs() < 1e-6 * y, "{x} vs {y}");
}
