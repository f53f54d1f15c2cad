//! Malformed inputs: each gives one clear line naming the line (or field) and what was
//! expected, never a panic.

use qfi::fuzzy::format::dataset::{parse_csv, parse_fld};
use qfi::fuzzy::format::{EngineFormat, ReadOptions, parse_engine};

const FLL_OK: &str = "Engine: t
InputVariable: x
  enabled: true
  range: 0 1
  lock-range: false
  term: low Triangle 0 0.5 1
OutputVariable: y
  enabled: true
  range: 0 1
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 100
  default: nan
  lock-previous: false
  term: a Triangle 0 0.5 1
RuleBlock: b
  enabled: true
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
  rule: if x is low then y is a
";

fn fll_with(line: usize, replacement: &str) -> String {
    FLL_OK.lines().enumerate().map(|(i, l)| if i + 1 == line { replacement } else { l }).collect::<Vec<_>>().join("\n")
}

fn fll_err(text: &str) -> String {
    parse_engine(text, EngineFormat::Fll, ReadOptions::default()).expect_err("must not parse").to_string()
}

#[test]
fn the_valid_file_parses() {
    parse_engine(FLL_OK, EngineFormat::Fll, ReadOptions::default()).unwrap();
}

#[test]
fn malformed_fll() {
    let cases: Vec<(String, &str)> = vec![
        (fll_with(4, "  range: 0"), "4: range: expected `MIN MAX`, found `0`"),
        (fll_with(4, "  range: zero one"), "4: range: expected two numbers, found `zero one`"),
        (fll_with(3, "  enabled: yes"), "3: expected true or false, found `yes`"),
        (fll_with(6, "  term: low Triangle 0 0.5"), "6: term low: term Triangle needs 3 parameters, found 2"),
        (
            fll_with(6, "  term: low Triangle 0 0.5 1 1 2"),
            "6: term low: term Triangle takes 3 parameters and an optional height, found 5",
        ),
        (fll_with(6, "  term: low Triangel 0 0.5 1"), "6: unknown term shape `Triangel`"),
        (fll_with(6, "  term: low Triangle 0 x 1"), "6: term low: expected a number, found `x`"),
        (fll_with(6, "  term: low"), "6: term low: expected a shape after the name"),
        (fll_with(6, "  colour: blue"), "6: unknown InputVariable key `colour`"),
        (fll_with(11, "  aggregation: Maximal"), "11: unknown SNorm `Maximal`"),
        (
            fll_with(12, "  defuzzifier: Centroid zero"),
            "12: defuzzifier Centroid: expected a positive resolution, found `zero`",
        ),
        (fll_with(12, "  defuzzifier: Middle"), "12: unknown defuzzifier `Middle`"),
        (fll_with(13, "  default: none"), "13: default: expected a number or nan, found `none`"),
        (fll_with(18, "  conjunction: And"), "18: unknown TNorm `And`"),
        (fll_with(21, "  activation: Sometimes"), "21: unknown activation `Sometimes`"),
        (fll_with(22, "  rule: if x is high then y is a"), "22: unknown term `high` of variable `x`"),
        (fll_with(22, "  rule: if z is low then y is a"), "22: unknown variable `z` in antecedent"),
        (fll_with(22, "  rule: if x is low y is a"), "22: rule has no `then`"),
        (fll_with(22, "  rule: x is low then y is a"), "22: rule must start with `if`"),
        (fll_with(22, "  rule: if x is low then y is a with heavy"), "22: rule weight must be a number, found `heavy`"),
        (fll_with(22, "  rule: if (x is low then y is a"), "22: unbalanced `(` in antecedent"),
        (fll_with(22, "  rule: if x low then y is a"), "22: expected `is` after `x`, found `low`"),
        (fll_with(22, "  rule: if x is low then q is a"), "22: unknown output variable `q` in consequent"),
        (
            fll_with(22, "  rule: if x is low and x is low then y is a or y is a"),
            "22: expected `and` or `with` in consequent, found `or`",
        ),
        (fll_with(1, "Engine t"), "1: expected `key: value`, found `Engine t`"),
        (
            fll_with(20, "  implication: none"),
            "rule block `b`: output `y` is defuzzified by Centroid but the block has no implication operator",
        ),
        (fll_with(11, "  aggregation: none"), "output `y`: defuzzifier Centroid needs an aggregation operator"),
        (fll_with(7, "OutputVariable: x").replace("then y is a", "then x is a"), "variable `x` is defined twice"),
        (fll_with(4, "  range: 1 0"), "variable `x`: range [1, 0] is not an interval"),
        ("  range: 0 1\n".to_string(), "1: `range:` outside a section"),
        (String::new(), "no engine found"),
    ];
    assert!(cases.len() >= 20);
    for (text, expected) in cases {
        let msg = fll_err(&text);
        assert!(msg.contains(expected), "expected `{expected}`\n     got `{msg}`");
        assert!(!msg.contains('\n'), "one line: {msg}");
    }
}

#[test]
fn malformed_fis_json_and_datasets() {
    let fis = |t: &str| parse_engine(t, EngineFormat::Fis, ReadOptions::default()).expect_err("must fail").to_string();
    let json =
        |t: &str| parse_engine(t, EngineFormat::Json, ReadOptions::default()).expect_err("must fail").to_string();
    let sys = "[System]\nName='t'\nType='mamdani'\nAndMethod='min'\nOrMethod='max'\nImpMethod='min'\nAggMethod='max'\nDefuzzMethod='centroid'\n";
    let input = "[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\nMF1='a':'trimf',[0 0.5 1]\n";
    let output = "[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='b':'trimf',[0 0.5 1]\n";
    let cases: Vec<(String, &str)> = vec![
        (format!("{sys}{input}{output}[Rules]\n1, 1 (1) : 3\n"), "20: rule connective: expected 1 (and) or 2 (or), found `3`"),
        (format!("{sys}{input}{output}[Rules]\n2, 1 (1) : 1\n"), "20: rule: input `x` has 1 terms, found index 2"),
        (format!("{sys}{input}{output}[Rules]\n1 1, 1 (1) : 1\n"), "20: rule: expected 1 input indices, found 2"),
        (format!("{sys}{input}{output}[Rules]\n1.7, 1 (1) : 1\n"), "20: unknown hedge code .70"),
        (format!("{sys}[Input1]\nName='x'\nRange=[0 1 2]\n"), "11: Range: expected `[MIN MAX]`"),
        (format!("{sys}[Input1]\nName='x'\nRange=[0 1]\nMF1='a':'blobmf',[0 1]\n"), "12: MF1: unsupported membership function `blobmf`"),
        (format!("{sys}[Input2]\n"), "9: expected [Input1], found [Input2]"),
        (sys.replace("centroid", "middle") + input + output, "8: DefuzzMethod: expected centroid"),
        ("Name='t'\n".to_string(), "1: `Name` before the first section"),
        ("{\"format\": \"qfi-kb\", \"version\": 7, \"engine\": {}}".to_string(), "version: this qfi reads version 1, found 7"),
        ("{\"format\": \"other\"}".to_string(), "format: expected \"qfi-kb\", found \"other\""),
        ("{\"format\": \"qfi-kb\",\n \"version\": 1,\n \"engine\": [}".to_string(), "3: invalid JSON"),
        (
            "{\"format\":\"qfi-kb\",\"version\":1,\"engine\":{\"inputs\":[{\"name\":\"x\",\"range\":[0,1],\"terms\":[{\"name\":\"a\",\"shape\":\"Blob\",\"params\":[]}]}]}}".to_string(),
            "engine.inputs[0].terms[0].shape: unknown term shape `Blob`",
        ),
        (
            "{\"format\":\"qfi-kb\",\"version\":1,\"engine\":{\"inputs\":[{\"name\":\"x\",\"range\":[0,\"big\"],\"terms\":[]}]}}".to_string(),
            "engine.inputs[0].range: expected a number, \"nan\", \"inf\" or \"-inf\", found \"big\"",
        ),
    ];
    for (text, expected) in cases {
        let msg = if text.starts_with('{') { json(&text) } else { fis(&text) };
        assert!(msg.contains(expected), "expected `{expected}`\n     got `{msg}`");
        assert!(!msg.contains('\n'), "one line: {msg}");
    }
    let e = parse_fld("a b\n1 2\n3\n").unwrap_err().to_string();
    assert_eq!(e, "3: expected 2 values, found 1");
    let e = parse_fld("a b\n1 2\n3 x\n").unwrap_err().to_string();
    assert_eq!(e, "3: expected a number, found `x`");
    let e = parse_csv("a,b\n1,2\n3,oops\n").unwrap_err().to_string();
    assert_eq!(e, "3: expected a number, found `oops`");
    let e = parse_csv("1,2\n3,4\n").unwrap_err().to_string();
    assert_eq!(e, "1: expected a header row of column names, found numbers");
}

/// The errors are values a program can match, not only text: the place (line) and the problem
/// with what was found.
#[test]
fn errors_carry_their_place_and_the_values_found() {
    use qfi::control::{ControllerSpec, DocProblem, Drives, SpecProblem};
    use qfi::fuzzy::format::FormatProblem;

    let fis = "[System]\nName='x'\n[Input3]\n";
    let e = parse_engine(fis, EngineFormat::Fis, ReadOptions::default()).unwrap_err();
    assert_eq!(e.line, Some(3));
    assert_eq!(*e.problem, FormatProblem::SectionOrder { expected: "Input1".into(), found: "Input3".into() });

    let e = parse_fld("a b\n1 2\n1 2 3\n").unwrap_err();
    assert_eq!((e.line, &*e.problem), (Some(3), &FormatProblem::RowWidth { expected: 2, found: 3 }));

    let e =
        parse_engine(r#"{"format": "qfi-kb", "version": 7}"#, EngineFormat::Json, ReadOptions::default()).unwrap_err();
    assert_eq!(*e.problem, FormatProblem::WrongVersion { reads: 1, found: 7 });

    let e = ControllerSpec::load("pid:1,2", Drives::Loop).unwrap_err();
    let want = DocProblem::Spec { spec: "pid:1,2".into(), problem: SpecProblem::PidArgument("1,2".into()) };
    assert_eq!((e.path.as_deref(), *e.problem), (None, want));

    // A fuzzy reader's error keeps its file and line inside a control error.
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("bad.fis");
    std::fs::write(&kb, fis).unwrap();
    let e = ControllerSpec::load(&format!("fc:{}", kb.display()), Drives::Loop).unwrap_err();
    assert_eq!((e.path.as_deref(), e.line), (Some(kb.as_path()), Some(3)));
    assert!(matches!(*e.problem, DocProblem::Format(FormatProblem::SectionOrder { .. })), "{e}");
}
