//! `qfi gate`: the QFI gate alone, on recorded FC outputs.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, emit};
use qfi::fuzzy::format::dataset::{read_dataset, to_csv};
use qfi::gate::{Correlation, Gate, GateConfig};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct GateArgs {
    #[command(subcommand)]
    pub command: Option<GateCommand>,
    /// CSV of FC outputs: columns kp1,kd1,ki1,kp2,kd2,ki2[,…] (and optionally t).
    #[arg(long, required = true)]
    pub input: Option<PathBuf>,
    /// spatial, temporal, spacetime or spacetime4 [default: the config file's, else spatial].
    #[arg(long)]
    pub correlation: Option<String>,
    /// A gate config (JSON); without it, the defaults with ranges from the data. A
    /// `--correlation` given with it replaces the file's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Sample period of the rows (s).
    #[arg(long, default_value_t = 0.005)]
    pub ts: f64,
    /// Print every stage of every row (JSON lines) instead of the fused gains.
    #[arg(long)]
    pub trace: bool,
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
pub enum GateCommand {
    /// Generate the whole QFI controller (FCs, gate, PID chain) as portable C99:
    /// `DIR/NAME.h`, `DIR/NAME.c` with `NAME_init`, `NAME_step(state, measurement) -> u`.
    ExportC(ExportCArgs),
    /// Build the whole QFI controller as an FMI 2.0 Co-Simulation FMU (linux64 binary and C
    /// sources): the error e in; the command u, the fused and each FC's gains out; sampled
    /// every --ts; u_max a tunable parameter.
    ExportFmu(ExportFmuArgs),
}

#[derive(Debug, Args)]
pub struct ExportFmuArgs {
    /// The gate config (JSON), e.g. kb/cartpole/qfi.json.
    pub config: PathBuf,
    /// The FCs' KBs, comma-separated, in the gate's order.
    #[arg(long, value_delimiter = ',', required = true)]
    pub kbs: Vec<PathBuf>,
    /// The FMU file to write (NAME.fmu).
    #[arg(long)]
    pub out: PathBuf,
    /// The model identifier (default: the --out file's name without .fmu).
    #[arg(long)]
    pub name: Option<String>,
    /// Control sample period (s).
    #[arg(long, default_value_t = 0.005)]
    pub ts: f64,
    /// The command's limit (the tunable parameter u_max's start).
    #[arg(long, default_value_t = 5.0)]
    pub u_max: f64,
    /// The units of the error and of the command (e.g. `rad,N`), from which the gains'
    /// follow; without, the FMU declares none but the period's.
    #[arg(long, value_name = "E,U")]
    pub units: Option<String>,
    /// The PID core, over the one the gate config (or else the FCs) states (DESIGN §4.2): KEY=VALUE,… of tf (the
    /// derivative filter's time constant, s; default 0.05), anti_windup (none, conditional or
    /// back-calculation), tt (back-calculation's tracking time constant, s), derivative (error or
    /// measurement: the same numbers here, where the input is regulated to 0).
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',')]
    pub pid: Vec<String>,
    /// Arithmetic of the generated code (the interface stays double).
    #[arg(long, default_value = "double")]
    pub real: qfi::codegen::Real,
}

fn export_fmu(a: ExportFmuArgs) -> Result<(), CliError> {
    let id = super::fmu::identifier(&a.out, a.name.as_deref())?;
    let (config, kbs, core) = load_controller(&a.config, &a.kbs, &a.pid)?;
    let refs: Vec<&qfi::fuzzy::Engine> = kbs.iter().collect();
    let slave = qfi::fmi::export::Slave::qfi(&config, &refs, &id, a.ts, a.u_max, &core, a.real)
        .map_err(|e| CliError::bad(format!("{}: {e}", a.config.display())))?;
    let slave = super::fmu::units(slave, a.units.as_deref())?;
    emit(None, &super::fmu::write(&slave, &a.out)?)
}

/// The gate config, the FCs' KBs and the PID core of a whole QFI controller (the config's, or
/// the one the FCs state, with `--pid`'s settings over it).
fn load_controller(
    path: &std::path::Path,
    kb_paths: &[PathBuf],
    pid: &[String],
) -> Result<(GateConfig, Vec<qfi::fuzzy::Engine>, qfi::control::PidCore), CliError> {
    let text = qfi::fuzzy::format::read_text(path)?;
    let config: GateConfig =
        serde_json::from_str(&text).map_err(|e| CliError::bad(format!("{}:{}: {e}", path.display(), e.line())))?;
    let (kbs, cores) = qfi::control::spec::read_fcs_with_cores(kb_paths)?;
    let stated = match config.pid {
        Some(core) => core,
        None => qfi::control::spec::fcs_core(kb_paths, &cores).map_err(|e| CliError::bad(format!("--kbs: {e}")))?,
    };
    let core = super::sco::core_over(stated, pid)?;
    Ok((config, kbs, core))
}

#[derive(Debug, Args)]
pub struct ExportCArgs {
    /// The gate config (JSON), e.g. kb/cartpole/qfi.json.
    pub config: PathBuf,
    /// The FCs' KBs, comma-separated, in the gate's order.
    #[arg(long, value_delimiter = ',', required = true)]
    pub kbs: Vec<PathBuf>,
    /// Directory for NAME.h and NAME.c (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Prefix of the module's files and identifiers.
    #[arg(long, default_value = "qfi_controller")]
    pub name: String,
    /// Control sample period (s).
    #[arg(long, default_value_t = 0.005)]
    pub ts: f64,
    /// Force limit (N): the command is clipped to ±U_MAX.
    #[arg(long, default_value_t = 5.0)]
    pub u_max: f64,
    /// The PID core, over the one the gate config (or else the FCs) states (DESIGN §4.2): KEY=VALUE,… of tf (the
    /// derivative filter's time constant, s; default 0.05), anti_windup (none, conditional or
    /// back-calculation), tt (back-calculation's tracking time constant, s), derivative (error or
    /// measurement: the same numbers here, where the input is regulated to 0).
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',')]
    pub pid: Vec<String>,
    /// Arithmetic of the generated code (the interface stays double).
    #[arg(long, default_value = "double")]
    pub real: qfi::codegen::Real,
}

fn export_c(a: ExportCArgs) -> Result<(), CliError> {
    let (config, kbs, core) = load_controller(&a.config, &a.kbs, &a.pid)?;
    let refs: Vec<&qfi::fuzzy::Engine> = kbs.iter().collect();
    let module = qfi::codegen::gate::export(&config, &refs, &a.name, a.ts, a.u_max, &core, a.real)
        .map_err(|e| CliError::bad(format!("{}: {e}", a.config.display())))?;
    let [h, c] = module.write(&a.out).map_err(|e| CliError::failed(format!("--out: {e}")))?;
    emit(
        None,
        &format!(
            "QFI controller over {} FCs, Ts {} s, |u| <= {} N, {} arithmetic -> {}, {}\n",
            kbs.len(),
            a.ts,
            a.u_max,
            a.real,
            h.display(),
            c.display()
        ),
    )
}

pub fn run(a: GateArgs) -> Result<(), CliError> {
    match a.command {
        Some(GateCommand::ExportC(e)) => return export_c(e),
        Some(GateCommand::ExportFmu(e)) => return export_fmu(e),
        None => {}
    }
    let Some(input) = a.input.clone() else {
        return Err(CliError::bad("--input: expected the CSV of FC outputs"));
    };
    let given: Option<Correlation> = a
        .correlation
        .as_deref()
        .map(str::parse)
        .transpose()
        .map_err(|e| CliError::bad(format!("--correlation: {e}")))?;
    let correlation = given.unwrap_or(Correlation::Spatial);
    let ds = read_dataset(&input)?;
    let mut fcs = 0;
    while ds.columns.iter().any(|c| c == &format!("kp{}", fcs + 1)) {
        fcs += 1;
    }
    if fcs == 0 {
        return Err(CliError::bad(format!(
            "{}: expected columns kp1,kd1,ki1,kp2,… (found {})",
            input.display(),
            ds.columns.join(",")
        )));
    }
    let mut cols = Vec::new();
    for i in 1..=fcs {
        for g in ["kp", "kd", "ki"] {
            let name = format!("{g}{i}");
            let c = ds.columns.iter().position(|c| *c == name).ok_or_else(|| {
                CliError::bad(format!(
                    "{}:1: expected a column `{name}` (columns kp1,kd1,ki1,… for every FC)",
                    input.display()
                ))
            })?;
            cols.push(c);
        }
    }
    // Recorded FC outputs are numbers; a NaN or ∞ here is a broken recording, not a signal.
    if let Some((r, c)) =
        ds.rows.iter().enumerate().find_map(|(r, row)| cols.iter().find(|&&c| !row[c].is_finite()).map(|&c| (r, c)))
    {
        return Err(CliError::bad(format!(
            "{}: data row {}: `{}` is {} (expected finite FC outputs)",
            input.display(),
            r + 1,
            ds.columns[c],
            ds.rows[r][c]
        )));
    }
    let rows: Vec<Vec<[f64; 3]>> = ds
        .rows
        .iter()
        .map(|r| (0..fcs).map(|i| [r[cols[3 * i]], r[cols[3 * i + 1]], r[cols[3 * i + 2]]]).collect())
        .collect();
    let config = match &a.config {
        Some(p) => {
            let text = qfi::fuzzy::format::read_text(p)?;
            let mut c: GateConfig =
                serde_json::from_str(&text).map_err(|e| CliError::bad(format!("{}:{}: {e}", p.display(), e.line())))?;
            if let Some(g) = given {
                c.correlation = g;
            }
            c
        }
        None => {
            let mut ranges = [(f64::INFINITY, f64::NEG_INFINITY); 3];
            for r in &rows {
                for k in r {
                    for g in 0..3 {
                        if k[g].is_finite() {
                            ranges[g] = (ranges[g].0.min(k[g]), ranges[g].1.max(k[g]));
                        }
                    }
                }
            }
            for r in &mut ranges {
                if r.1.is_nan() || r.0.is_nan() || r.1 <= r.0 {
                    *r = (r.0.min(0.0), r.0.max(0.0) + 1.0);
                }
            }
            GateConfig::defaults(correlation, ranges)
        }
    };
    config.check(fcs, a.ts).map_err(CliError::bad)?;
    let mut gate = Gate::new(config, fcs, a.ts);
    if a.trace {
        let mut s = String::new();
        for (k, r) in rows.iter().enumerate() {
            let (out, stages) = gate.fuse_traced(r);
            s.push_str(&serde_json::json!({"row": k + 1, "fused": out, "stages": {"kp": stages[0], "kd": stages[1], "ki": stages[2]}}).to_string());
            s.push('\n');
        }
        return emit(a.out.as_deref(), &s);
    }
    let fused: Vec<Vec<f64>> = rows.iter().map(|r| gate.fuse(r).to_vec()).collect();
    emit(a.out.as_deref(), &to_csv(&["kp".into(), "kd".into(), "ki".into()], &fused))
}
