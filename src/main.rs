//! The `qfi` binary: parse the command line, run the library, map errors to exit codes
//! (0 ok, 1 failure, 2 bad input or usage).

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("qfi: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
