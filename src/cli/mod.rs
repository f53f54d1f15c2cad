//! Command-line definitions and dispatch, one file per subcommand. No algorithm lives here:
//! each command turns its flags into library calls and prints the result.

pub mod fmu;
pub mod gate;
pub mod kb;
pub mod lqr;
pub mod map;
pub mod margins;
pub mod plant;
pub mod plant_file;
pub mod plot;
pub mod progress;
pub mod quantum;
pub mod remote;
pub mod report;
pub mod robot;
pub mod runs;
pub mod sco;
pub mod sco_manipulator;
pub mod shard;
pub mod simulate;
pub mod situation;

use clap::{Parser, Subcommand};

use qfi::fuzzy::format::FormatError;

/// Robust intelligent control with quantum fuzzy inference.
#[derive(Debug, Parser)]
#[command(name = "qfi", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Knowledge bases: show, evaluate, check against reference data, benchmark, convert.
    #[command(subcommand)]
    Kb(kb::KbCommand),
    /// The QFI gate alone on recorded FC outputs (`--trace`: every stage).
    Gate(gate::GateArgs),
    /// One closed-loop run of a plant in a situation under a controller.
    Simulate(simulate::SimulateArgs),
    /// The soft computing optimizer: GA-tuned PID, teaching signals, KB chains, QFI settings, the arm.
    #[command(subcommand)]
    Sco(sco::ScoCommand),
    /// Monte Carlo table: situations × controllers × seeds.
    Report(report::ReportArgs),
    /// Robustness map: failure rate and mean ISE of controllers on a 2-D grid of situation fields.
    Map(map::MapArgs),
    /// Robustness margins: per controller and situation field, the largest change in the harder
    /// direction at which the failure rate stays at or below a level.
    Margins(margins::MarginsArgs),
    /// The robot firmware emulator behind a serial port or a pseudo-terminal (prints its path).
    Robot(robot::RobotArgs),
    /// The host side of the serial link: on-line control of a robot.
    Remote(remote::RemoteArgs),
    /// Quantum checks: Grover against its closed form, locking of correlation, the work bound.
    #[command(subcommand)]
    Quantum(quantum::QuantumCommand),
    /// Situations: show a definition, list the built-in ones.
    #[command(subcommand)]
    Situation(situation::SituationCommand),
    /// Plants defined in a file: show one, or check it (every problem at once).
    #[command(subcommand)]
    Plant(plant_file::PlantCommand),
    /// FMI 2.0 FMUs: show one (its interfaces, variables and how qfi maps it as a plant), or
    /// build one from a source directory.
    #[command(subcommand)]
    Fmu(fmu::FmuCommand),
    /// The linear-quadratic regulator `lqr:Q1,…,Qn/R` of a plant's linearisation: its gains
    /// and poles (a reference that measures the whole state).
    #[command(subcommand)]
    Lqr(lqr::LqrCommand),
}

/// A command's failure: the message (one line) and the exit code.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub message: String,
}

impl CliError {
    /// Bad input or usage (exit code 2).
    pub fn bad(message: impl std::fmt::Display) -> Self {
        CliError { code: 2, message: one_line(message.to_string()) }
    }

    /// Bad input with several problems, one per line (exit code 2); each line is held to the
    /// length of one message, and past [`MAX_PROBLEM_LINES`] the rest are counted.
    pub fn problems(message: impl std::fmt::Display) -> Self {
        let text = message.to_string();
        let lines: Vec<&str> = text.lines().collect();
        let mut out: Vec<String> = lines.iter().take(MAX_PROBLEM_LINES).map(|l| one_line(l.to_string())).collect();
        if lines.len() > MAX_PROBLEM_LINES {
            out.push(format!("… and {} more problems", lines.len() - MAX_PROBLEM_LINES));
        }
        CliError { code: 2, message: out.join("\n") }
    }

    /// The command ran but its outcome is a failure (exit code 1).
    pub fn failed(message: impl std::fmt::Display) -> Self {
        CliError { code: 1, message: one_line(message.to_string()) }
    }
}

/// The most characters of an error message printed: a message quoting what it found (a line of
/// a file, a token) stays readable when that is megabytes long.
const MESSAGE_CHARS: usize = 600;

/// The most problems of one file an error prints.
const MAX_PROBLEM_LINES: usize = 100;

/// `message` on one line, its middle elided past [`MESSAGE_CHARS`].
fn one_line(message: String) -> String {
    let message = if message.contains(['\n', '\r']) { message.replace(['\n', '\r'], " ") } else { message };
    let n = message.chars().count();
    if n <= MESSAGE_CHARS {
        return message;
    }
    let head: String = message.chars().take(MESSAGE_CHARS / 2).collect();
    let tail: String = message.chars().skip(n - MESSAGE_CHARS / 4).collect();
    format!("{head} … ({} characters left out) … {tail}", n - MESSAGE_CHARS / 2 - MESSAGE_CHARS / 4)
}

impl<P: std::fmt::Display> From<FormatError<P>> for CliError {
    fn from(e: FormatError<P>) -> Self {
        CliError::bad(e.to_string())
    }
}

/// The files a command will write, with the flag that names each (a directory for `sco arm`).
fn outputs(command: &Command) -> Vec<(&'static str, &std::path::Path)> {
    use std::path::{Path, PathBuf};
    fn opt<'a>(flag: &'static str, p: &'a Option<PathBuf>) -> Option<(&'static str, &'a Path)> {
        p.as_deref().map(|p| (flag, p))
    }
    let all: Vec<Option<(&'static str, &Path)>> = match command {
        Command::Kb(kb::KbCommand::Eval(a)) => vec![opt("--out", &a.out)],
        Command::Kb(kb::KbCommand::Convert(a)) => vec![Some(("OUTPUT", a.output.as_path()))],
        Command::Kb(kb::KbCommand::ExportC(a)) => vec![Some(("--out", a.out.as_path()))],
        Command::Kb(kb::KbCommand::ExportFmu(a)) => vec![Some(("--out", a.out.as_path()))],
        Command::Fmu(fmu::FmuCommand::Build(a)) => vec![Some(("--out", a.out.as_path()))],
        Command::Gate(a) => match &a.command {
            Some(gate::GateCommand::ExportC(e)) => vec![Some(("--out", e.out.as_path()))],
            Some(gate::GateCommand::ExportFmu(e)) => vec![Some(("--out", e.out.as_path()))],
            None => vec![opt("--out", &a.out)],
        },
        Command::Simulate(a) => vec![opt("--out", &a.out), opt("--plot", &a.plot)],
        Command::Report(a) => match &a.command {
            Some(report::ReportCommand::Merge(m)) => vec![opt("--out", &m.parts.out)],
            None => vec![opt("--figure", &a.figure), opt("--curve", &a.curve), opt("--out", &a.sharding.out)],
        },
        Command::Map(a) => match &a.command {
            Some(map::MapCommand::Merge(m)) => vec![opt("--out", &m.parts.out), opt("--plot", &m.plot)],
            None => vec![opt("--out", &a.sharding.out), opt("--plot", &a.plot)],
        },
        Command::Margins(a) => vec![opt("--out", &a.out), opt("--plot", &a.plot)],
        Command::Sco(sco::ScoCommand::Pid(a)) => vec![opt("--out", &a.out), opt("--log", &a.ga.log)],
        Command::Sco(sco::ScoCommand::Qfi(a)) => vec![opt("--out", &a.out), opt("--log", &a.ga.log)],
        Command::Sco(sco::ScoCommand::Teach(a)) => vec![Some(("--out", a.out.as_path())), opt("--log", &a.ga.log)],
        Command::Sco(sco::ScoCommand::Train(a)) => vec![Some(("--out", a.out.as_path()))],
        Command::Sco(sco::ScoCommand::Manipulator(a)) => vec![Some(("--out", a.out.as_path()))],
        Command::Quantum(quantum::QuantumCommand::Grover(a)) => vec![opt("--plot", &a.plot)],
        Command::Robot(a) => vec![opt("--log", &a.log)],
        Command::Remote(a) => vec![opt("--out", &a.out), opt("--best", &a.best), opt("--log", &a.ga.log)],
        _ => Vec::new(),
    };
    all.into_iter().flatten().collect()
}

/// The files a string names: itself, and for a controller spec (`fc:A,B`, `qfi:CONFIG:…`,
/// `mean-gains:SPEC`) each path in it.
fn named_files(s: &str) -> Vec<std::path::PathBuf> {
    let mut names = vec![s.to_string()];
    let mut rest = s;
    while let Some((_, tail)) = rest.split_once(':') {
        names.extend(tail.split([',', ':']).map(str::to_string));
        rest = tail;
    }
    names.into_iter().filter(|n| !n.is_empty()).map(std::path::PathBuf::from).collect()
}

/// The files a command reads that it might be asked to overwrite (the files its specs name
/// included), with the flag that names each; the checkpoint, which a run both reads and
/// writes, among them.
fn inputs(command: &Command) -> Vec<(&'static str, std::path::PathBuf)> {
    use std::path::PathBuf;
    let mut v: Vec<(&'static str, PathBuf)> = Vec::new();
    fn add(v: &mut Vec<(&'static str, PathBuf)>, flag: &'static str, p: Option<&std::path::Path>) {
        if let Some(p) = p {
            v.push((flag, p.to_path_buf()));
        }
    }
    // A plant file (`--plant FILE.json`).
    fn plant(v: &mut Vec<(&'static str, PathBuf)>, name: &str) {
        if name.ends_with(".json") {
            v.push(("--plant", PathBuf::from(name)));
        } else if let Some((path, _, _)) = qfi::sim::plant_name::fmu_plant(name) {
            v.push(("--plant", PathBuf::from(path)));
        }
    }
    fn specs<'a>(v: &mut Vec<(&'static str, PathBuf)>, flag: &'static str, s: impl IntoIterator<Item = &'a String>) {
        for s in s {
            v.extend(named_files(s).into_iter().map(|p| (flag, p)));
        }
    }
    match command {
        Command::Kb(kb::KbCommand::Eval(a)) => {
            add(&mut v, "KB", Some(&a.kb.file));
            add(&mut v, "--input", a.input.as_deref());
        }
        Command::Kb(kb::KbCommand::Convert(a)) => add(&mut v, "INPUT", Some(&a.input)),
        Command::Kb(kb::KbCommand::ExportC(a)) => add(&mut v, "KB", Some(&a.kb.file)),
        Command::Kb(kb::KbCommand::ExportFmu(a)) => add(&mut v, "KB", Some(&a.kb.file)),
        Command::Gate(a) => match &a.command {
            Some(gate::GateCommand::ExportC(e)) => {
                add(&mut v, "CONFIG", Some(&e.config));
                e.kbs.iter().for_each(|k| add(&mut v, "--kbs", Some(k)));
            }
            Some(gate::GateCommand::ExportFmu(e)) => {
                add(&mut v, "CONFIG", Some(&e.config));
                e.kbs.iter().for_each(|k| add(&mut v, "--kbs", Some(k)));
            }
            None => {
                add(&mut v, "--input", a.input.as_deref());
                add(&mut v, "--config", a.config.as_deref());
            }
        },
        Command::Simulate(a) => {
            plant(&mut v, &a.plant);
            add(&mut v, "--chain", a.chain.as_deref());
            specs(&mut v, "--controller", [&a.controller]);
            specs(&mut v, "--situation", a.situation.as_ref());
        }
        Command::Report(a) => match &a.command {
            Some(report::ReportCommand::Merge(m)) => m.parts.parts.iter().for_each(|p| add(&mut v, "PARTS", Some(p))),
            None => {
                plant(&mut v, &a.plant);
                add(&mut v, "--chain", a.chain.as_deref());
                add(&mut v, "--family", a.family.as_deref());
                specs(&mut v, "--controllers", &a.controllers);
                specs(&mut v, "--reference", a.reference.as_ref());
                specs(&mut v, "--situations", &a.situations);
            }
        },
        Command::Map(a) => match &a.command {
            Some(map::MapCommand::Merge(m)) => m.parts.parts.iter().for_each(|p| add(&mut v, "PARTS", Some(p))),
            None => {
                plant(&mut v, &a.plant);
                add(&mut v, "--chain", a.chain.as_deref());
                specs(&mut v, "--controllers", &a.controllers);
                specs(&mut v, "--situation", a.situation.as_ref());
            }
        },
        Command::Margins(a) => {
            plant(&mut v, &a.plant);
            specs(&mut v, "--controllers", &a.controllers);
            specs(&mut v, "--situation", a.situation.as_ref());
        }
        Command::Sco(sco::ScoCommand::Pid(a)) => {
            plant(&mut v, &a.design.plant);
            specs(&mut v, "--situation", a.design.situation.as_ref());
            add(&mut v, "--checkpoint", a.ga.checkpoint.as_deref());
        }
        Command::Sco(sco::ScoCommand::Teach(a)) => {
            plant(&mut v, &a.design.plant);
            specs(&mut v, "--situation", a.design.situation.as_ref());
            add(&mut v, "--start-from", a.start_from.as_deref());
            add(&mut v, "--checkpoint", a.ga.checkpoint.as_deref());
        }
        Command::Sco(sco::ScoCommand::Qfi(a)) => {
            plant(&mut v, &a.plant);
            a.kbs.iter().for_each(|k| add(&mut v, "--kbs", Some(k)));
            add(&mut v, "--checkpoint", a.ga.checkpoint.as_deref());
        }
        Command::Sco(sco::ScoCommand::Train(a)) => {
            a.signals.iter().for_each(|k| add(&mut v, "--signal", Some(k)));
            add(&mut v, "--checkpoint", a.checkpoint.as_deref());
        }
        Command::Sco(sco::ScoCommand::Manipulator(a)) => {
            add(&mut v, "--chain", a.chain.as_deref());
            add(&mut v, "--checkpoint", a.checkpoint.as_deref());
        }
        Command::Remote(a) => {
            specs(&mut v, "--controller", a.controller.as_ref());
            add(&mut v, "--checkpoint", a.ga.checkpoint.as_deref());
        }
        _ => {}
    }
    v
}

/// The identity (device, inode) of the file a path ends at, when it exists.
fn identity(p: &std::path::Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().filter(|m| m.is_file()).map(|m| (m.dev(), m.ino()))
}

/// Refuses, before any work, an output that cannot be written or must not be: its directory
/// missing or not writable, the path a directory, a device or FIFO, a name too long
/// ([`qfi::fsio`]'s rule), the same file as one of the command's inputs or another of its
/// outputs (through links and hard links). A long run must not fail only at its end. Nothing
/// that exists is created or truncated to find out.
fn check_outputs(command: &Command) -> Result<(), CliError> {
    let dir_out =
        matches!(command, Command::Sco(sco::ScoCommand::Manipulator(_)) | Command::Kb(kb::KbCommand::ExportC(_)))
            || matches!(command, Command::Gate(g) if matches!(g.command, Some(gate::GateCommand::ExportC(_))));
    let outs = outputs(command);
    let ins = inputs(command);
    for (i, &(flag, path)) in outs.iter().enumerate() {
        if dir_out {
            // A directory, made if need be: the nearest folder that exists must take files.
            if path.exists() && !path.is_dir() {
                return Err(CliError::bad(format!("{flag}: {} exists and is not a directory", path.display())));
            }
            let mut dir = path;
            while !dir.is_dir() {
                dir = match dir.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d,
                    _ => std::path::Path::new("."),
                };
            }
            qfi::fsio::probe_dir(dir).map_err(|e| {
                CliError::bad(format!("{flag}: {}: cannot write in {}: {e}", path.display(), dir.display()))
            })?;
            continue;
        }
        let target =
            qfi::fsio::output_target(path).map_err(|e| CliError::bad(format!("{flag}: {}: {e}", path.display())))?;
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => std::path::Path::new("."),
        };
        if !dir.is_dir() {
            return Err(CliError::bad(format!("{flag}: {}: no directory {}", path.display(), dir.display())));
        }
        qfi::fsio::probe_dir(dir).map_err(|e| {
            CliError::bad(format!("{flag}: {}: cannot write in {}: {e}", path.display(), dir.display()))
        })?;
        if let Some((other, p)) =
            outs[..i].iter().find(|(_, p)| qfi::fsio::final_target(p).ok().as_ref() == Some(&target))
        {
            return Err(CliError::bad(format!(
                "{flag}: {} is the file {other} {} writes; give each output its own file",
                path.display(),
                p.display()
            )));
        }
        let Some(id) = identity(path) else { continue };
        if let Some((in_flag, p)) = ins.iter().find(|(_, p)| identity(p) == Some(id)) {
            return Err(CliError::bad(format!(
                "{flag}: {} is the file {in_flag} {} names (the same file, by its name or a link); write to another file",
                path.display(),
                p.display()
            )));
        }
        if let Some((other, p)) = outs[..i].iter().find(|(_, p)| identity(p) == Some(id)) {
            return Err(CliError::bad(format!(
                "{flag}: {} is the file {other} {} writes; give each output its own file",
                path.display(),
                p.display()
            )));
        }
    }
    Ok(())
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    check_outputs(&cli.command)?;
    match cli.command {
        Command::Kb(cmd) => kb::run(cmd),
        Command::Simulate(a) => simulate::run(a),
        Command::Gate(a) => gate::run(a),
        Command::Report(a) => report::run(a),
        Command::Map(a) => map::run(a),
        Command::Margins(a) => margins::run(a),
        Command::Sco(cmd) => sco::run(cmd),
        Command::Situation(cmd) => situation::run(cmd),
        Command::Quantum(cmd) => quantum::run(cmd),
        Command::Robot(a) => robot::run(a),
        Command::Remote(a) => remote::run(a),
        Command::Plant(cmd) => plant_file::run(cmd),
        Command::Fmu(cmd) => fmu::run(cmd),
        Command::Lqr(cmd) => lqr::run(cmd),
    }
}

/// Writes `text` to `path` atomically, or to stdout when `path` is `None`.
pub fn emit(path: Option<&std::path::Path>, text: &str) -> Result<(), CliError> {
    match path {
        Some(p) => qfi::fsio::write_atomic(p, text.as_bytes()).map_err(|e| {
            let message = format!("{}: cannot write: {e}", p.display());
            if e.kind() == std::io::ErrorKind::InvalidInput {
                CliError::bad(message)
            } else {
                CliError::failed(message)
            }
        }),
        None => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error worth reporting.
            let _ = out.write_all(text.as_bytes());
            let _ = out.flush();
            Ok(())
        }
    }
}
