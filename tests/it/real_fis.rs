//! `.fis` files as MATLAB users have them: NOT conclusions, names qfi's identifiers cannot
//! hold, files in Windows-1252. Each case is a small file of the project's own; the MATLAB
//! value is computed here from MATLAB's definition.

use std::path::{Path, PathBuf};

use super::common;
use common::fis_gen;
use qfi::fuzzy::format::{ReadOptions, read_engine};
use qfi::fuzzy::{Engine, Semantics};

/// One input `x` on [0, 1] (`hi` = trimf [0 1 2], `never` = trimf [5 6 7]), one output `y` on
/// [0, 1] (`lo` = trimf [−1 0 1]); `1, -1 (1) : 1` (x is hi → y is NOT lo) and `2, 1 (1) : 1`.
const NOT_LO: &str = "[System]
Name='t'
Type='mamdani'
Version=2.0
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 1]
NumMFs=2
MF1='hi':'trimf',[0 1 2]
MF2='never':'trimf',[5 6 7]

[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='lo':'trimf',[-1 0 1]

[Rules]
1, -1 (1) : 1
2, 1 (1) : 1
";

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn eval_rows(engine: &Engine, xs: &[f64]) -> Vec<f64> {
    let mut ev = engine.evaluator();
    xs.iter().map(|&x| ev.evaluate(&[x])[0]).collect()
}

/// MATLAB's value of [`NOT_LO`] at `x`: the set min(μ_hi(x), 1 − μ_lo(y)) at 101 points of
/// [0, 1], its centroid Σμy/Σμ (MATLAB's middle of the range if empty).
fn matlab_not_lo(x: f64) -> f64 {
    let w = tri(x, 0.0, 1.0, 2.0);
    matlab_centroid(|y| w.min(1.0 - tri(y, -1.0, 0.0, 1.0)))
}

fn tri(v: f64, a: f64, b: f64, c: f64) -> f64 {
    ((v - a) / (b - a)).min((c - v) / (c - b)).max(0.0)
}

/// MATLAB's centroid of the set `mu` at 101 points of [0, 1]: Σμy/Σμ, the middle if empty.
fn matlab_centroid(mu: impl Fn(f64) -> f64) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..=100 {
        let y = i as f64 / 100.0;
        num += mu(y) * y;
        den += mu(y);
    }
    if den == 0.0 { 0.5 } else { num / den }
}

#[test]
fn a_not_conclusion_of_a_mamdani_rule_implies_the_complemented_output_set() {
    let dir = tempfile::tempdir().unwrap();
    let fis = write(dir.path(), "t.fis", NOT_LO.as_bytes());
    let engine = read_engine(&fis, ReadOptions::default()).unwrap();
    assert_eq!(engine.semantics, Semantics::Matlab);
    // The number, and MATLAB's definition over the range (x = 0: no rule fires).
    assert!((matlab_not_lo(0.6) - 0.631229).abs() < 5e-7, "{}", matlab_not_lo(0.6));
    let xs: Vec<f64> = (0..=40).map(|k| k as f64 / 40.0).collect();
    let got = eval_rows(&engine, &xs);
    for (x, g) in xs.iter().zip(&got) {
        let want = matlab_not_lo(*x);
        assert!((g - want).abs() <= 1e-12, "x = {x}: qfi {g}, MATLAB {want}");
    }
    // fuzzylite's reading of the same file applies NOT to the degree instead: 1 − 0.6 = 0.4
    // implied on `lo`, another number.
    let fl =
        read_engine(&fis, ReadOptions { semantics: Some(Semantics::Fuzzylite), ..ReadOptions::default() }).unwrap();
    let y = fl.evaluator().evaluate(&[0.6])[0];
    assert!((y - matlab_not_lo(0.6)).abs() > 0.1, "fuzzylite's reading {y}");

    // `kb eval` says the same.
    let inputs = write(dir.path(), "x.csv", b"x\n0.6\n");
    let o = common::qfi(&["kb", "eval", fis.to_str().unwrap(), "--input", inputs.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(common::stdout(&o), "x y\n0.600000000 0.631229314\n");

    // Through every format and back, and into C: the same numbers. `.json` and `.fis` keep
    // MATLAB's semantics; `.fll` is fuzzylite's, so the conversion says the outputs change
    // and the way back restores them.
    let convert = |from: &Path, to: &str| -> (PathBuf, String) {
        let out = dir.path().join(to);
        let o = common::qfi(&["kb", "convert", from.to_str().unwrap(), out.to_str().unwrap()]);
        assert!(o.status.success(), "{to}: {}", common::stderr(&o));
        (out, common::stderr(&o))
    };
    let (json, said) = convert(&fis, "t.json");
    assert!(said.is_empty(), "{said}");
    let (back, said) = convert(&json, "back.fis");
    assert!(said.is_empty(), "{said}");
    let (fll, said) = convert(&fis, "t.fll");
    assert!(said.contains("a hedge in a conclusion modifies the degree (modified the output set)"), "{said}");
    assert!(said.contains("the outputs differ"), "{said}");
    let (again, _) = convert(&fll, "again.fis");
    for p in [&json, &back, &again] {
        let e = read_engine(p, ReadOptions::default()).unwrap();
        assert_eq!(eval_rows(&e, &xs), got, "{}", p.display());
    }
    assert!(std::fs::read_to_string(&back).unwrap().contains("1.00, -1.00 (1) : 1"));
    let json_text = std::fs::read_to_string(&json).unwrap();
    assert!(json_text.contains("then y is not lo"), "{json_text}");
    assert!(common::c::max_difference(&json, "double", 400) == 0.0, "the C module differs from kb eval");
}

#[test]
fn conclusions_under_matlab_semantics_are_independent_and_a_sugeno_not_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Two Mamdani outputs, one rule concluding NOT on the first and plainly on the second:
    // fuzzylite would carry the NOT's 1 − w into the second conclusion; MATLAB does not.
    let two = NOT_LO
        .replace("NumOutputs=1", "NumOutputs=2")
        .replace("[Rules]", "[Output2]\nName='z'\nRange=[0 1]\nNumMFs=1\nMF1='lo':'trimf',[-1 0 1]\n\n[Rules]")
        .replace("1, -1 (1) : 1", "1, -1 1 (1) : 1")
        .replace("2, 1 (1) : 1", "2, 1 1 (1) : 1");
    let fis = write(dir.path(), "two.fis", two.as_bytes());
    let e = read_engine(&fis, ReadOptions::default()).unwrap();
    let one = read_engine(&write(dir.path(), "one.fis", NOT_LO.as_bytes()), ReadOptions::default()).unwrap();
    // z is `lo` at degree μ_hi(x): min(w, 1 − y) over the points.
    let plain = |x: f64| {
        let w = tri(x, 0.0, 1.0, 2.0);
        matlab_centroid(|y| w.min(tri(y, -1.0, 0.0, 1.0)))
    };
    let mut ev = e.evaluator();
    let mut ev1 = one.evaluator();
    for x in [0.2, 0.5, 0.6, 0.9, 1.0] {
        let out = ev.evaluate(&[x]).to_vec();
        assert_eq!(out[0], ev1.evaluate(&[x])[0], "x = {x}");
        assert!((out[1] - plain(x)).abs() < 1e-12, "x = {x}: z {} MATLAB {}", out[1], plain(x));
    }
    // A NOT conclusion of a Sugeno output: MATLAB refuses it, and so does qfi (exit 2, the
    // line named); fuzzylite's reading (`--semantics fuzzylite`) takes it as a hedge.
    let sugeno = "[System]\nName='s'\nType='sugeno'\nNumInputs=1\nNumOutputs=1\nNumRules=1\nAndMethod='min'\nOrMethod='max'\nImpMethod='prod'\nAggMethod='sum'\nDefuzzMethod='wtaver'\n\n[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\nMF1='hi':'trimf',[0 1 2]\n\n[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='c':'constant',[0.3]\n\n[Rules]\n1, -1 (1) : 1\n";
    let s = write(dir.path(), "s.fis", sugeno.as_bytes());
    let o = common::qfi(&["kb", "show", s.to_str().unwrap()]);
    common::assert_refused(&o, "s.fis:26: rule: output index `-1` of `y`");
    assert!(common::stderr(&o).contains("a NOT consequent in a Sugeno rule"), "{}", common::stderr(&o));
    let o = common::qfi(&["kb", "show", s.to_str().unwrap(), "--semantics", "fuzzylite"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // `any` (.99) concludes nothing.
    let any = write(dir.path(), "any.fis", NOT_LO.replace("1, -1 (1)", "1, 1.99 (1)").as_bytes());
    let o = common::qfi(&["kb", "show", any.to_str().unwrap()]);
    common::assert_refused(&o, "`any` (.99) is no conclusion");
}

/// Variables and terms named as MATLAB users name them: two pairs that are one identifier once
/// cleaned (`dV` / `dV*`, `-ve_{soft}` / `+ve_{soft}`), a space, an accent, a `%` and a `:` in
/// quotes. `PLAIN` is the same engine with plain names.
const NAMED: &str = "[System]
Name='Control de posição'
Type='mamdani'
Version=2.0
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='dV'
Range=[0 1]
NumMFs=2
MF1='far left':'trimf',[-1 0 1]
MF2='50% duty':'trimf',[0 1 2]

[Input2]
Name='dV*'
Range=[0 1]
NumMFs=2
MF1='-ve_{soft}':'gaussmf',[0.3 0]
MF2='+ve_{soft}':'gaussmf',[0.3 1]

[Output1]
Name='Posição'
Range=[0 10]
NumMFs=2
MF1='a:b':'trimf',[0 2 6]
MF2='ve_soft':'trapmf',[4 6 8 12]

[Rules]
1 1, 1 (1) : 1
2 2, 2 (0.7) : 1
1 -2, -2 (1) : 2
";

fn plain_names(text: &str) -> String {
    text.replace("'far left'", "'t1'")
        .replace("'50% duty'", "'t2'")
        .replace("'dV*'", "'w'")
        .replace("'-ve_{soft}'", "'s1'")
        .replace("'+ve_{soft}'", "'s2'")
        .replace("'Posição'", "'u'")
        .replace("'a:b'", "'o1'")
        .replace("'ve_soft'", "'o2'")
}

fn grid_rows(n: usize) -> Vec<Vec<f64>> {
    (0..n * n).map(|k| vec![(k / n) as f64 / (n - 1) as f64, (k % n) as f64 / (n - 1) as f64]).collect()
}

fn outputs(engine: &Engine, rows: &[Vec<f64>]) -> Vec<u64> {
    let mut ev = engine.evaluator();
    rows.iter().flat_map(|r| ev.evaluate(r).to_vec()).map(f64::to_bits).collect()
}

#[test]
fn names_that_are_one_identifier_once_cleaned_stay_apart_and_keep_the_files_spelling() {
    let dir = tempfile::tempdir().unwrap();
    let fis = write(dir.path(), "named.fis", NAMED.as_bytes());
    let plain = write(dir.path(), "plain.fis", plain_names(NAMED).as_bytes());
    let e = read_engine(&fis, ReadOptions::default()).unwrap();
    let p = read_engine(&plain, ReadOptions::default()).unwrap();
    let rows = grid_rows(21);
    assert_eq!(outputs(&e, &rows), outputs(&p, &rows), "the names change nothing evaluated");
    // Identifiers by the documented rule, the file's names kept.
    let vars: Vec<(&str, Option<&str>)> = e
        .inputs
        .iter()
        .map(|v| (v.name.as_str(), v.original.as_deref()))
        .chain(e.outputs.iter().map(|v| (v.name.as_str(), v.original.as_deref())))
        .collect();
    assert_eq!(vars, [("dV", None), ("dV_2", Some("dV*")), ("Posicao", Some("Posição"))]);
    let terms = |ts: &[qfi::fuzzy::Term]| -> Vec<(String, Option<String>)> {
        ts.iter().map(|t| (t.name.clone(), t.original.clone())).collect()
    };
    let s = |x: &str| Some(x.to_string());
    assert_eq!(terms(&e.inputs[0].terms), [("far_left".into(), s("far left")), ("_50_duty".into(), s("50% duty"))]);
    assert_eq!(terms(&e.inputs[1].terms), [("ve_soft".into(), s("-ve_{soft}")), ("ve_soft_2".into(), s("+ve_{soft}"))]);
    // An identifier of the file keeps its name; the cleaned one steps aside.
    assert_eq!(terms(&e.outputs[0].terms), [("a_b".into(), s("a:b")), ("ve_soft".into(), None)]);

    // kb show says what it renamed.
    let o = common::qfi(&["kb", "show", fis.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let shown = common::stdout(&o);
    assert!(shown.contains("names: 7 of the file's are no identifiers"), "{shown}");
    assert!(shown.contains("dV_2") && shown.contains("(in the file: 'dV*')"), "{shown}");

    // --input headers may use the file's names or the identifiers.
    let by_original = write(dir.path(), "a.csv", "Posição,dV*,dV\n9,0.25,0.5\n".as_bytes());
    let by_identifier = write(dir.path(), "b.csv", b"dV,dV_2\n0.5,0.25\n");
    let eval = |input: &Path| {
        let o = common::qfi(&["kb", "eval", fis.to_str().unwrap(), "--input", input.to_str().unwrap()]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        common::stdout(&o)
    };
    assert_eq!(eval(&by_original), eval(&by_identifier));
    let want = p.evaluator().evaluate(&[0.5, 0.25])[0];
    assert!(eval(&by_identifier).ends_with(&format!("{want:.9}\n")), "{}", eval(&by_identifier));

    // Every format keeps the file's names, and the way back to .fis writes them as they were.
    let convert = |from: &Path, to: &str| -> PathBuf {
        let out = dir.path().join(to);
        let o = common::qfi(&["kb", "convert", from.to_str().unwrap(), out.to_str().unwrap()]);
        assert!(o.status.success(), "{to}: {}", common::stderr(&o));
        out
    };
    let json = convert(&fis, "named.json");
    let from_json = convert(&json, "from-json.fis");
    let fll = convert(&fis, "named.fll");
    let from_fll = convert(&fll, "from-fll.fis");
    for back in [&from_json, &from_fll] {
        let text = std::fs::read_to_string(back).unwrap();
        for name in ["'far left'", "'50% duty'", "'dV*'", "'-ve_{soft}'", "'+ve_{soft}'", "'Posição'", "'a:b'"] {
            assert!(text.contains(name), "{}: {name} lost:\n{text}", back.display());
        }
        let b = read_engine(back, ReadOptions::default()).unwrap();
        assert_eq!(b.inputs, e.inputs, "{}", back.display());
        // (.fll writes MATLAB's mid-range as its value: the same number, another policy.)
        let named = |e: &Engine| -> Vec<_> {
            e.outputs.iter().map(|v| (v.name.clone(), v.original.clone(), v.terms.clone())).collect()
        };
        assert_eq!(named(&b), named(&e), "{}", back.display());
        assert_eq!(outputs(&b, &rows), outputs(&e, &rows), "{}", back.display());
    }
    let fll_text = std::fs::read_to_string(&fll).unwrap();
    assert!(fll_text.contains("InputVariable: dV_2\n  # qfi: original=dV*\n"), "{fll_text}");
    // The rule language may name a variable or term by the file's name where it is one word.
    let edited = fll_text.replace("if dV is far_left and dV_2", "if dV is far_left and dV*");
    assert_ne!(edited, fll_text);
    let edited_path = write(dir.path(), "edited.fll", edited.as_bytes());
    let a = read_engine(&fll, ReadOptions::default()).unwrap();
    let b = read_engine(&edited_path, ReadOptions::default()).unwrap();
    assert_eq!(a, b);
    // Apostrophes in names, and comments after the values, as files have them.
    let apostrophes = NAMED
        .replace("'far left'", "'driver's seat'")
        .replace("Name='dV'", "Name='dV' % the error")
        .replace("'trimf',[-1 0 1]", "'trimf',[-1 0 1] % left");
    let ap = write(dir.path(), "apostrophes.fis", apostrophes.as_bytes());
    let ae = read_engine(&ap, ReadOptions::default()).unwrap();
    assert_eq!(ae.inputs[0].name, "dV");
    assert_eq!(
        (ae.inputs[0].terms[0].name.as_str(), ae.inputs[0].terms[0].original.as_deref()),
        ("driver_s_seat", Some("driver's seat"))
    );
    assert_eq!(outputs(&ae, &rows), outputs(&e, &rows));
    let again = write(
        dir.path(),
        "again.fis",
        qfi::fuzzy::format::engine_to_string(&ae, qfi::fuzzy::format::EngineFormat::Fis).as_bytes(),
    );
    assert_eq!(read_engine(&again, ReadOptions::default()).unwrap().inputs, ae.inputs);
    // An empty name, and one with a tab, read: the identifier stands alone (nothing to keep)
    // or keeps the text a line can hold.
    let odd = NAMED.replace("Name='dV*'", "Name=''").replace("'far left'", "'far\tleft'");
    let oe = read_engine(&write(dir.path(), "odd.fis", odd.as_bytes()), ReadOptions::default()).unwrap();
    assert_eq!((oe.inputs[1].name.as_str(), oe.inputs[1].original.as_deref()), ("input2", None));
    assert_eq!(
        (oe.inputs[0].terms[0].name.as_str(), oe.inputs[0].terms[0].original.as_deref()),
        ("far_left", Some("far left"))
    );
    // An original no line format can hold is refused by name.
    let json_text = std::fs::read_to_string(&json).unwrap();
    let broken = json_text.replace("\"original\": \"dV*\"", "\"original\": \"dV\\n*\"");
    assert_ne!(broken, json_text);
    let o = common::qfi(&["kb", "show", write(dir.path(), "broken.json", broken.as_bytes()).to_str().unwrap()]);
    common::assert_refused(&o, "`dV_2`: the original name \"dV\\n*\" holds a control character");
}

/// The bytes of `text` in Windows-1252 (every character of it has a byte there).
fn windows_1252(text: &str) -> Vec<u8> {
    text.chars()
        .map(|c| match c {
            '–' => 0x96,
            '’' => 0x92,
            '€' => 0x80,
            c if (c as u32) < 0x100 => c as u32 as u8,
            c => panic!("{c} is not in the test's table"),
        })
        .collect()
}

#[test]
fn windows_1252_files_are_read_by_a_stated_rule_and_kb_show_names_the_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let text = NAMED.replace("'a:b'", "'a–b’€'");
    let utf8 = write(dir.path(), "utf8.fis", text.as_bytes());
    let latin = write(dir.path(), "latin.fis", &windows_1252(&text));
    assert!(std::str::from_utf8(&std::fs::read(&latin).unwrap()).is_err());
    let a = read_engine(&utf8, ReadOptions::default()).unwrap();
    let b = read_engine(&latin, ReadOptions::default()).unwrap();
    assert_eq!(a, b, "the same engine whichever encoding the file is in");
    assert_eq!(b.outputs[0].terms[0].original.as_deref(), Some("a–b’€"));
    let show = |p: &Path| {
        let o = common::qfi(&["kb", "show", p.to_str().unwrap()]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        common::stdout(&o)
    };
    assert!(show(&utf8).contains("  text: UTF-8\n"), "{}", show(&utf8));
    assert!(show(&latin).contains("  text: Windows-1252 (the file is not valid UTF-8)\n"), "{}", show(&latin));
    let o = common::qfi(&["kb", "show", latin.to_str().unwrap(), "--json"]);
    assert!(common::stdout(&o).contains("\"encoding\":\"Windows-1252\""), "{}", common::stdout(&o));

    // An old fuzzylite-5 .fll in Windows-1252: accented names, rules that use them.
    let fll = "Engine: posição\nInputVariable: ângulo\n  enabled: true\n  range: 0.000 1.000\n  term: baixo Triangle 0.000 0.000 1.000\n  term: alto Triangle 0.000 1.000 1.000\nOutputVariable: força\n  enabled: true\n  range: 0.000 1.000\n  accumulation: Maximum\n  defuzzifier: Centroid 200\n  default: nan\n  lock-valid: false\n  term: fraca Triangle 0.000 0.000 1.000\n  term: forte Triangle 0.000 1.000 1.000\nRuleBlock: \n  enabled: true\n  conjunction: Minimum\n  disjunction: Maximum\n  activation: Minimum\n  rule: if ângulo is baixo then força is fraca\n  rule: if ângulo is alto then força is forte\n";
    let old = write(dir.path(), "old.fll", &windows_1252(fll));
    let e = read_engine(&old, ReadOptions::default()).unwrap();
    assert_eq!((e.inputs[0].name.as_str(), e.inputs[0].original.as_deref()), ("angulo", Some("ângulo")));
    assert_eq!((e.outputs[0].name.as_str(), e.outputs[0].original.as_deref()), ("forca", Some("força")));
    let y = e.evaluator().evaluate(&[0.25])[0];
    assert!(y > 0.0 && y < 0.5, "{y}");
    // JSON is UTF-8 by definition: a native KB in another encoding is refused, with its line.
    let json = "{\"format\": \"qfi-kb\", \"version\": 1,\n\"engine\": {\"name\": \"força\"}}\n";
    let bad = write(dir.path(), "bad.json", &windows_1252(json));
    let o = common::qfi(&["kb", "show", bad.to_str().unwrap()]);
    common::assert_refused(&o, "bad.json:2: file is not valid UTF-8 text");
}

/// Names as MATLAB users write them, plain and not: spaces, accents, symbols, a `%` and a `:`
/// in quotes, pairs that are one identifier once cleaned, nothing an identifier keeps, a
/// leading digit, and a name that is the identifier another one cleans to.
const NAME_POOL: &[&str] = &[
    "e",
    "de",
    "far left",
    "Posição",
    "dV",
    "dV*",
    "-ve_{soft}",
    "+ve_{soft}",
    "ve_soft",
    "50% duty",
    "a:b",
    "ângulo",
    "força",
    "Größe",
    "2nd",
    "***",
    "x.y",
    "mf1",
    "NB",
    "N B",
    "N-B",
    "zéro",
    "(left)",
    "left",
];

/// A random `.fis` of MATLAB's features with names from [`NAME_POOL`] (distinct within a
/// namespace, as a `.fis` that MATLAB reads has them), NOT in antecedents and in Mamdani
/// conclusions, index 0, OR rules, weights, comments.
fn corpus_fis(rng: &mut rand::rngs::StdRng, index: usize) -> String {
    use rand::RngExt;
    use std::fmt::Write as _;
    let names = |rng: &mut rand::rngs::StdRng, n: usize| -> Vec<&'static str> {
        let mut out: Vec<&'static str> = Vec::new();
        while out.len() < n {
            let c = fis_gen::pick(rng, NAME_POOL);
            if !out.contains(&c) {
                out.push(c);
            }
        }
        out
    };
    let n_in = rng.random_range(1..=3usize);
    let n_out = rng.random_range(1..=2usize);
    let mamdani = rng.random_bool(0.7);
    let vars = names(rng, n_in + n_out);
    let mut s = format!("% corpus engine {index}\n[System]\nName='corpus {index}'\n");
    let _ = writeln!(s, "Type='{}'\nVersion=2.0", if mamdani { "mamdani" } else { "sugeno" });
    let n_rules = rng.random_range(2..=7usize);
    let _ = writeln!(s, "NumInputs={n_in}\nNumOutputs={n_out}\nNumRules={n_rules}");
    let _ = writeln!(s, "{}", fis_gen::methods(rng, mamdani));
    let mut counts = Vec::new();
    for (k, name) in vars.iter().enumerate() {
        let input = k < n_in;
        let (lo, hi) = (rng.random_range(-5..=0) as f64, rng.random_range(1..=10) as f64);
        let n = rng.random_range(2..=4usize);
        let head = if input { format!("Input{}", k + 1) } else { format!("Output{}", k + 1 - n_in) };
        let _ = writeln!(s, "\n[{head}]\nName='{name}'\nRange=[{lo} {hi}]\nNumMFs={n}");
        for (t, term) in names(rng, n).iter().enumerate() {
            let shape = if input || mamdani {
                fis_gen::mf(rng, lo, hi)
            } else if rng.random_bool(0.5) {
                format!("'constant',[{}]", (lo + (hi - lo) * rng.random::<f64>() * 100.0).round() / 100.0)
            } else {
                let c: Vec<String> =
                    (0..=n_in).map(|_| format!("{}", rng.random_range(-20..=20) as f64 / 10.0)).collect();
                format!("'linear',[{}]", c.join(" "))
            };
            let _ = writeln!(s, "MF{}='{term}':{shape}", t + 1);
        }
        counts.push(n as i64);
    }
    s.push_str("\n[Rules]\n");
    for _ in 0..n_rules {
        let mut ins: Vec<i64> = counts[..n_in]
            .iter()
            .map(|&n| {
                if rng.random_bool(0.2) {
                    0
                } else {
                    rng.random_range(1..=n) * if rng.random_bool(0.2) { -1 } else { 1 }
                }
            })
            .collect();
        if ins.iter().all(|&x| x == 0) {
            ins[0] = 1;
        }
        let mut outs: Vec<i64> = counts[n_in..]
            .iter()
            .map(|&n| {
                if rng.random_bool(0.2) {
                    0
                } else {
                    rng.random_range(1..=n) * if mamdani && rng.random_bool(0.25) { -1 } else { 1 }
                }
            })
            .collect();
        if outs.iter().all(|&x| x == 0) {
            outs[0] = 1;
        }
        let join = |v: &[i64]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ");
        let weight = if rng.random_bool(0.7) { 1.0 } else { rng.random_range(1..=100) as f64 / 100.0 };
        let _ = writeln!(
            s,
            "{}, {} ({weight}) : {} % a rule",
            join(&ins),
            join(&outs),
            if rng.random_bool(0.3) { 2 } else { 1 }
        );
    }
    s
}

/// A variable's name and original, with its terms'.
type Names = (String, Option<String>, Vec<(String, Option<String>)>);

fn all_names(e: &Engine) -> Vec<Names> {
    let terms = |ts: &[qfi::fuzzy::Term]| ts.iter().map(|t| (t.name.clone(), t.original.clone())).collect();
    e.inputs
        .iter()
        .map(|v| (v.name.clone(), v.original.clone(), terms(&v.terms)))
        .chain(e.outputs.iter().map(|v| (v.name.clone(), v.original.clone(), terms(&v.terms))))
        .collect()
}

#[test]
fn a_corpus_of_matlab_users_files_reads_evaluates_and_writes_back_to_the_same_numbers() {
    use qfi::fuzzy::format::{EngineFormat, decode, engine_to_string, parse_engine};
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(36);
    let (mut renamed, mut negated, mut latin) = (0, 0, 0);
    for index in 0..80 {
        let text = corpus_fis(&mut rng, index);
        // A third in Windows-1252 (every pool name has its bytes there), a few with a BOM.
        let bytes = match index % 6 {
            0 | 3 => {
                latin += 1;
                windows_1252(&text)
            }
            1 => [b"\xef\xbb\xbf".as_slice(), text.as_bytes()].concat(),
            _ => text.as_bytes().to_vec(),
        };
        let (decoded, _) = decode(bytes);
        let read = |t: &str, f: EngineFormat| {
            parse_engine(t, f, ReadOptions::default()).unwrap_or_else(|e| panic!("engine {index}: {e}\n{t}"))
        };
        let e = read(&decoded, EngineFormat::Fis);
        renamed += !qfi::fuzzy::names::renamed(&e).is_empty() as usize;
        negated += e.blocks[0].rules.iter().any(|r| r.consequent.iter().any(|c| !c.hedges.is_empty())) as usize;
        let rows: Vec<Vec<f64>> = (0..60)
            .map(|_| e.inputs.iter().map(|v| v.min - 0.1 + (v.max - v.min + 0.2) * rng.random::<f64>()).collect())
            .collect();
        let want = outputs(&e, &rows);
        let fis = read(&engine_to_string(&e, EngineFormat::Fis), EngineFormat::Fis);
        let json = read(&engine_to_string(&e, EngineFormat::Json), EngineFormat::Json);
        // .fll is fuzzylite's: converted there and back, as `kb convert` does.
        let fll_text = engine_to_string(&e.with_semantics(Semantics::Fuzzylite), EngineFormat::Fll);
        let fll = read(&fll_text, EngineFormat::Fll).with_semantics(Semantics::Matlab);
        for (what, b) in [("fis", &fis), ("json", &json), ("fll and back", &fll)] {
            assert_eq!(outputs(b, &rows), want, "engine {index} through {what}:\n{text}");
            assert_eq!(all_names(b), all_names(&e), "engine {index} through {what}");
        }
    }
    // The corpus holds what it is for.
    assert!(
        renamed >= 60 && negated >= 20 && latin >= 20,
        "renamed {renamed}, NOT conclusions {negated}, Windows-1252 {latin}"
    );
}

#[test]
fn matlabs_linear_shoulders_read_as_matlab_defines_them_and_write_back() {
    let dir = tempfile::tempdir().unwrap();
    // MATLAB R2022b's linsmf [a b] (0 to a, 1 from b) and linzmf [a b] (1 to a, 0 from b).
    let text = NOT_LO
        .replace("MF1='hi':'trimf',[0 1 2]", "MF1='hi':'linsmf',[0.2 0.8]")
        .replace("MF2='never':'trimf',[5 6 7]", "MF2='never':'linzmf',[0.3 0.6]")
        .replace("1, -1 (1) : 1", "1, 1 (1) : 1");
    let fis = write(dir.path(), "lin.fis", text.as_bytes());
    let e = read_engine(&fis, ReadOptions::default()).unwrap();
    let linsmf = |x: f64, a: f64, b: f64| {
        if x <= a {
            0.0
        } else if x >= b {
            1.0
        } else {
            (x - a) / (b - a)
        }
    };
    let linzmf = |x: f64, a: f64, b: f64| 1.0 - linsmf(x, a, b);
    for k in 0..=50 {
        let x = k as f64 / 50.0;
        // Away from the vertices, where fuzzylite's comparisons are tolerant to 1e-6.
        if [0.2, 0.3, 0.6, 0.8].iter().any(|v| (x - v).abs() < 1e-6) {
            continue;
        }
        assert!((e.inputs[0].terms[0].membership(x) - linsmf(x, 0.2, 0.8)).abs() < 1e-15, "linsmf at {x}");
        assert!((e.inputs[0].terms[1].membership(x) - linzmf(x, 0.3, 0.6)).abs() < 1e-15, "linzmf at {x}");
    }
    let back = qfi::fuzzy::format::engine_to_string(&e, qfi::fuzzy::format::EngineFormat::Fis);
    assert!(back.contains("'linsmf',[0.2 0.8]") && back.contains("'linzmf',[0.3 0.6]"), "{back}");
    assert!(qfi::fuzzy::format::fis::not_matlab(&e).is_empty(), "{:?}", qfi::fuzzy::format::fis::not_matlab(&e));
    let bad = write(dir.path(), "step.fis", text.replace("[0.2 0.8]", "[0.5 0.5]").as_bytes());
    common::assert_refused(&common::qfi(&["kb", "show", bad.to_str().unwrap()]), "linsmf needs [a b] with a < b");
}
