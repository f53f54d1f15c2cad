//! `qfi quantum …`: the quantum-algorithm checks (DESIGN §8).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde_json::json;

use super::{CliError, emit};
use qfi::quantum::grover::{Grover, MAX_FULL_QUBITS, Method};

#[derive(Debug, Subcommand)]
pub enum QuantumCommand {
    /// Grover's search: success probability after each iteration, full state vector or the
    /// two-amplitude reduction, against the closed form.
    Grover(GroverArgs),
    /// Locking of classical correlation (paper eq. 2 with U₁ = H^⊗n): Bob's information before
    /// and after the one-bit message, and the quantum mutual information.
    Locking(LockingArgs),
    /// The work bound W_LB(α) = ΔF(α) − α⁻¹·D_KL(ρ₀ ‖ ρ_can,0(α)) and the α that maximises it.
    Work(WorkArgs),
}

#[derive(Debug, Args)]
pub struct LockingArgs {
    /// n (Alice's string has n bits, Bob holds n qubits); 1..=8.
    #[arg(long)]
    pub qubits: usize,
    /// Also measure Bob in this many Haar-random bases and report the largest information.
    #[arg(long, default_value_t = 0)]
    pub random_bases: usize,
    #[arg(long, default_value_t = super::plant::DEFAULT_SEED)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct WorkArgs {
    /// `{"initial": H0, "final": HT}`, each a square matrix (rows of numbers or [re, im]).
    #[arg(long)]
    pub hamiltonian: PathBuf,
    /// `{"rho": matrix}` or `{"psi": vector}`.
    #[arg(long)]
    pub state: PathBuf,
    /// Also evaluate the bound at these α (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub alpha: Vec<f64>,
    #[arg(long)]
    pub json: bool,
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
        QuantumCommand::Locking(a) => locking(a),
        QuantumCommand::Work(a) => work(a),
    }
}

fn locking(a: LockingArgs) -> Result<(), CliError> {
    use qfi::thermo::locking::{classical_mi, locking, random_unitary};
    use rand::SeedableRng;
    if !(1..=8).contains(&a.qubits) {
        return Err(CliError::bad(format!("--qubits: expected 1..=8, found {}", a.qubits)));
    }
    let r = locking(a.qubits);
    let mut rng = rand::rngs::StdRng::seed_from_u64(a.seed);
    let d = 1 << a.qubits;
    let random_max = (0..a.random_bases)
        .map(|_| {
            let v = random_unitary(d, &mut rng);
            classical_mi(a.qubits, &|_| v.clone(), false)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    if a.json {
        let mut v = serde_json::to_value(&r).unwrap_or_default();
        if a.random_bases > 0 {
            v["random_bases"] = json!(a.random_bases);
            v["random_bases_max_bits"] = json!(random_max);
            v["seed"] = json!(a.seed);
        }
        emit(None, &format!("{v}\n"))
    } else {
        let extra = if a.random_bases > 0 {
            format!("; best of {} random bases for Bob {random_max:.9} bits (seed {})", a.random_bases, a.seed)
        } else {
            String::new()
        };
        emit(
            None,
            &format!(
                "locking, n = {}: Bob's information before the message {:.9} bits (n/2), after the one-bit message {:.9} bits (n + 1, counting it); quantum mutual information {:.9} bits (n){extra}\n",
                r.n, r.i_before_bits, r.i_after_bits, r.quantum_mi_bits
            ),
        )
    }
}

fn read_json(path: &std::path::Path) -> Result<serde_json::Value, CliError> {
    let text = qfi::fuzzy::format::read_text(path)?;
    serde_json::from_str(&text)
        .map_err(|e| CliError::bad(format!("{}:{}: invalid JSON: {e}", path.display(), e.line())))
}

fn work(a: WorkArgs) -> Result<(), CliError> {
    use qfi::thermo::{WorkProblem, matrix_from_json, state_from_json, von_neumann};
    let h = read_json(&a.hamiltonian)?;
    let in_h = |e: &dyn std::fmt::Display| CliError::bad(format!("{}: {e}", a.hamiltonian.display()));
    let get =
        |k: &str| h.get(k).ok_or_else(|| in_h(&format!("{k}: missing (expected {{\"initial\": H0, \"final\": HT}})")));
    let h0 = matrix_from_json(get("initial")?, "initial").map_err(|e| in_h(&e))?;
    let ht = matrix_from_json(get("final")?, "final").map_err(|e| in_h(&e))?;
    let rho =
        state_from_json(&read_json(&a.state)?).map_err(|e| CliError::bad(format!("{}: {e}", a.state.display())))?;
    let p = WorkProblem::new(h0, ht, rho)
        .map_err(|e| CliError::bad(format!("{} / {}: {e}", a.hamiltonian.display(), a.state.display())))?;
    if let Some(x) = a.alpha.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(CliError::bad(format!("--alpha: expected positive numbers, found {x}")));
    }
    let best = p.best_alpha();
    let at_best = best.map(|b| p.bound(b));
    let at: Vec<_> = a.alpha.iter().map(|&x| p.bound(x)).collect();
    let s0 = von_neumann(&p.rho0);
    let e0 = qfi::thermo::trace_product(&p.rho0, &p.h0);
    if a.json {
        let v = json!({ "entropy_initial": s0, "energy_initial": e0, "best_alpha": best, "best": at_best, "at": at });
        emit(None, &format!("{v}\n"))
    } else {
        let mut out = format!("S(ρ₀) = {s0:.9} nats, ⟨H₀⟩ = {e0:.9}\n");
        match &at_best {
            Some(b) => {
                out += &format!(
                    "largest bound at α = {:.9}: W_LB = {:.9} (ΔF {:.9}, α⁻¹·D_KL {:.9})\n",
                    b.alpha, b.w_lb, b.delta_f, b.relative_entropy_term
                )
            }
            None => out += "no finite maximising α (the supremum is at α → 0 or α → ∞)\n",
        }
        for b in &at {
            out += &format!(
                "α = {}: W_LB = {:.9} (ΔF {:.9}, α⁻¹·D_KL {:.9})\n",
                b.alpha, b.w_lb, b.delta_f, b.relative_entropy_term
            );
        }
        emit(None, &out)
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
    // The library names the setting (`qubits: …`); the command line names its flag.
    let g = Grover::new(a.qubits, a.marked.clone(), method).map_err(|e| CliError::bad(format!("--{e}")))?;
    if method == Method::Full {
        // One state vector of 2ⁿ complex amplitudes, 16 bytes each.
        let needed = 16u64 << a.qubits;
        if let Some(free) = qfi::limits::available_memory()
            && needed > free
        {
            let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
            return Err(CliError::bad(format!(
                "--qubits: {} qubits on the full state vector need {:.1} GiB (2^{} amplitudes of 16 bytes), and this process may allocate {:.1} GiB; use --method reduced, which has no such limit",
                a.qubits,
                gib(needed),
                a.qubits,
                gib(free)
            )));
        }
    }
    let iterations = a.iterations.unwrap_or_else(|| g.optimal_iterations());
    if iterations > qfi::limits::MAX_GROVER_ITERATIONS {
        return Err(CliError::bad(format!(
            "--iterations: expected at most {}, found {iterations}",
            qfi::limits::MAX_GROVER_ITERATIONS
        )));
    }
    if method == Method::Full && (iterations as f64) * g.states() > 1e12 {
        return Err(CliError::bad(format!(
            "--iterations: {iterations} iterations over 2^{} amplitudes is more than 10^12 amplitude updates; use --method reduced or fewer iterations (at most {MAX_FULL_QUBITS} qubits either way)",
            a.qubits
        )));
    }
    if let Some(p) = &a.plot {
        super::plot::check_extension(p)?;
    }
    let p = g.run(method, iterations);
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
        qfi::sim::plot::plot_lines(path, &title, "iterations j", &[("success probability", curves)])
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
            "curve": p.iter().zip(&analytic).enumerate().map(|(j, (x, y))| json!([j, x, y])).collect::<Vec<_>>(),
        });
        emit(None, &format!("{v}\n"))
    } else {
        emit(
            None,
            &format!(
                "Grover, {} qubits, {} marked ({method:?}): after {iterations} iterations P(success) = {last:.12} (closed form {:.12}; largest difference over the run {max_error:.1e}); optimum {} iterations\n",
                a.qubits,
                g.marked.len(),
                analytic[iterations],
                g.optimal_iterations()
            ),
        )
    }
}
