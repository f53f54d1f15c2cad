//! `qfi quantum …`: the quantum-algorithm checks (DESIGN §8).

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, Subcommand};
use serde_json::json;

use super::{CliError, emit};
use crate::quantum::grover::{Grover, MAX_FULL_QUBITS, Method};

#[derive(Debug, Subcommand)]
pub enum QuantumCommand {
    /// Grover's search: success probability after each iteration, full state vector or the
    /// two-amplitude reduction, against the closed form.
    Grover(GroverArgs),
}

#[derive(Debug, Args)]
pub struct GroverArgs {
    /// Qubits n (N = 2ⁿ states).
    #[arg(long)]
    pub qubits: usize,
    /// The marked states (comma-separated basis indices).
    #[arg(long, value_delimiter = ',', required = true)]
    pub marked: Vec<usize>,
    /// Iterations J [default: the optimum, nearest π/(4θ) − ½].
    #[arg(long)]
    pub iterations: Option<usize>,
    /// full (the 2ⁿ state vector), reduced (two amplitudes) or auto (full up to 20 qubits).
    #[arg(long, default_value = "auto")]
    pub method: String,
    /// Draw the success probability against the iteration to this .svg/.png.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: QuantumCommand) -> Result<(), CliError> {
    match cmd {
        QuantumCommand::Grover(a) => grover(a),
    }
}

fn grover(a: GroverArgs) -> Result<(), CliError> {
    let method = match a.method.as_str() {
        "full" => Method::Full,
        "reduced" => Method::Reduced,
        "auto" if a.qubits <= 20 => Method::Full,
        "auto" => Method::Reduced,
        other => return Err(CliError::bad(format!("--method: expected auto, full or reduced, found `{other}`"))),
    };
    let g = Grover::new(a.qubits, a.marked.clone(), method).map_err(CliError::bad)?;
    let iterations = a.iterations.unwrap_or_else(|| g.optimal_iterations());
    if method == Method::Full && (iterations as f64) * g.states() > 1e12 {
        return Err(CliError::bad(format!(
            "--iterations: {iterations} iterations over 2^{} amplitudes is more than 10^12 amplitude updates; use --method reduced or fewer iterations (at most {MAX_FULL_QUBITS} qubits either way)",
            a.qubits
        )));
    }
    if let Some(p) = &a.plot {
        super::plot::check_extension(p)?;
    }
    let started = Instant::now();
    let p = g.run(method, iterations);
    let seconds = started.elapsed().as_secs_f64();
    let analytic: Vec<f64> = (0..=iterations).map(|j| g.analytic(j)).collect();
    let max_error = p.iter().zip(&analytic).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let last = p[iterations];
    if let Some(path) = &a.plot {
        let label = format!("{method:?}").to_lowercase();
        let curves = vec![
            (format!("{label} simulation"), p.iter().enumerate().map(|(j, &v)| (j as f64, v)).collect()),
            ("sin²((2j+1)θ)".to_string(), analytic.iter().enumerate().map(|(j, &v)| (j as f64, v)).collect()),
        ];
        let title = format!(
            "Grover · {} qubits · {} marked · optimum {} iterations",
            a.qubits,
            g.marked.len(),
            g.optimal_iterations()
        );
        crate::sim::plot::plot_lines(path, &title, "iterations j", &[("success probability", curves)])
            .map_err(CliError::failed)?;
    }
    if a.json {
        let v = json!({
            "qubits": a.qubits,
            "states": g.states(),
            "marked": g.marked,
            "method": method,
            "iterations": iterations,
            "optimal_iterations": g.optimal_iterations(),
            "success_probability": last,
            "analytic_probability": analytic[iterations],
            "max_abs_error": max_error,
            "seconds": seconds,
            "curve": p.iter().zip(&analytic).enumerate().map(|(j, (x, y))| json!([j, x, y])).collect::<Vec<_>>(),
        });
        emit(None, &format!("{v}\n"))
    } else {
        emit(
            None,
            &format!(
                "Grover, {} qubits, {} marked ({method:?}): after {iterations} iterations P(success) = {last:.12} (closed form {:.12}; largest difference over the run {max_error:.1e}); optimum {} iterations; {seconds:.3} s\n",
                a.qubits,
                g.marked.len(),
                analytic[iterations],
                g.optimal_iterations()
            ),
        )
    }
}
