//! Situation families: a declared distribution over a situation's fields, from which a seeded
//! draw makes concrete test situations nobody designed on (`qfi situation family`, `qfi report
//! --family`), and the family-wide summary of a report over them.
//!
//! A family file (`qfi-family`, version 1) names its plant, a base situation and a seed, and
//! lists draws applied in order to a copy of the base:
//!
//! ```json
//! {"format": "qfi-family", "version": 1, "name": "wide", "plant": "cartpole", "base": "S1",
//!  "seed": 7, "description": "…",
//!  "draws": [
//!    {"set": "plant.l", "relative": [0.5, 2.0]},
//!    {"set": "sensor_noise", "uniform": [0, 0.03]},
//!    {"set": "ts", "choice": [0.005, 0.01]},
//!    {"set": "delay", "integer": [0, 10], "times": "ts"},
//!    {"one_of": [[{"set": "disturbance.kind", "value": "none"}],
//!                [{"set": "disturbance.kind", "value": "gaussian"},
//!                 {"set": "disturbance.sigma", "uniform": [0.5, 4]}]]}
//!  ]}
//! ```
//!
//! - `uniform: [lo, hi]`: a value uniform on the interval;
//! - `relative: [lo, hi]`: the field's current value times a factor log-uniform on the interval
//!   (as likely halved as doubled for `[0.5, 2]`);
//! - `integer: [lo, hi]`: a whole number uniform on the range, times the field `times` names
//!   when given (a delay of whole samples);
//! - `choice: [v, …]` one of the values, `value: v` that value;
//! - `one_of: [[draw, …], …]`: one of the groups, each as likely (a disturbance kind with its
//!   own fields).
//!
//! Drawn numbers keep four significant digits. Situation k (from 1) is named `NAME#k`, has the
//! family's role — `contingency` (the default: a test family, no design step may use it) or
//! `design` (`"role": "design"`: a design family, whose draws a design step takes with
//! `--design-family`, and which a report refuses to test on) — and a description of what was
//! drawn. One RNG seeded with the family's seed draws the situations in order, so the first N of
//! a larger draw are the N of a smaller one.

use std::path::Path;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use serde_json::Value;

use super::scenario::{Catalogue, Reporting, RunMetrics, Swept};
use super::situation::SetError;
use super::stats::{Comparison, Verdict, Z95, wilson};

/// A family's file tag.
pub const FORMAT: &str = "qfi-family";
/// Most situations one draw makes.
pub const MAX_COUNT: usize = 100_000;
/// Most draws (with the groups' draws) a family lists.
const MAX_DRAWS: usize = 1000;

/// A distribution over situations, as its file declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    pub name: String,
    /// The plant's name (`cartpole`, `wip`, `manipulator`, …): a command checks `--plant`.
    pub plant: String,
    /// The base situation: a preset or a situation file (relative to the family's file).
    pub base: String,
    pub seed: u64,
    pub description: String,
    /// `contingency` (a test family, the default) or `design` (a design family).
    pub role: super::Role,
    pub draws: Vec<Draw>,
}

pub use crate::control::spec::DesignDraws;

/// One step of a draw.
#[derive(Debug, Clone, PartialEq)]
pub enum Draw {
    /// Sets `key` to a value from `from`.
    Set { key: String, from: Dist },
    /// One of the groups, each as likely.
    OneOf(Vec<Vec<Draw>>),
}

/// Where a drawn value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    Uniform(f64, f64),
    Relative(f64, f64),
    Integer { lo: i64, hi: i64, times: Option<String> },
    Choice(Vec<Value>),
}

/// Why a family was refused or could not draw.
#[derive(Debug, thiserror::Error)]
pub enum FamilyError {
    #[error("{}: {message}", path.display())]
    Read { path: std::path::PathBuf, message: String },
    /// The file cannot be read (its name and why).
    #[error("{0}")]
    Unreadable(String),
    #[error("{at}: expected {expected}")]
    Shape { at: String, expected: String },
    #[error("base `{base}`: {message}")]
    Base { base: String, message: String },
    /// A draw the base situation refuses (an unknown field, a value out of its range).
    #[error("{at}: {source}")]
    Set { at: String, source: Box<SetError> },
    #[error("--count: expected 1..={MAX_COUNT}, found {0}")]
    Count(usize),
}

fn shape(at: impl Into<String>, expected: impl Into<String>) -> FamilyError {
    FamilyError::Shape { at: at.into(), expected: expected.into() }
}

impl Family {
    /// Reads and checks a family file (the shipped ones are built in).
    pub fn read(path: &Path) -> Result<Family, FamilyError> {
        let read = |message: String| FamilyError::Read { path: path.to_path_buf(), message };
        let text = crate::fuzzy::format::read_text(path).map_err(|e| FamilyError::Unreadable(e.to_string()))?;
        let doc: Value = serde_json::from_str(&text).map_err(|e| read(format!("line {}: {e}", e.line())))?;
        let mut family = Family::from_json(&doc).map_err(|e| read(e.to_string()))?;
        // A base file is found beside the family.
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir.filter(|_| family.base.ends_with(".json") && Path::new(&family.base).is_relative()) {
            let beside = dir.join(&family.base);
            if beside.exists() || crate::shipped::get(&beside).is_some() {
                family.base = beside.display().to_string();
            }
        }
        Ok(family)
    }

    /// A family from its JSON form.
    pub fn from_json(doc: &Value) -> Result<Family, FamilyError> {
        let o = doc.as_object().ok_or_else(|| shape("the file", "a JSON object"))?;
        for k in o.keys() {
            if !["format", "version", "name", "plant", "base", "seed", "description", "role", "draws"]
                .contains(&k.as_str())
            {
                return Err(shape(
                    k.clone(),
                    "one of format, version, name, plant, base, seed, description, role, draws (an unknown key)",
                ));
            }
        }
        if o.get("format").and_then(Value::as_str) != Some(FORMAT) {
            return Err(shape("format", format!("\"{FORMAT}\"")));
        }
        if o.get("version").and_then(Value::as_u64) != Some(1) {
            return Err(shape("version", "1"));
        }
        let text = |k: &str| -> Result<String, FamilyError> {
            o.get(k).and_then(Value::as_str).map(str::to_string).ok_or_else(|| shape(k, "a string"))
        };
        let name = text("name")?;
        if name.is_empty() || name.len() > 64 || !name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)) {
            return Err(shape("name", "1 to 64 letters, digits, `-`, `_` or `.`"));
        }
        let seed = o.get("seed").and_then(Value::as_u64).ok_or_else(|| shape("seed", "a whole number ≥ 0"))?;
        let description = match o.get("description") {
            None => String::new(),
            Some(_) => text("description")?,
        };
        let role = match o.get("role") {
            None => super::Role::Contingency,
            Some(_) => match text("role")?.as_str() {
                "design" => super::Role::Design,
                "contingency" => super::Role::Contingency,
                _ => {
                    return Err(shape(
                        "role",
                        "\"design\" (a design family) or \"contingency\" (a test family, the default)",
                    ));
                }
            },
        };
        let mut count = 0;
        let draws = draws(o.get("draws").ok_or_else(|| shape("draws", "a list of draws"))?, "draws", &mut count)?;
        Ok(Family { name, plant: text("plant")?, base: text("base")?, seed, description, role, draws })
    }

    /// The digest of the distribution: plant, base (its file name), seed and draws.
    pub fn digest(&self) -> String {
        let base = Path::new(&self.base).file_name().map_or(self.base.clone(), |n| n.to_string_lossy().into_owned());
        let mut h = crate::hash::Fnv1a64::default();
        h.write(format!("{}|{}|{}|{:?}", self.plant, base, self.seed, self.draws).as_bytes());
        h.hex()
    }

    /// What a design on its first `count` draws records.
    pub fn design_draws(&self, count: usize) -> DesignDraws {
        DesignDraws { name: self.name.clone(), seed: self.seed, digest: self.digest(), count }
    }

    /// Whether `d` records a design on this family (the same name and seed, or the same
    /// distribution).
    pub fn designed(&self, d: &DesignDraws) -> bool {
        (d.name == self.name && d.seed == self.seed) || d.digest == self.digest()
    }

    /// Situations 1..=`count` of the family in `scenario`'s plant. Every branch of every
    /// `one_of` is tried on the base first, so a field the plant does not know is refused
    /// whatever the seed draws.
    pub fn draw<S: Catalogue>(&self, scenario: &S, count: usize) -> Result<Vec<S::Situation>, FamilyError> {
        if count == 0 || count > MAX_COUNT {
            return Err(FamilyError::Count(count));
        }
        let base = scenario
            .situation(&self.base)
            .map_err(|e| FamilyError::Base { base: self.base.clone(), message: e.to_string() })?;
        let mut probe = base.clone();
        walk::<S>(&self.draws, &mut probe, None, &mut Vec::new(), "draws")?;
        let mut rng = StdRng::seed_from_u64(self.seed);
        let mut out = Vec::with_capacity(count);
        for k in 1..=count {
            let mut s = base.clone();
            let mut drawn = Vec::new();
            walk::<S>(&self.draws, &mut s, Some(&mut rng), &mut drawn, "draws")?;
            let about = format!(
                "drawn from family {} (seed {}, #{k}) on {}: {}",
                self.name,
                self.seed,
                self.base,
                if drawn.is_empty() { "nothing changed".to_string() } else { drawn.join(", ") }
            );
            for kv in [format!("name={}#{k}", self.name), format!("role={}", self.role), format!("description={about}")]
            {
                S::set(&mut s, &kv)
                    .map_err(|source| FamilyError::Set { at: format!("situation {k}"), source: Box::new(source) })?;
            }
            out.push(s);
        }
        Ok(out)
    }
}

fn draws(v: &Value, at: &str, count: &mut usize) -> Result<Vec<Draw>, FamilyError> {
    let list = v.as_array().ok_or_else(|| shape(at, "a list of draws"))?;
    list.iter().enumerate().map(|(i, d)| draw(d, &format!("{at}[{i}]"), count)).collect()
}

fn draw(v: &Value, at: &str, count: &mut usize) -> Result<Draw, FamilyError> {
    *count += 1;
    if *count > MAX_DRAWS {
        return Err(shape(at, format!("at most {MAX_DRAWS} draws in a family")));
    }
    let o = v.as_object().ok_or_else(|| shape(at, "an object {\"set\": KEY, …} or {\"one_of\": […]}"))?;
    if let Some(groups) = o.get("one_of") {
        if o.len() != 1 {
            return Err(shape(at, "one_of alone"));
        }
        let groups = groups.as_array().filter(|g| !g.is_empty()).ok_or_else(|| shape(at, "one_of: [[draw, …], …]"))?;
        let parsed = groups
            .iter()
            .enumerate()
            .map(|(i, g)| draws(g, &format!("{at}.one_of[{i}]"), count))
            .collect::<Result<_, _>>()?;
        return Ok(Draw::OneOf(parsed));
    }
    let key = o.get("set").and_then(Value::as_str).ok_or_else(|| shape(format!("{at}.set"), "a field name"))?;
    let kinds = ["uniform", "relative", "integer", "choice", "value"];
    let given: Vec<&str> = kinds.iter().copied().filter(|k| o.contains_key(*k)).collect();
    let extra: Vec<&String> =
        o.keys().filter(|k| !["set", "times"].contains(&k.as_str()) && !kinds.contains(&k.as_str())).collect();
    if given.len() != 1 || !extra.is_empty() {
        return Err(shape(at, "\"set\" with one of uniform, relative, integer (and times), choice, value"));
    }
    if o.contains_key("times") && given[0] != "integer" {
        return Err(shape(format!("{at}.times"), "only with integer"));
    }
    let pair = |k: &str| -> Result<(f64, f64), FamilyError> {
        match o[k].as_array().map(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>()) {
            Some(Some(p)) if p.len() == 2 && p.iter().all(|x| x.is_finite()) && p[0] <= p[1] => Ok((p[0], p[1])),
            _ => Err(shape(format!("{at}.{k}"), "[LO, HI], two finite numbers with LO ≤ HI")),
        }
    };
    let from = match given[0] {
        "uniform" => {
            let (lo, hi) = pair("uniform")?;
            Dist::Uniform(lo, hi)
        }
        "relative" => {
            let (lo, hi) = pair("relative")?;
            if lo <= 0.0 {
                return Err(shape(format!("{at}.relative"), "factors above 0"));
            }
            Dist::Relative(lo, hi)
        }
        "integer" => {
            let bounds = o["integer"].as_array().map(|a| a.iter().map(Value::as_i64).collect::<Option<Vec<i64>>>());
            let (lo, hi) = match bounds {
                Some(Some(p)) if p.len() == 2 && p[0] <= p[1] => (p[0], p[1]),
                _ => return Err(shape(format!("{at}.integer"), "[LO, HI], two whole numbers with LO ≤ HI")),
            };
            let times = match o.get("times") {
                None => None,
                Some(t) => Some(t.as_str().ok_or_else(|| shape(format!("{at}.times"), "a field name"))?.to_string()),
            };
            Dist::Integer { lo, hi, times }
        }
        "choice" => {
            let values = o["choice"]
                .as_array()
                .filter(|c| !c.is_empty())
                .ok_or_else(|| shape(format!("{at}.choice"), "a list of values"))?;
            for v in values {
                scalar(v).ok_or_else(|| shape(format!("{at}.choice"), "numbers or strings"))?;
            }
            Dist::Choice(values.clone())
        }
        _ => {
            scalar(&o["value"]).ok_or_else(|| shape(format!("{at}.value"), "a number or a string"))?;
            Dist::Choice(vec![o["value"].clone()])
        }
    };
    Ok(Draw::Set { key: key.to_string(), from })
}

/// A number or a string as `--set` writes it.
fn scalar(v: &Value) -> Option<String> {
    match v {
        Value::Number(n) => n.as_f64().filter(|x| x.is_finite()).map(|x| x.to_string()),
        Value::String(s) => Some(s.clone()),
        _ => None,
    }
}

/// `x` to four significant digits.
fn round4(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(3 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

fn set<S: Catalogue>(s: &mut S::Situation, key: &str, value: &str, at: &str) -> Result<(), FamilyError> {
    S::set(s, &format!("{key}={value}"))
        .map_err(|source| FamilyError::Set { at: at.to_string(), source: Box::new(source) })
}

fn current<S: Catalogue>(s: &S::Situation, key: &str, at: &str) -> Result<f64, FamilyError> {
    S::get(s, key).ok_or_else(|| shape(at, format!("`{key}` to be a number of the situation")))
}

/// The value `from` gives at its low end (for [`check`]), or drawn with `rng`.
fn value<S: Catalogue>(
    s: &S::Situation,
    key: &str,
    from: &Dist,
    rng: Option<&mut StdRng>,
    at: &str,
) -> Result<String, FamilyError> {
    Ok(match from {
        Dist::Uniform(lo, hi) => {
            let u: f64 = rng.map_or(0.0, |r| r.random());
            round4(lo + (hi - lo) * u).to_string()
        }
        Dist::Relative(lo, hi) => {
            let u: f64 = rng.map_or(0.0, |r| r.random());
            let factor = (lo.ln() + (hi.ln() - lo.ln()) * u).exp();
            round4(current::<S>(s, key, at)? * factor).to_string()
        }
        Dist::Integer { lo, hi, times } => {
            let n = rng.map_or(*lo, |r| r.random_range(*lo..=*hi));
            match times {
                None => n.to_string(),
                // Whole multiples of the other field, rounded as a sweep rounds them.
                Some(t) => {
                    (((n as f64) * current::<S>(s, t, &format!("{at}.times"))? * 1e12).round() / 1e12).to_string()
                }
            }
        }
        Dist::Choice(values) => {
            let i = rng.map_or(0, |r| r.random_range(0..values.len()));
            scalar(&values[i]).unwrap_or_default()
        }
    })
}

/// Applies every draw to `s`, noting `key=value` of each in `drawn`: with `rng`, one draw of
/// the family; without, every draw at its low end and every group of every `one_of` in turn
/// (going on from the first), so that an unknown field or an impossible value is refused
/// before any run.
fn walk<S: Catalogue>(
    list: &[Draw],
    s: &mut S::Situation,
    mut rng: Option<&mut StdRng>,
    drawn: &mut Vec<String>,
    at: &str,
) -> Result<(), FamilyError> {
    for (i, d) in list.iter().enumerate() {
        let at = format!("{at}[{i}]");
        match d {
            Draw::Set { key, from } => {
                let v = value::<S>(s, key, from, rng.as_deref_mut(), &at)?;
                set::<S>(s, key, &v, &at)?;
                drawn.push(format!("{key}={v}"));
            }
            Draw::OneOf(groups) => match rng.as_deref_mut() {
                Some(r) => {
                    let g = r.random_range(0..groups.len());
                    walk::<S>(&groups[g], s, Some(r), drawn, &format!("{at}.one_of[{g}]"))?;
                }
                None => {
                    let mut first = None;
                    for (g, group) in groups.iter().enumerate() {
                        let mut probe = s.clone();
                        walk::<S>(group, &mut probe, None, drawn, &format!("{at}.one_of[{g}]"))?;
                        first.get_or_insert(probe);
                    }
                    if let Some(p) = first {
                        *s = p;
                    }
                }
            },
        }
    }
    Ok(())
}

/// Tests of one kind against the reference over a family's situations.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Tally {
    /// Situations where the controller is significantly better / worse at 5 %, each test on
    /// its own.
    pub better: usize,
    pub worse: usize,
    /// With Holm's correction over the family's situations (family-wise 5 %).
    pub better_holm: usize,
    pub worse_holm: usize,
    /// Situations with no test (no seed both controllers finished).
    pub untested: usize,
}

impl Tally {
    fn of(tests: &[Option<(f64, Verdict)>]) -> Tally {
        let mut t = Tally::default();
        let mut ps: Vec<(f64, Verdict)> = Vec::new();
        for test in tests {
            match test {
                None => t.untested += 1,
                Some((p, v)) => {
                    match v {
                        Verdict::Better => t.better += 1,
                        Verdict::Worse => t.worse += 1,
                        Verdict::NoDifference => {}
                    }
                    ps.push((if p.is_nan() { 1.0 } else { *p }, *v));
                }
            }
        }
        // Holm: the k-th smallest p is judged at 5 % / (m − k), and the first that fails
        // stops the rest.
        ps.sort_by(|a, b| a.0.total_cmp(&b.0));
        let m = ps.len();
        for (k, (p, v)) in ps.iter().enumerate() {
            if *p >= 0.05 / (m - k) as f64 {
                break;
            }
            match v {
                Verdict::Better => t.better_holm += 1,
                Verdict::Worse => t.worse_holm += 1,
                Verdict::NoDifference => {}
            }
        }
        t
    }
}

/// A controller across a family's situations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyRow {
    pub controller: String,
    pub situations: usize,
    pub runs: usize,
    pub failures: usize,
    /// 95 % Wilson interval of the family-wide failure rate (every run of every situation).
    pub failure_ci95: [f64; 2],
    /// Situations with at least one failure.
    pub situations_failing: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub versus: Option<Versus>,
}

/// A controller against the reference across the family.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Versus {
    pub reference: String,
    /// Fisher's exact test on failures, per situation.
    pub failures: Tally,
    /// Mann–Whitney U on the compared metric, per situation (runs both finished).
    pub metric: Tally,
    /// Situations where either fails at least 5 % of its runs.
    pub hard: usize,
    /// Of those, where the controller fails significantly less / more often (each test at 5 %).
    pub hard_better: usize,
    pub hard_worse: usize,
}

/// The family-wide rows of a report's cells (numbered as [`super::report::run_cells`]
/// numbers them): per controller, its failures over every run, and with a reference, in how
/// many situations it is better or worse on each test.
pub fn summarise<S: Reporting>(
    situations: &[Swept<S::Situation>],
    controllers: &[S::Spec],
    cells: &[Vec<S::Metrics>],
    reference: Option<usize>,
) -> Vec<FamilyRow> {
    let n = controllers.len();
    let pick = |r: &[S::Metrics]| -> Vec<(bool, f64)> { r.iter().map(|m| (m.failed(), S::compared(m))).collect() };
    let fails = |r: &[S::Metrics]| r.iter().filter(|m| m.failed()).count();
    (0..n)
        .map(|j| {
            let own: Vec<&Vec<S::Metrics>> = (0..situations.len()).map(|i| &cells[i * n + j]).collect();
            let runs: usize = own.iter().map(|r| r.len()).sum();
            let failures: usize = own.iter().map(|r| fails(r)).sum();
            let (lo, hi) = wilson(failures, runs, Z95);
            let versus = reference.filter(|&r| r != j).map(|r| {
                let label = S::label(&controllers[r]);
                let comparisons: Vec<(Comparison, bool)> = (0..situations.len())
                    .map(|i| {
                        let (a, b) = (&cells[i * n + j], &cells[i * n + r]);
                        let hard = 20 * fails(a) >= a.len() || 20 * fails(b) >= b.len();
                        (Comparison::of(&pick(a), &pick(b), &label, S::COMPARED), hard)
                    })
                    .collect();
                let on_failures: Vec<_> =
                    comparisons.iter().map(|(c, _)| Some((c.failures.p, c.failures.verdict))).collect();
                let on_metric: Vec<_> =
                    comparisons.iter().map(|(c, _)| c.on_metric.as_ref().map(|t| (t.p, t.verdict))).collect();
                let hard: Vec<&Comparison> = comparisons.iter().filter(|(_, h)| *h).map(|(c, _)| c).collect();
                Versus {
                    reference: label,
                    failures: Tally::of(&on_failures),
                    metric: Tally::of(&on_metric),
                    hard: hard.len(),
                    hard_better: hard.iter().filter(|c| c.failures.verdict == Verdict::Better).count(),
                    hard_worse: hard.iter().filter(|c| c.failures.verdict == Verdict::Worse).count(),
                }
            });
            FamilyRow {
                controller: S::label(&controllers[j]),
                situations: situations.len(),
                runs,
                failures,
                failure_ci95: [lo, hi],
                situations_failing: own.iter().filter(|r| fails(r) > 0).count(),
                versus,
            }
        })
        .collect()
}

/// The family summary as Markdown: a heading, the table, and how to read it.
pub fn markdown(family: &str, metric: &str, rows: &[FamilyRow]) -> String {
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut out = format!("\n## Family {family}: every situation together\n\n");
    let with_reference = rows.iter().any(|r| r.versus.is_some());
    out += "| controller | situations | failed runs [95 % CI] | situations with a failure |";
    if with_reference {
        out += &format!(
            " failures vs reference: better / worse (Holm) | {metric} vs reference: better / worse (Holm) | where either fails ≥ 5 %: failures better / worse |"
        );
    }
    out += "\n|---|---|---|---|";
    if with_reference {
        out += "---|---|---|";
    }
    out += "\n";
    for r in rows {
        let rate = if r.runs == 0 { 0.0 } else { r.failures as f64 / r.runs as f64 };
        out += &format!(
            "| {} | {} | {}/{} = {} [{}, {}] | {} |",
            super::table::cell(&r.controller),
            r.situations,
            r.failures,
            r.runs,
            pct(rate),
            pct(r.failure_ci95[0]),
            pct(r.failure_ci95[1]),
            r.situations_failing
        );
        if with_reference {
            match &r.versus {
                None => out += " (reference) | | |",
                Some(v) => {
                    let t = |t: &Tally| {
                        let untested =
                            if t.untested > 0 { format!("; {} untested", t.untested) } else { String::new() };
                        format!("{} / {} ({} / {}){untested}", t.better, t.worse, t.better_holm, t.worse_holm)
                    };
                    out += &format!(
                        " {} | {} | {} / {} of {} |",
                        t(&v.failures),
                        t(&v.metric),
                        v.hard_better,
                        v.hard_worse,
                        v.hard
                    );
                }
            }
        }
        out += "\n";
    }
    out += "\nBetter / worse: situations where the controller's failures (Fisher's exact test) or its \
            compared metric over the seeds both finished (Mann–Whitney U) differ from the \
            reference's at 5 %, each situation's test on its own; in brackets, after Holm's \
            correction over the family's situations (family-wise 5 %). With many situations some \
            uncorrected differences are expected by chance alone.\n";
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holms_correction_stops_at_the_first_p_over_its_level() {
        let b = |p: f64| Some((p, Verdict::Better));
        let w = |p: f64| Some((p, Verdict::Worse));
        // Sorted 0.001, 0.02, 0.04 against 0.05/3, 0.05/2, 0.05: all three hold.
        let t = Tally::of(&[b(0.04), w(0.001), b(0.02)]);
        assert_eq!((t.better, t.worse, t.better_holm, t.worse_holm), (2, 1, 2, 1));
        // Four tests, sorted 0.01, 0.03, 0.04, 0.6: 0.03 ≥ 0.05/3 stops the rest (a
        // no-difference test takes its place in the order); an untested situation counts apart.
        let t = Tally::of(&[w(0.04), b(0.01), b(0.03), None, Some((0.6, Verdict::NoDifference))]);
        assert_eq!((t.better, t.worse, t.better_holm, t.worse_holm, t.untested), (2, 1, 1, 0, 1));
    }

    #[test]
    fn four_significant_digits() {
        assert_eq!(round4(0.123456), 0.1235);
        assert_eq!(round4(-1234.56), -1235.0);
        assert_eq!(round4(0.0), 0.0);
    }
}
