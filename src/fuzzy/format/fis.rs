//! MATLAB's Fuzzy Inference System format (`.fis`), with fuzzylite's and Octave's extensions:
//! the extra membership functions (`rampmf`, `cosinemf`, `spikemf`, `concavemf`,
//! `discretemf`), the operators (`einstein_product`, …) and hedges coded in the fractional part
//! of a rule's term index (`.05` somewhat, `.2` very, `.3` extremely, `.4` very very, `.01`
//! seldom, `.99` any; a negative index means `not`).
//!
//! MATLAB R2022b's `linsmf` / `linzmf` read as a Ramp, written back by those names when the
//! engine has MATLAB's semantics. Names that are no identifiers are given one and kept as
//! originals ([`names`](crate::fuzzy::names)).
//!
//! A `.fis` is evaluated as MATLAB evaluates it ([`Semantics::Matlab`]): output sets sampled at
//! `NumPoints` points (a `[System]` key some writers add; MATLAB's 101 without it), the middle of
//! an output's range when no rule fires. Read as fuzzylite reads it (`--semantics fuzzylite`), a
//! `.fis` has fuzzylite's 100-cell resolution and NaN defaults. The writer records what a `.fis`
//! cannot hold (a resolution other than the default, an engine of fuzzylite semantics, defaults,
//! locks) in comments that the reader honours.

use std::fmt::Write as _;

use super::{FormatError, FormatProblem};
use crate::fuzzy::SyntaxError;
use crate::fuzzy::defuzz::{Defuzzifier, WeightedKind};
use crate::fuzzy::engine::Engine;
use crate::fuzzy::hedge::Hedge;
use crate::fuzzy::norm::{SNorm, TNorm};
use crate::fuzzy::op::{fmt_scalar, parse_scalar};
use crate::fuzzy::rule::{Antecedent, Conclusion, Proposition, Rule, RuleBlock, VarRef};
use crate::fuzzy::semantics::Semantics;
use crate::fuzzy::term::{Shape, ShapeKind, Term};
use crate::fuzzy::variable::{InputVariable, NoRuleFired, OutputVariable};

/// qfi's extension lines keep what `.fis` cannot: `% qfi: resolution=200`, and per variable
/// `% qfi: Output1 default=nan lock-previous=true lock-range=false defuzzifier=Centroid:200`,
/// and the rule block's activation method and the operators it has none of,
/// `% qfi: Rules activation=Highest:2 conjunction=none`.
/// Other readers see comments.
const EXT_TAG: &str = "% qfi: ";

fn tnorm_from(s: &str) -> Result<Option<TNorm>, SyntaxError> {
    Ok(Some(match s {
        "" | "none" => return Ok(None),
        "min" => TNorm::Minimum,
        "prod" | "algebraic_product" => TNorm::AlgebraicProduct,
        "bounded_difference" => TNorm::BoundedDifference,
        "drastic_product" => TNorm::DrasticProduct,
        "einstein_product" => TNorm::EinsteinProduct,
        "hamacher_product" => TNorm::HamacherProduct,
        "nilpotent_minimum" => TNorm::NilpotentMinimum,
        other => {
            return Err(SyntaxError::NotOneOf {
                what: "t-norm",
                found: other.into(),
                expected: "min, prod, bounded_difference, drastic_product, einstein_product, hamacher_product or nilpotent_minimum",
            });
        }
    }))
}

fn tnorm_to(t: TNorm) -> &'static str {
    match t {
        TNorm::Minimum => "min",
        TNorm::AlgebraicProduct => "prod",
        TNorm::BoundedDifference => "bounded_difference",
        TNorm::DrasticProduct => "drastic_product",
        TNorm::EinsteinProduct => "einstein_product",
        TNorm::HamacherProduct => "hamacher_product",
        TNorm::NilpotentMinimum => "nilpotent_minimum",
    }
}

fn snorm_from(s: &str) -> Result<Option<SNorm>, SyntaxError> {
    Ok(Some(match s {
        "" | "none" => return Ok(None),
        "max" => SNorm::Maximum,
        "probor" | "algebraic_sum" => SNorm::AlgebraicSum,
        "bounded_sum" => SNorm::BoundedSum,
        "drastic_sum" => SNorm::DrasticSum,
        "einstein_sum" => SNorm::EinsteinSum,
        "hamacher_sum" => SNorm::HamacherSum,
        "nilpotent_maximum" => SNorm::NilpotentMaximum,
        "normalized_sum" => SNorm::NormalizedSum,
        "sum" | "unbounded_sum" => SNorm::UnboundedSum,
        other => {
            return Err(SyntaxError::NotOneOf {
                what: "s-norm",
                found: other.into(),
                expected: "max, probor, bounded_sum, drastic_sum, einstein_sum, hamacher_sum, nilpotent_maximum, normalized_sum or sum",
            });
        }
    }))
}

fn snorm_to(s: SNorm) -> &'static str {
    match s {
        SNorm::Maximum => "max",
        SNorm::AlgebraicSum => "probor",
        SNorm::BoundedSum => "bounded_sum",
        SNorm::DrasticSum => "drastic_sum",
        SNorm::EinsteinSum => "einstein_sum",
        SNorm::HamacherSum => "hamacher_sum",
        SNorm::NilpotentMaximum => "nilpotent_maximum",
        SNorm::NormalizedSum => "normalized_sum",
        SNorm::UnboundedSum => "sum",
    }
}

/// MATLAB's parameter order → fuzzylite's.
fn term_from(name: String, mf: &str, p: &[f64]) -> Result<Term, SyntaxError> {
    let need = |n: usize| -> Result<(), SyntaxError> {
        if p.len() < n { Err(SyntaxError::Parameters { item: mf.into(), needs: n, found: p.len() }) } else { Ok(()) }
    };
    let height = |n: usize| -> Vec<f64> { p.get(n).map(|h| vec![*h]).unwrap_or_default() };
    let (kind, params) = match mf {
        "trimf" => (ShapeKind::Triangle, p.to_vec()),
        "trapmf" => (ShapeKind::Trapezoid, p.to_vec()),
        "rectmf" => (ShapeKind::Rectangle, p.to_vec()),
        "gaussmf" => {
            need(2)?;
            (ShapeKind::Gaussian, [vec![p[1], p[0]], height(2)].concat())
        }
        "gauss2mf" => {
            need(4)?;
            (ShapeKind::GaussianProduct, [vec![p[1], p[0], p[3], p[2]], height(4)].concat())
        }
        "gbellmf" => {
            need(3)?;
            (ShapeKind::Bell, [vec![p[2], p[0], p[1]], height(3)].concat())
        }
        "sigmf" => {
            need(2)?;
            (ShapeKind::Sigmoid, [vec![p[1], p[0]], height(2)].concat())
        }
        "dsigmf" | "psigmf" => {
            need(4)?;
            let kind = if mf == "dsigmf" { ShapeKind::SigmoidDifference } else { ShapeKind::SigmoidProduct };
            (kind, [vec![p[1], p[0], p[2], p[3]], height(4)].concat())
        }
        "pimf" => (ShapeKind::PiShape, p.to_vec()),
        "smf" => (ShapeKind::SShape, p.to_vec()),
        "zmf" => (ShapeKind::ZShape, p.to_vec()),
        "rampmf" => (ShapeKind::Ramp, p.to_vec()),
        // MATLAB R2022b's linear shoulders: 0 up to a, 1 from b (linsmf); 1 up to a, 0 from b
        // (linzmf). fuzzylite's Ramp is 0 at its start and 1 at its end.
        "linsmf" | "linzmf" => {
            need(2)?;
            if p[0].partial_cmp(&p[1]) != Some(std::cmp::Ordering::Less) {
                return Err(SyntaxError::Found {
                    what: format!("{mf} needs [a b] with a < b"),
                    found: format!("[{} {}]", fmt_scalar(p[0]), fmt_scalar(p[1])),
                });
            }
            let (start, end) = if mf == "linsmf" { (p[0], p[1]) } else { (p[1], p[0]) };
            (ShapeKind::Ramp, [vec![start, end], height(2)].concat())
        }
        "cosinemf" => (ShapeKind::Cosine, p.to_vec()),
        "spikemf" => (ShapeKind::Spike, p.to_vec()),
        "concavemf" => (ShapeKind::Concave, p.to_vec()),
        "discretemf" => (ShapeKind::Discrete, p.to_vec()),
        "constant" => (ShapeKind::Constant, p.to_vec()),
        "linear" => (ShapeKind::Linear, p.to_vec()),
        other => {
            return Err(SyntaxError::Unsupported {
                what: "membership function",
                found: other.into(),
                expected: "trimf, trapmf, rectmf, gaussmf, gauss2mf, gbellmf, sigmf, dsigmf, psigmf, pimf, smf, zmf, linsmf, linzmf, rampmf, cosinemf, spikemf, concavemf, discretemf, constant or linear",
            });
        }
    };
    Ok(Term::from_params(name, kind, &params)?)
}

/// fuzzylite's → MATLAB's parameter order. A Ramp of height 1 is MATLAB's `linsmf` / `linzmf`
/// in a `.fis` for MATLAB (`matlab`), else fuzzylite's `rampmf`.
fn term_to(t: &Term, matlab: bool) -> (&'static str, Vec<f64>) {
    let h = if t.height != 1.0 { vec![t.height] } else { vec![] };
    let with_h = |v: Vec<f64>| [v, h.clone()].concat();
    match &t.shape {
        Shape::Triangle { .. } => ("trimf", t.params()),
        Shape::Trapezoid { .. } => ("trapmf", t.params()),
        Shape::Rectangle { .. } => ("rectmf", t.params()),
        Shape::Gaussian { mean, sd } => ("gaussmf", with_h(vec![*sd, *mean])),
        Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => {
            ("gauss2mf", with_h(vec![*sd_a, *mean_a, *sd_b, *mean_b]))
        }
        Shape::Bell { center, width, slope } => ("gbellmf", with_h(vec![*width, *slope, *center])),
        Shape::Sigmoid { inflection, slope } => ("sigmf", with_h(vec![*slope, *inflection])),
        Shape::SigmoidDifference { left, rising, falling, right } => {
            ("dsigmf", with_h(vec![*rising, *left, *falling, *right]))
        }
        Shape::SigmoidProduct { left, rising, falling, right } => {
            ("psigmf", with_h(vec![*rising, *left, *falling, *right]))
        }
        Shape::PiShape { .. } => ("pimf", t.params()),
        Shape::SShape { .. } => ("smf", t.params()),
        Shape::ZShape { .. } => ("zmf", t.params()),
        Shape::Ramp { start, end } if matlab && t.height == 1.0 && start != end => {
            if start < end {
                ("linsmf", vec![*start, *end])
            } else {
                ("linzmf", vec![*end, *start])
            }
        }
        Shape::Ramp { .. } => ("rampmf", t.params()),
        Shape::Cosine { .. } => ("cosinemf", t.params()),
        Shape::Spike { .. } => ("spikemf", t.params()),
        Shape::Concave { .. } => ("concavemf", t.params()),
        Shape::Discrete(_) => ("discretemf", t.params()),
        Shape::Constant(_) => ("constant", t.params()),
        Shape::Linear(_) => ("linear", t.params()),
        Shape::Function(_) => ("function", Vec::new()),
    }
}

/// The line without its comment. A `%` or `#` starts one where the quotes before it are
/// balanced (so `'50% duty'` keeps its `%`); on a line whose quotes do not balance (a name
/// with an apostrophe, `'driver's seat'`), the first one after the last quote does.
fn without_comment(line: &str) -> &str {
    let mut quotes = 0;
    for (i, c) in line.char_indices() {
        match c {
            '\'' => quotes += 1,
            '%' | '#' if quotes % 2 == 0 => return &line[..i],
            _ => {}
        }
    }
    if quotes % 2 == 1 {
        let last = line.rfind('\'').unwrap_or(0);
        if let Some(k) = line[last..].find(['%', '#']) {
            return &line[..last + k];
        }
    }
    line
}

/// An `MFn=` value split into its name and the rest (`'type',[parameters]`): a quoted name
/// ends at the `':` that MATLAB writes after it (a name may hold `:` or `'`), an unquoted one
/// at the first `:`.
fn split_mf(value: &str) -> Option<(&str, &str)> {
    let v = value.trim();
    if let Some(inner) = v.strip_prefix('\'') {
        let end = inner.find("':").or_else(|| inner.find('\''))?;
        let rest = inner[end + 1..].trim_start().strip_prefix(':')?;
        return Some((&v[..end + 2], rest));
    }
    v.split_once(':')
}

/// How a name is written between the quotes of a `.fis`: the file's original unless it holds
/// `':` (which would end it), else the identifier.
fn quoted_name<'a>(original: Option<&'a str>, name: &'a str) -> &'a str {
    original.filter(|o| !o.contains("':")).unwrap_or(name)
}

fn unquote(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('\'').and_then(|x| x.strip_suffix('\'')).unwrap_or(s)
}

fn numbers(s: &str, what: &str) -> Result<Vec<f64>, SyntaxError> {
    let expected = |expected, found: &str| SyntaxError::Expected { item: what.into(), expected, found: found.into() };
    let inner = s.trim();
    let inner = inner.strip_prefix('[').and_then(|x| x.strip_suffix(']')).ok_or_else(|| expected("`[numbers]`", s))?;
    inner
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| parse_scalar(t).ok_or_else(|| expected("a number", t)))
        .collect()
}

#[derive(Default)]
struct VarDoc {
    name: String,
    range: Option<(f64, f64)>,
    mfs: Vec<(usize, Term)>,
    line: usize,
    /// `NumMFs=` and its line.
    num_mfs: Option<(usize, usize)>,
}

/// Parses `.fis` text, under the semantics the file names (`% qfi: semantics=…`) or MATLAB's.
pub fn parse(text: &str) -> Result<Engine, FormatError> {
    parse_as(text, None)
}

/// Parses `.fis` text as the tool of `semantics` reads it (its default resolution and
/// no-rule-fired value), or as [`parse`] does when `None`. In three steps: the lines into their
/// sections (`FisDoc::scan`), the counts the file declares checked against what it holds
/// (`FisDoc::check_counts`), then the engine built from the sections.
pub fn parse_as(text: &str, semantics: Option<Semantics>) -> Result<Engine, FormatError> {
    let doc = FisDoc::scan(text)?;
    if !doc.saw_system {
        return Err(FormatError::whole(SyntaxError::Malformed("no [System] section")));
    }
    doc.check_counts()?;
    let kind = doc.system_type()?;
    let op = |key: &str| doc.sys(key).map(|(_, v)| v.to_string()).unwrap_or_default();
    let and = tnorm_from(&op("AndMethod")).map_err(|m| doc.at("AndMethod", m))?;
    let or = snorm_from(&op("OrMethod")).map_err(|m| doc.at("OrMethod", m))?;
    let imp = tnorm_from(&op("ImpMethod")).map_err(|m| doc.at("ImpMethod", m))?;
    let agg = snorm_from(&op("AggMethod")).map_err(|m| doc.at("AggMethod", m))?;
    let defuzz = op("DefuzzMethod");
    let semantics = semantics.or(doc.named_semantics).unwrap_or(Semantics::Matlab);
    let num_points = match doc.sys("NumPoints") {
        None => None,
        Some((ln, v)) => Some(v.parse::<usize>().ok().filter(|&n| n >= 2).ok_or_else(|| {
            FormatError::at(
                ln,
                SyntaxError::Expected { item: "NumPoints".into(), expected: "a count of at least 2", found: v.into() },
            )
        })?),
    };
    let res = doc.resolution.or(num_points).unwrap_or(semantics.default_resolution());

    let name = match doc.sys("Name").map(|(_, v)| crate::fuzzy::names::identifier(v)) {
        Some(n) if n != "_" => n,
        _ => "fis".to_string(),
    };
    let mut engine = Engine { name, semantics, ..Engine::default() };
    let FisDoc { inputs, outputs, rule_lines, extensions, saw_rules, .. } = &doc;
    for v in inputs {
        let (name, min, max, terms) = v.finish("input")?;
        let mut var = InputVariable::new(name, min, max);
        var.terms = terms;
        engine.inputs.push(var);
    }
    for v in outputs {
        let (name, min, max, terms) = v.finish("output")?;
        let mut var = OutputVariable::new(name, min, max);
        if semantics == Semantics::Matlab {
            var.no_rule_fired = NoRuleFired::MidRange;
        }
        let weighted = terms.iter().all(|t| matches!(t.shape, Shape::Constant(_) | Shape::Linear(_)));
        let defuzzifier = defuzzifier_of(&kind, &defuzz, weighted, res).map_err(|m| doc.at("DefuzzMethod", m))?;
        var.aggregation = if defuzzifier.is_integral() { agg.or(Some(SNorm::Maximum)) } else { None };
        var.defuzzifier = Some(defuzzifier);
        var.terms = terms;
        engine.outputs.push(var);
    }
    crate::fuzzy::names::assign_engine(&mut engine);
    let integral = engine.outputs.iter().any(|o| o.defuzzifier.is_some_and(|d| d.is_integral()));
    let mut block = RuleBlock {
        conjunction: and,
        disjunction: or,
        implication: if integral { imp.or(Some(TNorm::Minimum)) } else { None },
        ..RuleBlock::default()
    };
    if !saw_rules {
        return Err(FormatError::whole(SyntaxError::Malformed("no [Rules] section")));
    }
    doc.declared("NumRules", "rules", rule_lines.len())?;
    for (ln, line) in rule_lines {
        block.rules.push(parse_rule(line, &engine).map_err(|m| FormatError::at(*ln, m))?);
    }
    engine.blocks.push(block);
    for (ln, section, key, value) in extensions {
        apply_extension(&mut engine, section, key, value).map_err(|m| FormatError::at(*ln, m))?;
    }
    Ok(engine)
}

/// The section a `.fis` line is in.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Section {
    None,
    System,
    Input(usize),
    Output(usize),
    Rules,
}

/// A `.fis` file's lines sorted into their sections, with their line numbers.
#[derive(Default)]
struct FisDoc {
    /// `[System]`'s `Key=Value` lines (values unquoted).
    system: Vec<(usize, String, String)>,
    inputs: Vec<VarDoc>,
    outputs: Vec<VarDoc>,
    rule_lines: Vec<(usize, String)>,
    /// `% qfi: resolution=N` and `% qfi: semantics=S`.
    resolution: Option<usize>,
    named_semantics: Option<Semantics>,
    /// Other `% qfi: SECTION key=value …` lines, one entry a pair.
    extensions: Vec<(usize, String, String, String)>,
    saw_system: bool,
    saw_rules: bool,
}

impl FisDoc {
    /// Every line into its section; a line that fits none is an error at its number.
    fn scan(text: &str) -> Result<FisDoc, FormatError> {
        let mut doc = FisDoc::default();
        let mut sec = Section::None;
        for (idx, raw) in text.lines().enumerate() {
            let ln = idx + 1;
            if let Some(ext) = raw.trim().strip_prefix(EXT_TAG) {
                doc.extension(ln, ext)?;
                continue;
            }
            let line = without_comment(raw).trim();
            if line.is_empty() {
                continue;
            }
            if line.starts_with('[') {
                sec = doc.section(ln, line.trim_start_matches('[').trim_end_matches(']').trim())?;
                continue;
            }
            if sec == Section::Rules {
                doc.rule_lines.push((ln, line.to_string()));
                continue;
            }
            let (key, value) = line.split_once('=').map(|(k, v)| (k.trim(), v.trim())).ok_or_else(|| {
                FormatError::at(ln, SyntaxError::Found { what: "expected `Key=Value`".into(), found: line.into() })
            })?;
            match sec {
                Section::None => return Err(FormatError::at(ln, FormatProblem::BeforeSystem { key: key.into() })),
                Section::System => doc.system.push((ln, key.to_string(), unquote(value).to_string())),
                Section::Input(i) => doc.inputs[i].set(ln, key, value)?,
                Section::Output(i) => doc.outputs[i].set(ln, key, value)?,
                Section::Rules => unreachable!("handled above"),
            }
        }
        Ok(doc)
    }

    /// A `% qfi: …` line.
    fn extension(&mut self, ln: usize, ext: &str) -> Result<(), FormatError> {
        let mut words = ext.split_whitespace();
        match words.next() {
            Some(w) if w.starts_with("resolution=") => {
                self.resolution = w["resolution=".len()..].parse::<usize>().ok().filter(|&n| n > 0);
            }
            Some(w) if w.starts_with("semantics=") => {
                self.named_semantics =
                    Some(w["semantics=".len()..].parse::<Semantics>().map_err(|e| FormatError::at(ln, e))?);
            }
            Some(section) => {
                for kv in words {
                    if let Some((k, v)) = kv.split_once('=') {
                        self.extensions.push((ln, section.to_string(), k.to_string(), v.to_string()));
                    }
                }
            }
            None => {}
        }
        Ok(())
    }

    /// A `[HEAD]` line: the section it opens (inputs and outputs numbered in order from 1).
    fn section(&mut self, ln: usize, head: &str) -> Result<Section, FormatError> {
        let index = |prefix: &str| -> Option<usize> {
            head.strip_prefix(prefix).and_then(|n| n.parse::<usize>().ok()).filter(|&n| n > 0)
        };
        let out_of_order =
            |expected: String| FormatError::at(ln, FormatProblem::SectionOrder { expected, found: head.into() });
        if head == "System" {
            self.saw_system = true;
            Ok(Section::System)
        } else if head == "Rules" {
            self.saw_rules = true;
            Ok(Section::Rules)
        } else if let Some(n) = index("Input") {
            if n != self.inputs.len() + 1 {
                return Err(out_of_order(format!("Input{}", self.inputs.len() + 1)));
            }
            self.inputs.push(VarDoc { line: ln, ..VarDoc::default() });
            Ok(Section::Input(n - 1))
        } else if let Some(n) = index("Output") {
            if n != self.outputs.len() + 1 {
                return Err(out_of_order(format!("Output{}", self.outputs.len() + 1)));
            }
            self.outputs.push(VarDoc { line: ln, ..VarDoc::default() });
            Ok(Section::Output(n - 1))
        } else {
            Err(FormatError::at(ln, FormatProblem::UnknownSection(head.into())))
        }
    }

    /// `[System]`'s value of `key`, with its line.
    fn sys(&self, key: &str) -> Option<(usize, &str)> {
        self.system.iter().find(|(_, k, _)| k == key).map(|(l, _, v)| (*l, v.as_str()))
    }

    /// A problem with `[System]`'s `key`, at its line.
    fn at(&self, key: &str, e: SyntaxError) -> FormatError {
        FormatError::at(self.sys(key).map_or(0, |(l, _)| l), e.at(key))
    }

    /// The count `[System]` declares under `key` is `found` (when it declares one).
    fn declared(&self, key: &'static str, what: &'static str, found: usize) -> Result<(), FormatError> {
        let Some((ln, v)) = self.sys(key) else { return Ok(()) };
        let declared = v.parse::<usize>().map_err(|_| {
            FormatError::at(ln, SyntaxError::Expected { item: key.into(), expected: "a count", found: v.into() })
        })?;
        if declared == found {
            Ok(())
        } else {
            Err(FormatError::at(ln, FormatProblem::Count { key, declared, found, what }))
        }
    }

    /// The counts [System] and the variables declare are the file's: MATLAB trusts them, so a
    /// file where they disagree with its sections is not read one way here and another there.
    fn check_counts(&self) -> Result<(), FormatError> {
        self.declared("NumInputs", "inputs", self.inputs.len())?;
        self.declared("NumOutputs", "outputs", self.outputs.len())?;
        for v in self.inputs.iter().chain(&self.outputs) {
            if let Some((ln, declared)) = v.num_mfs
                && declared != v.mfs.len()
            {
                return Err(FormatError::at(
                    ln,
                    FormatProblem::Count { key: "NumMFs", declared, found: v.mfs.len(), what: "MFs" },
                ));
            }
        }
        Ok(())
    }

    /// `Type`, lower case: mamdani (the default), sugeno, tsukamoto, hybrid or larsen.
    fn system_type(&self) -> Result<String, FormatError> {
        let kind = self.sys("Type").map_or("mamdani", |(_, v)| v).to_ascii_lowercase();
        if matches!(kind.as_str(), "mamdani" | "sugeno" | "tsukamoto" | "hybrid" | "larsen") {
            return Ok(kind);
        }
        let ln = self.sys("Type").map_or(0, |(l, _)| l);
        Err(FormatError::at(
            ln,
            SyntaxError::Expected {
                item: "Type".into(),
                expected: "mamdani, sugeno, tsukamoto or hybrid",
                found: kind,
            },
        ))
    }
}

impl VarDoc {
    /// One `Key=Value` line of an `[InputN]` or `[OutputN]` section (line `ln`).
    fn set(&mut self, ln: usize, key: &str, value: &str) -> Result<(), FormatError> {
        let err = |e: SyntaxError| FormatError::at(ln, e);
        match key {
            "Name" => self.name = unquote(value).to_string(),
            "Range" => match numbers(value, "Range").map_err(err)?.as_slice() {
                [a, b] => self.range = Some((*a, *b)),
                _ => {
                    return Err(err(SyntaxError::Expected {
                        item: "Range".into(),
                        expected: "`[MIN MAX]`",
                        found: value.into(),
                    }));
                }
            },
            "NumMFs" => {
                let n = value.parse::<usize>().map_err(|_| {
                    err(SyntaxError::Expected { item: "NumMFs".into(), expected: "a count", found: value.into() })
                })?;
                self.num_mfs = Some((ln, n));
            }
            k if k.starts_with("MF") => {
                let n = k[2..]
                    .parse::<usize>()
                    .map_err(|_| err(SyntaxError::Found { what: "expected `MFn=`".into(), found: k.into() }))?;
                // 'name':'type',[params] (the name in quotes may hold a `:`)
                let (name, rest) = split_mf(value).ok_or_else(|| {
                    err(SyntaxError::Missing("`'name':'type',[parameters]`".into()).at(format!("MF{n}")))
                })?;
                let (kind, params) = rest.split_once(',').ok_or_else(|| {
                    err(SyntaxError::Missing("`'type',[parameters]` after the name".into()).at(format!("MF{n}")))
                })?;
                let term = if unquote(kind) == "function" {
                    let text = params.trim().trim_start_matches('[').trim_end_matches(']');
                    Term::function(unquote(name), text).map_err(|m| err(SyntaxError::from(m).at(format!("MF{n}"))))?
                } else {
                    let p = numbers(params, &format!("MF{n}")).map_err(err)?;
                    term_from(unquote(name).to_string(), unquote(kind), &p).map_err(|m| err(m.at(format!("MF{n}"))))?
                };
                self.mfs.push((n, term));
            }
            _ => {}
        }
        Ok(())
    }

    /// The variable's name (`input<line>` when it has none), range and terms in MF order.
    fn finish(&self, what: &'static str) -> Result<(String, f64, f64, Vec<Term>), FormatError> {
        let (min, max) = self
            .range
            .ok_or_else(|| FormatError::at(self.line, FormatProblem::NoRange { what, variable: self.name.clone() }))?;
        let mut mfs = self.mfs.clone();
        mfs.sort_by_key(|(n, _)| *n);
        for (k, (n, _)) in mfs.iter().enumerate() {
            if *n != k + 1 {
                return Err(FormatError::at(
                    self.line,
                    FormatProblem::MfOrder { what, variable: self.name.clone(), expected: k + 1, found: *n },
                ));
            }
        }
        Ok((self.name.clone(), min, max, mfs.into_iter().map(|(_, t)| t).collect()))
    }
}

/// An output's defuzzifier from the system's `Type` (`kind`) and `DefuzzMethod` (`defuzz`):
/// Tsukamoto's weighted forms, weighted sums and averages of Takagi–Sugeno terms (`weighted`:
/// every term Constant or Linear), the integral ones at resolution `res`.
fn defuzzifier_of(kind: &str, defuzz: &str, weighted: bool, res: usize) -> Result<Defuzzifier, SyntaxError> {
    let ts = if weighted { WeightedKind::TakagiSugeno } else { WeightedKind::Automatic };
    Ok(match (kind, defuzz) {
        ("tsukamoto", "wtsum") => Defuzzifier::WeightedSum(WeightedKind::Tsukamoto),
        ("tsukamoto", _) => Defuzzifier::WeightedAverage(WeightedKind::Tsukamoto),
        (_, "wtsum") => Defuzzifier::WeightedSum(ts),
        ("sugeno", _) | (_, "wtaver") => Defuzzifier::WeightedAverage(ts),
        // A hybrid .fis keeps one DefuzzMethod; its Takagi–Sugeno outputs are recognised by
        // their terms.
        (_, _) if weighted => Defuzzifier::WeightedAverage(WeightedKind::TakagiSugeno),
        (_, "centroid") => Defuzzifier::Centroid(res),
        (_, "bisector") => Defuzzifier::Bisector(res),
        (_, "mom") => Defuzzifier::MeanOfMaximum(res),
        (_, "som") => Defuzzifier::SmallestOfMaximum(res),
        (_, "lom") => Defuzzifier::LargestOfMaximum(res),
        (_, other) => {
            return Err(SyntaxError::Found {
                what: "expected centroid, bisector, mom, som, lom, wtaver or wtsum".into(),
                found: other.into(),
            });
        }
    })
}

fn apply_extension(engine: &mut Engine, section: &str, key: &str, value: &str) -> Result<(), SyntaxError> {
    let item = || format!("qfi extension {section} {key}");
    let flag = |v: &str| match v {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(SyntaxError::Expected { item: item(), expected: "true or false", found: v.into() }),
    };
    let number = |v: &str| {
        parse_scalar(v).ok_or_else(|| SyntaxError::Expected { item: item(), expected: "a number", found: v.into() })
    };
    let unknown_key =
        || SyntaxError::UnknownIn { item: format!("qfi extension {section}"), what: "key", found: key.into() };
    let index = |prefix: &str, n: usize| -> Option<usize> {
        section.strip_prefix(prefix).and_then(|k| k.parse::<usize>().ok()).filter(|&k| k >= 1 && k <= n).map(|k| k - 1)
    };
    if let Some(i) = index("Input", engine.inputs.len()) {
        match key {
            "lock-range" => engine.inputs[i].lock_range = flag(value)?,
            _ => return Err(unknown_key()),
        }
        return Ok(());
    }
    if section == "Rules" {
        match key {
            "activation" => {
                let a: crate::fuzzy::activation::Activation = value.replace(':', " ").parse()?;
                engine.blocks.iter_mut().for_each(|b| b.activation = a);
            }
            "conjunction" | "disjunction" if value != "none" => {
                return Err(SyntaxError::Expected { item: item(), expected: "none", found: value.into() });
            }
            "conjunction" => engine.blocks.iter_mut().for_each(|b| b.conjunction = None),
            "disjunction" => engine.blocks.iter_mut().for_each(|b| b.disjunction = None),
            _ => return Err(unknown_key()),
        }
        return Ok(());
    }
    let Some(o) = index("Output", engine.outputs.len()) else {
        return Err(SyntaxError::UnknownIn { item: "qfi extension".into(), what: "section", found: section.into() });
    };
    let out = &mut engine.outputs[o];
    match key {
        "lock-range" => out.lock_range = flag(value)?,
        "default" if value == "mid-range" => out.no_rule_fired = NoRuleFired::MidRange,
        "default" => {
            let v = number(value)?;
            out.no_rule_fired = match out.no_rule_fired {
                NoRuleFired::HoldPrevious(_) => NoRuleFired::HoldPrevious(v),
                _ => NoRuleFired::Value(v),
            };
        }
        "lock-previous" => {
            let v = out.no_rule_fired.default_value(out.min, out.max);
            out.no_rule_fired = match (flag(value)?, out.no_rule_fired) {
                (true, _) => NoRuleFired::HoldPrevious(v),
                (false, NoRuleFired::MidRange) => NoRuleFired::MidRange,
                (false, _) => NoRuleFired::Value(v),
            };
        }
        "defuzzifier" => {
            let d: Defuzzifier = value.replace(':', " ").parse()?;
            out.aggregation = if d.is_integral() { out.aggregation.or(Some(SNorm::Maximum)) } else { None };
            out.defuzzifier = Some(d);
        }
        "aggregation" => out.aggregation = if value == "none" { None } else { Some(value.parse()?) },
        _ => return Err(unknown_key()),
    }
    Ok(())
}

/// Decodes `2.3` → term 2 with `extremely`; negative → `not`.
fn decode_index(x: f64) -> Result<(Option<usize>, Vec<Hedge>), SyntaxError> {
    let neg = x < 0.0;
    let a = x.abs();
    let index = a.floor();
    let code = ((a - index) * 100.0).round() as i64;
    let mut hedges = Vec::new();
    if neg {
        hedges.push(Hedge::Not);
    }
    match code {
        0 => {}
        5 => hedges.push(Hedge::Somewhat),
        20 => hedges.push(Hedge::Very),
        30 => hedges.push(Hedge::Extremely),
        40 => hedges.extend([Hedge::Very, Hedge::Very]),
        1 => hedges.push(Hedge::Seldom),
        99 => hedges.push(Hedge::Any),
        _ => return Err(SyntaxError::HedgeCode { code, value: x }),
    }
    let index = if index == 0.0 { None } else { Some(index as usize) };
    Ok((index, hedges))
}

fn parse_rule(line: &str, engine: &Engine) -> Result<Rule, SyntaxError> {
    let malformed = SyntaxError::Malformed;
    let (lhs, connective) =
        line.rsplit_once(':').ok_or(malformed("rule: expected `inputs, outputs (weight) : connective`"))?;
    let connective = connective.trim();
    let and = match connective {
        "1" => true,
        "2" => false,
        other => {
            return Err(SyntaxError::Expected {
                item: "rule connective".into(),
                expected: "1 (and) or 2 (or)",
                found: other.into(),
            });
        }
    };
    let (lhs, weight) = lhs.split_once('(').ok_or(malformed("rule: expected `(weight)`"))?;
    let weight = weight.trim().strip_suffix(')').ok_or(malformed("rule: expected `)` after the weight"))?;
    let weight = parse_scalar(weight).filter(|w| w.is_finite()).ok_or_else(|| SyntaxError::Expected {
        item: "rule weight".into(),
        expected: "a number",
        found: weight.into(),
    })?;
    let (ins, outs) = lhs.split_once(',').ok_or(malformed("rule: expected `,` between inputs and outputs"))?;
    let nums = |s: &str| -> Result<Vec<f64>, SyntaxError> {
        s.split_whitespace()
            .map(|t| {
                parse_scalar(t).filter(|x| x.is_finite()).ok_or_else(|| SyntaxError::Expected {
                    item: "rule".into(),
                    expected: "a term index",
                    found: t.into(),
                })
            })
            .collect()
    };
    let ins = nums(ins)?;
    let outs = nums(outs)?;
    if ins.len() != engine.inputs.len() {
        return Err(SyntaxError::Count {
            item: "rule",
            expected: engine.inputs.len(),
            what: "input indices",
            found: ins.len(),
        });
    }
    if outs.len() != engine.outputs.len() {
        return Err(SyntaxError::Count {
            item: "rule",
            expected: engine.outputs.len(),
            what: "output indices",
            found: outs.len(),
        });
    }
    let mut antecedent: Option<Antecedent> = None;
    for (i, x) in ins.iter().enumerate() {
        let (idx, hedges) = decode_index(*x)?;
        let term = match idx {
            None if hedges.last() == Some(&Hedge::Any) => None,
            None => continue,
            Some(t) if t <= engine.inputs[i].terms.len() => Some(t - 1),
            Some(t) => {
                return Err(SyntaxError::TermIndex {
                    side: "input",
                    variable: engine.inputs[i].name.clone(),
                    terms: engine.inputs[i].terms.len(),
                    index: t,
                });
            }
        };
        let p = Antecedent::Is(Proposition { var: VarRef::Input(i), hedges, term });
        antecedent = Some(match antecedent {
            None => p,
            Some(prev) if and => Antecedent::And(Box::new(prev), Box::new(p)),
            Some(prev) => Antecedent::Or(Box::new(prev), Box::new(p)),
        });
    }
    let antecedent = antecedent.ok_or(malformed("rule: no input term is used"))?;
    let mut consequent = Vec::new();
    for (o, x) in outs.iter().enumerate() {
        let (idx, hedges) = decode_index(*x)?;
        let Some(t) = idx else { continue };
        if t > engine.outputs[o].terms.len() {
            return Err(SyntaxError::TermIndex {
                side: "output",
                variable: engine.outputs[o].name.clone(),
                terms: engine.outputs[o].terms.len(),
                index: t,
            });
        }
        let refuse = |why| SyntaxError::ConsequentHedge { index: *x, output: engine.outputs[o].name.clone(), why };
        if hedges.contains(&Hedge::Any) {
            return Err(refuse("`any` (.99) is no conclusion"));
        }
        // MATLAB complements the output set of a Mamdani rule's NOT consequent and refuses
        // one in a Sugeno rule; fuzzylite applies it to the rule's degree in both.
        let weighted = !engine.outputs[o].defuzzifier.is_some_and(|d| d.is_integral());
        if hedges.contains(&Hedge::Not) && weighted && engine.semantics == Semantics::Matlab {
            return Err(refuse(
                "a NOT consequent in a Sugeno rule has no meaning under MATLAB's semantics (MATLAB refuses it too)",
            ));
        }
        consequent.push(Conclusion { output: o, hedges, term: t - 1 });
    }
    if consequent.is_empty() {
        return Err(malformed("rule: no output term is set"));
    }
    Ok(Rule { antecedent, consequent, weight })
}

fn encode_index(term: Option<usize>, hedges: &[Hedge]) -> Result<String, SyntaxError> {
    let (neg, rest) = match hedges.first() {
        Some(Hedge::Not) => (true, &hedges[1..]),
        _ => (false, hedges),
    };
    let code = match rest {
        [] => 0.0,
        [Hedge::Somewhat] => 0.05,
        [Hedge::Very] => 0.2,
        [Hedge::Extremely] => 0.3,
        [Hedge::Very, Hedge::Very] => 0.4,
        [Hedge::Seldom] => 0.01,
        [Hedge::Any] => 0.99,
        _ => return Err(SyntaxError::NoFisCode(format!("{hedges:?}"))),
    };
    let v = term.map_or(0.0, |t| (t + 1) as f64) + code;
    Ok(format!("{}{v:.2}", if neg { "-" } else { "" }))
}

/// Writes `.fis` text. Rules that the format cannot express (nested `and`/`or`, an input used
/// twice, output variables in antecedents, hedges without a code) are written as comments with
/// the reason.
pub fn to_string(engine: &Engine) -> String {
    let kinds: Vec<&str> = engine
        .outputs
        .iter()
        .map(|o| match o.defuzzifier {
            Some(Defuzzifier::WeightedAverage(WeightedKind::Tsukamoto))
            | Some(Defuzzifier::WeightedSum(WeightedKind::Tsukamoto)) => "tsukamoto",
            Some(d) if !d.is_integral() => "sugeno",
            _ => "mamdani",
        })
        .collect();
    let kind = match kinds.first() {
        Some(k) if kinds.iter().all(|x| x == k) => *k,
        Some(_) => "hybrid",
        None => "mamdani",
    };
    // One [System] holds one set of operators: the blocks' must agree where they matter
    // (an unused `and`, or the implication of a block with only Takagi–Sugeno conclusions,
    // does not).
    let and = engine.blocks.iter().find_map(|b| b.conjunction);
    let or = engine.blocks.iter().find_map(|b| b.disjunction);
    let integral_block = |b: &RuleBlock| {
        b.rules
            .iter()
            .flat_map(|r| &r.consequent)
            .any(|c| engine.outputs[c.output].defuzzifier.is_some_and(|d| d.is_integral()))
    };
    let imp = engine.blocks.iter().filter(|b| integral_block(b)).find_map(|b| b.implication);
    let mut conflicts = Vec::new();
    for b in &engine.blocks {
        let (uses_and, uses_or) = b.rules.iter().fold((false, false), |(a, o), r| {
            let (ra, ro) = r.antecedent.uses();
            (a || ra, o || ro)
        });
        if (uses_and && b.conjunction != and) || (uses_or && b.disjunction != or) {
            conflicts.push("rule blocks with different and/or operators");
        }
        if integral_block(b) && b.implication != imp {
            conflicts.push("rule blocks with different implications");
        }
        if b.activation != engine.blocks[0].activation {
            conflicts.push("rule blocks with different activation methods");
        }
        if !b.enabled {
            conflicts.push("a disabled rule block");
        }
    }
    let agg = engine.outputs.iter().find_map(|o| o.aggregation);
    let defuzz = engine.outputs.iter().find_map(|o| o.defuzzifier);
    let defuzz_name = match defuzz {
        Some(Defuzzifier::Centroid(_)) => "centroid",
        Some(Defuzzifier::Bisector(_)) => "bisector",
        Some(Defuzzifier::MeanOfMaximum(_)) => "mom",
        Some(Defuzzifier::SmallestOfMaximum(_)) => "som",
        Some(Defuzzifier::LargestOfMaximum(_)) => "lom",
        Some(Defuzzifier::WeightedSum(_)) => "wtsum",
        Some(Defuzzifier::WeightedAverage(_)) | None => "wtaver",
    };
    let mut s = String::new();
    let _ = writeln!(s, "% Written by qfi {}", env!("CARGO_PKG_VERSION"));
    if engine.semantics != Semantics::Matlab {
        let _ = writeln!(s, "{EXT_TAG}semantics={}", engine.semantics);
    }
    if let Some(r) = engine.outputs.iter().find_map(|o| o.defuzzifier.and_then(|d| d.resolution()))
        && r != engine.semantics.default_resolution()
    {
        let _ = writeln!(s, "{EXT_TAG}resolution={r}");
    }
    for (i, v) in engine.inputs.iter().enumerate() {
        if v.lock_range {
            let _ = writeln!(s, "{EXT_TAG}Input{} lock-range=true", i + 1);
        }
    }
    for (i, v) in engine.outputs.iter().enumerate() {
        let _ = write!(
            s,
            "{EXT_TAG}Output{} default={} lock-previous={} lock-range={} aggregation={}",
            i + 1,
            match v.no_rule_fired {
                NoRuleFired::MidRange => "mid-range".to_string(),
                p => fmt_scalar(p.default_value(v.min, v.max)),
            },
            matches!(v.no_rule_fired, NoRuleFired::HoldPrevious(_)),
            v.lock_range,
            v.aggregation.map_or("none".to_string(), |a| a.to_string()),
        );
        if let Some(d) = v.defuzzifier {
            let _ = write!(s, " defuzzifier={}", d.to_string().replace(' ', ":"));
        }
        s.push('\n');
    }
    let rules: Vec<(&RuleBlock, &Rule)> =
        engine.blocks.iter().flat_map(|b| b.rules.iter().map(move |r| (b, r))).collect();
    let _ = writeln!(s, "\n[System]\nName='{}'\nType='{kind}'\nVersion=2.0", engine.name);
    let _ =
        writeln!(s, "NumInputs={}\nNumOutputs={}\nNumRules={}", engine.inputs.len(), engine.outputs.len(), rules.len());
    // MATLAB and Octave need every method named: an operator the engine does not have is
    // written as MATLAB's default (a Sugeno system's are `prod` and `sum`), which reads back
    // as the same engine (an extension line says so where it would not).
    let sugeno = kind != "mamdani";
    let _ = writeln!(
        s,
        "AndMethod='{}'\nOrMethod='{}'\nImpMethod='{}'\nAggMethod='{}'\nDefuzzMethod='{defuzz_name}'",
        and.map_or("min", tnorm_to),
        or.map_or("max", snorm_to),
        imp.map_or(if sugeno { "prod" } else { "min" }, tnorm_to),
        agg.map_or(if sugeno { "sum" } else { "max" }, snorm_to),
    );
    let write_var = |s: &mut String, head: String, name: &str, min: f64, max: f64, terms: &[Term]| {
        let _ = writeln!(
            s,
            "\n[{head}]\nName='{name}'\nRange=[{} {}]\nNumMFs={}",
            fmt_scalar(min),
            fmt_scalar(max),
            terms.len()
        );
        for (k, t) in terms.iter().enumerate() {
            let (mf, p) = term_to(t, engine.semantics == Semantics::Matlab);
            let mut p: Vec<String> = p.iter().map(|x| fmt_scalar(*x)).collect();
            if let Some(f) = t.formula() {
                p = vec![f.to_string()];
            }
            let _ =
                writeln!(s, "MF{}='{}':'{mf}',[{}]", k + 1, quoted_name(t.original.as_deref(), &t.name), p.join(" "));
        }
    };
    let inputs = engine
        .inputs
        .iter()
        .enumerate()
        .map(|(i, v)| (format!("Input{}", i + 1), &v.name, &v.original, v.min, v.max, &v.terms));
    let outputs = engine
        .outputs
        .iter()
        .enumerate()
        .map(|(i, v)| (format!("Output{}", i + 1), &v.name, &v.original, v.min, v.max, &v.terms));
    for (head, name, original, min, max, terms) in inputs.chain(outputs) {
        write_var(&mut s, head, quoted_name(original.as_deref(), name), min, max, terms);
    }
    let mut rules_ext = String::new();
    if let Some(b) = engine.blocks.iter().find(|b| b.activation != crate::fuzzy::activation::Activation::General) {
        let _ = write!(rules_ext, " activation={}", b.activation.to_string().replace(' ', ":"));
    }
    if !engine.blocks.is_empty() && and.is_none() {
        rules_ext.push_str(" conjunction=none");
    }
    if !engine.blocks.is_empty() && or.is_none() {
        rules_ext.push_str(" disjunction=none");
    }
    if !rules_ext.is_empty() {
        let _ = writeln!(s, "{EXT_TAG}Rules{rules_ext}");
    }
    conflicts.sort_unstable();
    conflicts.dedup();
    for c in conflicts {
        let _ = writeln!(s, "% not expressible in .fis ({c}): one set of operators is written");
    }
    s.push_str("\n[Rules]\n");
    for (_, r) in rules {
        match rule_line(r, engine) {
            Ok(line) => {
                let _ = writeln!(s, "{line}");
            }
            Err(why) => {
                let _ = writeln!(s, "% not expressible in .fis ({why}): {}", r.to_text(&engine.names()));
            }
        }
    }
    s
}

/// What in `engine`, written as `.fis`, MATLAB's Fuzzy Logic Toolbox does not read as qfi does:
/// fuzzylite's extensions of the format (its types, operators, membership functions and hedge
/// codes) and what only a `% qfi:` comment or a commented-out rule keeps. Empty when MATLAB
/// evaluates the file as qfi does.
pub fn not_matlab(engine: &Engine) -> Vec<String> {
    let mut found = Vec::new();
    let text = to_string(engine);
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("Type='")
            && !v.starts_with("mamdani")
            && !v.starts_with("sugeno")
        {
            found.push(format!("Type='{}", v));
        }
    }
    let matlab_t = |t: TNorm| matches!(t, TNorm::Minimum | TNorm::AlgebraicProduct);
    for b in &engine.blocks {
        for (what, t) in [("AndMethod", b.conjunction), ("ImpMethod", b.implication)] {
            if let Some(t) = t.filter(|t| !matlab_t(*t)) {
                found.push(format!("{what}='{}'", tnorm_to(t)));
            }
        }
        if let Some(s) = b.disjunction.filter(|s| !matches!(s, SNorm::Maximum | SNorm::AlgebraicSum)) {
            found.push(format!("OrMethod='{}'", snorm_to(s)));
        }
        if b.activation != crate::fuzzy::activation::Activation::General {
            found.push(format!("activation {} (a qfi comment)", b.activation));
        }
    }
    for o in &engine.outputs {
        if let Some(a) =
            o.aggregation.filter(|a| !matches!(a, SNorm::Maximum | SNorm::AlgebraicSum | SNorm::UnboundedSum))
        {
            found.push(format!("AggMethod='{}'", snorm_to(a)));
        }
        if o.lock_range {
            found.push(format!("output `{}` locked to its range (a qfi comment)", o.name));
        }
        // MATLAB gives the middle of the range where no rule fires; a fixed value there is the
        // same thing.
        let middle = 0.5 * (o.min + o.max);
        if !matches!(o.no_rule_fired, NoRuleFired::MidRange) && o.no_rule_fired != NoRuleFired::Value(middle) {
            found.push(format!(
                "output `{}`: a value where no rule fires other than the middle of the range (a qfi comment)",
                o.name
            ));
        }
    }
    for v in &engine.inputs {
        if v.lock_range {
            found.push(format!("input `{}` locked to its range (a qfi comment)", v.name));
        }
    }
    let matlab_mfs = [
        "trimf", "trapmf", "gaussmf", "gauss2mf", "gbellmf", "sigmf", "dsigmf", "psigmf", "pimf", "smf", "zmf",
        "linsmf", "linzmf", "constant", "linear",
    ];
    let terms = engine
        .inputs
        .iter()
        .map(|v| (&v.name, &v.terms))
        .chain(engine.outputs.iter().map(|v| (&v.name, &v.terms)))
        .flat_map(|(v, ts)| ts.iter().map(move |t| (v, t)));
    for (v, t) in terms {
        let (mf, _) = term_to(t, engine.semantics == Semantics::Matlab);
        if !matlab_mfs.contains(&mf) {
            found.push(format!("`{v}` term `{}` ({mf})", t.name));
        } else if t.height != 1.0 {
            found.push(format!("`{v}` term `{}` of height {}", t.name, fmt_scalar(t.height)));
        }
    }
    for r in engine.blocks.iter().flat_map(|b| &b.rules) {
        let hedged = r.antecedent.propositions().iter().any(|p| p.hedges.iter().any(|h| *h != Hedge::Not))
            || r.consequent.iter().any(|c| {
                // A lone NOT on a Mamdani output is MATLAB's complemented set.
                let integral = engine.outputs[c.output].defuzzifier.is_some_and(|d| d.is_integral());
                !(c.hedges.is_empty() || (integral && c.hedges == [Hedge::Not]))
            });
        if hedged {
            found.push(format!("rule `{}`: a hedge", r.to_text(&engine.names())));
        }
    }
    for line in text.lines().filter(|l| l.starts_with("% not expressible")) {
        found.push(line.trim_start_matches("% ").to_string());
    }
    let mut seen = std::collections::HashSet::new();
    found.retain(|f| seen.insert(f.clone()));
    found
}

fn rule_line(r: &Rule, engine: &Engine) -> Result<String, SyntaxError> {
    let malformed = SyntaxError::Malformed;
    let (uses_and, uses_or) = r.antecedent.uses();
    if uses_and && uses_or {
        return Err(malformed("mixes and/or"));
    }
    let mut ins: Vec<Option<String>> = vec![None; engine.inputs.len()];
    for p in r.antecedent.propositions() {
        let VarRef::Input(i) = p.var else {
            return Err(malformed("an output variable in the antecedent"));
        };
        if ins[i].is_some() {
            return Err(malformed("an input used twice"));
        }
        ins[i] = Some(encode_index(p.term, &p.hedges)?);
    }
    let mut outs: Vec<Option<String>> = vec![None; engine.outputs.len()];
    for c in &r.consequent {
        if outs[c.output].is_some() {
            return Err(malformed("an output concluded twice"));
        }
        outs[c.output] = Some(encode_index(Some(c.term), &c.hedges)?);
    }
    let zero = || "0".to_string();
    let ins: Vec<String> = ins.into_iter().map(|x| x.unwrap_or_else(zero)).collect();
    let outs: Vec<String> = outs.into_iter().map(|x| x.unwrap_or_else(zero)).collect();
    Ok(format!("{}, {} ({}) : {}", ins.join(" "), outs.join(" "), fmt_scalar(r.weight), if uses_or { 2 } else { 1 }))
}
