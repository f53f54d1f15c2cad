//! A knowledge base as C: `void NAME_eval(const double in[], double out[])`.
//!
//! The function is the evaluator's general path written out for one engine: the inputs are
//! range-locked, every term a rule reads is fuzzified once, each rule's degree is
//! `weight · antecedent` with the block's operators and the hedges, a rule fires above the
//! semantics' threshold, and each output is defuzzified with the activations in firing order.
//! The membership functions, norms and hedges are fuzzylite's (with its tolerant comparisons),
//! copied from [`crate::fuzzy`] operation for operation, so a `double` module gives the
//! engine's numbers.
//!
//! Integral defuzzifiers (Mamdani, Larsen) sample the output's range as the engine does, with
//! each concluded term's memberships at the samples tabulated. Rules may read an output's
//! fuzzy set as it stands (chained engines).
//!
//! Every activation method is generated (`Highest`/`Lowest` pop their rules in the order of
//! fuzzylite's `std::priority_queue`, ties included).
//!
//! Not expressed (refused with the feature named): `Function` terms, resolutions above 4096,
//! and `lock-previous` outputs (they keep state between evaluations, which `NAME_eval` has none
//! of).

use std::collections::BTreeSet;
use std::fmt::Write;
use std::sync::OnceLock;

use super::{CModule, ExportError, Real, c_string, comment, is_c_identifier};
use crate::fuzzy::grid::GridIndex;
use crate::fuzzy::{
    Activation, Antecedent, Defuzzifier, Engine, Hedge, NoRuleFired, SNorm, Semantics, Shape, TNorm, Term, VarRef,
    WeightedKind,
};

/// Generates the module `name` (the engine's name when `None`) for `engine`.
pub fn export(engine: &Engine, name: Option<&str>, real: Real) -> Result<CModule, ExportError> {
    let name = name.unwrap_or(&engine.name).to_string();
    if !is_c_identifier(&name) {
        return Err(ExportError::Name(name));
    }
    super::check_name_length("engine", &engine.name)?;
    let variables =
        engine.inputs.iter().map(|v| (&v.name, &v.terms)).chain(engine.outputs.iter().map(|v| (&v.name, &v.terms)));
    for (v, terms) in variables {
        super::check_name_length("variable", v)?;
        for t in terms {
            super::check_name_length("term", &t.name)?;
        }
    }
    let g = generate(engine, "", real)?;
    let header = g.header(&name);
    let source = g.source(&name);
    Ok(CModule { name, header, source })
}

/// The arithmetic's type and the math functions it calls (`q_real`, `Q_EXP`, …).
pub(crate) fn prelude(real: Real) -> String {
    let mut s = String::from(match real {
        Real::Double => {
            "typedef double q_real;\n#define Q_C(x) x\n#define Q_FABS fabs\n#define Q_EXP exp\n#define Q_POW pow\n\
             #define Q_SQRT sqrt\n#define Q_COS cos\n#define Q_LOG log\n#define Q_FMIN fmin\n#define Q_FMAX fmax\n"
        }
        Real::Float => {
            "typedef float q_real;\n#define Q_C(x) x##f\n#define Q_FABS fabsf\n#define Q_EXP expf\n#define Q_POW powf\n\
             #define Q_SQRT sqrtf\n#define Q_COS cosf\n#define Q_LOG logf\n#define Q_FMIN fminf\n#define Q_FMAX fmaxf\n"
        }
    });
    let _ = writeln!(s, "#define Q_EPS {}", real.lit(crate::fuzzy::op::MACHEPS));
    let _ = writeln!(s, "#define Q_COVER {}\n", crate::fuzzy::grid::COVER);
    s
}

/// The definitions of the helpers in `needs`, in an order where each follows those it calls.
pub(crate) fn helpers(needs: &BTreeSet<&'static str>) -> String {
    let mut s = String::new();
    for h in runtime() {
        if needs.contains(h.name) {
            let _ = writeln!(s, "{}", h.code);
        }
    }
    s
}

/// `engine` as `static void FUNCTION(const double in[], double out[])` with its tables named
/// after `prefix`, and the helpers it needs: one of several KBs in one module.
pub(crate) fn static_function(
    engine: &Engine,
    function: &str,
    prefix: &str,
    real: Real,
) -> Result<(BTreeSet<&'static str>, String), ExportError> {
    let g = generate(engine, prefix, real)?;
    let text = format!(
        "/* the KB `{}` */\n{}static void {function}(const double in[], double out[]) {{\n{}}}\n",
        comment(&engine.name),
        g.tables,
        g.body
    );
    Ok((g.needs, text))
}

/// The checked engine's tables and body: the grid path's when the engine takes it with
/// triangles only, else the rules one by one.
fn generate<'e>(engine: &'e Engine, prefix: &str, real: Real) -> Result<Generator<'e>, ExportError> {
    let mut g = Generator {
        engine,
        real,
        needs: BTreeSet::new(),
        prefix: prefix.into(),
        tables: String::new(),
        body: String::new(),
    };
    let kinds = g.check()?;
    let grid = GridIndex::build(&engine.inputs, &engine.outputs, &engine.blocks);
    match grid.as_ref().and_then(GridIndex::fast3_view) {
        Some(v) if v.axes.iter().all(|a| a.entries.iter().all(|e| e.triangle.is_some())) => g.grid_body(&v),
        _ => g.eval_body(&kinds)?,
    }
    Ok(g)
}

fn unsupported(what: String) -> ExportError {
    ExportError::Unsupported(what)
}

/// The C helpers (`runtime.c`), in an order where each comes after those it calls; the
/// definitions use `q_real`, `Q_C(x)` for a literal and `Q_FABS`, `Q_FMIN`, … for the math
/// functions, which the prelude defines.
pub(super) const RUNTIME: &str = include_str!("runtime.c");

/// One helper of the C runtime.
#[derive(Debug)]
struct Helper {
    name: &'static str,
    /// The helpers it calls.
    needs: Vec<&'static str>,
    /// Its definition, without the marker, as it is copied into a module.
    code: &'static str,
}

/// The helpers of [`RUNTIME`], parsed once.
fn runtime() -> &'static [Helper] {
    static TABLE: OnceLock<Vec<Helper>> = OnceLock::new();
    TABLE.get_or_init(|| parse_runtime(RUNTIME))
}

/// The helpers of a runtime source: each marker line `/*@ NAME [needs DEP…] */` starts one,
/// which runs to the next marker (its last newline not included).
fn parse_runtime(text: &'static str) -> Vec<Helper> {
    let starts: Vec<usize> = text.match_indices("\n/*@ ").map(|(i, _)| i + 1).collect();
    let mut helpers = Vec::with_capacity(starts.len());
    for (k, &start) in starts.iter().enumerate() {
        let line_end = start + text[start..].find('\n').expect("a marker line ends");
        let marker = text[start + 4..line_end].strip_suffix(" */").expect("a marker ends with */");
        let (name, needs) = match marker.split_once(" needs ") {
            Some((name, deps)) => (name, deps.split(' ').collect()),
            None => (marker, Vec::new()),
        };
        let end = starts.get(k + 1).copied().unwrap_or(text.len());
        let code = text[line_end + 1..end].strip_suffix('\n').expect("a definition ends its line");
        helpers.push(Helper { name, needs, code });
    }
    helpers
}

fn tnorm_fn(t: TNorm) -> &'static str {
    match t {
        TNorm::Minimum => "q_t_minimum",
        TNorm::AlgebraicProduct => "q_t_algebraic_product",
        TNorm::BoundedDifference => "q_t_bounded_difference",
        TNorm::DrasticProduct => "q_t_drastic_product",
        TNorm::EinsteinProduct => "q_t_einstein_product",
        TNorm::HamacherProduct => "q_t_hamacher_product",
        TNorm::NilpotentMinimum => "q_t_nilpotent_minimum",
    }
}

fn snorm_fn(s: SNorm) -> &'static str {
    match s {
        SNorm::Maximum => "q_s_maximum",
        SNorm::AlgebraicSum => "q_s_algebraic_sum",
        SNorm::BoundedSum => "q_s_bounded_sum",
        SNorm::DrasticSum => "q_s_drastic_sum",
        SNorm::EinsteinSum => "q_s_einstein_sum",
        SNorm::HamacherSum => "q_s_hamacher_sum",
        SNorm::NilpotentMaximum => "q_s_nilpotent_maximum",
        SNorm::NormalizedSum => "q_s_normalized_sum",
        SNorm::UnboundedSum => "q_s_unbounded_sum",
    }
}

fn hedge_fn(h: Hedge) -> &'static str {
    match h {
        Hedge::Not => "q_h_not",
        Hedge::Very => "q_h_very",
        Hedge::Somewhat => "q_h_somewhat",
        Hedge::Extremely => "q_h_extremely",
        Hedge::Seldom => "q_h_seldom",
        Hedge::Any => "q_h_any",
    }
}

/// How an output's activations become its value.
#[derive(Clone, Copy, PartialEq)]
enum Weighted {
    /// Takagi–Sugeno: each activated term's constant or linear function.
    Sugeno,
    /// Tsukamoto: the abscissa where a monotonic term reaches the activation.
    Tsukamoto,
    /// Mamdani, Larsen: the implied terms aggregated at the sample points, then reduced.
    Integral(Defuzzifier),
}

/// The largest resolution generated (its tables are `resolution` values per concluded term).
const MAX_C_RESOLUTION: usize = 4096;

struct Generator<'e> {
    engine: &'e Engine,
    real: Real,
    needs: BTreeSet<&'static str>,
    /// Prefix of the static tables' names (several KBs share a module in `gate export-c`).
    prefix: String,
    /// Static tables the body reads (the grid path's).
    tables: String,
    body: String,
}

impl Generator<'_> {
    fn lit(&self, x: f64) -> String {
        self.real.lit(x)
    }

    fn need(&mut self, helper: &'static str) {
        if self.needs.insert(helper)
            && let Some(h) = runtime().iter().find(|h| h.name == helper)
        {
            for d in &h.needs {
                self.need(d);
            }
        }
    }

    /// What the generator cannot express, before any code is written; else how each output
    /// reads its activations (`None` for a disabled one).
    fn check(&self) -> Result<Vec<Option<Weighted>>, ExportError> {
        let e = self.engine;
        if e.inputs.is_empty() {
            return Err(unsupported("the KB has no inputs".into()));
        }
        if e.outputs.is_empty() {
            return Err(unsupported("the KB has no outputs".into()));
        }
        for v in &e.inputs {
            for t in &v.terms {
                check_term(&format!("input `{}`", v.name), t)?;
            }
        }
        let mut kinds = Vec::with_capacity(e.outputs.len());
        for o in &e.outputs {
            if !o.enabled {
                kinds.push(None);
                continue;
            }
            let what = format!("output `{}`", o.name);
            if let NoRuleFired::HoldPrevious(_) = o.no_rule_fired {
                return Err(unsupported(format!(
                    "{what}: lock-previous (the output keeps its last value, state that NAME_eval has none of)"
                )));
            }
            for t in &o.terms {
                check_term(&what, t)?;
            }
            kinds.push(Some(weighted(o)?));
        }
        Ok(kinds)
    }

    /// The statements of `NAME_eval`, each output read as `kinds` says.
    fn eval_body(&mut self, kinds: &[Option<Weighted>]) -> Result<(), ExportError> {
        let e = self.engine;
        let mut b = String::new();
        self.lock_inputs(&mut b);
        // The memberships the rules read, once each.
        let mut used: BTreeSet<(usize, usize)> = BTreeSet::new();
        for block in e.blocks.iter().filter(|b| b.enabled) {
            for r in &block.rules {
                collect_terms(&r.antecedent, e, &mut used);
            }
        }
        let slots: Vec<(usize, usize)> = used.into_iter().collect();
        if !slots.is_empty() {
            let _ = writeln!(b, "    q_real m[{}];", slots.len());
        }
        for (k, &(i, t)) in slots.iter().enumerate() {
            let term = &e.inputs[i].terms[t];
            let call = self.membership(term, &format!("x[{i}]"));
            let _ = writeln!(
                b,
                "    m[{k}] = isnan(x[{i}]) ? NAN : {call}; /* {}.{} */",
                comment(&e.inputs[i].name),
                comment(&term.name)
            );
        }
        // Per output: Σ w·z, Σ w and the number of activations.
        let concluded: Vec<bool> = (0..e.outputs.len())
            .map(|j| {
                e.outputs[j].enabled
                    && e.blocks
                        .iter()
                        .filter(|b| b.enabled)
                        .any(|b| b.rules.iter().any(|r| r.consequent.iter().any(|c| c.output == j)))
            })
            .collect();
        let any_rule = e.blocks.iter().any(|b| b.enabled && !b.rules.is_empty());
        let samples: Vec<Vec<f64>> = e
            .outputs
            .iter()
            .map(|o| match o.defuzzifier.and_then(|d| d.resolution()) {
                Some(n) if (o.min + o.max).is_finite() && n <= MAX_C_RESOLUTION => {
                    e.semantics.sample_points(o.min, o.max, n)
                }
                _ => Vec::new(),
            })
            .collect();
        for (j, &c) in concluded.iter().enumerate() {
            if !c {
                continue;
            }
            if let Some(Weighted::Integral(_)) = kinds[j] {
                let n = samples[j].len();
                let _ = writeln!(b, "    int n{j} = 0, bad{j} = 0;");
                if n > 0 {
                    let _ = writeln!(b, "    int lo{j} = {n}, hi{j} = 0, k{j};");
                    let _ = writeln!(b, "    q_real ys{j}[{n}];");
                    let _ = writeln!(b, "    for (k{j} = 0; k{j} < {n}; k{j}++) ys{j}[k{j}] = Q_C(0.0);");
                    let _ = writeln!(b, "    (void)q_{p}xs{j};", p = self.prefix);
                    let xs = samples[j].iter().map(|&x| self.lit(x)).collect::<Vec<_>>().join(", ");
                    let _ = writeln!(self.tables, "/* {}: the sample points */", comment(&e.outputs[j].name));
                    let _ = writeln!(self.tables, "static const q_real q_{p}xs{j}[{n}] = {{{xs}}};", p = self.prefix);
                }
            } else {
                let _ = writeln!(b, "    q_real s{j} = Q_C(0.0), w{j} = Q_C(0.0);");
                let _ = writeln!(b, "    int n{j} = 0;");
            }
        }
        let mut tabled: BTreeSet<(usize, usize, String)> = BTreeSet::new();
        // The terms of outputs that rules read (chained inference): their running degree.
        let mut read_sets: BTreeSet<(usize, usize)> = BTreeSet::new();
        for block in e.blocks.iter().filter(|b| b.enabled) {
            for r in &block.rules {
                collect_output_terms(&r.antecedent, &mut read_sets);
            }
        }
        for (o, t) in &read_sets {
            let _ = writeln!(b, "    q_real f{o}_{t} = Q_C(0.0);");
        }
        if any_rule {
            let _ = writeln!(b, "    q_real d;");
        }
        let threshold = match e.semantics {
            Semantics::Fuzzylite => format!("d >= {}", self.lit(crate::fuzzy::op::MACHEPS)),
            Semantics::Matlab => format!("d > {}", self.lit(0.0)),
        };
        let index = |i: usize, t: usize| slots.binary_search(&(i, t)).unwrap_or(0);
        for block in e.blocks.iter().filter(|b| b.enabled) {
            let _ = writeln!(b, "    /* {} */", comment(&block_label(block)));
            let mut degrees = Vec::with_capacity(block.rules.len());
            let mut triggers = Vec::with_capacity(block.rules.len());
            for r in &block.rules {
                let antecedent = self.antecedent(block, &r.antecedent, &index);
                degrees.push(if r.weight == 1.0 {
                    antecedent
                } else {
                    format!("{} * {antecedent}", self.lit(r.weight))
                });
                // The rule's conclusions at degree `d` (fuzzylite's `Rule::trigger`: a
                // conclusion's hedges modify `d` for it and the ones after it; under MATLAB's
                // semantics each conclusion is independent, and its hedges modify the set of
                // an integral output or the degree `dh` of a weighted one).
                let mut t = String::new();
                for c in &r.consequent {
                    let out = &e.outputs[c.output];
                    if !out.enabled {
                        continue;
                    }
                    let j = c.output;
                    let integral = matches!(kinds[j], Some(Weighted::Integral(_)));
                    let matlab = e.semantics == Semantics::Matlab;
                    let (restore, set_hedges): (bool, &[Hedge]) = if !matlab {
                        for h in c.hedges.iter().rev() {
                            self.need(hedge_fn(*h));
                            let _ = writeln!(t, "        d = {}(d);", hedge_fn(*h));
                        }
                        (false, &[])
                    } else if c.hedges.is_empty() {
                        (false, &[])
                    } else if integral {
                        (false, &c.hedges)
                    } else {
                        // The degree hedged for this conclusion only.
                        let dh = self.hedged(&c.hedges, "d".into());
                        let _ = writeln!(t, "        {{ const q_real d_rule = d; d = {dh};");
                        (true, &[])
                    };
                    if read_sets.contains(&(j, c.term)) && set_hedges.is_empty() {
                        let term = c.term;
                        let update = match out.aggregation {
                            Some(agg) => {
                                let f = snorm_fn(agg);
                                self.need(f);
                                format!("f{j}_{term} = {f}(f{j}_{term}, d);")
                            }
                            None => format!("f{j}_{term} += d;"),
                        };
                        let _ = writeln!(t, "        {update}");
                    }
                    if integral {
                        let acc = self.accumulate(j, c.term, set_hedges, block.implication, &samples[j], &mut tabled);
                        let _ = writeln!(t, "        {acc}");
                    } else {
                        let z = self.conclusion(&out.terms[c.term], kinds[j])?;
                        let _ = writeln!(t, "        s{j} += d * {z}; w{j} += d; n{j}++;");
                    }
                    if restore {
                        let _ = writeln!(t, "        d = d_rule; }}");
                    }
                }
                triggers.push(t);
            }
            self.activate(&mut b, block, &degrees, &triggers, &threshold);
        }
        self.finish_outputs(&mut b, &concluded, kinds, &samples);
        self.body = b;
        Ok(())
    }

    /// A block's activation: which rules fire, in which order, at which degree (the
    /// evaluator's `activate_block`). `degrees[k]` is rule k's degree expression, `triggers[k]`
    /// its conclusions at degree `d`.
    fn activate(
        &mut self,
        b: &mut String,
        block: &crate::fuzzy::RuleBlock,
        degrees: &[String],
        triggers: &[String],
        fires: &str,
    ) {
        let n = degrees.len();
        let fire = |b: &mut String, k: usize| {
            let _ = writeln!(b, "    if ({fires}) {{\n{}    }}", triggers[k]);
        };
        match block.activation {
            Activation::General => {
                for (k, deg) in degrees.iter().enumerate() {
                    let _ = writeln!(b, "    d = {deg};");
                    fire(b, k);
                }
            }
            Activation::Threshold { comparison, value } => {
                use crate::fuzzy::Comparison as C;
                let (f, negate) = match comparison {
                    C::Lt => ("q_lt", ""),
                    C::Le => ("q_le", ""),
                    C::Eq => ("q_eq", ""),
                    C::Ne => ("q_eq", "!"),
                    C::Ge => ("q_ge", ""),
                    C::Gt => ("q_gt", ""),
                };
                self.need(f);
                for (k, deg) in degrees.iter().enumerate() {
                    let _ = writeln!(b, "    d = {deg};");
                    let _ = writeln!(b, "    if ({negate}{f}(d, {})) {{", self.lit(value));
                    fire(b, k);
                    let _ = writeln!(b, "    }}");
                }
            }
            Activation::First { n: count, threshold } | Activation::Last { n: count, threshold } => {
                self.need("q_ge");
                let _ = writeln!(b, "    {{\n    int fired = 0;");
                let order: Vec<usize> = if matches!(block.activation, Activation::First { .. }) {
                    (0..n).collect()
                } else {
                    (0..n).rev().collect()
                };
                for k in order {
                    let _ = writeln!(b, "    d = {};", degrees[k]);
                    let _ = writeln!(
                        b,
                        "    if (fired < {count} && {fires} && q_ge(d, {})) {{\n        fired++;",
                        self.lit(threshold)
                    );
                    fire(b, k);
                    let _ = writeln!(b, "    }}");
                }
                let _ = writeln!(b, "    (void)fired;\n    }}");
            }
            Activation::Proportional => {
                let _ = writeln!(b, "    {{\n    q_real dg[{}], sum = Q_C(0.0);", n.max(1));
                for (k, deg) in degrees.iter().enumerate() {
                    let _ = writeln!(b, "    dg[{k}] = {deg};\n    sum += dg[{k}];");
                }
                let _ = writeln!(b, "    if (sum > Q_C(0.0)) {{");
                for k in 0..n {
                    let _ = writeln!(b, "    d = dg[{k}] / sum;");
                    fire(b, k);
                }
                let _ = writeln!(b, "    }}\n    (void)dg;\n    }}");
            }
            Activation::Highest(count) | Activation::Lowest(count) => {
                // Every degree first; the rules that fire, in the order fuzzylite's
                // std::priority_queue pops them (ties included); the first `count` of them.
                let highest = matches!(block.activation, Activation::Highest(_));
                self.need(if highest { "q_pq_highest" } else { "q_pq_lowest" });
                let m = n.max(1);
                let _ =
                    writeln!(b, "    {{\n    q_real dg[{m}];\n    int items[{m}], heap[{m}], order[{m}], ni = 0, r;");
                for (k, deg) in degrees.iter().enumerate() {
                    let _ = writeln!(b, "    dg[{k}] = {deg};");
                    let _ = writeln!(b, "    d = dg[{k}];\n    if ({fires}) items[ni++] = {k};");
                }
                let f = if highest { "q_pq_highest" } else { "q_pq_lowest" };
                let _ = writeln!(b, "    {f}(dg, items, ni, heap, order);");
                let _ = writeln!(
                    b,
                    "    for (r = 0; r < ni && r < {count}; r++) {{\n    d = dg[order[r]];\n    switch (order[r]) {{"
                );
                for k in 0..n {
                    let _ = writeln!(b, "    case {k}:");
                    fire(b, k);
                    let _ = writeln!(b, "    break;");
                }
                let _ = writeln!(b, "    default: break;\n    }}\n    }}\n    (void)heap;\n    }}");
            }
        }
    }

    /// One activation of term `t` of integral output `j` at degree `d`: `ys = S(ys, I(μ, d))`
    /// over the samples where the term is not zero (all of them for a NaN degree or the
    /// nilpotent maximum), as [`Evaluator`](crate::fuzzy::Evaluator) does, with the term's
    /// memberships at the samples tabulated.
    fn accumulate(
        &mut self,
        j: usize,
        t: usize,
        hedges: &[Hedge],
        implication: Option<TNorm>,
        xs: &[f64],
        tabled: &mut BTreeSet<(usize, usize, String)>,
    ) -> String {
        let out = &self.engine.outputs[j];
        let n = xs.len();
        let (Some(imp), Some(agg)) = (implication, out.aggregation) else {
            // fuzzylite's value without an implication (or aggregation) is NaN.
            return format!("n{j}++; bad{j} = 1;");
        };
        if n == 0 {
            return format!("n{j}++;");
        }
        let term = &out.terms[t];
        // The set a MATLAB conclusion's hedges modify (`not`: 1 − μ) is tabled apart.
        let values: Vec<f64> = xs.iter().map(|&x| Hedge::apply_all(hedges, term.membership(x))).collect();
        let start = values.iter().position(|&m| m != 0.0).unwrap_or(n);
        let end = values.iter().rposition(|&m| m != 0.0).map_or(start, |i| i + 1);
        let suffix: String = hedges.iter().map(|h| format!("_{h}")).collect();
        if tabled.insert((j, t, suffix.clone())) {
            let list = values.iter().map(|&v| self.lit(v)).collect::<Vec<_>>().join(", ");
            let modified: String = hedges.iter().map(|h| format!("{h} ")).collect();
            let _ = writeln!(
                self.tables,
                "/* {}.{modified}{} at the sample points */",
                comment(&out.name),
                comment(&term.name)
            );
            let _ =
                writeln!(self.tables, "static const q_real q_{p}mt{j}_{t}{suffix}[{n}] = {{{list}}};", p = self.prefix);
        }
        let (imp_f, agg_f) = (tnorm_fn(imp), snorm_fn(agg));
        self.need(imp_f);
        self.need(agg_f);
        let (s, e) = if agg == SNorm::NilpotentMaximum { (0, n) } else { (start, end) };
        format!(
            "{{ int s = isnan(d) ? 0 : {s}, e = isnan(d) ? {n} : {e}, k; n{j}++; if (s < lo{j}) lo{j} = s; if (e > hi{j}) hi{j} = e; \
             for (k = s; k < e; k++) ys{j}[k] = {agg_f}(ys{j}[k], {imp_f}(q_{p}mt{j}_{t}{suffix}[k], d)); }}",
            p = self.prefix
        )
    }

    /// `x[]`: the inputs, range-locked where the KB says so.
    fn lock_inputs(&mut self, b: &mut String) {
        let e = self.engine;
        let _ = writeln!(b, "    q_real x[{}];", e.inputs.len());
        let _ = writeln!(b, "    (void)x;");
        for (i, v) in e.inputs.iter().enumerate() {
            if v.lock_range {
                self.need("q_bound");
                let _ = writeln!(
                    b,
                    "    x[{i}] = q_bound((q_real)in[{i}], {}, {}); /* {} */",
                    self.lit(v.min),
                    self.lit(v.max),
                    comment(&v.name)
                );
            } else {
                let _ = writeln!(b, "    x[{i}] = (q_real)in[{i}]; /* {} */", comment(&v.name));
            }
        }
    }

    /// `out[]` from each output's sums `s`, `w` and activation count `n`: the weighted value,
    /// or the no-rule-fired value, range-locked where the KB says so.
    fn finish_outputs(&mut self, b: &mut String, concluded: &[bool], kinds: &[Option<Weighted>], samples: &[Vec<f64>]) {
        let e = self.engine;
        for (j, out) in e.outputs.iter().enumerate() {
            if !out.enabled {
                let _ = writeln!(b, "    out[{j}] = NAN; /* {} (disabled) */", comment(&out.name));
                continue;
            }
            let fallback = match out.no_rule_fired {
                NoRuleFired::Value(v) | NoRuleFired::HoldPrevious(v) => self.lit(v),
                NoRuleFired::MidRange => format!("Q_C(0.5) * ({} + {})", self.lit(out.min), self.lit(out.max)),
            };
            let integral = match kinds.get(j) {
                Some(Some(Weighted::Integral(d))) => Some(*d),
                _ => None,
            };
            let value = if let (true, Some(d)) = (concluded[j], integral) {
                let n = samples[j].len();
                if n == 0 || out.aggregation.is_none() {
                    format!("(n{j} == 0) ? {fallback} : NAN")
                } else {
                    let (min, max) = (self.lit(out.min), self.lit(out.max));
                    let range = format!("lo{j}, hi{j} > lo{j} ? hi{j} : lo{j}");
                    match e.semantics {
                        Semantics::Fuzzylite => {
                            let call = match d {
                                Defuzzifier::Centroid(_) => {
                                    format!("q_centroid(q_{p}xs{j}, ys{j}, {range})", p = self.prefix)
                                }
                                Defuzzifier::Bisector(_) => format!("q_bisector(ys{j}, {n}, {min}, {max})"),
                                Defuzzifier::SmallestOfMaximum(_) => {
                                    format!("q_som(q_{p}xs{j}, ys{j}, {n}, {min})", p = self.prefix)
                                }
                                Defuzzifier::LargestOfMaximum(_) => {
                                    format!("q_lom(q_{p}xs{j}, ys{j}, {n}, {max})", p = self.prefix)
                                }
                                _ => format!("q_mom(q_{p}xs{j}, ys{j}, {n}, {min}, {max})", p = self.prefix),
                            };
                            self.need(match d {
                                Defuzzifier::Centroid(_) => "q_centroid",
                                Defuzzifier::Bisector(_) => "q_bisector",
                                Defuzzifier::SmallestOfMaximum(_) => "q_som",
                                Defuzzifier::LargestOfMaximum(_) => "q_lom",
                                _ => "q_mom",
                            });
                            format!("(n{j} == 0) ? {fallback} : bad{j} ? NAN : {call}")
                        }
                        Semantics::Matlab => {
                            let (f, mode) = match d {
                                Defuzzifier::Centroid(_) => ("q_m_centroid", None),
                                Defuzzifier::Bisector(_) => ("q_m_bisector", None),
                                Defuzzifier::SmallestOfMaximum(_) => ("q_m_maxima", Some(0)),
                                Defuzzifier::MeanOfMaximum(_) => ("q_m_maxima", Some(1)),
                                _ => ("q_m_maxima", Some(2)),
                            };
                            self.need(f);
                            let mode = mode.map(|m| format!(", {m}")).unwrap_or_default();
                            let _ = writeln!(b, "    q_real v{j} = Q_C(0.0);");
                            let _ = writeln!(
                                b,
                                "    int ok{j} = n{j} > 0 && !bad{j} && {f}(q_{p}xs{j}, ys{j}, {range}{mode}, &v{j});",
                                p = self.prefix
                            );
                            format!("(n{j} == 0) ? {fallback} : bad{j} ? NAN : ok{j} ? v{j} : {fallback}")
                        }
                    }
                }
            } else if concluded[j] {
                let average = matches!(out.defuzzifier, Some(Defuzzifier::WeightedAverage(_)));
                let raw = if out.defuzzifier.is_none() {
                    "NAN".to_string()
                } else if average {
                    format!("s{j} / w{j}")
                } else {
                    format!("s{j}")
                };
                let empty = match e.semantics {
                    Semantics::Fuzzylite => format!("n{j} == 0"),
                    Semantics::Matlab if out.defuzzifier.is_some() => format!("n{j} == 0 || w{j} == Q_C(0.0)"),
                    Semantics::Matlab => format!("n{j} == 0"),
                };
                format!("({empty}) ? {fallback} : {raw}")
            } else {
                fallback
            };
            let value = if out.lock_range {
                self.need("q_bound");
                format!("q_bound({value}, {}, {})", self.lit(out.min), self.lit(out.max))
            } else {
                value
            };
            let _ = writeln!(b, "    out[{j}] = (double)({value}); /* {} */", comment(&out.name));
        }
    }

    /// The statements of `NAME_eval` for a grid KB on the engine's three-input path: its
    /// tables (each input's terms in support order, the cell table of weights and constants)
    /// and its loops — the covering terms of each input, then only the cells they span, in
    /// the engine's order. A NaN input, or more than [`COVER`](crate::fuzzy::grid::COVER)
    /// terms covering one, takes the rules one by one from the same table (the general path).
    fn grid_body(&mut self, v: &crate::fuzzy::grid::Fast3View<'_>) {
        let e = self.engine;
        let n_out = v.averages.len();
        let width = 1 + n_out;
        let real = self.real;
        let p = self.prefix.clone();
        let list = |xs: &mut dyn Iterator<Item = String>| xs.collect::<Vec<_>>().join(", ");
        let mut t = String::new();
        for (i, a) in v.axes.iter().enumerate() {
            let n = a.entries.len();
            let _ = writeln!(t, "/* {}: terms in the order of their supports */", comment(&e.inputs[i].name));
            let _ = writeln!(
                t,
                "static const q_real q_{p}lo{i}[{n}] = {{{}}};",
                list(&mut a.entries.iter().map(|e| real.lit(e.lo)))
            );
            let _ = writeln!(
                t,
                "static const q_real q_{p}hi{i}[{n}] = {{{}}};",
                list(&mut a.hi.iter().map(|&x| real.lit(x)))
            );
            let _ = writeln!(
                t,
                "static const long q_{p}off{i}[{n}] = {{{}}};",
                list(&mut a.entries.iter().map(|e| e.offset.to_string()))
            );
            let tri = a.entries.iter().map(|e| {
                let abch = e.triangle.unwrap_or([f64::NAN; 4]);
                format!("{{{}}}", list(&mut abch.iter().map(|&x| real.lit(x))))
            });
            let _ = writeln!(t, "static const q_real q_{p}tri{i}[{n}][4] = {{{}}};", list(&mut tri.into_iter()));
        }
        let _ = writeln!(t, "/* per cell: the rule's weight (NAN: no rule) and its {n_out} constants */");
        let _ = writeln!(t, "static const q_real q_{p}cells[{}] = {{", v.table.len());
        for row in v.table.chunks(width) {
            let _ = writeln!(t, "    {},", list(&mut row.iter().map(|&x| real.lit(x))));
        }
        let _ = writeln!(t, "}};");
        let _ = writeln!(t, "/* the cell of each rule, in rule order */");
        let _ = writeln!(
            t,
            "static const long q_{p}rule_cells[{}] = {{{}}};",
            v.rule_cells.len(),
            list(&mut v.rule_cells.iter().map(|c| c.to_string()))
        );
        self.need("q_triangle");
        self.need("q_cover");
        self.tables = t;

        let tn = |me: &mut Self, a: &str, b: &str| -> String {
            match v.conjunction {
                Some(c) => {
                    let f = tnorm_fn(c);
                    me.need(f);
                    format!("{f}({a}, {b})")
                }
                None => "NAN".into(),
            }
        };
        let fires = match e.semantics {
            Semantics::Fuzzylite => format!("d >= {}", self.lit(crate::fuzzy::op::MACHEPS)),
            Semantics::Matlab => format!("d > {}", self.lit(0.0)),
        };
        let mut add = String::new();
        for j in 0..n_out {
            let _ = write!(add, " s{j} += d * row[{}]; w{j} += d; n{j}++;", 1 + j);
        }
        let n: Vec<usize> = v.axes.iter().map(|a| a.entries.len()).collect();
        let mut b = String::new();
        self.lock_inputs(&mut b);
        for j in 0..n_out {
            let _ = writeln!(b, "    q_real s{j} = Q_C(0.0), w{j} = Q_C(0.0);");
            let _ = writeln!(b, "    int n{j} = 0;");
        }
        let _ = writeln!(b, "    q_real d;");
        let _ =
            writeln!(b, "    long o[3][Q_COVER];\n    q_real mu[3][Q_COVER];\n    int c[3] = {{-1, -1, -1}}, i, j, k;");
        let _ = writeln!(b, "    int grid = !isnan(x[0]) && !isnan(x[1]) && !isnan(x[2]);");
        let _ = writeln!(
            b,
            "    if (grid) c[0] = q_cover({}, q_{p}lo0, q_{p}hi0, q_{p}tri0, q_{p}off0, x[0], o[0], mu[0]);",
            n[0]
        );
        let _ = writeln!(
            b,
            "    if (grid && c[0] > 0) c[1] = q_cover({}, q_{p}lo1, q_{p}hi1, q_{p}tri1, q_{p}off1, x[1], o[1], mu[1]);",
            n[1]
        );
        let _ = writeln!(
            b,
            "    if (grid && c[0] > 0 && c[1] > 0) c[2] = q_cover({}, q_{p}lo2, q_{p}hi2, q_{p}tri2, q_{p}off2, x[2], o[2], mu[2]);",
            n[2]
        );
        let _ = writeln!(b, "    /* no term covers an input: no rule fires; more than Q_COVER: the general path */");
        let _ = writeln!(b, "    grid = grid && c[0] >= 0 && (c[0] == 0 || (c[1] >= 0 && (c[1] == 0 || c[2] >= 0)));");
        let _ = writeln!(b, "    if (grid) {{");
        let _ = writeln!(b, "        for (i = 0; i < c[0] && c[1] > 0 && c[2] > 0; i++) {{");
        let _ = writeln!(b, "            for (j = 0; j < c[1]; j++) {{");
        let _ = writeln!(b, "                long ab = o[0][i] + o[1][j];");
        let dab = tn(self, "mu[0][i]", "mu[1][j]");
        let _ = writeln!(b, "                q_real dab = {dab};");
        let _ = writeln!(b, "                for (k = 0; k < c[2]; k++) {{");
        let _ = writeln!(b, "                    const q_real *row = q_{p}cells + ab + o[2][k];");
        let d = tn(self, "dab", "mu[2][k]");
        let _ = writeln!(b, "                    d = row[0] * {d};");
        let _ = writeln!(b, "                    if ({fires}) {{{add} }}");
        let _ = writeln!(b, "                }}\n            }}\n        }}");
        let _ = writeln!(b, "    }} else {{");
        let _ = writeln!(b, "        long r;");
        let _ = writeln!(b, "        q_real m0[{}], m1[{}], m2[{}];", n[0], n[1], n[2]);
        for (i, var) in e.inputs.iter().enumerate() {
            for (k, term) in var.terms.iter().enumerate() {
                let call = self.membership(term, &format!("x[{i}]"));
                let _ = writeln!(b, "        m{i}[{k}] = isnan(x[{i}]) ? NAN : {call};");
            }
        }
        let _ = writeln!(b, "        for (r = 0; r < {}; r++) {{", v.rule_cells.len());
        let _ = writeln!(b, "            long cell = q_{p}rule_cells[r];");
        let _ = writeln!(b, "            const q_real *row = q_{p}cells + cell * {width};");
        let s = v.strides;
        let ab = tn(self, &format!("m0[cell / {} % {}]", s[0], n[0]), &format!("m1[cell / {} % {}]", s[1], n[1]));
        let abc = tn(self, &ab, &format!("m2[cell / {} % {}]", s[2], n[2]));
        let _ = writeln!(b, "            d = row[0] * {abc};");
        let _ = writeln!(b, "            if ({fires}) {{{add} }}");
        let _ = writeln!(b, "        }}\n    }}");
        self.finish_outputs(&mut b, &vec![true; n_out], &[], &[]);
        self.body = b;
    }

    /// The C expression of an antecedent's degree.
    fn antecedent(
        &mut self,
        block: &crate::fuzzy::RuleBlock,
        a: &Antecedent,
        index: &dyn Fn(usize, usize) -> usize,
    ) -> String {
        match a {
            Antecedent::Is(p) => {
                if p.hedges.last() == Some(&Hedge::Any) {
                    return self.hedged(&p.hedges, "NAN".into());
                }
                let i = match p.var {
                    VarRef::Input(i) => i,
                    VarRef::Output(o) => {
                        // The degree of the term in the output's fuzzy set as it stands.
                        if !self.engine.outputs[o].enabled {
                            return self.lit(0.0);
                        }
                        return self.hedged(&p.hedges, format!("f{o}_{}", p.term.unwrap_or(0)));
                    }
                };
                if !self.engine.inputs[i].enabled {
                    return self.lit(0.0);
                }
                let mu = format!("m[{}]", index(i, p.term.unwrap_or(0)));
                self.hedged(&p.hedges, mu)
            }
            Antecedent::And(l, r) | Antecedent::Or(l, r) => {
                let (l, r) = (self.antecedent(block, l, index), self.antecedent(block, r, index));
                let f = match a {
                    Antecedent::And(..) => block.conjunction.map(tnorm_fn),
                    _ => block.disjunction.map(snorm_fn),
                };
                match f {
                    Some(f) => {
                        self.need(f);
                        format!("{f}({l}, {r})")
                    }
                    None => "NAN".into(),
                }
            }
        }
    }

    /// `hedges` applied right to left to `x`.
    fn hedged(&mut self, hedges: &[Hedge], x: String) -> String {
        hedges.iter().rev().fold(x, |acc, h| {
            let f = hedge_fn(*h);
            self.need(f);
            format!("{f}({acc})")
        })
    }

    /// A term's membership of `x` (not NaN) as a call.
    fn membership(&mut self, term: &Term, x: &str) -> String {
        let real = self.real;
        let l = move |v: f64| real.lit(v);
        let h = l(term.height);
        let (f, args): (&'static str, Vec<f64>) = match term.shape {
            Shape::Triangle { a, b, c } => ("q_triangle", vec![a, b, c]),
            Shape::Trapezoid { a, b, c, d } => ("q_trapezoid", vec![a, b, c, d]),
            Shape::Rectangle { start, end } => ("q_rectangle", vec![start, end]),
            Shape::Gaussian { mean, sd } => ("q_gaussian", vec![mean, sd]),
            Shape::GaussianProduct { mean_a, sd_a, mean_b, sd_b } => {
                ("q_gaussian_product", vec![mean_a, sd_a, mean_b, sd_b])
            }
            Shape::Bell { center, width, slope } => ("q_bell", vec![center, width, slope]),
            Shape::Sigmoid { inflection, slope } => ("q_sigmoid", vec![inflection, slope]),
            Shape::SigmoidDifference { left, rising, falling, right } => {
                ("q_sigmoid_difference", vec![left, rising, falling, right])
            }
            Shape::SigmoidProduct { left, rising, falling, right } => {
                ("q_sigmoid_product", vec![left, rising, falling, right])
            }
            Shape::PiShape { bottom_left, top_left, top_right, bottom_right } => {
                ("q_pi_shape", vec![bottom_left, top_left, top_right, bottom_right])
            }
            Shape::SShape { start, end } => ("q_s_shape", vec![start, end]),
            Shape::ZShape { start, end } => ("q_z_shape", vec![start, end]),
            Shape::Ramp { start, end } => ("q_ramp", vec![start, end]),
            Shape::Cosine { center, width } => ("q_cosine", vec![center, width]),
            Shape::Spike { center, width } => ("q_spike", vec![center, width]),
            Shape::Concave { inflection, end } => ("q_concave", vec![inflection, end]),
            Shape::Discrete(ref xy) => {
                self.need("q_discrete");
                let xs: Vec<String> = xy.iter().map(|p| l(p.0)).collect();
                let ys: Vec<String> = xy.iter().map(|p| l(p.1)).collect();
                return format!(
                    "{h} * q_discrete((const q_real[]){{{}}}, (const q_real[]){{{}}}, {}, {x})",
                    xs.join(", "),
                    ys.join(", "),
                    xy.len()
                );
            }
            Shape::Constant(v) => return l(v),
            Shape::Linear(ref c) => return l(c.last().copied().unwrap_or(0.0)),
            // Refused by `check`.
            Shape::Function(_) => return "NAN".into(),
        };
        self.need(f);
        let args: Vec<String> = args.into_iter().map(l).collect();
        format!("{f}({x}, {}, {h})", args.join(", "))
    }

    /// The value `z` an activated output term contributes at degree `d`.
    fn conclusion(&mut self, term: &Term, kind: Option<Weighted>) -> Result<String, ExportError> {
        let real = self.real;
        let l = move |v: f64| real.lit(v);
        Ok(match (kind, &term.shape) {
            (_, Shape::Constant(v)) => l(*v),
            (_, Shape::Linear(c)) => {
                // Σ cᵢ·xᵢ over the inputs, then the constant (`term::linear`).
                let n = self.engine.inputs.len();
                let mut sum = l(0.0);
                for (i, ci) in c.iter().take(n).enumerate() {
                    sum = format!("({sum} + {} * x[{i}])", l(*ci));
                }
                if c.len() > n {
                    sum = format!("({sum} + {})", l(c[c.len() - 1]));
                }
                sum
            }
            (Some(Weighted::Tsukamoto), shape) => {
                let h = l(term.height);
                match *shape {
                    Shape::Ramp { start, end } => {
                        format!("({} + ({} - {}) * d / {h})", l(start), l(end), l(start))
                    }
                    Shape::Sigmoid { inflection, slope } => {
                        format!("({} + Q_LOG({h} / d - Q_C(1.0)) / -{})", l(inflection), l(slope))
                    }
                    Shape::Concave { inflection, end } => {
                        format!(
                            "({h} * ({} - {}) / d + Q_C(2.0) * {} - {})",
                            l(inflection),
                            l(end),
                            l(end),
                            l(inflection)
                        )
                    }
                    Shape::SShape { start, end } => {
                        let (a, b) = (l(start), l(end));
                        format!(
                            "((d / {h}) <= Q_C(0.5) ? {a} + ({b} - {a}) * Q_SQRT((d / {h}) / Q_C(2.0)) : {b} - ({b} - {a}) * Q_SQRT((Q_C(1.0) - d / {h}) / Q_C(2.0)))"
                        )
                    }
                    Shape::ZShape { start, end } => {
                        let (a, b) = (l(start), l(end));
                        format!(
                            "((d / {h}) >= Q_C(0.5) ? {a} + ({b} - {a}) * Q_SQRT((Q_C(1.0) - d / {h}) / Q_C(2.0)) : {b} - ({b} - {a}) * Q_SQRT((d / {h}) / Q_C(2.0)))"
                        )
                    }
                    _ => self.degree_membership(term),
                }
            }
            _ => self.degree_membership(term),
        })
    }

    /// The membership of the activation degree `d` itself (fuzzylite's value of a
    /// non-constant consequent).
    fn degree_membership(&mut self, term: &Term) -> String {
        let call = self.membership(term, "d");
        format!("(isnan(d) ? NAN : {call})")
    }

    fn header(&self, name: &str) -> String {
        let e = self.engine;
        let guard = super::header_guard(name);
        let mut h = String::new();
        let _ = writeln!(
            h,
            "/* {name}.h: the fuzzy knowledge base `{}` as C99, generated by qfi {} ({} arithmetic).",
            comment(&e.name),
            env!("CARGO_PKG_VERSION"),
            self.real
        );
        let _ = writeln!(h, " * Regenerate with `qfi kb export-c`; do not edit. */");
        let _ = writeln!(h, "#ifndef {guard}\n#define {guard}\n");
        let _ = writeln!(h, "#define {name}_INPUTS {}\n#define {name}_OUTPUTS {}\n", e.inputs.len(), e.outputs.len());
        let _ = writeln!(h, "/* Names and ranges, in the order of in[] and out[]. */");
        let _ = writeln!(h, "extern const char *const {name}_input_names[{name}_INPUTS];");
        let _ = writeln!(h, "extern const double {name}_input_min[{name}_INPUTS];");
        let _ = writeln!(h, "extern const double {name}_input_max[{name}_INPUTS];");
        let _ = writeln!(h, "extern const char *const {name}_output_names[{name}_OUTPUTS];");
        let _ = writeln!(h, "extern const double {name}_output_min[{name}_OUTPUTS];");
        let _ = writeln!(h, "extern const double {name}_output_max[{name}_OUTPUTS];\n");
        let _ = writeln!(h, "/* One inference: in[{name}_INPUTS] to out[{name}_OUTPUTS]. No state, no allocation. */");
        let _ = writeln!(h, "void {name}_eval(const double in[], double out[]);\n");
        let _ = writeln!(h, "#endif");
        h
    }

    fn source(&self, name: &str) -> String {
        let e = self.engine;
        let mut s = String::new();
        let _ = writeln!(s, "/* {name}.c: generated by qfi {}; do not edit. */", env!("CARGO_PKG_VERSION"));
        let _ = writeln!(s, "#include <math.h>\n#include \"{name}.h\"\n");
        s.push_str(&prelude(self.real));
        let names = |v: Vec<&str>| v.into_iter().map(c_string).collect::<Vec<_>>().join(", ");
        let nums = |v: Vec<f64>| v.into_iter().map(|x| Real::Double.lit(x)).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "const char *const {name}_input_names[{name}_INPUTS] = {{{}}};",
            names(e.inputs.iter().map(|v| v.name.as_str()).collect())
        );
        let _ = writeln!(
            s,
            "const double {name}_input_min[{name}_INPUTS] = {{{}}};",
            nums(e.inputs.iter().map(|v| v.min).collect())
        );
        let _ = writeln!(
            s,
            "const double {name}_input_max[{name}_INPUTS] = {{{}}};",
            nums(e.inputs.iter().map(|v| v.max).collect())
        );
        let _ = writeln!(
            s,
            "const char *const {name}_output_names[{name}_OUTPUTS] = {{{}}};",
            names(e.outputs.iter().map(|v| v.name.as_str()).collect())
        );
        let _ = writeln!(
            s,
            "const double {name}_output_min[{name}_OUTPUTS] = {{{}}};",
            nums(e.outputs.iter().map(|v| v.min).collect())
        );
        let _ = writeln!(
            s,
            "const double {name}_output_max[{name}_OUTPUTS] = {{{}}};\n",
            nums(e.outputs.iter().map(|v| v.max).collect())
        );
        s.push_str(&self.tables);
        s.push_str(&helpers(&self.needs));
        let _ = writeln!(s, "\nvoid {name}_eval(const double in[], double out[]) {{");
        s.push_str(&self.body);
        let _ = writeln!(s, "}}");
        s
    }
}

fn block_label(b: &crate::fuzzy::RuleBlock) -> String {
    if b.name.is_empty() { "rule block".into() } else { format!("rule block `{}`", b.name) }
}

fn check_term(what: &str, t: &Term) -> Result<(), ExportError> {
    match &t.shape {
        Shape::Function(_) => Err(unsupported(format!("{what}: term `{}` is a Function (a formula)", t.name))),
        Shape::Discrete(xy)
            if xy.is_empty() || xy.iter().any(|p| p.0.is_nan()) || xy.windows(2).any(|w| w[1].0 < w[0].0) =>
        {
            Err(unsupported(format!("{what}: Discrete term `{}` whose abscissae are not in order", t.name)))
        }
        _ => Ok(()),
    }
}

/// How a weighted output reads its activations; an error for what is not generated.
fn weighted(o: &crate::fuzzy::OutputVariable) -> Result<Weighted, ExportError> {
    let what = format!("output `{}`", o.name);
    let kind = match o.defuzzifier {
        None => return Ok(Weighted::Sugeno),
        Some(Defuzzifier::WeightedAverage(k)) | Some(Defuzzifier::WeightedSum(k)) => k,
        Some(d) => {
            let n = d.resolution().unwrap_or(0);
            if n > MAX_C_RESOLUTION {
                return Err(unsupported(format!(
                    "{what}: defuzzifier {} at resolution {n} (at most {MAX_C_RESOLUTION} samples are tabulated)",
                    d.name()
                )));
            }
            return Ok(Weighted::Integral(d));
        }
    };
    let sugeno = |t: &Term| matches!(t.shape, Shape::Constant(_) | Shape::Linear(_));
    Ok(match kind {
        WeightedKind::TakagiSugeno => Weighted::Sugeno,
        WeightedKind::Tsukamoto => Weighted::Tsukamoto,
        WeightedKind::Automatic if o.terms.iter().all(sugeno) => Weighted::Sugeno,
        WeightedKind::Automatic if !o.terms.iter().any(sugeno) => Weighted::Tsukamoto,
        WeightedKind::Automatic => {
            return Err(unsupported(format!(
                "{what}: Automatic weighted defuzzifier over both constant/linear and other terms (its kind depends on which fires first)"
            )));
        }
    })
}

fn collect_output_terms(a: &Antecedent, read: &mut BTreeSet<(usize, usize)>) {
    match a {
        Antecedent::Is(p) => {
            if let VarRef::Output(o) = p.var
                && p.hedges.last() != Some(&Hedge::Any)
            {
                read.insert((o, p.term.unwrap_or(0)));
            }
        }
        Antecedent::And(l, r) | Antecedent::Or(l, r) => {
            collect_output_terms(l, read);
            collect_output_terms(r, read);
        }
    }
}

fn collect_terms(a: &Antecedent, e: &Engine, used: &mut BTreeSet<(usize, usize)>) {
    match a {
        Antecedent::Is(p) => {
            if p.hedges.last() == Some(&Hedge::Any) {
                return;
            }
            if let VarRef::Input(i) = p.var
                && e.inputs[i].enabled
            {
                used.insert((i, p.term.unwrap_or(0)));
            }
        }
        Antecedent::And(l, r) | Antecedent::Or(l, r) => {
            collect_terms(l, e, used);
            collect_terms(r, e, used);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_runtime_defines_each_helper_once_after_those_it_calls() {
        let helpers = runtime();
        assert!(helpers.len() >= 50, "{} helpers", helpers.len());
        let mut defined = BTreeSet::new();
        for h in helpers {
            for d in &h.needs {
                assert!(defined.contains(d), "{} calls {d}, which is not defined before it", h.name);
            }
            // A helper is a function of its name, or a group of them (`q_pq`) under one name.
            assert!(
                h.code.contains(&format!("{}(", h.name)) || h.code.contains(&format!("{}_", h.name)),
                "{}: {}",
                h.name,
                h.code
            );
            assert!(!h.code.contains("/*@"), "{}: a marker inside a definition", h.name);
            assert!(defined.insert(h.name), "{} twice", h.name);
        }
    }
}
