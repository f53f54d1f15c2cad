//! The `qfi` binary: parse the command line, run the library, map errors to exit codes
//! (0 ok, 1 failure, 2 bad input or usage).

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    if let Err(message) = threads() {
        eprintln!("qfi: {message}");
        return ExitCode::from(2);
    }
    let cli = cli::Cli::parse();
    qfi::fsio::track_files();
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line per problem (a plant file's problems are several).
            for line in e.message.lines() {
                eprintln!("qfi: {line}");
            }
            ExitCode::from(e.code)
        }
    }
}

/// Builds the worker pool from `RAYON_NUM_THREADS` read here, not by rayon on first use (which
/// panics on a value it cannot build and hangs spawning billions): unset, empty or 0 is one
/// thread per core; otherwise a whole number up to [`qfi::limits::MAX_THREADS`], else refused.
fn threads() -> Result<(), String> {
    let Some(raw) = std::env::var_os("RAYON_NUM_THREADS") else { return Ok(()) };
    let text = raw.to_string_lossy();
    let max = qfi::limits::MAX_THREADS;
    let n = match text.trim() {
        "" => 0,
        t => t.parse::<usize>().ok().filter(|n| *n <= max).ok_or_else(|| {
            format!("RAYON_NUM_THREADS: expected a whole number of threads 0..={max} (0: one per core), found `{text}`")
        })?,
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| format!("RAYON_NUM_THREADS={text}: cannot start the worker threads: {e}"))
}
