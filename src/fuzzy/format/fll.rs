//! FuzzyLite Language (`.fll`), fuzzylite 6's native engine format.
//!
//! ```text
//! Engine: name
//! InputVariable: e
//!   enabled: true
//!   range: -1.000 1.000
//!   lock-range: false
//!   term: N Triangle -2 -1 0
//! OutputVariable: kp
//!   aggregation: none
//!   defuzzifier: WeightedAverage TakagiSugeno
//!   default: nan
//!   lock-previous: false
//!   term: low Constant 1
//! RuleBlock: gains
//!   conjunction: AlgebraicProduct
//!   implication: none
//!   activation: General
//!   rule: if e is N then kp is low
//! ```
//! The reader also takes fuzzylite 5's spellings (`accumulation:`, `lock-valid:`, an
//! implication written as `activation:`). Numbers are written in shortest round-trip form, so
//! an engine written and read back evaluates identically.

use std::fmt::Write as _;

use super::{FormatError, FormatProblem};
use crate::fuzzy::SyntaxError;
use crate::fuzzy::activation::Activation;
use crate::fuzzy::defuzz::Defuzzifier;
use crate::fuzzy::engine::Engine;
use crate::fuzzy::norm::{SNorm, TNorm};
use crate::fuzzy::op::{fmt_scalar, parse_scalar};
use crate::fuzzy::rule::{Rule, RuleBlock};
use crate::fuzzy::semantics::Semantics;
use crate::fuzzy::term::{ShapeKind, Term};
use crate::fuzzy::variable::{InputVariable, NoRuleFired, OutputVariable};

enum Section {
    None,
    Engine,
    Input(usize),
    Output(usize),
    Block(usize),
}

/// qfi's comment naming an engine's semantics when it is not fuzzylite's (fuzzylite reads a
/// comment).
const SEMANTICS_TAG: &str = "# qfi: semantics=";

/// qfi's comment after a variable or term line keeping the name the source file gave it
/// (see [`names`](crate::fuzzy::names)).
const ORIGINAL_TAG: &str = "# qfi: original=";

/// The variable or term a `# qfi: original=` line follows.
#[derive(Clone, Copy)]
enum Named {
    Input(usize),
    Output(usize),
    InputTerm(usize),
    OutputTerm(usize),
}

/// Parses `.fll` text (fuzzylite's semantics unless a `# qfi: semantics=matlab` line says
/// otherwise).
pub fn parse(text: &str) -> Result<Engine, FormatError> {
    let mut engine = Engine::default();
    let mut section = Section::None;
    let mut pending_rules: Vec<(usize, usize, String)> = Vec::new();
    let mut lock_previous: Vec<bool> = Vec::new();
    let mut default_value: Vec<f64> = Vec::new();
    let mut seen_engine = false;
    let mut named: Option<Named> = None;
    for (idx, raw_line) in text.lines().enumerate() {
        let ln = idx + 1;
        if let Some(value) = raw_line.trim().strip_prefix(SEMANTICS_TAG) {
            engine.semantics = value.trim().parse::<Semantics>().map_err(|e| FormatError::at(ln, e))?;
            continue;
        }
        if let Some(value) = raw_line.trim().strip_prefix(ORIGINAL_TAG) {
            let original = Some(value.to_string());
            match named {
                Some(Named::Input(i)) => engine.inputs[i].original = original,
                Some(Named::Output(o)) => engine.outputs[o].original = original,
                Some(Named::InputTerm(i)) => {
                    if let Some(t) = engine.inputs[i].terms.last_mut() {
                        t.original = original;
                    }
                }
                Some(Named::OutputTerm(o)) => {
                    if let Some(t) = engine.outputs[o].terms.last_mut() {
                        t.original = original;
                    }
                }
                None => {
                    return Err(FormatError::at(
                        ln,
                        SyntaxError::Malformed("`# qfi: original=` must follow a variable or term line"),
                    ));
                }
            }
            continue;
        }
        let line = raw_line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let (key, value) = match line.split_once(':') {
            Some((k, v)) => (k.trim(), v.trim()),
            None => {
                return Err(FormatError::at(
                    ln,
                    SyntaxError::Found { what: "expected `key: value`".into(), found: line.into() },
                ));
            }
        };
        let err = |p: FormatProblem| FormatError::at(ln, p);
        let bad = |e: SyntaxError| FormatError::at(ln, e);
        match key {
            "Engine" => {
                if seen_engine {
                    return Err(bad(SyntaxError::Malformed("a second `Engine:` section")));
                }
                seen_engine = true;
                engine.name = value.to_string();
                section = Section::Engine;
                continue;
            }
            "InputVariable" => {
                engine.inputs.push(InputVariable::new(value, f64::NEG_INFINITY, f64::INFINITY));
                section = Section::Input(engine.inputs.len() - 1);
                named = Some(Named::Input(engine.inputs.len() - 1));
                continue;
            }
            "OutputVariable" => {
                engine.outputs.push(OutputVariable::new(value, f64::NEG_INFINITY, f64::INFINITY));
                lock_previous.push(false);
                default_value.push(f64::NAN);
                section = Section::Output(engine.outputs.len() - 1);
                named = Some(Named::Output(engine.outputs.len() - 1));
                continue;
            }
            "RuleBlock" => {
                engine.blocks.push(RuleBlock { name: value.to_string(), ..RuleBlock::default() });
                named = None;
                section = Section::Block(engine.blocks.len() - 1);
                continue;
            }
            _ => {}
        }
        match section {
            Section::None => {
                return Err(err(FormatProblem::OutsideSection { key: key.into() }));
            }
            Section::Engine => match key {
                "description" => engine.description = value.to_string(),
                _ => {
                    return Err(bad(SyntaxError::NotOneOf {
                        what: "Engine key",
                        found: key.into(),
                        expected: "description",
                    }));
                }
            },
            Section::Input(i) => {
                let v = &mut engine.inputs[i];
                match key {
                    "description" => v.description = value.to_string(),
                    "enabled" => v.enabled = parse_bool(value).map_err(bad)?,
                    "range" => (v.min, v.max) = parse_range(value).map_err(bad)?,
                    "lock-range" => v.lock_range = parse_bool(value).map_err(bad)?,
                    "term" => {
                        v.terms.push(parse_term(value).map_err(bad)?);
                        named = Some(Named::InputTerm(i));
                    }
                    _ => {
                        return Err(bad(SyntaxError::NotOneOf {
                            what: "InputVariable key",
                            found: key.into(),
                            expected: "description, enabled, range, lock-range or term",
                        }));
                    }
                }
            }
            Section::Output(o) => {
                let v = &mut engine.outputs[o];
                match key {
                    "description" => v.description = value.to_string(),
                    "enabled" => v.enabled = parse_bool(value).map_err(bad)?,
                    "range" => (v.min, v.max) = parse_range(value).map_err(bad)?,
                    "lock-range" => v.lock_range = parse_bool(value).map_err(bad)?,
                    "aggregation" | "accumulation" => v.aggregation = parse_snorm(value).map_err(bad)?,
                    "defuzzifier" => {
                        v.defuzzifier =
                            if value == "none" { None } else { Some(value.parse::<Defuzzifier>().map_err(bad)?) }
                    }
                    "default" => {
                        default_value[o] = parse_scalar(value).ok_or_else(|| {
                            bad(SyntaxError::Expected {
                                item: "default".into(),
                                expected: "a number or nan",
                                found: value.into(),
                            })
                        })?
                    }
                    "lock-previous" | "lock-valid" => lock_previous[o] = parse_bool(value).map_err(bad)?,
                    "term" => {
                        v.terms.push(parse_term(value).map_err(bad)?);
                        named = Some(Named::OutputTerm(o));
                    }
                    _ => {
                        return Err(bad(SyntaxError::NotOneOf {
                            what: "OutputVariable key",
                            found: key.into(),
                            expected: "description, enabled, range, lock-range, aggregation, defuzzifier, default, lock-previous or term",
                        }));
                    }
                }
            }
            Section::Block(b) => {
                let rb = &mut engine.blocks[b];
                match key {
                    "description" => rb.description = value.to_string(),
                    "enabled" => rb.enabled = parse_bool(value).map_err(bad)?,
                    "conjunction" => rb.conjunction = parse_tnorm(value).map_err(bad)?,
                    "disjunction" => rb.disjunction = parse_snorm(value).map_err(bad)?,
                    "implication" => rb.implication = parse_tnorm(value).map_err(bad)?,
                    "activation" => {
                        // fuzzylite 5 wrote the implication operator here.
                        if let Ok(t) = value.parse::<TNorm>() {
                            rb.implication = Some(t);
                        } else {
                            rb.activation = value.parse::<Activation>().map_err(bad)?;
                        }
                    }
                    "rule" => pending_rules.push((ln, b, value.to_string())),
                    _ => {
                        return Err(bad(SyntaxError::NotOneOf {
                            what: "RuleBlock key",
                            found: key.into(),
                            expected: "description, enabled, conjunction, disjunction, implication, activation or rule",
                        }));
                    }
                }
            }
        }
    }
    if engine.inputs.is_empty() && engine.outputs.is_empty() && engine.blocks.is_empty() && !seen_engine {
        return Err(FormatError::whole(SyntaxError::Malformed(
            "no engine found (expected `Engine: NAME` and variables)",
        )));
    }
    for (o, out) in engine.outputs.iter_mut().enumerate() {
        out.no_rule_fired = if lock_previous[o] {
            NoRuleFired::HoldPrevious(default_value[o])
        } else {
            NoRuleFired::Value(default_value[o])
        };
    }
    // Names that are no identifiers (an old file's accents) get one; rules may use either.
    crate::fuzzy::names::assign_engine(&mut engine);
    for (ln, b, text) in pending_rules {
        let rule = Rule::parse(&text, &engine.names()).map_err(|m| FormatError::at(ln, m))?;
        engine.blocks[b].rules.push(rule);
    }
    Ok(engine)
}

fn parse_bool(s: &str) -> Result<bool, SyntaxError> {
    match s {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(SyntaxError::Found { what: "expected true or false".into(), found: s.into() }),
    }
}

fn parse_range(s: &str) -> Result<(f64, f64), SyntaxError> {
    let parts: Vec<&str> = s.split_whitespace().collect();
    let expected = |expected| SyntaxError::Expected { item: "range".into(), expected, found: s.into() };
    match parts.as_slice() {
        [a, b] => match (parse_scalar(a), parse_scalar(b)) {
            (Some(min), Some(max)) => Ok((min, max)),
            _ => Err(expected("two numbers")),
        },
        _ => Err(expected("`MIN MAX`")),
    }
}

fn parse_tnorm(s: &str) -> Result<Option<TNorm>, SyntaxError> {
    if s == "none" || s.is_empty() { Ok(None) } else { s.parse().map(Some) }
}

fn parse_snorm(s: &str) -> Result<Option<SNorm>, SyntaxError> {
    if s == "none" || s.is_empty() { Ok(None) } else { s.parse().map(Some) }
}

fn parse_term(s: &str) -> Result<Term, SyntaxError> {
    let mut parts = s.split_whitespace();
    let name = parts.next().ok_or(SyntaxError::Malformed("term: expected `NAME SHAPE PARAMETERS…`"))?;
    let place = || format!("term {name}");
    let kind: ShapeKind =
        parts.next().ok_or_else(|| SyntaxError::Missing("a shape after the name".into()).at(place()))?.parse()?;
    if kind == ShapeKind::Function {
        let formula = parts.collect::<Vec<_>>().join(" ");
        return Term::function(name, &formula).map_err(|e| SyntaxError::from(e).at(place()));
    }
    let mut params = Vec::new();
    for p in parts {
        params.push(
            parse_scalar(p)
                .ok_or_else(|| SyntaxError::Found { what: "expected a number".into(), found: p.into() }.at(place()))?,
        );
    }
    Term::from_params(name, kind, &params).map_err(|e| SyntaxError::from(e).at(place()))
}

fn opt_name<T: std::fmt::Display>(x: Option<T>) -> String {
    x.map_or_else(|| "none".to_string(), |v| v.to_string())
}

fn write_term(s: &mut String, t: &Term) {
    let _ = write!(s, "  term: {} {}", t.name, t.kind());
    if let Some(f) = t.formula() {
        let _ = write!(s, " {f}");
    }
    for p in t.params() {
        let _ = write!(s, " {}", fmt_scalar(p));
    }
    s.push('\n');
    write_original(s, &t.original);
}

fn write_original(s: &mut String, original: &Option<String>) {
    if let Some(o) = original {
        let _ = writeln!(s, "  {ORIGINAL_TAG}{}", one_line(o));
    }
}

/// Writes `.fll` text.
pub fn to_string(engine: &Engine) -> String {
    let mut s = String::new();
    if engine.semantics != Semantics::Fuzzylite {
        let _ = writeln!(s, "{SEMANTICS_TAG}{}", engine.semantics);
    }
    let _ = writeln!(s, "Engine: {}", engine.name);
    if !engine.description.is_empty() {
        let _ = writeln!(s, "description: {}", one_line(&engine.description));
    }
    for v in &engine.inputs {
        let _ = writeln!(s, "InputVariable: {}", v.name);
        write_original(&mut s, &v.original);
        if !v.description.is_empty() {
            let _ = writeln!(s, "  description: {}", one_line(&v.description));
        }
        let _ = writeln!(s, "  enabled: {}", v.enabled);
        let _ = writeln!(s, "  range: {} {}", fmt_scalar(v.min), fmt_scalar(v.max));
        let _ = writeln!(s, "  lock-range: {}", v.lock_range);
        v.terms.iter().for_each(|t| write_term(&mut s, t));
    }
    for v in &engine.outputs {
        let _ = writeln!(s, "OutputVariable: {}", v.name);
        write_original(&mut s, &v.original);
        if !v.description.is_empty() {
            let _ = writeln!(s, "  description: {}", one_line(&v.description));
        }
        let _ = writeln!(s, "  enabled: {}", v.enabled);
        let _ = writeln!(s, "  range: {} {}", fmt_scalar(v.min), fmt_scalar(v.max));
        let _ = writeln!(s, "  lock-range: {}", v.lock_range);
        let _ = writeln!(s, "  aggregation: {}", opt_name(v.aggregation));
        let _ = writeln!(s, "  defuzzifier: {}", opt_name(v.defuzzifier));
        let _ = writeln!(s, "  default: {}", fmt_scalar(v.no_rule_fired.default_value(v.min, v.max)));
        let _ = writeln!(s, "  lock-previous: {}", matches!(v.no_rule_fired, NoRuleFired::HoldPrevious(_)));
        v.terms.iter().for_each(|t| write_term(&mut s, t));
    }
    let names = engine.names();
    for b in &engine.blocks {
        let _ = writeln!(s, "RuleBlock: {}", b.name);
        if !b.description.is_empty() {
            let _ = writeln!(s, "  description: {}", one_line(&b.description));
        }
        let _ = writeln!(s, "  enabled: {}", b.enabled);
        let _ = writeln!(s, "  conjunction: {}", opt_name(b.conjunction));
        let _ = writeln!(s, "  disjunction: {}", opt_name(b.disjunction));
        let _ = writeln!(s, "  implication: {}", opt_name(b.implication));
        let _ = writeln!(s, "  activation: {}", b.activation);
        for r in &b.rules {
            let _ = writeln!(s, "  rule: {}", r.to_text(&names));
        }
    }
    s
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r', '#'], " ")
}
