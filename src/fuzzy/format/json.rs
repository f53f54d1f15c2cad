//! The native knowledge-base format: versioned JSON with a provenance block.
//!
//! ```json
//! { "format": "qfi-kb", "version": 1,
//!   "provenance": { "tool": "qfi 0.1.0", "method": "hand-written", "seed": null, … },
//!   "engine": { "name": "…", "inputs": [ { "name": "e", "range": [-1, 1],
//!       "terms": [ { "name": "N", "shape": "Triangle", "params": [-2, -1, 0] } ] } ],
//!     "outputs": [ { "name": "kp", "range": [0, 10], "aggregation": null,
//!       "defuzzifier": "WeightedAverage TakagiSugeno", "no_rule_fired": "nan", … } ],
//!     "blocks": [ { "conjunction": "AlgebraicProduct", "activation": "General",
//!       "rules": [ "if e is N then kp is low" ] } ] } }
//! ```
//! Non-finite numbers are written as the strings `"nan"`, `"inf"`, `"-inf"`. Semantic errors
//! name the field (`engine.outputs[1].terms[0].params`).

use serde::{Deserialize, Serialize};

use super::{FormatError, FormatProblem};
use crate::fuzzy::SyntaxError;
use crate::fuzzy::activation::Activation;
use crate::fuzzy::defuzz::Defuzzifier;
use crate::fuzzy::engine::Engine;
use crate::fuzzy::norm::{SNorm, TNorm};
use crate::fuzzy::op::parse_scalar;
use crate::fuzzy::rule::{Rule, RuleBlock};
use crate::fuzzy::semantics::Semantics;
use crate::fuzzy::term::{ShapeKind, Term, TermError};
use crate::fuzzy::variable::{InputVariable, NoRuleFired, OutputVariable};

/// The format tag every native KB carries.
pub const FORMAT: &str = "qfi-kb";
/// The version this build reads and writes.
pub const VERSION: u32 = 1;

/// How a knowledge base was made: free-form beyond the common fields.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Provenance {
    /// The program and version that wrote the file.
    #[serde(default)]
    pub tool: String,
    /// How the KB was built (`hand-written`, `converted from x.fll`, `sco`, …).
    #[serde(default)]
    pub method: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub criterion: Option<String>,
    /// Anything else: teaching-signal hash, fitness history per stage, …
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// A native KB file: an engine and its provenance, and the PID core the fuzzy PID over it
/// runs with when the file states one (`"pid": {"tf": …, "anti_windup": …}`, DESIGN §4.2).
#[derive(Debug, Clone, PartialEq)]
pub struct KbDocument {
    pub provenance: Provenance,
    pub engine: Engine,
    pub pid: Option<crate::pid_core::PidCore>,
}

impl KbDocument {
    /// A document for `engine` written by this build of qfi.
    pub fn new(engine: Engine) -> Self {
        KbDocument {
            provenance: Provenance { tool: format!("qfi {}", env!("CARGO_PKG_VERSION")), ..Provenance::default() },
            engine,
            pid: None,
        }
    }
}

/// A number that may be non-finite (`"nan"`, `"inf"`, `"-inf"` in JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
enum Num {
    F(f64),
    S(String),
}

impl Num {
    fn of(x: f64) -> Num {
        if x.is_finite() { Num::F(x) } else { Num::S(crate::fuzzy::op::fmt_scalar(x)) }
    }
    fn get(&self, field: &str) -> Result<f64, SyntaxError> {
        match self {
            Num::F(x) => Ok(*x),
            Num::S(s) => parse_scalar(s).ok_or_else(|| {
                SyntaxError::ExpectedJson { expected: "a number, \"nan\", \"inf\" or \"-inf\"", found: s.clone() }
                    .at(field)
            }),
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    format: String,
    version: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pid: Option<crate::pid_core::PidCore>,
    #[serde(default)]
    provenance: Provenance,
    engine: EngineDoc,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EngineDoc {
    #[serde(default)]
    name: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    description: String,
    /// `"matlab"` or `"fuzzylite"` (the default, not written).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    semantics: Option<String>,
    #[serde(default)]
    inputs: Vec<InputDoc>,
    #[serde(default)]
    outputs: Vec<OutputDoc>,
    #[serde(default)]
    blocks: Vec<BlockDoc>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TermDoc {
    name: String,
    /// The name as the source file spelt it, when that is no identifier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    original: Option<String>,
    shape: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    params: Vec<Num>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    formula: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    height: Option<Num>,
}

fn yes() -> bool {
    true
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct InputDoc {
    name: String,
    /// The name as the source file spelt it, when that is no identifier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    original: Option<String>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    description: String,
    #[serde(default = "yes")]
    enabled: bool,
    range: [Num; 2],
    #[serde(default)]
    lock_range: bool,
    terms: Vec<TermDoc>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputDoc {
    name: String,
    /// The name as the source file spelt it, when that is no identifier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    original: Option<String>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    description: String,
    #[serde(default = "yes")]
    enabled: bool,
    range: [Num; 2],
    #[serde(default)]
    lock_range: bool,
    aggregation: Option<String>,
    defuzzifier: Option<String>,
    /// `"nan"`, a number, `"hold-previous"` (then `default` is the value until one was
    /// computed) or `"mid-range"`.
    no_rule_fired: Num,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    default: Option<Num>,
    terms: Vec<TermDoc>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BlockDoc {
    #[serde(default)]
    name: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    description: String,
    #[serde(default = "yes")]
    enabled: bool,
    conjunction: Option<String>,
    disjunction: Option<String>,
    implication: Option<String>,
    #[serde(default = "general")]
    activation: String,
    rules: Vec<String>,
}

fn general() -> String {
    "General".into()
}

/// Parses a native KB.
pub fn parse(text: &str) -> Result<KbDocument, FormatError> {
    // Check the header first, so that a file of another version fails with that message
    // rather than with whatever field changed.
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| FormatError::at(e.line(), FormatProblem::Json(e.into())))?;
    check_header(&value, FORMAT, u64::from(VERSION)).map_err(FormatError::whole)?;
    let doc: Doc = serde_json::from_str(text).map_err(|e| FormatError::at(e.line(), FormatProblem::Shape(e.into())))?;
    from_doc(doc).map_err(FormatError::whole)
}

/// Checks a versioned document's `format` tag and `version` (the one this qfi reads).
pub fn check_header(value: &serde_json::Value, format: &'static str, reads: u64) -> Result<(), FormatProblem> {
    match value.get("format").and_then(|f| f.as_str()) {
        Some(f) if f == format => {}
        Some(found) => return Err(FormatProblem::WrongFormat { expected: format, found: found.to_string() }),
        None => return Err(FormatProblem::NoFormat { expected: format }),
    }
    match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v == reads => Ok(()),
        Some(found) => Err(FormatProblem::WrongVersion { reads, found }),
        None => Err(FormatProblem::NoVersion { reads }),
    }
}

fn norm<T: std::str::FromStr<Err = SyntaxError>>(s: &Option<String>, field: &str) -> Result<Option<T>, SyntaxError> {
    match s.as_deref() {
        None | Some("none") => Ok(None),
        Some(v) => v.parse().map(Some).map_err(|e: SyntaxError| e.at(field)),
    }
}

fn terms_from(docs: Vec<TermDoc>, field: &str) -> Result<Vec<Term>, SyntaxError> {
    docs.into_iter()
        .enumerate()
        .map(|(k, t)| {
            let f = format!("{field}.terms[{k}]");
            let kind: ShapeKind =
                t.shape.parse().map_err(|e: TermError| SyntaxError::from(e).at(format!("{f}.shape")))?;
            if kind == ShapeKind::Function {
                let formula = t.formula.as_deref().ok_or_else(|| {
                    SyntaxError::Malformed("a Function term needs a formula").at(format!("{f}.formula"))
                })?;
                let mut term =
                    Term::function(t.name, formula).map_err(|e| SyntaxError::from(e).at(format!("{f}.formula")))?;
                term.original = t.original;
                return Ok(term);
            }
            let mut params = t.params.iter().map(|p| p.get(&format!("{f}.params"))).collect::<Result<Vec<_>, _>>()?;
            // In this format the height has its own field, so an odd count is a lost value.
            if kind == ShapeKind::Discrete && params.len() % 2 == 1 {
                return Err(SyntaxError::from(TermError::DiscreteOdd(params.len())).at(format!("{f}.params")));
            }
            if let Some(h) = &t.height {
                params.push(h.get(&format!("{f}.height"))?);
            }
            let mut term = Term::from_params(t.name, kind, &params).map_err(|e| SyntaxError::from(e).at(f))?;
            term.original = t.original;
            Ok(term)
        })
        .collect()
}

fn from_doc(doc: Doc) -> Result<KbDocument, SyntaxError> {
    let e = doc.engine;
    let semantics = match e.semantics.as_deref() {
        None => Semantics::default(),
        Some(s) => s.parse::<Semantics>().map_err(|err| err.at("engine.semantics"))?,
    };
    let mut engine = Engine { name: e.name, description: e.description, semantics, ..Engine::default() };
    for (i, v) in e.inputs.into_iter().enumerate() {
        let f = format!("engine.inputs[{i}]");
        let mut var =
            InputVariable::new(v.name, v.range[0].get(&format!("{f}.range"))?, v.range[1].get(&format!("{f}.range"))?);
        var.original = v.original;
        var.description = v.description;
        var.enabled = v.enabled;
        var.lock_range = v.lock_range;
        var.terms = terms_from(v.terms, &f)?;
        engine.inputs.push(var);
    }
    for (i, v) in e.outputs.into_iter().enumerate() {
        let f = format!("engine.outputs[{i}]");
        let mut var =
            OutputVariable::new(v.name, v.range[0].get(&format!("{f}.range"))?, v.range[1].get(&format!("{f}.range"))?);
        var.original = v.original;
        var.description = v.description;
        var.enabled = v.enabled;
        var.lock_range = v.lock_range;
        var.aggregation = norm::<SNorm>(&v.aggregation, &format!("{f}.aggregation"))?;
        var.defuzzifier = match v.defuzzifier.as_deref() {
            None | Some("none") => None,
            Some(d) => Some(d.parse::<Defuzzifier>().map_err(|e| e.at(format!("{f}.defuzzifier")))?),
        };
        let fallback = match &v.default {
            Some(n) => n.get(&format!("{f}.default"))?,
            None => f64::NAN,
        };
        var.no_rule_fired = match &v.no_rule_fired {
            Num::S(s) if s == "hold-previous" => NoRuleFired::HoldPrevious(fallback),
            Num::S(s) if s == "mid-range" => NoRuleFired::MidRange,
            n => NoRuleFired::Value(n.get(&format!("{f}.no_rule_fired")).map_err(|_| {
                SyntaxError::Missing("a number, \"nan\", \"hold-previous\" or \"mid-range\"".into())
                    .at(format!("{f}.no_rule_fired"))
            })?),
        };
        var.terms = terms_from(v.terms, &f)?;
        engine.outputs.push(var);
    }
    for (b, blk) in e.blocks.into_iter().enumerate() {
        let f = format!("engine.blocks[{b}]");
        let mut rb = RuleBlock {
            name: blk.name,
            description: blk.description,
            enabled: blk.enabled,
            conjunction: norm::<TNorm>(&blk.conjunction, &format!("{f}.conjunction"))?,
            disjunction: norm::<SNorm>(&blk.disjunction, &format!("{f}.disjunction"))?,
            implication: norm::<TNorm>(&blk.implication, &format!("{f}.implication"))?,
            activation: blk.activation.parse::<Activation>().map_err(|e| e.at(format!("{f}.activation")))?,
            rules: Vec::new(),
        };
        for (r, text) in blk.rules.iter().enumerate() {
            rb.rules.push(Rule::parse(text, &engine.names()).map_err(|e| e.at(format!("{f}.rules[{r}]")))?);
        }
        engine.blocks.push(rb);
    }
    Ok(KbDocument { provenance: doc.provenance, engine, pid: doc.pid })
}

fn terms_doc(terms: &[Term]) -> Vec<TermDoc> {
    terms
        .iter()
        .map(|t| {
            let mut params = t.params();
            let has_height = match t.kind().arity() {
                Some(n) => params.len() > n,
                None => t.kind() == ShapeKind::Discrete && params.len() % 2 == 1,
            };
            let height = if has_height { params.pop().map(Num::of) } else { None };
            TermDoc {
                name: t.name.clone(),
                original: t.original.clone(),
                shape: t.kind().to_string(),
                params: params.into_iter().map(Num::of).collect(),
                formula: t.formula().map(|f| f.to_string()),
                height,
            }
        })
        .collect()
}

/// Writes a native KB (pretty-printed JSON).
pub fn to_string(doc: &KbDocument) -> String {
    let e = &doc.engine;
    let names = e.names();
    let engine = EngineDoc {
        name: e.name.clone(),
        description: e.description.clone(),
        semantics: (e.semantics != Semantics::default()).then(|| e.semantics.name().to_string()),
        inputs: e
            .inputs
            .iter()
            .map(|v| InputDoc {
                name: v.name.clone(),
                original: v.original.clone(),
                description: v.description.clone(),
                enabled: v.enabled,
                range: [Num::of(v.min), Num::of(v.max)],
                lock_range: v.lock_range,
                terms: terms_doc(&v.terms),
            })
            .collect(),
        outputs: e
            .outputs
            .iter()
            .map(|v| {
                let (no_rule_fired, default) = match v.no_rule_fired {
                    NoRuleFired::Value(x) => (Num::of(x), None),
                    NoRuleFired::HoldPrevious(x) => (Num::S("hold-previous".into()), Some(Num::of(x))),
                    NoRuleFired::MidRange => (Num::S("mid-range".into()), None),
                };
                OutputDoc {
                    name: v.name.clone(),
                    original: v.original.clone(),
                    description: v.description.clone(),
                    enabled: v.enabled,
                    range: [Num::of(v.min), Num::of(v.max)],
                    lock_range: v.lock_range,
                    aggregation: v.aggregation.map(|s| s.to_string()),
                    defuzzifier: v.defuzzifier.map(|d| d.to_string()),
                    no_rule_fired,
                    default,
                    terms: terms_doc(&v.terms),
                }
            })
            .collect(),
        blocks: e
            .blocks
            .iter()
            .map(|b| BlockDoc {
                name: b.name.clone(),
                description: b.description.clone(),
                enabled: b.enabled,
                conjunction: b.conjunction.map(|t| t.to_string()),
                disjunction: b.disjunction.map(|s| s.to_string()),
                implication: b.implication.map(|t| t.to_string()),
                activation: b.activation.to_string(),
                rules: b.rules.iter().map(|r| r.to_text(&names)).collect(),
            })
            .collect(),
    };
    let d = Doc { format: FORMAT.into(), version: VERSION, pid: doc.pid, provenance: doc.provenance.clone(), engine };
    let mut s = serde_json::to_string_pretty(&d).unwrap_or_default();
    s.push('\n');
    s
}
