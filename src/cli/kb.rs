//! `qfi kb show | eval | check | bench | convert`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use serde_json::json;

use super::{CliError, emit};
use qfi::fuzzy::batch;
use qfi::fuzzy::format::dataset::{self, Dataset};
use qfi::fuzzy::format::{Encoding, EngineFormat, ReadOptions, engine_to_string, json as kbjson, read_engine_decoded};
use qfi::fuzzy::grid::GridIndex;
use qfi::fuzzy::op::fmt_scalar;
use qfi::fuzzy::{Defuzzifier, Engine, Evaluator, NoRuleFired, Semantics};

#[derive(Debug, Subcommand)]
pub enum KbCommand {
    /// Variables, terms, rule counts and engine type of a knowledge base.
    Show(ShowArgs),
    /// Evaluate on rows of inputs; writes `.fld` rows (inputs, then outputs).
    Eval(EvalArgs),
    /// Evaluate the inputs of a `.fld` and compare with its outputs (exit 1 on mismatch).
    Check(CheckArgs),
    /// Time evaluation alone (no parsing or printing).
    Bench(BenchArgs),
    /// Convert between .json (native), .fis (MATLAB) and .fll (fuzzylite), by extension.
    Convert(ConvertArgs),
    /// Generate portable C99 (`DIR/NAME.h`, `DIR/NAME.c`) that evaluates the KB on a
    /// microcontroller: `void NAME_eval(const double in[], double out[])`.
    ExportC(ExportCArgs),
    /// Build an FMI 2.0 Co-Simulation FMU (linux64 binary and C sources): the FC alone (its
    /// inputs in, its outputs out), or with --controller the whole fuzzy PID (the error e in;
    /// the command u and the gains out; sampled every --ts).
    ExportFmu(ExportFmuArgs),
}

#[derive(Debug, Args)]
pub struct ExportFmuArgs {
    #[command(flatten)]
    pub kb: KbFile,
    /// The FMU file to write (NAME.fmu).
    #[arg(long)]
    pub out: PathBuf,
    /// The model identifier (default: the --out file's name without .fmu).
    #[arg(long)]
    pub name: Option<String>,
    /// The whole fuzzy PID over the FC instead of the FC alone.
    #[arg(long)]
    pub controller: bool,
    /// With --controller: the control sample period (s).
    #[arg(long, default_value_t = 0.005, requires = "controller")]
    pub ts: f64,
    /// With --controller: the command's limit (the tunable parameter u_max's start).
    #[arg(long, default_value_t = 5.0, requires = "controller")]
    pub u_max: f64,
    /// With --controller: the units of the error and of the command (e.g. `rad,N`), from
    /// which the gains' follow; without, the FMU declares none but the period's.
    #[arg(long, value_name = "E,U", requires = "controller")]
    pub units: Option<String>,
    /// With --controller: the PID core, over the one the KB states (DESIGN §4.2): KEY=VALUE,… of tf (the
    /// derivative filter's time constant, s; default 0.05), anti_windup (none, conditional or
    /// back-calculation), tt (back-calculation's tracking time constant, s), derivative (error or
    /// measurement: the same numbers here, where the input is regulated to 0).
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',', requires = "controller")]
    pub pid: Vec<String>,
    /// Arithmetic of the generated code (the interface stays double).
    #[arg(long, default_value = "double")]
    pub real: qfi::codegen::Real,
}

#[derive(Debug, Args)]
pub struct ExportCArgs {
    #[command(flatten)]
    pub kb: KbFile,
    /// Directory for NAME.h and NAME.c (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Prefix of the module's files and identifiers (default: the KB's name).
    #[arg(long)]
    pub name: Option<String>,
    /// Arithmetic of the generated code (the interface stays double).
    #[arg(long, default_value = "double")]
    pub real: qfi::codegen::Real,
}

#[derive(Debug, Args)]
pub struct KbFile {
    /// Knowledge base: .json (native), .fll (fuzzylite) or .fis (MATLAB).
    pub file: PathBuf,
    /// Resolution of integral defuzzifiers (overrides the file's): the number of cells whose
    /// midpoints are sampled under fuzzylite's semantics, of points (both ends included) under
    /// MATLAB's.
    #[arg(long)]
    pub resolution: Option<usize>,
    /// Evaluate by fuzzylite's or MATLAB's conventions instead of the file's (a .fll is
    /// fuzzylite's, a .fis MATLAB's, a .json names its own).
    #[arg(long, value_parser = parse_semantics)]
    pub semantics: Option<Semantics>,
}

fn parse_semantics(s: &str) -> Result<Semantics, String> {
    s.parse::<Semantics>().map_err(|_| format!("expected fuzzylite or matlab, found `{s}`"))
}

impl KbFile {
    fn load(&self) -> Result<Engine, CliError> {
        Ok(self.load_decoded()?.0)
    }

    /// [`KbFile::load`], with the encoding the file's text was read in.
    fn load_decoded(&self) -> Result<(Engine, Encoding), CliError> {
        if self.resolution == Some(0) {
            return Err(CliError::bad("--resolution: expected a positive number of samples"));
        }
        let opts = ReadOptions { resolution: self.resolution, semantics: self.semantics };
        Ok(read_engine_decoded(&self.file, opts)?)
    }
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    #[command(flatten)]
    pub kb: KbFile,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub kb: KbFile,
    /// Inputs: CSV with a header, or `.fld` (space-separated, header line). Without it, the
    /// grid over the input ranges that fuzzylite's exporter writes.
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Number of grid points when no --input is given (as fuzzylite's `-values`).
    #[arg(long, default_value_t = 1024)]
    pub values: usize,
    /// Decimal places in the output.
    #[arg(long, default_value_t = 9)]
    pub decimals: usize,
    /// Write to this file instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub kb: KbFile,
    /// Reference dataset (`.fld`: inputs then expected outputs).
    #[arg(long)]
    pub against: PathBuf,
    /// Largest absolute difference accepted.
    #[arg(long, default_value_t = 1e-6)]
    pub tolerance: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub kb: KbFile,
    /// Inputs (CSV or `.fld`).
    #[arg(long)]
    pub input: PathBuf,
    /// Passes over the inputs.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Force the general path (scan every rule) even for a grid knowledge base.
    #[arg(long)]
    pub general: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Source knowledge base.
    pub input: PathBuf,
    /// Destination; its extension picks the format.
    pub output: PathBuf,
    /// Resolution of integral defuzzifiers (a .fis source does not store one).
    #[arg(long)]
    pub resolution: Option<usize>,
    /// Read the source by fuzzylite's or MATLAB's conventions instead of its own. The
    /// destination's format decides how it is evaluated (a .fis by MATLAB's, a .fll by
    /// fuzzylite's, a .json as the source): where that differs, the engine is converted and
    /// what changes is measured and printed.
    #[arg(long, value_parser = parse_semantics)]
    pub semantics: Option<Semantics>,
}

pub fn run(cmd: KbCommand) -> Result<(), CliError> {
    match cmd {
        KbCommand::Show(a) => show(a),
        KbCommand::Eval(a) => eval(a),
        KbCommand::Check(a) => check(a),
        KbCommand::Bench(a) => bench(a),
        KbCommand::Convert(a) => convert(a),
        KbCommand::ExportC(a) => export_c(a),
        KbCommand::ExportFmu(a) => export_fmu(a),
    }
}

fn export_fmu(a: ExportFmuArgs) -> Result<(), CliError> {
    let id = super::fmu::identifier(&a.out, a.name.as_deref())?;
    let engine = a.kb.load()?;
    let slave = if a.controller {
        let (_, stated) =
            qfi::fuzzy::format::read_engine_with_core(&a.kb.file, qfi::fuzzy::format::ReadOptions::default())?;
        let core = super::sco::core_over(stated.unwrap_or_default(), &a.pid)?;
        qfi::fmi::export::Slave::fuzzy_pid(&engine, &id, a.ts, a.u_max, &core, a.real)
    } else {
        qfi::fmi::export::Slave::fc(&engine, &id, a.real)
    }
    .map_err(|e| CliError::bad(format!("{}: {e}", a.kb.file.display())))?;
    let slave = super::fmu::units(slave, a.units.as_deref())?;
    emit(None, &super::fmu::write(&slave, &a.out)?)
}

fn export_c(a: ExportCArgs) -> Result<(), CliError> {
    let engine = a.kb.load()?;
    let module = qfi::codegen::kb::export(&engine, a.name.as_deref(), a.real)
        .map_err(|e| CliError::bad(format!("{}: {e}", a.kb.file.display())))?;
    let [h, c] = module.write(&a.out).map_err(|e| CliError::failed(format!("--out: {e}")))?;
    let rules: usize = engine.blocks.iter().filter(|b| b.enabled).map(|b| b.rules.len()).sum();
    emit(
        None,
        &format!(
            "{}: {} inputs, {} outputs, {rules} rules, {} arithmetic -> {}, {}\n",
            a.kb.file.display(),
            engine.inputs.len(),
            engine.outputs.len(),
            a.real,
            h.display(),
            c.display()
        ),
    )
}

fn show(a: ShowArgs) -> Result<(), CliError> {
    let (engine, encoding) = a.kb.load_decoded()?;
    let renamed = qfi::fuzzy::names::renamed(&engine);
    let grid = GridIndex::build(&engine.inputs, &engine.outputs, &engine.blocks);
    let grid_cells: usize = engine.inputs.iter().map(|v| v.terms.len()).product();
    let active_rules: usize =
        engine.blocks.iter().filter(|b| b.enabled).flat_map(|b| &b.rules).filter(|r| r.weight != 0.0).count();
    let names = engine.names();
    // What each output attains over the input box (sampled, corners and term points included).
    let reach = qfi::fuzzy::reach::sample(&engine, qfi::fuzzy::reach::DEFAULT_POINTS);
    let attained = |i: usize| reach.ranges.get(i).copied().flatten();
    if a.json {
        let terms = |ts: &[qfi::fuzzy::Term]| -> Vec<serde_json::Value> {
            ts.iter()
                .map(|t| match t.formula() {
                    Some(f) => json!({"name": t.name, "original": t.original, "shape": t.kind().name(), "formula": f.text()}),
                    None => json!({"name": t.name, "original": t.original, "shape": t.kind().name(), "params": t.params().iter().map(|p| fmt_scalar(*p)).collect::<Vec<_>>()}),
                })
                .collect()
        };
        let v = json!({
            "file": a.kb.file.display().to_string(),
            "name": engine.name,
            "engine_type": engine.kind().to_string(),
            "semantics": engine.semantics.name(),
            "encoding": encoding.to_string(),
            "inputs": engine.inputs.iter().map(|v| json!({
                "name": v.name, "original": v.original, "range": [fmt_scalar(v.min), fmt_scalar(v.max)], "terms": terms(&v.terms)
            })).collect::<Vec<_>>(),
            "outputs": engine.outputs.iter().enumerate().map(|(i, v)| json!({
                "name": v.name, "original": v.original, "range": [fmt_scalar(v.min), fmt_scalar(v.max)],
                "attained": attained(i).map(|(lo, hi)| [lo, hi]),
                "defuzzifier": v.defuzzifier.map(|d| d.to_string()),
                "aggregation": v.aggregation.map(|s| s.to_string()),
                "terms": terms(&v.terms)
            })).collect::<Vec<_>>(),
            "blocks": engine.blocks.iter().map(|b| json!({
                "name": b.name, "enabled": b.enabled, "rules": b.rules.len(),
                "conjunction": b.conjunction.map(|t| t.to_string()),
                "disjunction": b.disjunction.map(|s| s.to_string()),
                "implication": b.implication.map(|t| t.to_string()),
                "activation": b.activation.to_string(),
            })).collect::<Vec<_>>(),
            "rule_count": engine.rule_count(),
            "active_rule_count": active_rules,
            "grid_cells": grid_cells,
            "grid_fast_path": grid.is_some(),
            "attained_samples": reach.samples,
        });
        return emit(None, &format!("{v}\n"));
    }
    let mut s = String::new();
    let _ = writeln!(s, "{}: {} engine `{}`", a.kb.file.display(), engine.kind(), engine.name);
    let _ = writeln!(s, "  semantics: {}", describe_semantics(&engine));
    let _ = writeln!(
        s,
        "  text: {encoding}{}",
        if encoding == Encoding::Windows1252 { " (the file is not valid UTF-8)" } else { "" }
    );
    if !renamed.is_empty() {
        let _ = writeln!(
            s,
            "  names: {} of the file's are no identifiers and are used as shown (rules and --input headers may use either; conversions keep the file's)",
            renamed.len()
        );
    }
    for v in &engine.inputs {
        let _ = writeln!(
            s,
            "  input  {:<16} [{}, {}]  {} terms{}",
            v.name,
            fmt_scalar(v.min),
            fmt_scalar(v.max),
            v.terms.len(),
            was(&v.original)
        );
        write_terms(&mut s, &v.terms);
    }
    for (i, v) in engine.outputs.iter().enumerate() {
        let _ = writeln!(
            s,
            "  output {:<16} [{}, {}]  {} terms, {}{}",
            v.name,
            fmt_scalar(v.min),
            fmt_scalar(v.max),
            v.terms.len(),
            v.defuzzifier.map_or("no defuzzifier".to_string(), |d| describe_defuzzifier(&engine, d)),
            was(&v.original)
        );
        let _ = match attained(i) {
            Some((lo, hi)) => writeln!(
                s,
                "         attains [{}, {}] over the inputs' box ({} points sampled){}",
                fmt_scalar(lo),
                fmt_scalar(hi),
                reach.samples,
                if lo < 0.0 { "; negative somewhere" } else { "" }
            ),
            None => writeln!(s, "         no finite value over the inputs' box ({} points sampled)", reach.samples),
        };
        write_terms(&mut s, &v.terms);
    }
    for b in &engine.blocks {
        let _ = writeln!(
            s,
            "  rule block `{}`: {} rules, conjunction {}, disjunction {}, implication {}, activation {}",
            b.name,
            b.rules.len(),
            b.conjunction.map_or("none".into(), |t| t.to_string()),
            b.disjunction.map_or("none".into(), |t| t.to_string()),
            b.implication.map_or("none".into(), |t| t.to_string()),
            b.activation
        );
        for r in b.rules.iter().take(10) {
            let _ = writeln!(s, "    {}", r.to_text(&names));
        }
        if b.rules.len() > 10 {
            let _ = writeln!(s, "    … {} more", b.rules.len() - 10);
        }
    }
    let _ = writeln!(
        s,
        "  rules: {} ({} active) of a {}-cell grid; grid fast path: {}",
        engine.rule_count(),
        active_rules,
        grid_cells,
        if grid.is_some() { "yes" } else { "no" }
    );
    emit(None, &s)
}

/// The semantics and what it means for this engine, for `kb show`.
fn describe_semantics(engine: &Engine) -> String {
    match engine.semantics {
        Semantics::Fuzzylite => "fuzzylite (output sets sampled at cell midpoints; rules fire above 1e-6)".into(),
        Semantics::Matlab => {
            "matlab (MATLAB's evalfis: output sets sampled at points with both ends; rules fire above 0; mid-range where no rule fires)".into()
        }
    }
}

fn describe_defuzzifier(engine: &Engine, d: Defuzzifier) -> String {
    match (engine.semantics, d.resolution()) {
        (Semantics::Matlab, Some(n)) => format!("{} at {n} points", d.name()),
        (_, Some(n)) => format!("{} over {n} cells", d.name()),
        _ => d.to_string(),
    }
}

fn write_terms(s: &mut String, terms: &[qfi::fuzzy::Term]) {
    for t in terms {
        let _ = writeln!(s, "         {:<16} {} {}{}", t.name, t.kind(), term_params(t), was(&t.original));
    }
}

/// `  (in the file: 'far left')` after a renamed variable or term in `kb show`.
fn was(original: &Option<String>) -> String {
    original.as_ref().map_or(String::new(), |o| format!("  (in the file: '{o}')"))
}

fn term_params(t: &qfi::fuzzy::Term) -> String {
    match t.formula() {
        Some(f) => f.to_string(),
        None => t.params().iter().map(|p| fmt_scalar(*p)).collect::<Vec<_>>().join(" "),
    }
}

fn load_inputs(engine: &Engine, path: Option<&Path>, values: usize) -> Result<Vec<Vec<f64>>, CliError> {
    match path {
        Some(p) => {
            let ds = dataset::read_dataset(p)?;
            batch::input_rows(engine, &ds).map_err(|e| CliError::from(e.in_file(p)))
        }
        None if !(1..=qfi::limits::MAX_GRID_ROWS).contains(&values) => {
            Err(CliError::bad(format!("--values: expected 1..={}, found {values}", qfi::limits::MAX_GRID_ROWS)))
        }
        None => Ok(dataset::input_grid(engine, values)),
    }
}

fn eval(a: EvalArgs) -> Result<(), CliError> {
    let engine = a.kb.load()?;
    if a.decimals > 17 {
        return Err(CliError::bad("--decimals: expected at most 17"));
    }
    let rows = load_inputs(&engine, a.input.as_deref(), a.values)?;
    let out = batch::evaluate_rows(&engine, &rows);
    let columns: Vec<String> =
        engine.inputs.iter().map(|v| v.name.clone()).chain(engine.outputs.iter().map(|v| v.name.clone())).collect();
    emit(a.out.as_deref(), &dataset::to_fld(&columns, &out, a.decimals))
}

fn check(a: CheckArgs) -> Result<(), CliError> {
    let engine = a.kb.load()?;
    if a.tolerance.is_nan() || a.tolerance < 0.0 {
        return Err(CliError::bad("--tolerance: expected a non-negative number"));
    }
    let ds: Dataset = dataset::read_dataset(&a.against)?;
    let report = batch::check(&engine, &ds, a.tolerance).map_err(|e| CliError::from(e.in_file(&a.against)))?;
    if a.json {
        let v = json!({
            "file": a.kb.file.display().to_string(),
            "against": a.against.display().to_string(),
            "rows": report.rows,
            "tolerance": report.tolerance,
            "max_abs_error": report.max_abs_error,
            "mismatches": report.mismatches.len(),
            "first_mismatches": report.mismatches.iter().take(20).map(|m| json!({
                "row": m.row + 1, "output": m.output, "expected": fmt_scalar(m.expected), "actual": fmt_scalar(m.actual)
            })).collect::<Vec<_>>(),
        });
        emit(None, &format!("{v}\n"))?;
    } else {
        let mut s = format!(
            "{} rows, {} outputs: max abs error {:.3e}, {} mismatches (tolerance {:e})\n",
            report.rows,
            engine.outputs.len(),
            report.max_abs_error,
            report.mismatches.len(),
            report.tolerance
        );
        for m in report.mismatches.iter().take(20) {
            let _ = writeln!(
                s,
                "  row {}: {} expected {} got {}",
                m.row + 1,
                m.output,
                fmt_scalar(m.expected),
                fmt_scalar(m.actual)
            );
        }
        if report.mismatches.len() > 20 {
            let _ = writeln!(s, "  … {} more", report.mismatches.len() - 20);
        }
        emit(None, &s)?;
    }
    if report.mismatches.is_empty() {
        Ok(())
    } else {
        Err(CliError::failed(format!(
            "{} values differ from {} by more than {:e}",
            report.mismatches.len(),
            a.against.display(),
            a.tolerance
        )))
    }
}

fn bench(a: BenchArgs) -> Result<(), CliError> {
    let engine = a.kb.load()?;
    if a.runs == 0 {
        return Err(CliError::bad("--runs: expected at least 1"));
    }
    let rows = load_inputs(&engine, Some(&a.input), 0)?;
    let ev = if a.general { Evaluator::general(&engine) } else { engine.evaluator() };
    let r = batch::bench(ev, &rows, a.runs);
    if a.json {
        let v = json!({
            "file": a.kb.file.display().to_string(),
            "rows": rows.len(),
            "runs": a.runs,
            "evaluations": r.evaluations,
            "seconds": r.seconds,
            "ns_per_eval": r.ns_per_eval,
            "grid_fast_path": r.grid_fast_path,
        });
        emit(None, &format!("{v}\n"))
    } else {
        emit(
            None,
            &format!(
                "{} evaluations in {:.6} s: ns_per_eval {:.1} ({} path)\n",
                r.evaluations,
                r.seconds,
                r.ns_per_eval,
                if r.grid_fast_path { "grid" } else { "general" }
            ),
        )
    }
}

fn convert(a: ConvertArgs) -> Result<(), CliError> {
    let target = EngineFormat::from_path(&a.output)?;
    // The same file (by any name or link) as the input is refused before (`check_outputs`).
    let src = KbFile { file: a.input.clone(), resolution: a.resolution, semantics: a.semantics };
    let source = src.load()?;
    let engine = match target {
        EngineFormat::Fis => source.with_semantics(Semantics::Matlab),
        EngineFormat::Fll => source.with_semantics(Semantics::Fuzzylite),
        EngineFormat::Json => source.clone(),
    };
    if engine.semantics != source.semantics {
        eprintln!("qfi: {}", semantics_change(&source, &engine, &a.input, &a.output));
    }
    if target == EngineFormat::Fis {
        let gaps = qfi::fuzzy::format::fis::not_matlab(&engine);
        if !gaps.is_empty() {
            eprintln!(
                "qfi: warning: {} holds what MATLAB does not read as qfi does: {}",
                a.output.display(),
                gaps.join("; ")
            );
        }
    }
    let text = if target == EngineFormat::Json {
        // Keep the source's provenance when it is a native KB; else record the conversion.
        let mut doc = match EngineFormat::from_path(&a.input)? {
            EngineFormat::Json => kbjson::parse(&qfi::fuzzy::format::read_text(&a.input)?)
                .map_err(|e| CliError::from(e.in_file(&a.input)))?,
            _ => kbjson::KbDocument::new(engine.clone()),
        };
        if doc.provenance.method.is_empty() {
            doc.provenance.method = format!("converted from {}", a.input.display());
        }
        doc.engine = engine;
        kbjson::to_string(&doc)
    } else {
        engine_to_string(&engine, target)
    };
    emit(Some(&a.output), &text)
}

/// What converting `from` to `to` (another semantics) changes: the settings, and the outputs'
/// largest differences measured on the grid `kb eval` evaluates without `--input`.
fn semantics_change(from: &Engine, to: &Engine, src: &Path, dst: &Path) -> String {
    const VALUES: usize = 1024;
    let rows = dataset::input_grid(from, VALUES);
    let (mut a, mut b) = (from.evaluator(), to.evaluator());
    let mut worst = vec![(0.0f64, 0usize); from.outputs.len()];
    for row in &rows {
        let ya = a.evaluate(row).to_vec();
        let yb = b.evaluate(row);
        for (j, (x, y)) in ya.iter().zip(yb).enumerate() {
            if x.is_nan() != y.is_nan() {
                worst[j].1 += 1;
            } else if !x.is_nan() {
                worst[j].0 = worst[j].0.max((x - y).abs());
            }
        }
    }
    let mut changes = Vec::new();
    for (o, p) in from.outputs.iter().zip(&to.outputs) {
        if let (Some(d), Some(e)) = (o.defuzzifier, p.defuzzifier)
            && let (Some(r), Some(q)) = (d.resolution(), e.resolution())
        {
            let unit = |s: Semantics| if s == Semantics::Matlab { "points" } else { "cells" };
            changes.push(format!(
                "{}: {} at {q} {} (was {r} {})",
                o.name,
                e.name(),
                unit(to.semantics),
                unit(from.semantics)
            ));
        }
        // (An explicit default MATLAB does not have is in `fis::not_matlab`'s warning.)
        if matches!(o.no_rule_fired, NoRuleFired::Value(v) if v.is_nan()) && p.no_rule_fired == NoRuleFired::MidRange {
            changes.push(format!("{}: mid-range where no rule fires (was NaN)", o.name));
        }
    }
    let hedged = from.blocks.iter().flat_map(|b| &b.rules).flat_map(|r| &r.consequent).any(|c| !c.hedges.is_empty());
    if hedged {
        changes.push(match to.semantics {
            Semantics::Matlab => "a hedge in a conclusion modifies the output set (modified the degree)".to_string(),
            Semantics::Fuzzylite => "a hedge in a conclusion modifies the degree (modified the output set)".to_string(),
        });
    }
    changes.push(match to.semantics {
        Semantics::Matlab => "rules fire above 0 (were above 1e-6)".to_string(),
        Semantics::Fuzzylite => "rules fire above 1e-6 (were above 0)".to_string(),
    });
    let measured: Vec<String> = from
        .outputs
        .iter()
        .zip(&worst)
        .map(|(o, (d, nan))| {
            let mut m = format!("{} by up to {d:.3e}", o.name);
            if *nan > 0 {
                let _ = write!(m, " and is NaN in one only in {nan} rows");
            }
            m
        })
        .collect();
    let same = worst.iter().all(|(d, nan)| *d == 0.0 && *nan == 0);
    let tool = |s: Semantics| if s == Semantics::Matlab { "MATLAB" } else { "fuzzylite" };
    format!(
        "{}: {} is evaluated as {} does it, {} as {} does: {}; on the {} inputs of `kb eval --values {VALUES}` {}",
        if same { "note" } else { "warning" },
        dst.display(),
        tool(to.semantics),
        src.display(),
        tool(from.semantics),
        changes.join(", "),
        rows.len(),
        if same {
            "the outputs are the same".to_string()
        } else {
            format!("the outputs differ: {}", measured.join(", "))
        }
    )
}
