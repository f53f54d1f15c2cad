//! The engine (variables and rule blocks: plain data, what the file formats read and write)
//! and its [`Evaluator`] (the mutable state of inference and the hot loop).
//!
//! An evaluator runs fuzzylite's cycle: clear the output fuzzy sets; activate each enabled
//! block's rules in order (each rule's degree is `weight · antecedent`, and it fires when that
//! is above [`MACHEPS`](super::op::MACHEPS), or above 0 under MATLAB's [`Semantics`]);
//! defuzzify every output. Rules may read an
//! output's fuzzy set as it stands at that moment (chained engines such as Laundry).
//!
//! When the engine is a grid knowledge base (see [`GridIndex`]) the evaluator takes the fast
//! path, which visits only the rules whose terms all cover the input.

use super::activation::{Activation, priority_queue_order};
use super::defuzz::{Defuzzifier, WeightedKind};
use super::grid::GridIndex;
use super::hedge::Hedge;
use super::norm::TNorm;
use super::op::bound;
use super::rule::{Antecedent, Names, RuleBlock, VarRef};
use super::semantics::Semantics;
use super::term::Shape;
use super::variable::{InputVariable, NoRuleFired, OutputVariable};

/// A fuzzy inference engine.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Engine {
    pub name: String,
    pub description: String,
    pub inputs: Vec<InputVariable>,
    pub outputs: Vec<OutputVariable>,
    pub blocks: Vec<RuleBlock>,
    /// Whose conventions the last steps of inference follow (see [`Semantics`]).
    pub semantics: Semantics,
}

/// The inference model an engine implements, as `qfi kb show` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineKind {
    Mamdani,
    Larsen,
    TakagiSugeno,
    Tsukamoto,
    Hybrid,
    Unknown,
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EngineKind::Mamdani => "Mamdani",
            EngineKind::Larsen => "Larsen",
            EngineKind::TakagiSugeno => "TakagiSugeno",
            EngineKind::Tsukamoto => "Tsukamoto",
            EngineKind::Hybrid => "Hybrid",
            EngineKind::Unknown => "Unknown",
        })
    }
}

pub use crate::limits::MAX_RESOLUTION;

/// What [`Engine::validate`] found wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidEngine {
    #[error("variable name `{0}` is not a valid identifier (letters, digits, `_`, `.`)")]
    VariableName(String),
    #[error("variable `{0}` is defined twice")]
    DuplicateVariable(String),
    /// The name a source file gave a variable (`{name}`) or term (`{name}.{term}`).
    #[error("`{name}`: the original name {original:?} {problem}")]
    OriginalName { name: String, original: String, problem: &'static str },
    #[error("variable `{variable}`: range [{min}, {max}] is not an interval (expected finite min < max)")]
    Range { variable: String, min: f64, max: f64 },
    #[error("variable `{variable}`: term `{term}`: {problem}")]
    Term { variable: String, term: String, problem: super::term::ShapeProblem },
    /// A `Function` term reading a name that is no variable of the engine.
    #[error("variable `{variable}`: term `{term}` reads `{name}`, which is no variable of the engine")]
    FunctionVariable { variable: String, term: String, name: String },
    #[error("output `{output}`: resolution {resolution} is outside {min}..={max}", max = MAX_RESOLUTION)]
    Resolution { output: String, resolution: usize, min: usize },
    #[error("variable `{variable}`: term name `{term}` is not a valid identifier")]
    TermName { variable: String, term: String },
    #[error("variable `{variable}`: term `{term}` is defined twice")]
    DuplicateTerm { variable: String, term: String },
    #[error(
        "variable `{variable}`: Linear term `{term}` has {found} coefficients, expected {inputs} or {} (one per input, then the constant)",
        .inputs + 1
    )]
    LinearCoefficients { variable: String, term: String, found: usize, inputs: usize },
    #[error("output `{output}`: defuzzifier {defuzzifier} needs an aggregation operator")]
    NoAggregation { output: String, defuzzifier: &'static str },
    /// A rule block (`rule block` or ``rule block `NAME` ``) and what is wrong in it.
    #[error("{block}: {problem}")]
    Block { block: String, problem: BlockProblem },
}

/// What is wrong in a rule block.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BlockProblem {
    #[error("a rule uses `and` but the block has no conjunction")]
    NoConjunction,
    #[error("a rule uses `or` but the block has no disjunction")]
    NoDisjunction,
    #[error("rule weight {0} is not finite")]
    Weight(f64),
    #[error("a proposition refers to a missing variable or term")]
    MissingProposition,
    #[error("a conclusion refers to a missing output")]
    MissingOutput,
    #[error("a conclusion refers to a missing term of `{0}`")]
    MissingTerm(String),
    #[error("output `{output}` is defuzzified by {defuzzifier} but the block has no implication operator")]
    NoImplication { output: String, defuzzifier: &'static str },
}

impl Engine {
    /// The names the rule language resolves against.
    pub fn names(&self) -> Names<'_> {
        Names { inputs: &self.inputs, outputs: &self.outputs }
    }

    /// Index of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|v| v.name == name)
    }

    /// Index of the output called `name`.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|v| v.name == name)
    }

    /// Total number of rules.
    pub fn rule_count(&self) -> usize {
        self.blocks.iter().map(|b| b.rules.len()).sum()
    }

    /// Checks what evaluation relies on, so that a loaded engine never fails at run time:
    /// unique names, finite ranges, terms that exist, operators where the rules need them.
    pub fn validate(&self) -> Result<(), InvalidEngine> {
        let mut seen = std::collections::HashSet::new();
        for name in self.inputs.iter().map(|v| &v.name).chain(self.outputs.iter().map(|v| &v.name)) {
            if !is_identifier(name) {
                return Err(InvalidEngine::VariableName(name.clone()));
            }
            if !seen.insert(name.as_str()) {
                return Err(InvalidEngine::DuplicateVariable(name.clone()));
            }
        }
        let originals = self
            .inputs
            .iter()
            .map(|v| (&v.name, &v.original, &v.terms))
            .chain(self.outputs.iter().map(|v| (&v.name, &v.original, &v.terms)))
            .flat_map(|(name, original, terms)| {
                std::iter::once((name.clone(), original))
                    .chain(terms.iter().map(move |t| (format!("{name}.{}", t.name), &t.original)))
            });
        for (name, original) in originals {
            if let Some(o) = original
                && let Some(problem) = original_problem(o)
            {
                return Err(InvalidEngine::OriginalName { name, original: o.clone(), problem });
            }
        }
        let ranges = self
            .inputs
            .iter()
            .map(|v| (&v.name, v.min, v.max, &v.terms))
            .chain(self.outputs.iter().map(|v| (&v.name, v.min, v.max, &v.terms)));
        for (name, min, max, terms) in ranges {
            if !(min.is_finite() && max.is_finite() && min < max) {
                return Err(InvalidEngine::Range { variable: name.clone(), min, max });
            }
            let mut tn = std::collections::HashSet::new();
            for t in terms {
                if !is_identifier(&t.name) {
                    return Err(InvalidEngine::TermName { variable: name.clone(), term: t.name.clone() });
                }
                if !tn.insert(t.name.as_str()) {
                    return Err(InvalidEngine::DuplicateTerm { variable: name.clone(), term: t.name.clone() });
                }
                t.check().map_err(|problem| InvalidEngine::Term {
                    variable: name.clone(),
                    term: t.name.clone(),
                    problem,
                })?;
                if let Shape::Function(f) = &t.shape
                    && let Some(unknown) = f
                        .variables()
                        .into_iter()
                        .find(|v| self.input_index(v).is_none() && self.output_index(v).is_none())
                {
                    return Err(InvalidEngine::FunctionVariable {
                        variable: name.clone(),
                        term: t.name.clone(),
                        name: unknown.to_string(),
                    });
                }
                if let Shape::Linear(c) = &t.shape
                    && c.len() != self.inputs.len()
                    && c.len() != self.inputs.len() + 1
                {
                    return Err(InvalidEngine::LinearCoefficients {
                        variable: name.clone(),
                        term: t.name.clone(),
                        found: c.len(),
                        inputs: self.inputs.len(),
                    });
                }
            }
        }
        for out in &self.outputs {
            if let Some(r) = out.defuzzifier.and_then(|d| d.resolution())
                && !(self.semantics.min_resolution()..=MAX_RESOLUTION).contains(&r)
            {
                return Err(InvalidEngine::Resolution {
                    output: out.name.clone(),
                    resolution: r,
                    min: self.semantics.min_resolution(),
                });
            }
            if let Some(d) = out.defuzzifier
                && d.is_integral()
                && out.aggregation.is_none()
                && !out.terms.is_empty()
            {
                return Err(InvalidEngine::NoAggregation { output: out.name.clone(), defuzzifier: d.name() });
            }
        }
        for b in &self.blocks {
            let label = if b.name.is_empty() { "rule block".to_string() } else { format!("rule block `{}`", b.name) };
            for r in &b.rules {
                let (and, or) = r.antecedent.uses();
                if and && b.conjunction.is_none() {
                    return Err(InvalidEngine::Block { block: label, problem: BlockProblem::NoConjunction });
                }
                if or && b.disjunction.is_none() {
                    return Err(InvalidEngine::Block { block: label, problem: BlockProblem::NoDisjunction });
                }
                if !r.weight.is_finite() {
                    return Err(InvalidEngine::Block { block: label, problem: BlockProblem::Weight(r.weight) });
                }
                for p in r.antecedent.propositions() {
                    let (n_vars, n_terms) = match p.var {
                        VarRef::Input(i) => (self.inputs.len() > i, self.inputs.get(i).map_or(0, |v| v.terms.len())),
                        VarRef::Output(i) => (self.outputs.len() > i, self.outputs.get(i).map_or(0, |v| v.terms.len())),
                    };
                    if !n_vars || p.term.is_some_and(|t| t >= n_terms) {
                        return Err(InvalidEngine::Block { block: label, problem: BlockProblem::MissingProposition });
                    }
                }
                for c in &r.consequent {
                    let Some(out) = self.outputs.get(c.output) else {
                        return Err(InvalidEngine::Block { block: label, problem: BlockProblem::MissingOutput });
                    };
                    if c.term >= out.terms.len() {
                        return Err(InvalidEngine::Block {
                            block: label,
                            problem: BlockProblem::MissingTerm(out.name.clone()),
                        });
                    }
                    if out.defuzzifier.is_some_and(|d| d.is_integral()) && b.implication.is_none() {
                        return Err(InvalidEngine::Block {
                            block: label,
                            problem: BlockProblem::NoImplication {
                                output: out.name.clone(),
                                defuzzifier: out.defuzzifier.map_or("", |d| d.name()),
                            },
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Classifies the engine by its outputs' defuzzifiers and terms and its implication.
    pub fn kind(&self) -> EngineKind {
        let mut kinds = Vec::new();
        for out in &self.outputs {
            let k = match out.defuzzifier {
                Some(d) if d.is_integral() => {
                    let products = self
                        .blocks
                        .iter()
                        .filter(|b| {
                            b.rules.iter().any(|r| r.consequent.iter().any(|c| self.outputs[c.output].name == out.name))
                        })
                        .all(|b| b.implication == Some(TNorm::AlgebraicProduct));
                    if products { EngineKind::Larsen } else { EngineKind::Mamdani }
                }
                Some(Defuzzifier::WeightedAverage(k)) | Some(Defuzzifier::WeightedSum(k)) => match k {
                    WeightedKind::TakagiSugeno => EngineKind::TakagiSugeno,
                    WeightedKind::Tsukamoto => EngineKind::Tsukamoto,
                    WeightedKind::Automatic => {
                        if out.terms.iter().all(|t| matches!(t.shape, Shape::Constant(_) | Shape::Linear(_))) {
                            EngineKind::TakagiSugeno
                        } else {
                            EngineKind::Tsukamoto
                        }
                    }
                },
                _ => EngineKind::Unknown,
            };
            if !kinds.contains(&k) {
                kinds.push(k);
            }
        }
        match kinds.as_slice() {
            [k] => *k,
            [] => EngineKind::Unknown,
            _ => EngineKind::Hybrid,
        }
    }

    /// The same engine under other semantics, with the settings that keep closest to its
    /// numbers: integral defuzzifiers keep their sample spacing (fuzzylite's `n` cells are
    /// MATLAB's `n + 1` points), and going to MATLAB an output with fuzzylite's NaN default
    /// takes MATLAB's middle of the range when no rule fires. Where the two still differ, see
    /// [`Semantics`].
    pub fn with_semantics(&self, to: Semantics) -> Engine {
        let mut e = self.clone();
        if to == self.semantics {
            return e;
        }
        for out in &mut e.outputs {
            out.defuzzifier = out.defuzzifier.map(|d| match d.resolution() {
                Some(r) => d.with_resolution(self.semantics.convert_resolution(to, r)),
                None => d,
            });
            if to == Semantics::Matlab && matches!(out.no_rule_fired, NoRuleFired::Value(v) if v.is_nan()) {
                out.no_rule_fired = NoRuleFired::MidRange;
            }
        }
        e.semantics = to;
        e
    }

    /// An evaluator that takes the grid fast path when the engine allows it.
    pub fn evaluator(&self) -> Evaluator<'_> {
        let mut e = Evaluator::general(self);
        e.grid = GridIndex::build(&self.inputs, &self.outputs, &self.blocks);
        e
    }
}

/// Why a variable's or term's original name (the file's, see [`names`](super::names)) cannot
/// be kept: a control character breaks every line format.
fn original_problem(original: &str) -> Option<&'static str> {
    if original.is_empty() {
        return Some("is empty");
    }
    if original.chars().any(char::is_control) {
        return Some("holds a control character");
    }
    None
}

/// Letters, digits, `_` and `.`, not starting with a digit (fuzzylite's valid names).
pub fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    match chars.next() {
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {}
        _ => return false,
    }
    chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
}

/// One activated term in an output's fuzzy set.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Activated {
    pub term: usize,
    /// The set implied: the term's own (`set == term`), or under MATLAB's semantics the term
    /// modified by a conclusion's hedges (`set` ≥ the output's term count: see
    /// [`Evaluator`]'s `modified`).
    pub set: usize,
    pub degree: f64,
    pub implication: Option<TNorm>,
}

/// Evaluates an [`Engine`]: holds the crisp values, the output fuzzy sets and previous values.
/// Reusing one evaluator allocates nothing per evaluation.
#[derive(Debug, Clone)]
pub struct Evaluator<'e> {
    engine: &'e Engine,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    previous: Vec<f64>,
    fuzzy: Vec<Vec<Activated>>,
    degrees: Vec<f64>,
    order: Vec<usize>,
    heap: Vec<usize>,
    fired: Vec<usize>,
    raw: Vec<Option<f64>>,
    /// Per output with an integral defuzzifier: the abscissae it samples, and each term's
    /// memberships there.
    samples: Vec<Vec<f64>>,
    tables: Vec<Vec<Option<TermTable>>>,
    /// Per output under MATLAB's semantics with an integral defuzzifier: the term and hedges
    /// of each modified set a conclusion implies (`not lo` is the set `1 − μ_lo(y)`), in the
    /// order of `tables[j]` after the terms' own.
    modified: Vec<Vec<(usize, Vec<Hedge>)>>,
    /// Scratch for integral defuzzification: the aggregated set and one activated term.
    ys: Vec<f64>,
    ms: Vec<f64>,
    pub(crate) grid: Option<GridIndex>,
    /// Whether some rule fired for some output at the last evaluation.
    fired_any: bool,
    /// When every output is enabled and none keeps its previous value: per output, its
    /// no-rule-fired value and its range if locked — [`Evaluator::finish_output`] with
    /// nothing left to decide at an evaluation (the grid path's outputs).
    plain: Option<Vec<PlainOutput>>,
}

/// An output's no-rule-fired value and its range when locked ([`Evaluator`]'s `plain`).
type PlainOutput = (f64, Option<(f64, f64)>);

impl<'e> Evaluator<'e> {
    /// An evaluator that always scans every rule (the reference path).
    pub fn general(engine: &'e Engine) -> Self {
        let mut ev = Evaluator {
            engine,
            inputs: vec![f64::NAN; engine.inputs.len()],
            outputs: vec![f64::NAN; engine.outputs.len()],
            previous: vec![f64::NAN; engine.outputs.len()],
            fuzzy: vec![Vec::new(); engine.outputs.len()],
            degrees: Vec::new(),
            order: Vec::new(),
            heap: Vec::new(),
            fired: Vec::new(),
            raw: vec![None; engine.outputs.len()],
            samples: engine
                .outputs
                .iter()
                .map(|o| match o.defuzzifier.and_then(|d| d.resolution()) {
                    Some(n) if (o.min + o.max).is_finite() => engine.semantics.sample_points(o.min, o.max, n),
                    _ => Vec::new(),
                })
                .collect(),
            tables: Vec::new(),
            modified: modified_sets(engine),
            ys: Vec::new(),
            ms: Vec::new(),
            grid: None,
            fired_any: false,
            plain: engine
                .outputs
                .iter()
                .map(|o| {
                    let none = match o.no_rule_fired {
                        _ if !o.enabled => return None,
                        NoRuleFired::Value(v) => v,
                        NoRuleFired::HoldPrevious(_) => return None,
                        NoRuleFired::MidRange => 0.5 * (o.min + o.max),
                    };
                    Some((none, o.lock_range.then_some((o.min, o.max))))
                })
                .collect(),
        };
        ev.tables = engine
            .outputs
            .iter()
            .zip(&ev.samples)
            .zip(&ev.modified)
            .map(|((o, xs), modified)| {
                let own = o.terms.iter().map(|t| TermTable::build(t, xs, &[]));
                own.chain(modified.iter().map(|(t, hedges)| TermTable::build(&o.terms[*t], xs, hedges))).collect()
            })
            .collect();
        ev
    }

    /// The grid path without its three-input specialisation (the general grid loop), or the
    /// general path when the engine is no grid: the reference the specialisation is tested
    /// against, bit for bit.
    #[doc(hidden)]
    pub fn grid_loop(engine: &'e Engine) -> Self {
        let mut e = engine.evaluator();
        if let Some(g) = e.grid.as_mut() {
            g.without_fast3();
        }
        e
    }

    /// Whether evaluation takes the three-input grid specialisation.
    #[doc(hidden)]
    pub fn uses_fast3(&self) -> bool {
        self.grid.as_ref().is_some_and(GridIndex::has_fast3)
    }

    /// The engine being evaluated.
    pub fn engine(&self) -> &'e Engine {
        self.engine
    }

    /// Whether evaluation takes the grid fast path.
    pub fn uses_grid(&self) -> bool {
        self.grid.is_some()
    }

    /// Forgets previous output values (for `lock-previous`) and fuzzy sets.
    pub fn reset(&mut self) {
        self.outputs.iter_mut().for_each(|v| *v = f64::NAN);
        self.previous.iter_mut().for_each(|v| *v = f64::NAN);
        self.fuzzy.iter_mut().for_each(Vec::clear);
    }

    /// Sets the inputs (in input order; extra values are ignored, missing ones are NaN), runs
    /// one inference cycle and returns the outputs in output order.
    pub fn evaluate(&mut self, inputs: &[f64]) -> &[f64] {
        let engine = self.engine;
        self.fired_any = false;
        for (i, var) in engine.inputs.iter().enumerate() {
            let x = inputs.get(i).copied().unwrap_or(f64::NAN);
            self.inputs[i] = if var.lock_range { bound(x, var.min, var.max) } else { x };
        }
        let on_grid = match self.grid.as_mut() {
            Some(grid) => grid.evaluate(&engine.inputs, &self.inputs, engine.semantics, &mut self.raw),
            None => false,
        };
        if on_grid {
            match &self.plain {
                Some(plain) => {
                    // finish_output's steps with the policy resolved (no previous value is
                    // kept, as none is ever read).
                    for ((out, &raw), &(none, lock)) in self.outputs.iter_mut().zip(&self.raw).zip(plain) {
                        self.fired_any |= raw.is_some();
                        let value = raw.unwrap_or(none);
                        *out = match lock {
                            Some((lo, hi)) => bound(value, lo, hi),
                            None => value,
                        };
                    }
                }
                None => {
                    for j in 0..self.raw.len() {
                        let r = self.raw[j];
                        self.finish_output(j, r);
                    }
                }
            }
        } else {
            self.run_general();
        }
        &self.outputs
    }

    /// The current output values.
    pub fn outputs(&self) -> &[f64] {
        &self.outputs
    }

    /// Whether at least one rule fired for at least one output at the last evaluation (when
    /// none did, every output took its no-rule-fired policy's value).
    pub fn rule_fired(&self) -> bool {
        self.fired_any
    }

    fn run_general(&mut self) {
        let engine = self.engine;
        for f in &mut self.fuzzy {
            f.clear();
        }
        for block in engine.blocks.iter().filter(|b| b.enabled) {
            self.activate_block(block);
        }
        for j in 0..engine.outputs.len() {
            let out = &engine.outputs[j];
            if !out.enabled {
                continue;
            }
            let raw = if self.fuzzy[j].is_empty() { None } else { self.defuzzify(j) };
            self.finish_output(j, raw);
        }
    }

    /// Applies the no-rule-fired policy (`raw` is `None` when no rule fired), lock-range and
    /// the previous-value bookkeeping.
    fn finish_output(&mut self, j: usize, raw: Option<f64>) {
        let out = &self.engine.outputs[j];
        if !out.enabled {
            return;
        }
        let current = self.outputs[j];
        if current.is_finite() {
            self.previous[j] = current;
        }
        self.fired_any |= raw.is_some();
        let value = match raw {
            Some(v) => v,
            None => match out.no_rule_fired {
                NoRuleFired::Value(v) => v,
                NoRuleFired::HoldPrevious(v) => {
                    if self.previous[j].is_nan() {
                        v
                    } else {
                        self.previous[j]
                    }
                }
                NoRuleFired::MidRange => 0.5 * (out.min + out.max),
            },
        };
        self.outputs[j] = if out.lock_range { bound(value, out.min, out.max) } else { value };
    }

    fn activate_block(&mut self, block: &RuleBlock) {
        let n = block.rules.len();
        self.degrees.clear();
        match block.activation {
            Activation::General => {
                for rule in &block.rules {
                    let d = rule.weight * self.antecedent(block, &rule.antecedent);
                    self.trigger(block, rule, d);
                }
            }
            Activation::Threshold { comparison, value } => {
                for rule in &block.rules {
                    let d = rule.weight * self.antecedent(block, &rule.antecedent);
                    if comparison.holds(d, value) {
                        self.trigger(block, rule, d);
                    }
                }
            }
            Activation::First { n: count, threshold } | Activation::Last { n: count, threshold } => {
                let forward = matches!(block.activation, Activation::First { .. });
                let mut fired = 0;
                for k in 0..n {
                    let rule = &block.rules[if forward { k } else { n - 1 - k }];
                    let d = rule.weight * self.antecedent(block, &rule.antecedent);
                    if fired < count && self.engine.semantics.fires(d) && super::op::is_ge(d, threshold) {
                        self.trigger(block, rule, d);
                        fired += 1;
                    }
                }
            }
            Activation::Highest(count) | Activation::Lowest(count) => {
                for rule in &block.rules {
                    let d = rule.weight * self.antecedent(block, &rule.antecedent);
                    self.degrees.push(d);
                }
                self.order.clear();
                let semantics = self.engine.semantics;
                self.order.extend((0..n).filter(|&k| semantics.fires(self.degrees[k])));
                // Rules of equal degree fire in the order fuzzylite's std::priority_queue
                // pops them.
                let degrees = &self.degrees;
                let (candidates, heap) = (std::mem::take(&mut self.order), &mut self.heap);
                let mut order = std::mem::take(&mut self.fired);
                if matches!(block.activation, Activation::Highest(_)) {
                    priority_queue_order(&candidates, |a, b| degrees[a] < degrees[b], heap, &mut order);
                } else {
                    priority_queue_order(&candidates, |a, b| degrees[a] > degrees[b], heap, &mut order);
                }
                self.order = candidates;
                for &idx in order.iter().take(count) {
                    let d = self.degrees[idx];
                    self.trigger(block, &block.rules[idx], d);
                }
                self.fired = order;
            }
            Activation::Proportional => {
                let mut sum = 0.0;
                for rule in &block.rules {
                    let d = rule.weight * self.antecedent(block, &rule.antecedent);
                    self.degrees.push(d);
                    sum += d;
                }
                if sum > 0.0 {
                    for k in 0..n {
                        let d = self.degrees[k] / sum;
                        self.trigger(block, &block.rules[k], d);
                    }
                }
            }
        }
    }

    #[inline]
    fn trigger(&mut self, block: &RuleBlock, rule: &super::rule::Rule, degree: f64) {
        if !self.engine.semantics.fires(degree) {
            return;
        }
        if self.engine.semantics == Semantics::Matlab {
            // MATLAB's conclusions are independent: each implies its output's set at the
            // rule's degree, a NOT (or another hedge) modifying the set of an integral output
            // (`1 − μ(y)`) and, on a weighted one, the degree.
            for c in &rule.consequent {
                if !self.engine.outputs[c.output].enabled {
                    continue;
                }
                let (set, d) = if c.hedges.is_empty() {
                    (c.term, degree)
                } else if let Some(k) = self.modified[c.output].iter().position(|(t, h)| *t == c.term && *h == c.hedges)
                {
                    (self.engine.outputs[c.output].terms.len() + k, degree)
                } else {
                    (c.term, Hedge::apply_all(&c.hedges, degree))
                };
                self.fuzzy[c.output].push(Activated { term: c.term, set, degree: d, implication: block.implication });
            }
            return;
        }
        // fuzzylite applies each conclusion's hedges to the running degree, so the hedges of
        // one conclusion carry over to the next ones (`Consequent::modify`); the reference
        // data (sugeno_tip_calculator) depends on it.
        let mut d = degree;
        for c in &rule.consequent {
            if !self.engine.outputs[c.output].enabled {
                continue;
            }
            d = Hedge::apply_all(&c.hedges, d);
            self.fuzzy[c.output].push(Activated {
                term: c.term,
                set: c.term,
                degree: d,
                implication: block.implication,
            });
        }
    }

    fn antecedent(&self, block: &RuleBlock, a: &Antecedent) -> f64 {
        match a {
            Antecedent::Is(p) => {
                if p.hedges.last() == Some(&Hedge::Any) {
                    return Hedge::apply_all(&p.hedges, f64::NAN);
                }
                let term = p.term.unwrap_or(0);
                let mu = match p.var {
                    VarRef::Input(i) => {
                        let var = &self.engine.inputs[i];
                        if !var.enabled {
                            return 0.0;
                        }
                        self.membership(&var.terms[term], self.inputs[i])
                    }
                    VarRef::Output(i) => {
                        let var = &self.engine.outputs[i];
                        if !var.enabled {
                            return 0.0;
                        }
                        // The degree of a term in the output's current fuzzy set.
                        let mut r = 0.0;
                        for act in self.fuzzy[i].iter().filter(|a| a.set == term) {
                            r = match var.aggregation {
                                Some(s) => s.compute(r, act.degree),
                                None => r + act.degree,
                            };
                        }
                        r
                    }
                };
                Hedge::apply_all(&p.hedges, mu)
            }
            Antecedent::And(l, r) => {
                let (a, b) = (self.antecedent(block, l), self.antecedent(block, r));
                block.conjunction.map_or(f64::NAN, |t| t.compute(a, b))
            }
            Antecedent::Or(l, r) => {
                let (a, b) = (self.antecedent(block, l), self.antecedent(block, r));
                block.disjunction.map_or(f64::NAN, |s| s.compute(a, b))
            }
        }
    }

    /// A term's membership, with `Function` terms seeing the engine's current values.
    #[inline]
    fn membership(&self, term: &super::term::Term, x: f64) -> f64 {
        match term.formula() {
            None => term.membership(x),
            Some(f) => {
                let engine = self.engine;
                let lookup = |name: &str| -> Option<f64> {
                    if let Some(i) = engine.input_index(name) {
                        Some(self.inputs[i])
                    } else {
                        engine.output_index(name).map(|j| self.outputs[j])
                    }
                };
                term.height * f.eval(x, &lookup)
            }
        }
    }

    /// The output's value from its fuzzy set (some rule fired); `None` under MATLAB's semantics
    /// when the set is empty or its weights sum to zero (then the no-rule-fired policy holds).
    fn defuzzify(&mut self, j: usize) -> Option<f64> {
        let out = &self.engine.outputs[j];
        let fuzzy = &self.fuzzy[j];
        let Some(defuzzifier) = out.defuzzifier else {
            return Some(f64::NAN);
        };
        match defuzzifier {
            Defuzzifier::WeightedAverage(kind) | Defuzzifier::WeightedSum(kind) => {
                let kind = match kind {
                    WeightedKind::Automatic => match out.terms[fuzzy[0].term].shape {
                        Shape::Constant(_) | Shape::Linear(_) => WeightedKind::TakagiSugeno,
                        _ => WeightedKind::Tsukamoto,
                    },
                    k => k,
                };
                let (mut sum, mut weights) = (0.0, 0.0);
                for a in fuzzy {
                    let term = &out.terms[a.term];
                    let z = if term.formula().is_some() {
                        self.membership(term, a.degree)
                    } else if kind == WeightedKind::TakagiSugeno {
                        term.consequent_value(a.degree, &self.inputs)
                    } else {
                        term.tsukamoto(a.degree, &self.inputs)
                    };
                    sum += a.degree * z;
                    weights += a.degree;
                }
                if self.engine.semantics == Semantics::Matlab && weights == 0.0 {
                    return None;
                }
                Some(if matches!(defuzzifier, Defuzzifier::WeightedAverage(_)) { sum / weights } else { sum })
            }
            integral => self.integral(j, integral),
        }
    }
}

impl Evaluator<'_> {
    /// Integral defuzzification of output `j`. A term's memberships at the sampled abscissae
    /// do not change between evaluations, so they are tabulated once; each activated term then
    /// costs an implication and an aggregation per sample, and only where its membership is
    /// non-zero. Skipping its zeros is exact: every implication of 0 is 0, and `S(y, 0) = y`
    /// for every s-norm but NilpotentMaximum (which jumps to 1 within 1e-6 of 1), so for that
    /// one, and for a NaN degree, the whole range is visited. Formulas (`Function` terms) read
    /// the engine's state and are evaluated afresh.
    fn integral(&mut self, j: usize, defuzzifier: Defuzzifier) -> Option<f64> {
        let engine = self.engine;
        let out = &engine.outputs[j];
        let Some(agg) = out.aggregation else {
            return Some(f64::NAN);
        };
        let xs = &self.samples[j];
        let n = xs.len();
        if n == 0 {
            return Some(f64::NAN);
        }
        let mut ys = std::mem::take(&mut self.ys);
        let mut ms = std::mem::take(&mut self.ms);
        ys.clear();
        ys.resize(n, 0.0);
        let skip_zeros = agg != super::norm::SNorm::NilpotentMaximum;
        let (mut lo, mut hi) = (n, 0);
        let mut valid = true;
        // Whether the aggregated set came from plain accumulations only (so far: the zeros it
        // starts from), so that its values are numbers ≥ 0 and none is −0.
        let mut clean = true;
        for a in &self.fuzzy[j] {
            let Some(imp) = a.implication else {
                valid = false;
                break;
            };
            let (values, range): (&[f64], std::ops::Range<usize>) = match &self.tables[j][a.set] {
                Some(t) => (&t.values, if skip_zeros && !a.degree.is_nan() { t.nonzero.clone() } else { 0..n }),
                None => {
                    let hedges = match a.set.checked_sub(out.terms.len()) {
                        Some(k) => self.modified[j][k].1.as_slice(),
                        None => &[],
                    };
                    ms.clear();
                    ms.extend(xs.iter().map(|&x| Hedge::apply_all(hedges, self.membership(&out.terms[a.term], x))));
                    (&ms, 0..n)
                }
            };
            let plain = clean
                && a.degree > 0.0
                && a.degree.is_finite()
                && self.tables[j][a.set].as_ref().is_some_and(|t| t.plain);
            if plain {
                accumulate_plain(&mut ys[range.clone()], &values[range.clone()], a.degree, imp, agg);
            } else {
                accumulate(&mut ys[range.clone()], &values[range.clone()], a.degree, imp, agg);
            }
            clean &= plain;
            lo = lo.min(range.start);
            hi = hi.max(range.end);
        }
        let result = match (valid, engine.semantics) {
            (false, _) => Some(f64::NAN),
            (true, Semantics::Fuzzylite) => Some(defuzzifier.reduce(out.min, out.max, xs, &ys, lo..hi.max(lo))),
            (true, Semantics::Matlab) => defuzzifier.reduce_matlab(xs, &ys, lo..hi.max(lo)),
        };
        self.ys = ys;
        self.ms = ms;
        result
    }
}

/// Per output, the modified sets its conclusions imply (see [`Evaluator`]'s `modified`):
/// under MATLAB's semantics, each distinct term and hedges of a hedged conclusion on an output
/// with an integral defuzzifier; none under fuzzylite's, whose hedges modify the degree.
fn modified_sets(engine: &Engine) -> Vec<Vec<(usize, Vec<Hedge>)>> {
    let mut sets = vec![Vec::new(); engine.outputs.len()];
    if engine.semantics != Semantics::Matlab {
        return sets;
    }
    for c in engine.blocks.iter().flat_map(|b| &b.rules).flat_map(|r| &r.consequent) {
        let integral = engine.outputs.get(c.output).and_then(|o| o.defuzzifier).is_some_and(|d| d.is_integral());
        let set = (c.term, c.hedges.clone());
        if integral && !c.hedges.is_empty() && !sets[c.output].contains(&set) {
            sets[c.output].push(set);
        }
    }
    sets
}

/// `y = S(y, T(m, d))` over the samples, monomorphised for every operator pair so the loop
/// has no branch on the operators per sample (63 small loops; the formulas are
/// `TNorm::compute` / `SNorm::compute` with the variant fixed).
#[inline]
fn accumulate(ys: &mut [f64], ms: &[f64], d: f64, imp: TNorm, agg: super::norm::SNorm) {
    use super::norm::SNorm;
    #[inline(always)]
    fn run(ys: &mut [f64], ms: &[f64], d: f64, imp: impl Fn(f64, f64) -> f64, agg: impl Fn(f64, f64) -> f64) {
        for (y, m) in ys.iter_mut().zip(ms) {
            *y = agg(*y, imp(*m, d));
        }
    }
    macro_rules! with_agg {
        ($t:expr) => {
            match agg {
                SNorm::Maximum => run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::Maximum.compute(a, b)),
                SNorm::AlgebraicSum => {
                    run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::AlgebraicSum.compute(a, b))
                }
                SNorm::BoundedSum => run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::BoundedSum.compute(a, b)),
                SNorm::DrasticSum => run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::DrasticSum.compute(a, b)),
                SNorm::EinsteinSum => run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::EinsteinSum.compute(a, b)),
                SNorm::HamacherSum => run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::HamacherSum.compute(a, b)),
                SNorm::NilpotentMaximum => {
                    run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::NilpotentMaximum.compute(a, b))
                }
                SNorm::NormalizedSum => {
                    run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::NormalizedSum.compute(a, b))
                }
                SNorm::UnboundedSum => {
                    run(ys, ms, d, |m, d| $t.compute(m, d), |a, b| SNorm::UnboundedSum.compute(a, b))
                }
            }
        };
    }
    match imp {
        TNorm::Minimum => with_agg!(TNorm::Minimum),
        TNorm::AlgebraicProduct => with_agg!(TNorm::AlgebraicProduct),
        TNorm::BoundedDifference => with_agg!(TNorm::BoundedDifference),
        TNorm::DrasticProduct => with_agg!(TNorm::DrasticProduct),
        TNorm::EinsteinProduct => with_agg!(TNorm::EinsteinProduct),
        TNorm::HamacherProduct => with_agg!(TNorm::HamacherProduct),
        TNorm::NilpotentMinimum => with_agg!(TNorm::NilpotentMinimum),
    }
}

/// [`accumulate`] when the term's memberships are numbers ≥ 0 with no −0, the degree is
/// positive and finite, and the aggregated set so far came from such terms: then every
/// implied value and every value of the set is a number ≥ 0 and never −0, so `min` and `max`
/// have one answer that a comparison gives (no NaN to pass over, no pair of zeros to choose
/// from), and the loop is written with comparisons, which vectorise. The other pairs are
/// [`accumulate`]'s loops; the result is its bits
/// (`tests::the_plain_accumulation_is_accumulate`).
#[inline]
fn accumulate_plain(ys: &mut [f64], ms: &[f64], d: f64, imp: TNorm, agg: super::norm::SNorm) {
    use super::norm::SNorm;
    #[inline(always)]
    fn run(ys: &mut [f64], ms: &[f64], d: f64, imp: impl Fn(f64, f64) -> f64, agg: impl Fn(f64, f64) -> f64) {
        for (y, m) in ys.iter_mut().zip(ms) {
            *y = agg(*y, imp(*m, d));
        }
    }
    let min = |m: f64, d: f64| if m < d { m } else { d };
    let max = |y: f64, t: f64| if y > t { y } else { t };
    let sum = |y: f64, t: f64| SNorm::AlgebraicSum.compute(y, t);
    let prod = |m: f64, d: f64| TNorm::AlgebraicProduct.compute(m, d);
    match (imp, agg) {
        (TNorm::Minimum, SNorm::Maximum) => run(ys, ms, d, min, max),
        (TNorm::Minimum, SNorm::AlgebraicSum) => run(ys, ms, d, min, sum),
        (TNorm::AlgebraicProduct, SNorm::Maximum) => run(ys, ms, d, prod, max),
        _ => accumulate(ys, ms, d, imp, agg),
    }
}

/// A term's memberships at an output's sample points, the index range outside which they
/// are exactly zero, and whether all are ≥ 0 and none is −0 ([`accumulate_plain`]).
#[derive(Debug, Clone)]
struct TermTable {
    values: Vec<f64>,
    nonzero: std::ops::Range<usize>,
    plain: bool,
}

impl TermTable {
    /// Tables up to this many samples per term (larger resolutions are sampled on the fly).
    const MAX_SAMPLES: usize = 1 << 16;

    /// The term's memberships, modified by `hedges` (none: the term's own set).
    fn build(term: &super::term::Term, xs: &[f64], hedges: &[Hedge]) -> Option<TermTable> {
        if xs.is_empty() || xs.len() > Self::MAX_SAMPLES || term.formula().is_some() {
            return None;
        }
        Some(Self::build_from(xs.iter().map(|&x| Hedge::apply_all(hedges, term.membership(x))).collect()))
    }

    fn build_from(values: Vec<f64>) -> TermTable {
        let start = values.iter().position(|&m| m != 0.0).unwrap_or(values.len());
        let end = values.iter().rposition(|&m| m != 0.0).map_or(start, |i| i + 1);
        let plain = values.iter().all(|m| *m >= 0.0 && m.to_bits() != (-0.0f64).to_bits());
        TermTable { values, nonzero: start..end, plain }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::norm::SNorm;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_plain_accumulation_is_accumulate() {
        // Memberships ≥ 0 without −0 (zeros, ones, subnormals, values equal to the degree,
        // runs of one value), positive finite degrees below, at and above 1, and aggregated
        // sets built by earlier plain accumulations: every operator pair gives the bits of
        // `accumulate`, term after term.
        let mut rng = StdRng::seed_from_u64(18);
        let (imps, aggs) = (TNorm::ALL, SNorm::ALL);
        for &imp in imps {
            for &agg in aggs {
                for _ in 0..40 {
                    let n = rng.random_range(1..70);
                    let (mut plain, mut general) = (vec![0.0; n], vec![0.0; n]);
                    for _ in 0..rng.random_range(1..6) {
                        let d = match rng.random_range(0..5) {
                            0 => 1.0,
                            1 => f64::MIN_POSITIVE / 4.0,
                            2 => rng.random_range(1.0..3.0),
                            _ => rng.random::<f64>().max(1e-9),
                        };
                        let ms: Vec<f64> = (0..n)
                            .map(|_| match rng.random_range(0..6) {
                                0 => 0.0,
                                1 => 1.0,
                                2 => d,
                                3 => 5e-324,
                                _ => rng.random::<f64>(),
                            })
                            .collect();
                        let table = TermTable::build_from(ms.clone());
                        assert!(table.plain);
                        accumulate_plain(&mut plain, &ms, d, imp, agg);
                        accumulate(&mut general, &ms, d, imp, agg);
                        assert_eq!(
                            plain.iter().map(|y| y.to_bits()).collect::<Vec<_>>(),
                            general.iter().map(|y| y.to_bits()).collect::<Vec<_>>(),
                            "{imp:?} then {agg:?}, degree {d}"
                        );
                    }
                }
            }
        }
        // What the plain loops may not see is kept from them.
        for bad in [f64::NAN, -0.0, -0.5] {
            assert!(!TermTable::build_from(vec![0.5, bad]).plain, "{bad}");
        }
    }
}
