//! A plant defined in a file (`qfi-plant`, version 1): parameters, states, the control input
//! and its limit, the disturbance, definitions, derivatives, the regulated output and its
//! set-point, the failure condition and the entropy production, as data. The expressions are
//! the engine's formula grammar plus `sign` ([`super::expr`]), compiled once into one register
//! program ([`super::tape`]); a [`FilePlant`] evaluates it for one run's parameters.
//!
//! ```json
//! {"format": "qfi-plant", "version": 1, "name": "pendulum",
//!  "parameters": {"m": {"value": 1, "unit": "kg", "min": 0}, "l": 0.5, "g": 9.81, "u_max": 20},
//!  "states": {"theta": {"initial": 0.1, "unit": "rad"}, "omega": 0},
//!  "input": {"name": "u", "limit": "u_max", "unit": "N·m"},
//!  "disturbance": {"name": "w", "unit": "N·m"},
//!  "define": {"inertia": "m*l*l"},
//!  "derivatives": {"theta": "omega", "omega": "(m*g*l*sin(theta) + u + w)/inertia"},
//!  "output": {"signal": "theta", "set_point": 0, "unit": "rad", "settle_band": 0.01},
//!  "failure": "gt(abs(theta), 1)",
//!  "entropy": {"friction": "0"},
//!  "situations": [ … ]}
//! ```
//!
//! Reading reports every problem of the file at once, each with its line and the path of the
//! value ([`json::Problems`]). The situations are read by the loop that runs them
//! ([`crate::sim::file_plant`]), which knows their fields.

pub mod fmu;
pub mod json;

use std::cell::RefCell;
use std::path::Path;

use json::{Document, Json, Problem, Problems, Reader};

use super::Plant;
use super::expr::ExprError;
use super::native::{Inputs, Native, Shape};
use super::tape::{Builder, NodeId, Program};
use std::sync::{Arc, OnceLock};

/// The format tag of a plant file.
pub const FORMAT: &str = "qfi-plant";
/// The version this build reads.
pub const VERSION: u32 = 1;

/// Most states, parameters, definitions or entropy terms a plant file declares.
pub const MAX_SYMBOLS: usize = 10_000;

/// Most operations (nodes of the compiled graph, inputs and constants included) a model
/// makes: a hundred times a large model's, and what every check of every situation evaluates
/// in well under a second.
pub const MAX_OPERATIONS: usize = 100_000;

/// Most situations a plant file declares.
pub const MAX_SITUATIONS: usize = 1000;

/// Most problems one reading reports (the rest would repeat them).
pub const MAX_PROBLEMS: usize = 100;

/// A parameter: a number fixed within a run, which a situation may set (`plant.NAME=`).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub description: String,
    /// The range a situation's value must lie in (inclusive), when declared.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// A state with its initial value (a situation may set it: `init.NAME=`).
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub name: String,
    pub initial: f64,
    pub unit: String,
    pub description: String,
}

/// A named signal: the control input, the disturbance.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    pub name: String,
    pub unit: String,
}

/// A named expression.
#[derive(Debug, Clone, PartialEq)]
pub struct Definition {
    pub name: String,
    pub text: String,
    pub unit: String,
    pub description: String,
}

/// The regulated output.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Its expression (over time, states, parameters and definitions).
    pub signal: String,
    /// The set-point's expression (over time and parameters).
    pub set_point: String,
    pub unit: String,
    /// A run has settled when |output − set-point| stays within this over its last 20 %.
    pub settle_band: Option<f64>,
}

/// The registers of the compiled program's inputs and roots.
#[derive(Debug, Clone)]
struct Layout {
    t: NodeId,
    states: Vec<NodeId>,
    u: NodeId,
    d: Option<NodeId>,
    params: Vec<NodeId>,
    derivatives: Vec<NodeId>,
    entropy: Vec<NodeId>,
    output: NodeId,
    set_point: NodeId,
    failure: Option<NodeId>,
    limit: NodeId,
    defines: Vec<NodeId>,
}

/// The per-call programs.
const DERIVATIVE: usize = 0;
const OBSERVE: usize = 1;
const EVERYTHING: usize = 2;

/// A plant read from a file, compiled.
#[derive(Clone)]
pub struct PlantModel {
    pub name: String,
    pub description: String,
    /// The file it was read from, as given.
    pub file: String,
    pub parameters: Vec<Parameter>,
    pub states: Vec<State>,
    pub input: Signal,
    /// The input limit's expression (over parameters): |u| ≤ limit.
    pub limit: String,
    pub disturbance: Option<Signal>,
    pub definitions: Vec<Definition>,
    /// Per state, its derivative's expression.
    pub derivatives: Vec<String>,
    pub output: Output,
    pub failure: Option<String>,
    /// Entropy-production rates by name (integrated along the states; their sum at the run's
    /// end is the plant's entropy production).
    pub entropy: Vec<(String, String)>,
    /// The file's situations, as read (the loop reads their fields), with their paths.
    pub situations: Vec<(Json, String)>,
    /// The document, for the places of the situations' problems.
    document: Document,
    program: Program,
    layout: Layout,
    /// The native form, built on the first run (shared by the model's clones).
    native: Arc<OnceLock<Result<Native, String>>>,
    /// The FMU whose equations these are, when the file names one (`fmu`).
    pub fmu: Option<Arc<fmu::FmuSource>>,
}

impl std::fmt::Debug for PlantModel {
    /// What the file declares (not the compiled program, whose functions are addresses): the
    /// same model gives the same text in every process, as a sharded run's fingerprint needs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlantModel")
            .field("name", &self.name)
            .field("parameters", &self.parameters)
            .field("states", &self.states)
            .field("input", &self.input)
            .field("limit", &self.limit)
            .field("disturbance", &self.disturbance)
            .field("definitions", &self.definitions)
            .field("derivatives", &self.derivatives)
            .field("output", &self.output)
            .field("failure", &self.failure)
            .field("entropy", &self.entropy)
            .field("fmu", &self.fmu.as_ref().map(|f| (&f.fmu.digest, f.fmu.kind, f.step)))
            .finish()
    }
}

/// The classes of varying input (a bit each).
const TIME: u32 = 1;
const STATE: u32 = 2;
const INPUT: u32 = 4;
const DISTURBANCE: u32 = 8;

/// Names no declaration may take: time, the grammar's constants and words, its functions.
pub(crate) fn reserved(name: &str) -> Option<&'static str> {
    if matches!(name, "t" | "pi" | "e") {
        return Some("is reserved (time, or one of the constants pi and e)");
    }
    if matches!(name, "and" | "or") {
        return Some("is an operator of the grammar");
    }
    let functions = crate::fuzzy::function::FUNCTIONS.iter().chain(super::expr::MODEL_FUNCTIONS);
    functions.clone().any(|(f, _)| *f == name).then_some("is a function of the grammar")
}

fn is_identifier(name: &str) -> bool {
    let mut c = name.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

/// Edit distance, for "did you mean".
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for j in 0..b.len() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != b[j])).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// What a declared name is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Parameter,
    State,
    Input,
    Disturbance,
    Definition,
}

impl Kind {
    fn as_str(self) -> &'static str {
        match self {
            Kind::Parameter => "a parameter",
            Kind::State => "a state",
            Kind::Input => "the control input",
            Kind::Disturbance => "the disturbance",
            Kind::Definition => "a definition",
        }
    }
}

/// A declared name: its kind, its index among its kind, and where.
#[derive(Debug, Clone)]
struct Declared {
    name: String,
    kind: Kind,
    index: usize,
    path: String,
}

impl PlantModel {
    /// Reads and compiles a plant file (`path` as given names it in messages).
    pub fn read(path: &Path) -> Result<PlantModel, Problems> {
        let file = path.display().to_string();
        let whole = |message: String| Problems {
            file: file.clone(),
            list: vec![Problem { line: None, path: String::new(), message }],
        };
        let text = crate::fuzzy::format::read_text(path).map_err(|e| {
            // The format error names the file itself.
            let message = e.to_string();
            let message = message.strip_prefix(&format!("{file}: ")).unwrap_or(&message).to_string();
            whole(message)
        })?;
        PlantModel::from_text(&text, &file)
    }

    /// Reads and compiles the text of a plant file named `file`.
    pub fn from_text(text: &str, file: &str) -> Result<PlantModel, Problems> {
        PlantModel::from_text_of(text, file, None)
    }

    /// Reads and compiles `text`, the mapping an FMU carries (`resources/qfi-plant.json`) or
    /// one made for it, whose `fmu` is `fmu` itself.
    pub fn for_fmu(text: &str, file: &str, fmu: &fmu::Embedded) -> Result<PlantModel, Problems> {
        PlantModel::from_text_of(text, file, Some(fmu))
    }

    fn from_text_of(text: &str, file: &str, embedded: Option<&fmu::Embedded>) -> Result<PlantModel, Problems> {
        let doc = Document::parse(text).map_err(|e| Problems {
            file: file.to_string(),
            list: vec![Problem {
                line: Some(e.line),
                path: String::new(),
                message: format!("not JSON: {}", e.message),
            }],
        })?;
        let mut r = Reader::new(&doc);
        let model = read_model(&mut r, file, embedded);
        let mut problems = std::mem::take(&mut r.problems);
        // In the file's order (a problem without a line last).
        problems.sort_by_key(|p| p.line.unwrap_or(usize::MAX));
        match model {
            Some(m) if problems.is_empty() => Ok(m),
            _ => Err(Problems { file: file.to_string(), list: problems }),
        }
    }

    /// The document the model was read from (for the places of its situations' problems).
    pub fn document(&self) -> &Document {
        &self.document
    }

    /// The parameters' default values, in order.
    pub fn defaults(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.value).collect()
    }

    /// The states' initial values, in order.
    pub fn initial(&self) -> Vec<f64> {
        self.states.iter().map(|s| s.initial).collect()
    }

    /// The index of parameter `name`.
    pub fn parameter(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// The index of state `name`.
    pub fn state(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// The plant for one run with these parameter values (in order): native code when the
    /// host can compile it ([`PlantModel::native`]), else the interpreter; the same bits.
    pub fn plant(&self, params: &[f64]) -> FilePlant<'_> {
        let native = self.native().ok();
        FilePlant { native, ..self.interpreted(params) }
    }

    /// The varying inputs as the native code reads them, and per program the lengths of `x`,
    /// `u` and `out`.
    fn native_signature(&self) -> (Inputs, [Shape; 2]) {
        let l = &self.layout;
        let mut inputs = vec![(l.t, "t".to_string()), (l.u, "u[0]".to_string())];
        inputs.extend(l.states.iter().enumerate().map(|(i, &n)| (n, format!("x[{i}]"))));
        inputs.extend(l.d.map(|d| (d, "u[1]".to_string())));
        let (nx, nu) = (l.states.len(), 1 + usize::from(l.d.is_some()));
        let observed = 2 + usize::from(l.failure.is_some());
        (inputs, [(nx, nu, l.derivatives.len() + l.entropy.len()), (nx, 0, observed)])
    }

    /// The plant for one run evaluated by the interpreter.
    pub fn interpreted(&self, params: &[f64]) -> FilePlant<'_> {
        let mut regs = self.program.registers();
        for (&slot, &v) in self.layout.params.iter().zip(params) {
            regs[slot as usize] = v;
        }
        self.program.prepare(&mut regs);
        FilePlant {
            model: self,
            scratch: RefCell::new(regs.clone()),
            regs,
            native: None,
            params: if self.fmu.is_some() { params.to_vec() } else { Vec::new() },
            fmu: RefCell::new(FmuRun::NotYet),
            entropy_rates: RefCell::new(if self.fmu.is_some() {
                vec![0.0; 2 * self.entropy.len()]
            } else {
                Vec::new()
            }),
        }
    }

    /// The native form of the model's programs, compiled on first use ([`super::native`]),
    /// or why there is none (no C compiler, `QFI_NATIVE=0`).
    pub fn native(&self) -> Result<&Native, &str> {
        self.native
            .get_or_init(|| {
                let (inputs, shapes) = self.native_signature();
                Native::build(&self.program, &[DERIVATIVE, OBSERVE], &inputs, &shapes)
            })
            .as_ref()
            .map_err(String::as_str)
    }

    /// Instructions one derivative evaluation runs, and those run once per run.
    pub fn cost(&self) -> (usize, usize) {
        (self.program.len(DERIVATIVE), self.program.prepared())
    }

    /// What is not finite (or out of range) at `init` with `params`, `u = 0`, no disturbance,
    /// `t = 0`: one message per expression, in the file's order, each naming its path.
    pub fn problems_at(&self, params: &[f64], init: &[f64]) -> Vec<(String, String)> {
        let plant = self.interpreted(params);
        let mut r = plant.scratch.borrow_mut();
        r[self.layout.t as usize] = 0.0;
        for (&slot, &v) in self.layout.states.iter().zip(init) {
            r[slot as usize] = v;
        }
        r[self.layout.u as usize] = 0.0;
        if let Some(d) = self.layout.d {
            r[d as usize] = 0.0;
        }
        self.program.run(EVERYTHING, &mut r);
        let mut out = Vec::new();
        let mut check = |path: String, slot: NodeId| {
            let v = r[slot as usize];
            if !v.is_finite() {
                out.push((
                    path,
                    format!("is {v} at the initial state (parameters as given, u = 0, no disturbance, t = 0)"),
                ));
            }
        };
        for (d, &slot) in self.definitions.iter().zip(&self.layout.defines) {
            check(format!("define.{}", d.name), slot);
        }
        for (s, &slot) in self.states.iter().zip(&self.layout.derivatives) {
            check(format!("derivatives.{}", s.name), slot);
        }
        for ((name, _), &slot) in self.entropy.iter().zip(&self.layout.entropy) {
            check(format!("entropy.{name}"), slot);
        }
        check("output.signal".into(), self.layout.output);
        check("output.set_point".into(), self.layout.set_point);
        if let Some(f) = self.layout.failure {
            check("failure".into(), f);
        }
        let limit = r[self.layout.limit as usize];
        if !(limit.is_finite() && limit > 0.0) {
            out.push(("input.limit".into(), format!("expected a positive limit, found {limit}")));
        }
        drop(r);
        if let Some(src) = &self.fmu
            && let Err(e) = fmu::probe(src, params, init, &self.initial(), self.disturbance.is_some())
        {
            out.push(("fmu".into(), format!("{}: {e}", src.fmu.file)));
        }
        out
    }
}

/// Reads the whole model; `None` when a problem stops the compilation (the problems are in
/// `r`).
fn read_model(r: &mut Reader<'_>, file: &str, embedded: Option<&fmu::Embedded>) -> Option<PlantModel> {
    const FIELDS: [&str; 15] = [
        "format",
        "version",
        "name",
        "description",
        "parameters",
        "states",
        "input",
        "disturbance",
        "define",
        "derivatives",
        "output",
        "failure",
        "entropy",
        "situations",
        "fmu",
    ];
    let doc = r.doc;
    let f = r.fields(&doc.root, "", &FIELDS);
    if !f.is_object() {
        return None;
    }
    match f.get("format") {
        Some(Json::Str(s)) if s == FORMAT => {}
        Some(other) => r.problem("format", format!("expected \"{FORMAT}\", found {}", show(other))),
        None => r.problem(
            "",
            format!("no `format` (a plant file begins {{\"format\": \"{FORMAT}\", \"version\": {VERSION}, …}})"),
        ),
    }
    match f.get("version") {
        Some(Json::Num(v)) if *v == f64::from(VERSION) => {}
        Some(other) => r.problem("version", format!("expected {VERSION}, found {}", show(other))),
        None => r.problem("", "no `version` (expected 1)"),
    }
    let name = match f.get("name") {
        Some(j) => r.string(j, "name").unwrap_or_default(),
        None => {
            r.problem("", "no `name`");
            String::new()
        }
    };
    let description = f.get("description").and_then(|j| r.string(j, "description")).unwrap_or_default();
    let plan = match (f.get("fmu"), embedded) {
        (Some(j), _) => {
            let plan = fmu::read_block(r, j, file, embedded);
            // Nothing else compiles without the FMU's declarations.
            plan.as_ref()?;
            plan
        }
        (None, Some(_)) => {
            r.problem("", "no `fmu` (the mapping of an FMU: \"fmu\": {})");
            return None;
        }
        (None, None) => None,
    };
    let mut declared: Vec<Declared> = Vec::new();
    // Each name's place in `declared`: a lookup per name a file mentions, not a search.
    let mut index: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let mut declare = |r: &mut Reader<'_>, name: &str, kind: Kind, position: usize, path: &str, occurrence: usize| {
        if !is_identifier(name) {
            r.problem_at(
                path,
                occurrence,
                format!("`{name}` is not a name (expected letters, digits and _, not starting with a digit)"),
            );
        } else if let Some(why) = reserved(name) {
            r.problem_at(path, occurrence, format!("`{name}` {why}"));
        }
        if let Some(first) = index.get(name).map(|&i| &declared[i]) {
            let at = r.line(&first.path).map_or(String::new(), |l| format!(" at line {l}"));
            r.problem_at(
                path,
                occurrence,
                format!("`{name}` is declared twice (first as {}{at})", first.kind.as_str()),
            );
        } else {
            index.insert(name.to_string(), declared.len());
            declared.push(Declared { name: name.to_string(), kind, index: position, path: path.to_string() });
        }
    };

    // Parameters.
    let mut parameters = Vec::new();
    if let Some(j) = f.get("parameters") {
        for (k, v, path, occurrence) in r.members(j, "parameters") {
            let p = match v {
                Json::Num(x) => Some(Parameter {
                    name: k.to_string(),
                    value: *x,
                    unit: String::new(),
                    description: String::new(),
                    min: None,
                    max: None,
                }),
                _ => {
                    let g = r.fields(v, &path, &["value", "unit", "description", "min", "max"]);
                    let value = match g.get("value") {
                        Some(x) => r.number(x, &g.path("value")),
                        None => {
                            if g.is_object() {
                                r.problem_at(&path, occurrence, "no `value`");
                            }
                            None
                        }
                    };
                    let text = |r: &mut Reader<'_>, key: &str| {
                        g.get(key).and_then(|x| r.string(x, &g.path(key))).unwrap_or_default()
                    };
                    let (unit, description) = (text(r, "unit"), text(r, "description"));
                    let min = g.get("min").and_then(|x| r.number(x, &g.path("min")));
                    let max = g.get("max").and_then(|x| r.number(x, &g.path("max")));
                    value.map(|value| Parameter { name: k.to_string(), value, unit, description, min, max })
                }
            };
            if let Some(p) = p {
                if let Some(why) = range_problem(&p, p.value) {
                    r.problem_at(&path, occurrence, why);
                }
                declare(r, k, Kind::Parameter, parameters.len(), &path, occurrence);
                parameters.push(p);
            }
        }
    }

    // The FMU's parameters: its own, or a file's of the same name (whose value and range it
    // keeps).
    let mut parameter_vr: Vec<Option<u32>> = vec![None; parameters.len()];
    if let Some(plan) = &plan {
        for (p, vr) in &plan.parameters {
            match parameters.iter().position(|q: &Parameter| q.name == p.name) {
                Some(i) => parameter_vr[i] = Some(*vr),
                None => {
                    declare(r, &p.name, Kind::Parameter, parameters.len(), "fmu", 0);
                    parameters.push(p.clone());
                    parameter_vr.push(Some(*vr));
                }
            }
        }
    }

    // States.
    let mut states = Vec::new();
    if let Some(plan) = &plan {
        if f.get("states").is_some() {
            r.problem("states", "the states are the FMU's: a plant file of an FMU declares none");
        }
        for (st, _) in &plan.states {
            declare(r, &st.name, Kind::State, states.len(), "fmu", 0);
            states.push(st.clone());
        }
    }
    match f.get("states") {
        _ if plan.is_some() => {}
        Some(j) => {
            for (k, v, path, occurrence) in r.members(j, "states") {
                let s = match v {
                    Json::Num(x) => {
                        Some(State { name: k.into(), initial: *x, unit: String::new(), description: String::new() })
                    }
                    _ => {
                        let g = r.fields(v, &path, &["initial", "unit", "description"]);
                        let initial = match g.get("initial") {
                            Some(x) => r.number(x, &g.path("initial")),
                            None => {
                                if g.is_object() {
                                    r.problem_at(&path, occurrence, "no `initial`");
                                }
                                None
                            }
                        };
                        let text = |r: &mut Reader<'_>, key: &str| {
                            g.get(key).and_then(|x| r.string(x, &g.path(key))).unwrap_or_default()
                        };
                        let (unit, description) = (text(r, "unit"), text(r, "description"));
                        initial.map(|initial| State { name: k.into(), initial, unit, description })
                    }
                };
                if let Some(s) = s {
                    declare(r, k, Kind::State, states.len(), &path, occurrence);
                    states.push(s);
                }
            }
            if states.is_empty() && matches!(j, Json::Obj(_)) {
                r.problem("states", "no state declared");
            }
        }
        None => r.problem("", "no `states`"),
    }

    // The input and the disturbance.
    let signal = |r: &mut Reader<'_>, j: &Json, path: &str, extra: &[&str]| -> (Option<Signal>, Option<Json>) {
        let mut known = vec!["name", "unit"];
        known.extend_from_slice(extra);
        let g = r.fields(j, path, &known);
        let name = match g.get("name") {
            Some(x) => r.string(x, &g.path("name")),
            None => {
                if g.is_object() {
                    r.problem(path, "no `name`");
                }
                None
            }
        };
        let unit = g.get("unit").and_then(|x| r.string(x, &g.path("unit"))).unwrap_or_default();
        let more = extra.first().and_then(|e| g.get(e)).cloned();
        (name.map(|name| Signal { name, unit }), more)
    };
    let (input, limit) = match f.get("input") {
        Some(j) => {
            let (s, limit) = signal(r, j, "input", &["limit"]);
            if let Some(s) = &s {
                declare(r, &s.name.clone(), Kind::Input, 0, "input.name", 0);
            }
            let limit = match limit {
                Some(Json::Num(v)) => Some(number_text(v)),
                Some(Json::Str(t)) => Some(t),
                Some(other) => {
                    r.problem("input.limit", format!("expected a number or an expression, found {}", other.kind()));
                    None
                }
                None => {
                    if s.is_some() {
                        r.problem("input", "no `limit` (|u| ≤ limit: a number or an expression over the parameters)");
                    }
                    None
                }
            };
            (s, limit)
        }
        None => {
            r.problem("", "no `input`");
            (None, None)
        }
    };
    let disturbance = f.get("disturbance").and_then(|j| {
        let (s, _) = signal(r, j, "disturbance", &[]);
        if let Some(s) = &s {
            declare(r, &s.name.clone(), Kind::Disturbance, 0, "disturbance.name", 0);
        }
        s
    });

    // Definitions (their names are declared before anything is compiled).
    let mut definitions = Vec::new();
    if let Some(j) = f.get("define") {
        for (k, v, path, occurrence) in r.members(j, "define") {
            let d = match v {
                Json::Str(t) => Some(Definition {
                    name: k.into(),
                    text: t.clone(),
                    unit: String::new(),
                    description: String::new(),
                }),
                _ => {
                    let g = r.fields(v, &path, &["value", "unit", "description"]);
                    let text = |r: &mut Reader<'_>, key: &str| g.get(key).and_then(|x| r.string(x, &g.path(key)));
                    let value = text(r, "value");
                    if value.is_none() && g.is_object() && g.get("value").is_none() {
                        r.problem_at(&path, occurrence, "no `value` (the definition's expression)");
                    }
                    let (unit, description) =
                        (text(r, "unit").unwrap_or_default(), text(r, "description").unwrap_or_default());
                    value.map(|text| Definition { name: k.into(), text, unit, description })
                }
            };
            if let Some(d) = d {
                declare(r, k, Kind::Definition, definitions.len(), &path, occurrence);
                definitions.push(d);
            }
        }
    }

    // Derivatives, by state.
    let mut derivatives: Vec<Option<(String, String)>> = vec![None; states.len()];
    if plan.is_some() && f.get("derivatives").is_some() {
        r.problem("derivatives", "the derivatives are the FMU's: a plant file of an FMU gives none");
    }
    match f.get("derivatives") {
        _ if plan.is_some() => {}
        Some(j) => {
            for (k, v, path, occurrence) in r.members(j, "derivatives") {
                let Some(text) = r.string(v, &path) else { continue };
                match index.get(k).map(|&i| &declared[i]) {
                    Some(d) if d.kind == Kind::State => {
                        if derivatives[d.index].is_some() {
                            r.problem_at(&path, occurrence, format!("a second derivative for state `{k}`"));
                        } else {
                            derivatives[d.index] = Some((text, path));
                        }
                    }
                    Some(d) => r.problem_at(&path, occurrence, format!("`{k}` is {}, not a state", d.kind.as_str())),
                    None => {
                        r.problem_at(&path, occurrence, format!("a derivative for `{k}`, which is no declared state"))
                    }
                }
            }
            for (s, d) in states.iter().zip(&derivatives) {
                if d.is_none() {
                    r.problem("derivatives", format!("no derivative for state `{}`", s.name));
                }
            }
        }
        None => r.problem("", "no `derivatives`"),
    }

    // The output.
    let output = match f.get("output") {
        Some(j) => {
            let g = r.fields(j, "output", &["signal", "set_point", "unit", "settle_band"]);
            let signal = match g.get("signal") {
                Some(x) => r.string(x, "output.signal"),
                None => {
                    if g.is_object() {
                        r.problem("output", "no `signal` (the regulated output's expression)");
                    }
                    None
                }
            };
            let set_point = match g.get("set_point") {
                None => "0".to_string(),
                Some(Json::Num(v)) => number_text(*v),
                Some(Json::Str(t)) => t.clone(),
                Some(other) => {
                    r.problem(
                        "output.set_point",
                        format!("expected a number or an expression, found {}", other.kind()),
                    );
                    "0".to_string()
                }
            };
            let unit = g.get("unit").and_then(|x| r.string(x, "output.unit")).unwrap_or_default();
            let settle_band = g.get("settle_band").and_then(|x| r.number(x, "output.settle_band"));
            if let Some(b) = settle_band
                && b <= 0.0
            {
                r.problem("output.settle_band", format!("expected a positive number, found {b}"));
            }
            signal.map(|signal| Output { signal, set_point, unit, settle_band })
        }
        None => {
            r.problem("", "no `output` (the regulated signal and its set-point)");
            None
        }
    };
    let failure = f.get("failure").and_then(|j| r.string(j, "failure"));
    let mut entropy = Vec::new();
    if let Some(j) = f.get("entropy") {
        for (k, v, path, occurrence) in r.members(j, "entropy") {
            if entropy.iter().any(|(n, _): &(String, String)| n == k) {
                r.problem_at(&path, occurrence, format!("`{k}` is given twice"));
            } else if let Some(t) = r.string(v, &path) {
                entropy.push((k.to_string(), t));
            }
        }
    }
    let mut situations = Vec::new();
    match f.get("situations") {
        Some(Json::Arr(list)) if list.len() > MAX_SITUATIONS => {
            r.problem("situations", format!("{} situations, over the limit of {MAX_SITUATIONS}", list.len()))
        }
        Some(Json::Arr(list)) if !list.is_empty() => {
            for (i, s) in list.iter().enumerate() {
                situations.push((s.clone(), format!("situations[{}]", i + 1)));
            }
        }
        Some(Json::Arr(_)) => r.problem("situations", "no situation (expected at least one)"),
        Some(other) => r.problem("situations", format!("expected a list of situations, found {}", other.kind())),
        None => r.problem("", "no `situations` (a list of at least one: its design and test situations)"),
    }
    for (what, n) in [
        ("parameters", parameters.len()),
        ("states", states.len()),
        ("definitions", definitions.len()),
        ("entropy terms", entropy.len()),
    ] {
        if n > MAX_SYMBOLS {
            r.problem("", format!("{n} {what}, over the limit of {MAX_SYMBOLS}"));
        }
    }
    // The expressions are compiled even when a declaration had a problem, so that theirs
    // are reported too; a model is made only of a file without any.
    // The FMU's side: its input, its disturbance, its states.
    let source = match &plan {
        None => None,
        Some(plan) => {
            let md = &plan.fmu.description;
            let real_input = |r: &mut Reader<'_>, name: &str, path: &str| -> Option<u32> {
                let found = md.variable(name).map(|i| &md.variables[i]);
                match found {
                    Some(v) if v.causality == crate::fmi::description::Causality::Input && v.is_real() => {
                        Some(v.value_reference)
                    }
                    Some(v) => {
                        r.problem(path, format!("the FMU's `{}` is not a real input", v.name));
                        None
                    }
                    None => {
                        let inputs: Vec<&str> = md
                            .variables
                            .iter()
                            .filter(|v| v.causality == crate::fmi::description::Causality::Input && v.is_real())
                            .map(|v| v.name.as_str())
                            .collect();
                        r.problem(
                            path,
                            format!("the FMU has no input `{name}` (its real inputs: {})", inputs.join(", ")),
                        );
                        None
                    }
                }
            };
            let input_vr = input.as_ref().and_then(|i| real_input(r, &i.name, "input.name"));
            let disturbance_vr = disturbance.as_ref().map(|d| real_input(r, &d.name, "disturbance.name"));
            let state_vr = match plan.fmu.kind {
                crate::fmi::import::Kind::CoSimulation => plan.states.iter().map(|(_, vr)| *vr).collect(),
                crate::fmi::import::Kind::ModelExchange => Vec::new(),
            };
            match (input_vr, disturbance_vr) {
                (Some(input_vr), None) => Some((input_vr, None, state_vr)),
                (Some(input_vr), Some(Some(d))) => Some((input_vr, Some(d), state_vr)),
                _ => None,
            }
        }
    };
    let (input, limit, output) = (input?, limit?, output?);
    if plan.is_some() && source.is_none() {
        return None;
    }
    let complete = plan.is_some() || derivatives.iter().all(Option::is_some);
    let derivatives: Vec<(String, String)> = derivatives.into_iter().flatten().collect();

    // Compile.
    let mut b = Builder::new();
    let t = b.input(TIME);
    let state_slots: Vec<NodeId> = states.iter().map(|_| b.input(STATE)).collect();
    let u = b.input(INPUT);
    let d = disturbance.as_ref().map(|_| b.input(DISTURBANCE));
    let param_slots: Vec<NodeId> = parameters.iter().map(|_| b.input(0)).collect();
    let mut define_slots: Vec<NodeId> = Vec::new();
    let lookup = |name: &str, defined: &[NodeId]| -> Option<NodeId> {
        if name == "t" {
            return Some(t);
        }
        let d_ = &declared[*index.get(name)?];
        match d_.kind {
            Kind::Parameter => Some(param_slots[d_.index]),
            Kind::State => Some(state_slots[d_.index]),
            Kind::Input => Some(u),
            Kind::Disturbance => d,
            Kind::Definition => defined.get(d_.index).copied(),
        }
    };
    let compile = |r: &mut Reader<'_>, b: &mut Builder, text: &str, path: &str, defined: &[NodeId]| -> NodeId {
        let expr = match super::expr::parse(text) {
            Ok(e) => e,
            Err(e) => {
                r.problem(path, ExprError::Syntax(e).to_string());
                return 0;
            }
        };
        let mut unknown = Vec::new();
        let n = b.expr(&expr, &|name| lookup(name, defined), &mut unknown);
        for name in unknown {
            if r.problems.len() >= MAX_PROBLEMS {
                break;
            }
            let later = index.get(&name).map(|&i| &declared[i]).filter(|x| x.kind == Kind::Definition);
            let message = match later {
                Some(x) => format!(
                    "`{name}` is defined below{} (a definition may use only those above it)",
                    r.line(&x.path).map_or(String::new(), |l| format!(" at line {l}"))
                ),
                None => {
                    let near = declared
                        .iter()
                        .map(|x| (distance(&name, &x.name), &x.name))
                        .filter(|(dist, _)| *dist <= 2)
                        .min();
                    let hint = near.map_or(String::new(), |(_, n)| format!(" (did you mean `{n}`?)"));
                    format!("{}{hint}", ExprError::Unknown(vec![name.clone()]))
                }
            };
            r.problem(path, message);
        }
        n
    };
    for def in &definitions {
        let n = compile(r, &mut b, &def.text, &format!("define.{}", def.name), &define_slots);
        define_slots.push(n);
        if b.len() > MAX_OPERATIONS || r.problems.len() >= MAX_PROBLEMS {
            break;
        }
    }
    if b.len() > MAX_OPERATIONS {
        r.problem("define", format!("the definitions make more than {MAX_OPERATIONS} operations, over the limit"));
        return None;
    }
    if r.problems.len() >= MAX_PROBLEMS {
        return None;
    }
    let all = &define_slots;
    let derivative_slots: Vec<NodeId> =
        derivatives.iter().map(|(text, path)| compile(r, &mut b, text, path, all)).collect();
    let entropy_slots: Vec<NodeId> =
        entropy.iter().map(|(name, text)| compile(r, &mut b, text, &format!("entropy.{name}"), all)).collect();
    let output_slot = compile(r, &mut b, &output.signal, "output.signal", all);
    let set_point_slot = compile(r, &mut b, &output.set_point, "output.set_point", all);
    let failure_slot = failure.as_ref().map(|text| compile(r, &mut b, text, "failure", all));
    let limit_slot = compile(r, &mut b, &limit, "input.limit", all);
    if b.len() > MAX_OPERATIONS {
        r.problem(
            "",
            format!("the model's expressions make {} operations, over the limit of {MAX_OPERATIONS}", b.len()),
        );
        return None;
    }
    // What each may read.
    let (input_name, d_name) = (input.name.clone(), disturbance.as_ref().map_or(String::new(), |s| s.name.clone()));
    let signals = |reads: u32| -> String {
        let mut v = Vec::new();
        if reads & INPUT != 0 {
            v.push(format!("the control input `{input_name}`"));
        }
        if reads & DISTURBANCE != 0 {
            v.push(format!("the disturbance `{d_name}`"));
        }
        v.join(" and ")
    };
    for (path, slot) in [("output.signal", output_slot)].into_iter().chain(failure_slot.map(|s| ("failure", s))) {
        let reads = b.reads(slot);
        if reads & (INPUT | DISTURBANCE) != 0 {
            r.problem(
                path,
                format!(
                    "reads {} (the output and the failure are measured before the controller acts)",
                    signals(reads)
                ),
            );
        }
    }
    if b.reads(set_point_slot) & !TIME != 0 {
        r.problem("output.set_point", "may read time and the parameters only");
    }
    if b.reads(limit_slot) != 0 {
        r.problem("input.limit", "may read the parameters only");
    }
    if !r.problems.is_empty() || !complete {
        return None;
    }
    let mut observe = vec![output_slot, set_point_slot];
    observe.extend(failure_slot);
    let mut derivative_roots = derivative_slots.clone();
    derivative_roots.extend(&entropy_slots);
    let mut everything = define_slots.clone();
    everything.extend(&derivative_roots);
    everything.extend(&observe);
    everything.push(limit_slot);
    let program = b.finish(&[&derivative_roots, &observe, &everything]);
    let layout = Layout {
        t,
        states: state_slots,
        u,
        d,
        params: param_slots,
        derivatives: derivative_slots,
        entropy: entropy_slots,
        output: output_slot,
        set_point: set_point_slot,
        failure: failure_slot,
        limit: limit_slot,
        defines: define_slots,
    };
    let model = PlantModel {
        name,
        description,
        file: file.to_string(),
        parameters,
        states,
        input,
        limit,
        disturbance,
        definitions,
        derivatives: match &plan {
            Some(p) => p.states.iter().map(|_| format!("(the FMU's, {})", p.fmu.kind.name())).collect(),
            None => derivatives.into_iter().map(|(t, _)| t).collect(),
        },
        output,
        failure,
        entropy,
        situations,
        document: r.doc.clone(),
        program,
        layout,
        native: Arc::new(OnceLock::new()),
        fmu: plan.zip(source).map(|(plan, (input_vr, disturbance_vr, state_vr))| {
            let completed_step = !plan.fmu.interface().completed_step_not_needed;
            Arc::new(fmu::FmuSource {
                fmu: plan.fmu,
                step: plan.step,
                parameter_vr,
                state_vr,
                input_vr,
                disturbance_vr,
                completed_step,
            })
        }),
    };
    for (path, message) in model.problems_at(&model.defaults(), &model.initial()) {
        r.problem(&path, message);
    }
    Some(model)
}

/// Why `v` is outside parameter `p`'s declared range, if it is.
pub fn range_problem(p: &Parameter, v: f64) -> Option<String> {
    match (p.min, p.max) {
        (Some(lo), _) if v < lo => Some(format!("{v} is below its minimum {lo}")),
        (_, Some(hi)) if v > hi => Some(format!("{v} is above its maximum {hi}")),
        _ => None,
    }
}

/// A number as an expression's text (shortest round trip).
fn number_text(v: f64) -> String {
    format!("{v:?}")
}

/// A value in a message.
pub(crate) fn show(j: &Json) -> String {
    match j {
        Json::Str(s) => format!("\"{s}\""),
        Json::Num(v) => format!("{v}"),
        other => other.kind().to_string(),
    }
}

/// A file plant for one run: the compiled model with one parameter set. Its state is the
/// model's states followed by one integrated entropy production per entropy term; its inputs
/// are the control input and, when the model has one, the disturbance.
#[derive(Debug)]
pub struct FilePlant<'m> {
    model: &'m PlantModel,
    /// The register file with the run's parameters and what is computed from them alone.
    regs: Vec<f64>,
    /// The interpreter's working copy of it.
    scratch: RefCell<Vec<f64>>,
    native: Option<&'m Native>,
    /// The run's parameters (for an FMU's instance).
    params: Vec<f64>,
    /// An FMU plant's instance for this run, made on first use, or the error that ended it.
    fmu: RefCell<FmuRun>,
    /// A Co-Simulation plant's entropy rates at a step's two ends.
    entropy_rates: RefCell<Vec<f64>>,
}

/// The state of a run's FMU instance.
#[derive(Debug)]
enum FmuRun {
    NotYet,
    Live(Box<fmu::Run>),
    Failed(String),
}

/// What the plant's output does at a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    pub output: f64,
    pub set_point: f64,
    /// The failure condition holds.
    pub failed: bool,
}

impl FilePlant<'_> {
    /// |u| ≤ this.
    pub fn limit(&self) -> f64 {
        self.regs[self.model.layout.limit as usize]
    }

    /// The output, set-point and failure at time `t` and state `x`.
    #[inline]
    pub fn observe(&self, t: f64, x: &[f64]) -> Observation {
        let l = &self.model.layout;
        if let Some(n) = self.native {
            let mut out = [0.0; 3];
            n.run(1, t, x, &[], &mut out, &self.regs);
            return Observation { output: out[0], set_point: out[1], failed: l.failure.is_some() && out[2] != 0.0 };
        }
        let mut r = self.scratch.borrow_mut();
        r[l.t as usize] = t;
        for (&slot, &v) in l.states.iter().zip(x) {
            r[slot as usize] = v;
        }
        self.model.program.run(OBSERVE, &mut r);
        Observation {
            output: r[l.output as usize],
            set_point: r[l.set_point as usize],
            failed: l.failure.is_some_and(|f| r[f as usize] != 0.0),
        }
    }

    pub fn model(&self) -> &PlantModel {
        self.model
    }

    /// Calls `f` on the run's FMU instance (made on first use); the first error ends it: it
    /// is kept ([`FilePlant::fmu_error`]) and every later call fails at once.
    fn with_fmu<T>(&self, f: impl FnOnce(&mut fmu::Run) -> Result<T, crate::fmi::import::FmuError>) -> Option<T> {
        let src = self.model.fmu.as_ref()?;
        let mut state = self.fmu.borrow_mut();
        if matches!(*state, FmuRun::NotYet) {
            *state = match fmu::Run::new(src, &self.params, self.model.disturbance.is_some(), None) {
                Ok(r) => FmuRun::Live(Box::new(r)),
                Err(e) => FmuRun::Failed(format!("{}: {e}", src.fmu.file)),
            };
        }
        let FmuRun::Live(run) = &mut *state else { return None };
        match f(run) {
            Ok(v) => Some(v),
            Err(e) => {
                *state = FmuRun::Failed(format!("{}: {e}", src.fmu.file));
                None
            }
        }
    }

    /// What ended the run's FMU, if something did.
    pub fn fmu_error(&self) -> Option<String> {
        match &*self.fmu.borrow() {
            FmuRun::Failed(m) => Some(m.clone()),
            _ => None,
        }
    }

    /// Starts the run at the state `x`: an FMU plant's instance is made (a Co-Simulation
    /// FMU's outputs, its states, read into `x`).
    pub fn begin(&self, x: &mut [f64]) {
        let Some(src) = &self.model.fmu else { return };
        let ns = self.model.states.len();
        let defaults = self.model.initial();
        let made = fmu::Run::new(src, &self.params, self.model.disturbance.is_some(), Some((&x[..ns], &defaults)));
        *self.fmu.borrow_mut() = match made {
            Ok(r) => FmuRun::Live(Box::new(r)),
            Err(e) => FmuRun::Failed(format!("{}: {e}", src.fmu.file)),
        };
        if src.fmu.kind == crate::fmi::import::Kind::CoSimulation {
            self.with_fmu(|run| run.outputs(&mut x[..ns]));
        }
    }

    /// Advances the state `x` from `t` by `dt` with the inputs `u`: RK4 on the equations or a
    /// Model Exchange FMU's derivatives, or a Co-Simulation FMU's own step.
    #[inline]
    pub fn advance(&self, rk4: &mut super::Rk4, t: f64, x: &mut [f64], u: &[f64], dt: f64) -> super::StepOutcome {
        use super::{Integrator, StepOutcome};
        let Some(src) = &self.model.fmu else { return rk4.step(self, t, x, u, dt) };
        let ns = self.model.states.len();
        match src.fmu.kind {
            crate::fmi::import::Kind::ModelExchange => {
                let outcome = rk4.step(self, t, x, u, dt);
                if outcome == StepOutcome::Ok
                    && src.completed_step
                    && self.with_fmu(|run| run.completed(t + dt, &mut x[..ns])).is_none()
                {
                    return StepOutcome::NonFinite;
                }
                if self.fmu_error().is_some() { StepOutcome::NonFinite } else { outcome }
            }
            crate::fmi::import::Kind::CoSimulation => {
                // The entropy rates by the trapezoid rule over the step (the FMU's own solver
                // integrates the states).
                let ne = self.model.entropy.len();
                let mut rates = self.entropy_rates.borrow_mut();
                let (r0, r1) = rates.split_at_mut(ne);
                if ne > 0 {
                    self.rates(t, x, u, r0);
                }
                if self.with_fmu(|run| run.step(t, dt, u, &mut x[..ns])).is_none() {
                    return StepOutcome::NonFinite;
                }
                if ne > 0 {
                    self.rates(t + dt, x, u, r1);
                    for ((e, a), b) in x[ns..].iter_mut().zip(r0.iter()).zip(r1.iter()) {
                        *e += 0.5 * dt * (a + b);
                    }
                }
                if x.iter().all(|v| v.is_finite()) { StepOutcome::Ok } else { StepOutcome::NonFinite }
            }
        }
    }
}

impl Plant for FilePlant<'_> {
    fn state_len(&self) -> usize {
        self.model.states.len() + self.model.entropy.len()
    }

    fn input_len(&self) -> usize {
        1 + usize::from(self.model.disturbance.is_some())
    }

    #[inline]
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        // An FMU's states' derivatives are its own; the entropy rates follow them.
        let dx = match &self.model.fmu {
            None => dx,
            Some(_) => {
                let ns = self.model.states.len();
                let (states, rest) = dx.split_at_mut(ns);
                if self.with_fmu(|run| run.derivatives(t, &x[..ns], u, states)).is_none() {
                    states.fill(f64::NAN);
                }
                rest
            }
        };
        self.rates(t, x, u, dx);
    }
}

impl FilePlant<'_> {
    /// The equations' derivatives and the entropy rates (an FMU plant's: the rates only) at
    /// (`t`, `x`, `u`), into `out`.
    #[inline]
    fn rates(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        if let Some(n) = self.native {
            n.run(0, t, x, u, dx, &self.regs);
            return;
        }
        let l = &self.model.layout;
        let mut r = self.scratch.borrow_mut();
        r[l.t as usize] = t;
        for (&slot, &v) in l.states.iter().zip(x) {
            r[slot as usize] = v;
        }
        r[l.u as usize] = u[0];
        if let Some(d) = l.d {
            r[d as usize] = u[1];
        }
        self.model.program.run(DERIVATIVE, &mut r);
        for (out, &slot) in dx.iter_mut().zip(l.derivatives.iter().chain(&l.entropy)) {
            *out = r[slot as usize];
        }
    }
}
