//! Progress on stderr: the GA's bar (an observer the CLI attaches to a run), and the bar and
//! throughput line of the Monte Carlo commands.

use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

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

/// The bar of a batch of closed-loop runs (`report`, `map`) and, at the end, the throughput
/// line on stderr: runs, seconds, threads and runs per second. Neither reaches a result file,
/// which stays the same bytes from run to run.
pub struct RunBar {
    bar: indicatif::ProgressBar,
    what: &'static str,
    start: Instant,
    quiet: bool,
}

impl RunBar {
    /// A bar over `runs` runs labelled `what`; drawn only on a terminal, silent when `quiet`.
    pub fn new(what: &'static str, runs: usize, quiet: bool) -> Result<Self, String> {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            indicatif::ProgressBar::hidden()
        } else {
            indicatif::ProgressBar::new(runs as u64)
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{what} [{{bar:30}}] {{pos}}/{{len}} runs ({{per_sec}}, eta {{eta}})"
            ))
            .map_err(|e| e.to_string())?
            .progress_chars("=> "),
        );
        Ok(RunBar { bar, what, start: Instant::now(), quiet })
    }

    /// One run done.
    pub fn inc(&self) {
        self.bar.inc(1);
    }

    /// Clears the bar and prints the throughput of `runs` runs.
    pub fn finish(self, runs: usize) {
        self.bar.finish_and_clear();
        if !self.quiet {
            eprintln!(
                "{}",
                throughput(self.what, runs, self.start.elapsed().as_secs_f64(), rayon::current_num_threads())
            );
        }
    }
}

/// `report: 4000 runs in 2.31 s on 2 threads (1732 runs/s)`.
pub fn throughput(what: &str, runs: usize, seconds: f64, threads: usize) -> String {
    let rate = if seconds > 0.0 { runs as f64 / seconds } else { f64::INFINITY };
    let plural = if threads == 1 { "" } else { "s" };
    format!("{what}: {runs} runs in {seconds:.2} s on {threads} thread{plural} ({rate:.0} runs/s)")
}

/// A remote optimisation's bar: one tick per candidate judged (or answered from the evaluation
/// log), the best fitness so far beside it; hidden when quiet.
pub struct CandidateBar {
    bar: indicatif::ProgressBar,
}

impl CandidateBar {
    pub fn new(what: &str, expected: usize, quiet: bool) -> CandidateBar {
        let bar = if quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(expected as u64) };
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} candidates  {msg}  ({elapsed_precise}, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_prefix(format!("remote {what}"));
        CandidateBar { bar }
    }

    /// What the optimisation calls after every candidate: `(fitness, from_log)`.
    pub fn on_eval(&self) -> Box<dyn FnMut(f64, bool) + Send + 'static> {
        let (tick, mut best) = (self.bar.clone(), f64::INFINITY);
        Box::new(move |f: f64, recalled: bool| {
            best = best.min(f);
            tick.inc(1);
            tick.set_message(format!("best {best:.6e}{}", if recalled { " (from the log)" } else { "" }));
        })
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
