//! `qfi robot`: the robot firmware emulator behind a serial port or a pseudo-terminal.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use serde_json::json;

use super::{CliError, emit};
use qfi::link::robot::{Faults, RobotOptions, RobotPlant, run_robot};
use qfi::link::transport::{self, DEFAULT_BAUD};
use qfi::sim::plant_name::PlantId;

#[derive(Debug, Args)]
pub struct RobotArgs {
    /// Create a pseudo-terminal pair and serve its slave side (its path is printed first).
    #[arg(long, conflicts_with = "port", required_unless_present = "port")]
    pub pty: bool,
    /// Serve a real serial port (8N1).
    #[arg(long)]
    pub port: Option<String>,
    /// Line speed of --port, and of the wire timing with --wire.
    #[arg(long, default_value_t = DEFAULT_BAUD)]
    pub baud: u32,
    /// Plant: cartpole (the paper's equations), cartpole-physical, wip (the inverted-pendulum
    /// robot of Benchmarks 2–3), or a plant FILE.json (its one sensor: the measured error,
    /// output − set-point).
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
    /// Situation: S0..S4 (cart-pole), R1..R3 (robot) or a FILE.json: the robot's world
    /// (disturbance, delay, sensor noise) [default: S0, or R1 for wip].
    #[arg(long)]
    pub situation: Option<String>,
    /// Override one situation field (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seed of the disturbance and sensor noise (a `RESET seed=N` changes it per episode).
    #[arg(long, default_value_t = super::plant::DEFAULT_SEED)]
    pub seed: u64,
    /// Do not pace in real time: step as soon as each command arrives.
    #[arg(long)]
    pub fast: bool,
    /// Give every frame its wire time at --baud (10 bits per byte), as a real UART does.
    #[arg(long)]
    pub wire: bool,
    /// With --fast (lockstep): how long to wait for a sample's command before holding the last
    /// one (ms; default 1000: only a host that died is that slow; a frame the emulator itself
    /// dropped or corrupted is not waited for)
    #[arg(long)]
    pub reply_timeout_ms: Option<f64>,
    /// Periods a missing command is held before the watchdog applies 0 N.
    #[arg(long, default_value_t = 2)]
    pub watchdog: u32,
    /// Exit after this many sessions (default: serve until killed).
    #[arg(long)]
    pub sessions: Option<u64>,
    /// The PID core of the robot's own PID, whose gains `K` frames set (DESIGN §4.2):
    /// KEY=VALUE,… of tf (s; default 0.05), anti_windup (none, conditional or
    /// back-calculation), tt (s) and derivative (error or measurement). State the one of the
    /// controller `qfi remote --send gains` runs.
    #[arg(long = "pid", value_name = "KEY=VALUE,…", value_delimiter = ',')]
    pub pid: Vec<String>,
    /// Fault injection: probability that a frame (either way) gets one corrupted byte.
    #[arg(long, default_value_t = 0.0)]
    pub corrupt_rate: f64,
    /// Fault injection: probability that a line (either way) is lost.
    #[arg(long, default_value_t = 0.0)]
    pub drop_rate: f64,
    /// Fault injection: reboot at these cycles (counted over the robot's life; comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub reset_at: Vec<u64>,
    /// Fault injection: go silent at this cycle.
    #[arg(long)]
    pub hang_at: Option<u64>,
    /// Seed of the fault stream.
    #[arg(long, default_value_t = 1)]
    pub fault_seed: u64,
    /// Write one CSV row per cycle (true state, sent measurement, applied command).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// At exit, print the counters and the last episode's metrics as one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn rate(name: &str, v: f64) -> Result<f64, CliError> {
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(CliError::bad(format!("--{name}: expected a probability in [0, 1], found {v}")))
    }
}

pub fn run(a: RobotArgs) -> Result<(), CliError> {
    let from_file = a.plant.ends_with(".json") || qfi::sim::plant_name::fmu_plant(&a.plant).is_some();
    let (robot_plant, robot_name) = if from_file {
        // A plant read from a file (or an FMU), in one of its situations (or a situation file
        // of it).
        let id = super::plant::plant_id(&a.plant)?;
        let PlantId::File(l) = &id else { unreachable!("a plant file or an FMU is a file plant") };
        let name = a.situation.clone().unwrap_or_else(|| id.default_situation());
        let s = super::plant::load_situation(&id, &**l, "--situation", &name, &a.set, None)?;
        (RobotPlant::File(Box::new(s)), l.model().name.clone())
    } else {
        let (plant, model) = super::plant::plant_model(&a.plant)?;
        let name = a.situation.clone().unwrap_or_else(|| plant.default_situation().into());
        let situation = super::plant::situation(&name, &a.set)?;
        super::plant::check_cartpole_plant(plant, &situation)?;
        (RobotPlant::Balance { situation: Box::new(situation), model }, a.plant.clone())
    };
    let bauds = qfi::link::robot::BAUD_RANGE;
    if !bauds.contains(&a.baud) {
        return Err(CliError::bad(format!(
            "--baud: expected a line speed of {}..={} baud, found {}",
            bauds.start(),
            bauds.end(),
            a.baud
        )));
    }
    let reply_timeout = match a.reply_timeout_ms {
        Some(ms) if ms.is_finite() && ms > 0.0 => Duration::from_secs_f64(ms / 1000.0),
        Some(ms) => return Err(CliError::bad(format!("--reply-timeout-ms: expected a positive number, found {ms}"))),
        // Lockstep waits for the host's answer; only a host that died takes this long.
        None => Duration::from_secs(1),
    };
    let o = RobotOptions {
        name: robot_name,
        plant: robot_plant,
        seed: a.seed,
        fast: a.fast,
        wire_baud: a.wire.then_some(a.baud),
        reply_timeout,
        watchdog: a.watchdog,
        sessions: a.sessions,
        faults: Faults {
            corrupt_rate: rate("corrupt-rate", a.corrupt_rate)?,
            drop_rate: rate("drop-rate", a.drop_rate)?,
            reset_at: a.reset_at.clone(),
            hang_at: a.hang_at,
            seed: a.fault_seed,
        },
        interrupt: Some(super::runs::interrupt_flag()),
        pid: super::sco::core_over(Default::default(), &a.pid)?,
    };
    // The log appears whole when the robot stops (after its sessions, when the port goes
    // away, or on Ctrl-C/SIGTERM), never half-written.
    let mut log_file = match &a.log {
        Some(p) => Some(
            qfi::fuzzy::format::AtomicFile::create(p)
                .map_err(|e| CliError::bad(format!("{}: cannot write: {e}", p.display())))?,
        ),
        None => None,
    };
    let log: Option<&mut dyn Write> = log_file.as_mut().map(|w| w as &mut dyn Write);
    let (stats, path) = if a.pty {
        let (master, slave) = transport::pty_pair().map_err(CliError::failed)?;
        let path = transport::port_path(&slave);
        announce(&path);
        // The slave stays open here, so the master reads nothing but EOF-free silence
        // while no host has the port open.
        let stats = run_robot(master, &o, log);
        drop(slave);
        (stats, path)
    } else {
        let path = a.port.clone().unwrap_or_default();
        let port = transport::open(&path, a.baud).map_err(CliError::bad)?;
        announce(&path);
        (run_robot(port, &o, log), path)
    };
    if let (Some(w), Some(dst)) = (log_file, a.log.as_ref()) {
        w.commit().map_err(|e| CliError::failed(format!("{}: cannot write: {e}", dst.display())))?;
    }
    let stats = stats.map_err(|e| CliError::failed(format!("robot on {path}: {e}")))?;
    if a.json {
        let mut v = serde_json::to_value(&stats).unwrap_or_default();
        v["port"] = json!(path);
        v["plant"] = json!(a.plant);
        v["situation"] = json!(o.plant.situation_name());
        emit(None, &format!("{v}\n"))
    } else {
        emit(
            None,
            &format!(
                "robot on {path}: {} sessions, {} cycles, {} bad frames received, {} corrupted and {} dropped sent\n",
                stats.sessions, stats.cycles, stats.bad_frames, stats.corrupted_sent, stats.dropped_sent
            ),
        )
    }
}

/// The port path, first on stdout, so that scripts can read it and connect.
fn announce(path: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{path}");
    let _ = out.flush();
}
