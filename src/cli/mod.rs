//! Command-line definitions and dispatch, one file per subcommand. No algorithm lives here:
//! each command turns its flags into library calls and prints the result.

pub mod gate;
pub mod kb;
pub mod map;
pub mod margins;
pub mod plant;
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

    /// The command ran but its outcome is a failure (exit code 1).
    pub fn failed(message: impl std::fmt::Display) -> Self {
        CliError { code: 1, message: one_line(message.to_string()) }
    }
}

/// The most characters of an error message printed: a message quoting what it found (a line of
/// a file, a token) stays readable when that is megabytes long.
const MESSAGE_CHARS: usize = 600;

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
        Command::Gate(a) => match &a.command {
            Some(gate::GateCommand::ExportC(e)) => vec![Some(("--out", e.out.as_path()))],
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

/// Refuses, before any work, an output that cannot be written: its directory missing or not
/// writable, or the path a directory (a long run must not fail only at its end).
fn check_outputs(command: &Command) -> Result<(), CliError> {
    let arm_dir =
        matches!(command, Command::Sco(sco::ScoCommand::Manipulator(_)) | Command::Kb(kb::KbCommand::ExportC(_)))
            || matches!(command, Command::Gate(g) if g.command.is_some());
    for (flag, path) in outputs(command) {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => std::path::Path::new("."),
        };
        if !arm_dir && path.is_dir() {
            return Err(CliError::bad(format!("{flag}: {} is a directory", path.display())));
        }
        if !dir.is_dir() {
            return Err(CliError::bad(format!("{flag}: {}: no directory {}", path.display(), dir.display())));
        }
        let probe = dir.join(format!(".qfi-probe-{}", std::process::id()));
        match std::fs::File::create(&probe) {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => {
                return Err(CliError::bad(format!(
                    "{flag}: {}: cannot write in {}: {e}",
                    path.display(),
                    dir.display()
                )));
            }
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
    }
}

/// Writes `text` to `path` atomically, or to stdout when `path` is `None`.
pub fn emit(path: Option<&std::path::Path>, text: &str) -> Result<(), CliError> {
    match path {
        Some(p) => qfi::fuzzy::format::write_atomic(p, text.as_bytes())
            .map_err(|e| CliError::failed(format!("{}: cannot write: {e}", p.display()))),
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
