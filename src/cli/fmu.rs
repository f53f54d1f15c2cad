//! `qfi fmu show|build`, and what `kb export-fmu` and `gate export-fmu` share: the model
//! identifier and the FMU written.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

use super::CliError;
use qfi::fmi::export::{BuildError, Slave};

/// The model identifier: `--name`, else the stem of `--out` (`pid.fmu` → `pid`), which must
/// be a C identifier: the library's name and the C's prefix.
pub fn identifier(out: &Path, name: Option<&str>) -> Result<String, CliError> {
    if out.extension().is_none_or(|e| e != "fmu") {
        return Err(CliError::bad(format!("--out {}: expected a file name ending in .fmu", out.display())));
    }
    let id = match name {
        Some(n) => n.to_string(),
        None => out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
    };
    if !qfi::codegen::is_c_identifier(&id) {
        let whence = if name.is_some() { "--name" } else { "--out (its name without .fmu)" };
        return Err(CliError::bad(format!(
            "{whence}: `{}` cannot be the FMU's model identifier: expected a C identifier of at most 31 characters (a letter, then letters, digits and `_`); give one with --name",
            id.escape_debug().take(64).collect::<String>()
        )));
    }
    Ok(id)
}

/// `slave` with the units `--units E,U` names, if it does.
pub fn units(slave: Slave, units: Option<&str>) -> Result<Slave, CliError> {
    let Some(text) = units else { return Ok(slave) };
    let ok = |u: &str| !u.is_empty() && u.len() <= 40 && u.chars().all(|c| c.is_ascii_graphic() && c != ',');
    match text.split_once(',') {
        Some((e, u)) if ok(e) && ok(u) => Ok(slave.with_units(e, u)),
        _ => Err(CliError::bad(format!(
            "--units: expected the error's and the command's units, E,U (e.g. rad,N: printable ASCII, no spaces), found `{}`",
            text.escape_debug().take(60).collect::<String>()
        ))),
    }
}

/// Builds `slave` and writes it to `out`, whole or not at all; a line saying what it holds.
pub fn write(slave: &Slave, out: &Path) -> Result<String, CliError> {
    let bytes = slave.build().map_err(|e| match e {
        BuildError::Platform => CliError::bad(e),
        BuildError::Compiler(_) | BuildError::Io(_) => CliError::failed(e),
    })?;
    qfi::fsio::write_atomic(out, &bytes).map_err(|e| CliError::failed(format!("--out {}: {e}", out.display())))?;
    let inputs = slave.variables.iter().filter(|v| v.causality == qfi::fmi::export::Causality::Input).count();
    let outputs = slave.variables.iter().filter(|v| v.causality == qfi::fmi::export::Causality::Output).count();
    let sampling = match slave.sample_period {
        Some(ts) => format!(", sampled every {ts} s"),
        None => String::new(),
    };
    Ok(format!(
        "{}: FMI 2.0 Co-Simulation FMU `{}` ({inputs} inputs, {outputs} outputs{sampling}; binaries/{}, sources) -> {}\n",
        slave.model_name,
        slave.identifier,
        qfi::fmi::PLATFORM,
        out.display()
    ))
}

#[derive(Debug, Subcommand)]
pub enum FmuCommand {
    /// An FMU's model description: its interfaces, platforms, parameters, inputs, outputs and
    /// continuous states (exit 2 when it cannot be read).
    Show(ShowArgs),
    /// Build an FMU from a source directory (`modelDescription.xml`, `sources/*.c`, optional
    /// `resources/` and `documentation/`): the C compiled by the host's compiler for linux64
    /// with qfi's `qfi_fmi2.h` beside it, the sources kept.
    Build(BuildArgs),
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// The FMU.
    pub file: PathBuf,
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The source directory.
    pub dir: PathBuf,
    /// The FMU to write (NAME.fmu).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(cmd: FmuCommand) -> Result<(), CliError> {
    match cmd {
        FmuCommand::Show(a) => show(a),
        FmuCommand::Build(a) => build(a),
    }
}

fn build(a: BuildArgs) -> Result<(), CliError> {
    if a.out.extension().is_none_or(|e| e != "fmu") {
        return Err(CliError::bad(format!("--out {}: expected a file name ending in .fmu", a.out.display())));
    }
    let (bytes, md) = qfi::fmi::build::build_dir(&a.dir).map_err(|e| match e {
        qfi::fmi::build::SourceError::Input(m) => CliError::bad(m),
        qfi::fmi::build::SourceError::Build(b @ BuildError::Platform) => CliError::bad(b),
        qfi::fmi::build::SourceError::Build(b) => CliError::failed(b),
    })?;
    qfi::fsio::write_atomic(&a.out, &bytes).map_err(|e| CliError::failed(format!("--out {}: {e}", a.out.display())))?;
    let kinds: Vec<&str> =
        [(md.model_exchange.is_some(), "Model Exchange"), (md.co_simulation.is_some(), "Co-Simulation")]
            .into_iter()
            .filter_map(|(has, k)| has.then_some(k))
            .collect();
    super::emit(
        None,
        &format!(
            "{}: FMI 2.0 FMU `{}` ({}; {} variables; binaries/{}, sources) -> {}\n",
            a.dir.display(),
            md.model_name,
            kinds.join(" and "),
            md.variables.len(),
            qfi::fmi::PLATFORM,
            a.out.display()
        ),
    )
}

fn show(a: ShowArgs) -> Result<(), CliError> {
    use qfi::fmi::description::{Causality, Type};
    let md = qfi::fmi::import::read_description(&a.file).map_err(CliError::bad)?;
    let mut s = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(s, "{}: `{}`, FMI {} (guid {})", a.file.display(), md.model_name, md.fmi_version, md.guid);
    if !md.description.is_empty() {
        let _ = writeln!(s, "  {}", md.description);
    }
    if !md.generation_tool.is_empty() {
        let _ = writeln!(s, "  generated by {}", md.generation_tool);
    }
    for (name, i) in [("Model Exchange", &md.model_exchange), ("Co-Simulation", &md.co_simulation)] {
        if let Some(i) = i {
            let _ = writeln!(
                s,
                "  {name}: model identifier `{}`{}{}",
                i.model_identifier,
                if i.only_once_per_process { ", one instance per process" } else { "" },
                if i.can_get_and_set_state { ", FMU state get/set" } else { "" }
            );
        }
    }
    let d = md.default_experiment;
    let _ = writeln!(
        s,
        "  default experiment: start {}, stop {}, step {}",
        d.start_time.map_or("-".into(), |v| v.to_string()),
        d.stop_time.map_or("-".into(), |v| v.to_string()),
        d.step_size.map_or("-".into(), |v| v.to_string())
    );
    let states: Vec<&str> = md.states.iter().map(|&(x, _)| md.variables[x].name.as_str()).collect();
    let _ = writeln!(s, "  continuous states ({}): {}", states.len(), states.join(", "));
    let _ = writeln!(s, "  event indicators: {}", md.event_indicators);
    for (title, c) in
        [("parameters", Causality::Parameter), ("inputs", Causality::Input), ("outputs", Causality::Output)]
    {
        let vars: Vec<_> = md.variables.iter().filter(|v| v.causality == c).collect();
        let _ = writeln!(s, "  {title} ({}):", vars.len());
        for v in vars {
            let kind = match &v.kind {
                Type::Real { .. } => "real",
                Type::Integer => "integer",
                Type::Boolean => "boolean",
                Type::String => "string",
                Type::Enumeration => "enumeration",
            };
            let start = v.real_start().map_or(String::new(), |x| format!(" = {x}"));
            let unit = v.unit().map_or(String::new(), |u| format!(" {u}"));
            let _ = writeln!(s, "    {} ({kind}, vr {}){start}{unit}  {}", v.name, v.value_reference, v.description);
        }
    }
    super::emit(None, &s)
}
