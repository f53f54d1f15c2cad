//! The GA's progress bar: an observer the CLI attaches to a run.

use std::path::Path;

use qfi::sco::ga;

/// An [`Observer`] that draws a progress bar (generation, best and mean fitness) on stderr,
/// and optionally appends each generation to a CSV log.
pub struct Progress {
    bar: indicatif::ProgressBar,
    log: Option<std::fs::File>,
}

impl Progress {
    /// A bar labelled `what`; hidden when `quiet` or stderr is not a terminal.
    pub fn new(what: &str, generations: usize, quiet: bool, log: Option<&Path>) -> Result<Self, String> {
        let bar =
            if quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(generations as u64) };
        bar.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] gen {pos}/{len} {msg} ({elapsed}, eta {eta})")
                .map_err(|e| e.to_string())?
                .progress_chars("=> "),
        );
        bar.set_prefix(what.to_string());
        let log = match log {
            Some(p) => {
                use std::io::Write;
                let fresh = !p.exists();
                let mut f = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .map_err(|e| format!("{}: cannot write log: {e}", p.display()))?;
                if fresh {
                    writeln!(f, "generation,best,mean,evaluations").map_err(|e| e.to_string())?;
                }
                Some(f)
            }
            None => None,
        };
        Ok(Progress { bar, log })
    }
}

impl ga::Observer for Progress {
    fn on_generation(&mut self, state: &ga::GaState, _config: &ga::GaConfig) {
        let last = state.history.last();
        self.bar.set_position(state.generation as u64);
        if let Some(g) = last {
            self.bar.set_message(format!("best {:.6e} mean {:.6e}", g.best, g.mean));
            if let Some(f) = self.log.as_mut() {
                use std::io::Write;
                let _ = writeln!(f, "{},{},{},{}", g.generation, g.best, g.mean, g.evaluations);
            }
        }
    }

    fn on_finish(&mut self, result: &ga::GaResult) {
        self.bar.finish_with_message(format!("best {:.6e} ({:?})", result.state.best_fitness, result.reason));
    }
}
