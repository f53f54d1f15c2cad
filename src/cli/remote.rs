//! `qfi remote`: the host side of the serial link — on-line control of a robot (or the
//! emulator) with any controller, a per-cycle record, statistics.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use serde_json::json;

use super::{CliError, emit};
use qfi::control::{Controller, ControllerSpec, Drives};
use qfi::link::host::{Host, HostOptions, LinkError, OnBoard, Record, Sending, SessionEnd, SessionMetrics};
use qfi::link::transport::{self, DEFAULT_BAUD, Transport};
use qfi::link::tune::{RecordError, RecordedSignal, teaching_signal};
use qfi::plant::CartPoleParams;

#[derive(Debug, Args)]
pub struct RemoteArgs {
    /// The serial port (or pseudo-terminal) the robot is on.
    #[arg(long)]
    pub port: String,
    /// Line speed (8N1).
    #[arg(long, default_value_t = DEFAULT_BAUD)]
    pub baud: u32,
    /// Controller: `pid:KP,KD,KI`, `pid:GAINS.json`, `fc:KB.json`, `schedule:TS.csv` or
    /// `qfi:KB1,KB2[:corr][@CONFIG]`.
    #[arg(long, required_unless_present = "onboard", conflicts_with = "onboard")]
    pub controller: Option<String>,
    /// The robot runs its own controller (firmware built with one `qfi gate export-c` wrote):
    /// only supervise — start, log its `S`/`A` reports, `RESET`, `STOP`.
    #[arg(long)]
    pub onboard: bool,
    /// With --onboard: first send `K 0 KP KD KI` and `RESET`, so that the episode runs the
    /// robot's own PID at these gains (the fixed-gain baseline on the same board).
    #[arg(long, value_delimiter = ',', value_name = "KP,KD,KI", requires = "onboard")]
    pub onboard_pid: Vec<f64>,
    /// Control cycles to run (default: --duration worth of the robot's period).
    #[arg(long)]
    pub cycles: Option<u64>,
    /// Session length in seconds of robot time, when --cycles is not given.
    #[arg(long, default_value_t = 20.0)]
    pub duration: f64,
    /// The actuator limit the controller assumes [default: the emulator's plant by the robot's
    /// HELLO name: 5 N for cartpole, 2 N·m for wip].
    #[arg(long)]
    pub u_max: Option<f64>,
    /// What to send each cycle: force (U frames) or gains (K frames, for the robot's own PID).
    #[arg(long, default_value = "force")]
    pub send: String,
    /// Silence (ms) without a usable frame after which the host sends STOP and gives up
    /// (default: ten robot periods and at least 50 ms).
    #[arg(long)]
    pub timeout_ms: Option<f64>,
    /// Busy-poll the port (one core at 100 %): the lowest, steadiest latency per cycle.
    #[arg(long)]
    pub spin: bool,
    /// Keep the working set warm: while waiting for a frame, repeat the last cycle's work on a
    /// shadow controller every this many µs (e.g. 100), so a frame after an idle gap does not
    /// meet cold caches. Costs a few % of a core.
    #[arg(long, value_name = "US")]
    pub keep_warm_us: Option<f64>,
    /// How long to wait for the robot's HELLO (ms).
    #[arg(long, default_value_t = 3000.0)]
    pub handshake_ms: f64,
    /// Start with `RESET KEY=VALUE …` (repeatable; e.g. seed=3, init.theta0_deg=5).
    #[arg(long = "reset", value_name = "KEY=VALUE")]
    pub reset: Vec<String>,
    /// Write the per-cycle record (t, episode, seq, sensors, u, controller signals, e,de,ie) as CSV: a
    /// teaching signal `qfi sco train --signal` reads.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Remote optimisation: `kb` (GA2 over the rule consequents of the `fc:` KB), `qfi-scale`
    /// (the scaling factors of the `qfi:` controller) or `teach` (a gain schedule found on the
    /// robot, written as a teaching signal), each candidate judged over --cycles control cycles
    /// on the robot.
    #[arg(long, value_name = "kb|qfi-scale|teach")]
    pub optimize: Option<String>,
    /// With --optimize: start every candidate with `RESET` (and the --reset parameters), so that
    /// each meets the same episode; without it the robot keeps running between candidates.
    #[arg(long)]
    pub episodes: bool,
    /// With --optimize: the criterion to minimise (from the sensor frames; failures penalised).
    #[arg(long, default_value = "ise")]
    pub criterion: String,
    /// With --optimize: write the best KB (kb), QFI config (qfi-scale) or teaching signal
    /// (teach: the best schedule's run on the robot, a TS for `qfi sco train`) here.
    #[arg(long)]
    pub best: Option<PathBuf>,
    /// With --optimize teach: segments of the gain schedule over the --cycles of an episode.
    #[arg(long, default_value_t = 10)]
    pub segments: usize,
    /// With --optimize teach: upper bounds of kp, kd, ki.
    #[arg(long, value_delimiter = ',', value_name = "KP,KD,KI")]
    pub max_gains: Vec<f64>,
    #[command(flatten, next_help_heading = "Remote optimisation (GA)")]
    pub ga: super::sco::GaArgs,
}

/// Turns `KEY=VALUE` flags into RESET parameters.
pub fn reset_params(flags: &[String]) -> Result<Vec<(String, String)>, CliError> {
    let params = flags
        .iter()
        .map(|kv| match kv.split_once('=') {
            Some((k, v)) => Ok((k.to_string(), v.to_string())),
            _ => Err(CliError::bad(format!("--reset `{}`: expected KEY=VALUE", kv.escape_debug()))),
        })
        .collect::<Result<Vec<_>, _>>()?;
    qfi::link::host::check_reset_params(&params).map_err(|e| CliError::bad(format!("--reset: {e}")))?;
    Ok(params)
}

/// The host options from the shared flags.
pub fn host_options(
    send: &str,
    timeout_ms: Option<f64>,
    handshake_ms: f64,
    spin: bool,
    keep_warm_us: Option<f64>,
) -> Result<HostOptions, CliError> {
    let send: Sending = send.parse().map_err(|e| CliError::bad(format!("--send: {e}")))?;
    let ms = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(Duration::from_secs_f64(v / 1000.0))
        } else {
            Err(CliError::bad(format!("--{name}: expected a positive number of milliseconds, found {v}")))
        }
    };
    Ok(HostOptions {
        silence: timeout_ms.map(|v| ms("timeout-ms", v)).transpose()?,
        handshake: ms("handshake-ms", handshake_ms)?,
        send,
        spin,
        keep_warm: keep_warm_us.map(|v| ms("keep-warm-us", v / 1000.0)).transpose()?,
    })
}

/// `--u-max`, or the limit of the plant the robot names itself after.
fn u_max_for(flag: Option<f64>, robot: &str) -> Result<f64, CliError> {
    match (flag, robot) {
        (Some(u), _) if u.is_finite() && u > 0.0 => Ok(u),
        (Some(u), _) => Err(CliError::bad(format!("--u-max: expected a positive limit, found {u}"))),
        (None, name) if name.starts_with("cartpole") => Ok(CartPoleParams::default().u_max),
        (None, "wip") => Ok(qfi::plant::WipParams::default().u_max),
        (None, name) => Err(CliError::bad(format!(
            "--u-max: the robot `{name}` is not one of qfi's plants; give its actuator limit"
        ))),
    }
}

/// Opens the port and shakes hands.
pub fn connect(port: &str, baud: u32, opts: HostOptions) -> Result<Host<impl Transport>, CliError> {
    let bauds = qfi::link::robot::BAUD_RANGE;
    if !bauds.contains(&baud) {
        return Err(CliError::bad(format!(
            "--baud: expected a line speed of {}..={} baud, found {baud}",
            bauds.start(),
            bauds.end()
        )));
    }
    let p = transport::open(port, baud).map_err(CliError::bad)?;
    Host::connect(p, opts).map_err(|e| CliError::failed(format!("remote on {port}: {e}")))
}

pub fn run(a: RemoteArgs) -> Result<(), CliError> {
    if a.optimize.is_some() {
        if a.onboard {
            return Err(CliError::bad("--optimize: tunes a controller on the host; --onboard leaves it to the robot"));
        }
        return optimize(a);
    }
    // The optimisation's own outputs mean nothing to a plain session: refused, not ignored.
    for (flag, given) in [
        ("--log", a.ga.log.is_some()),
        ("--checkpoint", a.ga.checkpoint.is_some()),
        ("--best", a.best.is_some()),
        ("--episodes", a.episodes),
    ] {
        if given {
            return Err(CliError::bad(format!("{flag}: only with --optimize")));
        }
    }
    if a.onboard {
        return supervise(a);
    }
    let spec = ControllerSpec::load(&controller_flag(&a)?, Drives::Loop)?;
    let opts = host_options(&a.send, a.timeout_ms, a.handshake_ms, a.spin, a.keep_warm_us)?;
    let reset = reset_params(&a.reset)?;
    check_length(&a)?;
    let mut host = connect(&a.port, a.baud, opts)?;
    host.set_interrupt(super::runs::interrupt_flag());
    let u_max = u_max_for(a.u_max, &host.info.name)?;
    let mut controller = spec.instantiate(host.period(), u_max).map_err(CliError::bad)?;
    let mut shadow =
        a.keep_warm_us.map(|_| spec.instantiate(host.period(), u_max)).transpose().map_err(CliError::bad)?;
    let cycles = a.cycles.unwrap_or_else(|| (a.duration / host.period()).round().max(1.0) as u64);
    let fail = |e: LinkError| match e {
        LinkError::NoGainsToSend => CliError::bad(format!("--send gains: {e}")),
        e => CliError::failed(format!("remote on {}: {e}", a.port)),
    };
    if !reset.is_empty() {
        host.reset(&reset).map_err(fail)?;
    }
    let mut record = Record::new(host.info.sensors, &host.info.name, controller.as_ref());
    let mut metrics = SessionMetrics::default();
    let started = Instant::now();
    let outcome = host.session_warm(
        controller.as_mut(),
        shadow.as_mut().map(|s| s.as_mut() as &mut dyn Controller),
        cycles,
        &mut |c, ctl| {
            metrics.push(c, ctl);
            record.push(c, ctl);
        },
    );
    let elapsed = started.elapsed().as_secs_f64();
    if outcome.is_ok() {
        host.stop();
    }
    // The record of what ran is kept even when the link failed.
    if let Some(path) = &a.out {
        emit(Some(path), &record.csv())?;
    }
    let failure = plant_failure(&outcome);
    let m = metrics.finish(failure.as_deref());
    let label = spec.label();
    let send = a.send.clone();
    report(
        &a,
        &host,
        Session { label, send: Some(send), metrics: m, episodes: metrics.episodes(), elapsed },
        outcome,
        fail,
    )
}

/// `--controller`, which clap requires unless `--onboard`.
fn controller_flag(a: &RemoteArgs) -> Result<String, CliError> {
    a.controller
        .clone()
        .ok_or_else(|| CliError::bad("--controller: name the controller (or --onboard for the robot's own)"))
}

fn check_length(a: &RemoteArgs) -> Result<(), CliError> {
    if a.cycles == Some(0) || !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(CliError::bad("--cycles/--duration: expected a positive session length"));
    }
    Ok(())
}

/// The robot's plant failure, if that is how the session ended.
fn plant_failure(outcome: &Result<SessionEnd, LinkError>) -> Option<String> {
    match outcome {
        Ok(SessionEnd::PlantFailed(why)) => Some(why.clone()),
        _ => None,
    }
}

/// What a session ran and measured, for [`report`].
struct Session {
    label: String,
    send: Option<String>,
    metrics: Option<qfi::sim::BalanceMetrics>,
    episodes: u32,
    elapsed: f64,
}

/// `--onboard`: the robot closes the loop itself; the host starts it, takes its reports and
/// stops it.
fn supervise(a: RemoteArgs) -> Result<(), CliError> {
    // What only a host-side controller uses is refused, not ignored.
    if a.keep_warm_us.is_some() {
        return Err(CliError::bad("--keep-warm-us: there is no host-side controller to keep warm with --onboard"));
    }
    if a.send != "force" {
        return Err(CliError::bad("--send: with --onboard the host sends no commands (K frames: --onboard-pid)"));
    }
    if a.u_max.is_some() {
        return Err(CliError::bad("--u-max: with --onboard the board's controller applies its own limit"));
    }
    let pid = match a.onboard_pid.as_slice() {
        [] => None,
        [p, d, i] if [p, d, i].iter().all(|v| v.is_finite()) => Some((*p, *d, *i)),
        _ => return Err(CliError::bad("--onboard-pid: expected KP,KD,KI (three finite numbers)")),
    };
    let opts = host_options("force", a.timeout_ms, a.handshake_ms, a.spin, None)?;
    let reset = reset_params(&a.reset)?;
    check_length(&a)?;
    let mut host = connect(&a.port, a.baud, opts)?;
    host.set_interrupt(super::runs::interrupt_flag());
    let cycles = a.cycles.unwrap_or_else(|| (a.duration / host.period()).round().max(1.0) as u64);
    let fail = |e: LinkError| CliError::failed(format!("remote on {}: {e}", a.port));
    if let Some((kp, kd, ki)) = pid {
        // The board's PID from its next sample; the RESET then gives it a whole episode.
        host.send_gains(0, kp, kd, ki).map_err(fail)?;
        host.reset(&reset).map_err(fail)?;
    } else if !reset.is_empty() {
        host.reset(&reset).map_err(fail)?;
    }
    let mut record = Record::new(host.info.sensors, &host.info.name, &OnBoard::default());
    let mut metrics = SessionMetrics::default();
    let started = Instant::now();
    let outcome = host.supervise(cycles, &mut |c, board| {
        metrics.push(c, board);
        record.push(c, board);
    });
    let elapsed = started.elapsed().as_secs_f64();
    if outcome.is_ok() {
        // Enough for a fast host build blocked on its reports to read the STOP.
        let quiet = Duration::from_millis((3 * u64::from(host.info.period_ms)).max(50));
        host.stop_and_drain(quiet, Duration::from_secs(2));
    }
    if let Some(path) = &a.out {
        emit(Some(path), &record.csv())?;
    }
    let failure = plant_failure(&outcome);
    let mut m = metrics.finish(failure.as_deref());
    if let Some(m) = m.as_mut() {
        // The host sees the board's gains, not its filtered derivative.
        m.entropy_controller = f64::NAN;
    }
    let label = match pid {
        Some((kp, kd, ki)) => format!("onboard-pid:{kp},{kd},{ki}"),
        None => "onboard".into(),
    };
    report(&a, &host, Session { label, send: None, metrics: m, episodes: metrics.episodes(), elapsed }, outcome, fail)
}

/// Prints a session's summary (JSON with --json); a link error is still an error after it.
fn report<T: Transport>(
    a: &RemoteArgs,
    host: &Host<T>,
    run: Session,
    outcome: Result<SessionEnd, LinkError>,
    fail: impl Fn(LinkError) -> CliError,
) -> Result<(), CliError> {
    let failure = plant_failure(&outcome);
    let failure = failure.as_deref();
    let error = outcome.err();
    let (m, elapsed) = (run.metrics, run.elapsed);
    let s = &host.stats;
    let (bytes_in, bytes_out) = host.bytes();
    let v = json!({
        "port": a.port,
        "baud": a.baud,
        "robot": {
            "name": host.info.name,
            "version": host.info.version,
            "sensors": host.info.sensors,
            "actuators": host.info.actuators,
            "period_ms": host.info.period_ms,
        },
        "controller": run.label,
        "onboard": a.onboard,
        "send": run.send,
        "cycles": s.cycles,
        "bad_frames": s.bad_frames,
        "timeouts": s.timeouts,
        "missed": s.missed,
        "robot_resets": s.robot_resets,
        "bad_times": s.bad_times,
        "episodes": run.episodes,
        "latency_us_p50": s.latency_us(0.5),
        "latency_us_p99": s.latency_us(0.99),
        "latency_us_max": s.latency_us(1.0),
        "work_us_p50": s.work_us(0.5),
        "work_us_p99": s.work_us(0.99),
        "max_gap_ms": s.max_gap_ns as f64 / 1e6,
        "bytes_in": bytes_in,
        "bytes_out": bytes_out,
        "elapsed_s": elapsed,
        "cycle_period_ms": if s.cycles > 0 { elapsed * 1000.0 / s.cycles as f64 } else { f64::NAN },
        "metrics": m,
        "metrics_of": "the last episode",
        "error": error.as_ref().map(|e| e.to_string()),
    });
    if let Some(e) = error {
        // The counters of a session that failed are still what happened: print them.
        if a.json {
            emit(None, &format!("{v}\n"))?;
        }
        return Err(fail(e));
    }
    if a.json {
        emit(None, &format!("{v}\n"))
    } else {
        let status = match failure {
            Some(why) => format!("robot reported {why}"),
            None => "done".into(),
        };
        emit(
            None,
            &format!(
                "remote on {} ({} v{}, {} ms): {} cycles, {status}; bad frames {}, missed {}, robot resets {}; {}\n  ISE {:.6} rad²·s  IAE {:.6} rad·s  max |θ| {:.3}°  (from the sensor frames{})\n",
                a.port,
                host.info.name,
                host.info.version,
                host.info.period_ms,
                s.cycles,
                s.bad_frames,
                s.missed,
                s.robot_resets,
                if a.onboard {
                    format!("the controller on board ({})", run.label)
                } else {
                    format!("host work p50 {:.1} µs p99 {:.1} µs", s.latency_us(0.5), s.latency_us(0.99))
                },
                m.as_ref().map_or(f64::NAN, |m| m.ise),
                m.as_ref().map_or(f64::NAN, |m| m.iae),
                m.as_ref().map_or(f64::NAN, |m| m.max_abs_theta_deg),
                if run.episodes > 1 { format!(" of the last of {} episodes", run.episodes) } else { String::new() },
            ),
        )
    }
}

/// `--optimize kb|qfi-scale|teach`: the GA with candidates judged on the robot.
fn optimize(a: RemoteArgs) -> Result<(), CliError> {
    use qfi::link::tune::{
        Judging, OptimizeError, Optimized, Records, RemoteRun, ScheduleShape, Tunable, TunableKind, TuneError, optimize,
    };

    let what = a.optimize.clone().unwrap_or_default();
    let kind: TunableKind = what.parse().map_err(|e| CliError::bad(format!("--optimize: {e}")))?;
    let spec = ControllerSpec::load(&controller_flag(&a)?, Drives::Loop)?;
    let mut shape = ScheduleShape { segments: a.segments, max: [0.0; 3] };
    if kind == TunableKind::Teach {
        shape.max = match a.max_gains.as_slice() {
            [p, d, i] if [p, d, i].iter().all(|v| v.is_finite() && **v > 0.0) => [*p, *d, *i],
            _ => {
                return Err(CliError::bad("--optimize teach: --max-gains KP,KD,KI (three positive numbers) is needed"));
            }
        };
        if !a.episodes {
            return Err(CliError::bad("--optimize teach: a schedule runs from an episode's start: add --episodes"));
        }
        if a.segments == 0 {
            return Err(CliError::bad("--segments: expected at least 1"));
        }
    }
    let mut target = Tunable::of(kind, &spec, shape).map_err(|e| match e {
        TuneError::WrongController { kind, expected } => {
            CliError::bad(format!("--optimize {kind}: expected --controller {expected}"))
        }
        e => CliError::bad(format!("--optimize {e}")),
    })?;
    let criterion: qfi::sco::Criterion = a.criterion.parse().map_err(CliError::bad)?;
    if a.criterion.contains("entropy_plant") {
        return Err(CliError::bad(
            "--criterion: entropy_plant is not measured on a remote run (the host does not know the plant)",
        ));
    }
    if criterion.aggregate() != qfi::sco::criterion::Aggregate::Mean {
        return Err(CliError::bad(
            "--criterion: worst(…) and cvar(…) combine a design's runs; a remote candidate is judged on one session",
        ));
    }
    let opts = host_options(&a.send, a.timeout_ms, a.handshake_ms, a.spin, a.keep_warm_us)?;
    let reset = reset_params(&a.reset)?;
    if a.cycles == Some(0) || !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(CliError::bad("--cycles/--duration: expected a positive length per candidate"));
    }
    let config = a.ga.config()?;
    config.check_for(&target.genes()).map_err(|e| CliError::bad(e.to_string()))?;
    let control = a.ga.control("remote-ga");
    let mut host = connect(&a.port, a.baud, opts)?;
    let cycles = a.cycles.unwrap_or_else(|| (a.duration / host.period()).round().max(1.0) as u64);
    target.set_length(cycles as f64 * host.period());
    let u_max = u_max_for(a.u_max, &host.info.name)?;
    let judging = Judging { cycles, criterion: criterion.clone(), episode: a.episodes.then(|| reset.clone()), u_max };
    if !a.episodes && !reset.is_empty() {
        host.reset(&reset).map_err(|e| CliError::failed(format!("remote on {}: {e}", a.port)))?;
    }
    let expected = config.population + config.generations * config.population.saturating_sub(config.elitism);
    let bar = super::progress::CandidateBar::new(&what, expected, a.ga.quiet || a.json);
    let log_path = a.ga.checkpoint.as_ref().map(|d| d.join("remote-evaluations.jsonl"));
    // The candidate bar above is the one shown; this one is hidden and writes --log.
    let mut generations =
        super::progress::Progress::new(&format!("remote {what}"), config.generations, true, a.ga.log.as_deref())
            .map_err(CliError::bad)?;
    let records = Records { log: log_path.as_deref(), on_eval: bar.on_eval(), observer: &mut generations };
    let outcome = optimize(&mut host, &target, judging, &config, &control, records);
    bar.finish();
    let optimized = match outcome {
        Ok(o) => o,
        Err(OptimizeError::Interrupted { generation }) => {
            host.stop();
            return Err(super::runs::interrupted(Some(generation), &a.ga.checkpoint));
        }
        Err(e @ (OptimizeError::Ga(_) | OptimizeError::Log(_))) => return Err(CliError::bad(e)),
        Err(e @ OptimizeError::Pool(_)) => return Err(CliError::failed(e)),
        Err(OptimizeError::Stopped(why)) => {
            return Err(CliError::failed(format!(
                "remote optimisation on {} stopped: {why}; {}",
                a.port,
                match &a.ga.checkpoint {
                    Some(d) => format!("every judged candidate is in {}: run the same command to resume", d.display()),
                    None => "nothing was kept (use --checkpoint DIR to make runs resumable)".into(),
                }
            )));
        }
    };
    let about = RemoteRun {
        kind,
        robot: &host.info.name,
        port: &a.port,
        controller: &spec.label(),
        criterion: &criterion,
        cycles,
        episodes: a.episodes,
        reset: &a.reset,
        seed: config.seed,
    };
    let provenance = about.provenance(&optimized);
    let Optimized { result, initial_fitness, judged, recalled } = optimized;
    let best_fitness = result.state.best_fitness;
    let improved = best_fitness < initial_fitness;
    if let Some(path) = &a.best {
        let recording = Recording { reset: &reset, cycles, u_max };
        write_best(&a, path, &mut host, &target, &result.best, &provenance, recording)?;
    }
    host.stop();
    let s = &host.stats;
    let v = json!({
        "optimize": what,
        "port": a.port,
        "controller": spec.label(),
        "seed": config.seed,
        "cycles_per_candidate": cycles,
        "episodes": a.episodes,
        "initial_fitness": initial_fitness,
        "best_fitness": best_fitness,
        "improved": improved,
        "best": result.best,
        "generations": result.state.generation,
        "evaluations": result.state.evaluations,
        "judged_on_robot": judged,
        "cached": recalled,
        "stop": result.reason,
        "cycles": s.cycles,
        "bad_frames": s.bad_frames,
        "timeouts": s.timeouts,
        "missed": s.missed,
        "latency_us_p50": s.latency_us(0.5),
        "latency_us_p99": s.latency_us(0.99),
    });
    if a.json {
        emit(None, &format!("{v}\n"))
    } else {
        emit(
            None,
            &format!(
                "remote {what} on {}: best {best_fitness:.6e} vs the given controller's {initial_fitness:.6e} ({}); {} generations, {} candidates judged on the robot, {} answered from the evaluation log (repeats, or judged before a resume), seed {}\n",
                a.port,
                if improved { "better" } else { "no better: the given controller stays the best found" },
                result.state.generation,
                judged,
                recalled,
                config.seed
            ),
        )
    }
}

/// How the best schedule's teaching signal is recorded on the robot.
struct Recording<'a> {
    reset: &'a [(String, String)],
    cycles: u64,
    u_max: f64,
}

/// `--best FILE`: the best KB (a KB document), the best gate settings (with their provenance
/// beside them), or the teaching signal of the best schedule, recorded on the robot.
fn write_best<T: Transport>(
    a: &RemoteArgs,
    path: &std::path::Path,
    host: &mut Host<T>,
    target: &qfi::link::tune::Tunable,
    best: &[f64],
    provenance: &serde_json::Value,
    recording: Recording<'_>,
) -> Result<(), CliError> {
    use qfi::link::tune::{Tunable, kb_document};
    let text = match target {
        Tunable::Kb { core, .. } => {
            let kb = target.kb_of(best).unwrap_or_else(|| unreachable!("a kb target makes a KB"));
            let mut doc = kb_document(kb, provenance);
            doc.pid = (!core.is_default()).then_some(*core);
            qfi::fuzzy::format::json::to_string(&doc)
        }
        Tunable::Schedule { .. } => {
            let fitness = provenance["best_fitness"].to_string();
            let about = RecordedSignal {
                port: &a.port,
                criterion: &a.criterion,
                reset: &a.reset,
                seed: a.ga.seed,
                fitness: &fitness,
            };
            let Recording { reset, cycles, u_max } = recording;
            let signal = teaching_signal(host, target, best, reset, cycles, u_max, &about).map_err(|e| match e {
                e @ (RecordError::Controller(_) | RecordError::NotASchedule) => CliError::bad(e),
                e => CliError::failed(format!("remote on {}: {e}", a.port)),
            })?;
            signal.to_csv()
        }
        Tunable::QfiScale { core, .. } => {
            let mut cfg = target.config_of(best).unwrap_or_else(|| unreachable!("a qfi-scale target makes settings"));
            if cfg.pid.is_none() && !core.is_default() {
                cfg.pid = Some(*core);
            }
            let prov_path = path.with_extension("provenance.json");
            emit(Some(&prov_path), &(serde_json::to_string_pretty(provenance).unwrap_or_default() + "\n"))?;
            serde_json::to_string_pretty(&cfg).unwrap_or_default() + "\n"
        }
    };
    emit(Some(path), &text)
}
