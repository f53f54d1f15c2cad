//! What every long design command shares: Ctrl-C stops a GA between generations, the message
//! that says how to resume, and the guard that keeps test situations out of design steps.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::CliError;

/// A flag Ctrl-C (or SIGTERM, SIGHUP: a batch system's stop) sets: the first stops a GA after
/// its current generation (with a checkpoint, the same command resumes) and the robot emulator
/// after its current wait; a second exits at once (130).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    interrupt
}

/// Refuses a test-only (`contingency`) situation to a design step. `allow`: `None` when the
/// command has no `--allow-test-situation` (experiments only), else that flag.
pub fn design_only(flag: &str, name: &str, role: qfi::sim::Role, allow: Option<bool>) -> Result<(), CliError> {
    if !role.is_test() || allow == Some(true) {
        return Ok(());
    }
    Err(CliError::bad(format!(
        "{flag} {name}: a test-only (contingency) situation; design steps may not see it{}",
        if allow.is_some() { " (--allow-test-situation overrides, for experiments only)" } else { "" }
    )))
}

pub fn interrupted(generation: Option<usize>, checkpoint: &Option<PathBuf>) -> CliError {
    CliError::failed(format!(
        "interrupted{}; {}",
        generation.map_or(String::new(), |g| format!(" after generation {g}")),
        match checkpoint {
            Some(d) => format!("run the same command to resume from {}", d.display()),
            None => "nothing was written (use --checkpoint DIR to make runs resumable)".into(),
        }
    ))
}
