//! The robot side of the link: the logic a firmware runs, driving a simulated plant.
//!
//! A session starts when the host says `HELLO`: the robot answers with its own `HELLO` and
//! then, every control period, sends `S seq t_ms y…` (the plant's measurement, with the
//! situation's sensor noise and delay), waits for the command of that sample (`U seq u` sets
//! the force, `K seq kp kd ki` sets the gains of the robot's own PID), applies it over the
//! period and steps the plant. A missing command holds the last one for `watchdog` periods,
//! then the watchdog applies 0 N. `STOP` ends the session (0 N, no more frames); `RESET
//! key=value …` starts a new episode from the (changed) initial state, acknowledged by a
//! `HELLO` before seq 0 (a reboot announces itself the same way); a pole that
//! falls ends the episode with `ERR 2 pole_fell` and the robot waits, at 0 N, for `RESET`,
//! `STOP` or `HELLO`.
//!
//! Paced in real time by default (one sample per period of the wall clock); `fast` is lockstep:
//! it steps as soon as the command arrives, and a frame it knows lost (its own injected drop or
//! corruption, either way) it does not wait for, so a fast session is the same bytes every
//! time; `reply_timeout` only bounds the wait for a host that has died. `wire_baud` makes the
//! emulator's UART take the wire time of every frame (10 bits per byte), as a real one does;
//! a pseudo-terminal alone moves bytes as fast as the kernel can.
//!
//! Fault injection (seeded, counted): a frame is corrupted with probability `corrupt_rate`
//! (one byte changed in one bit, never into a line break: the case an XOR checksum always
//! catches), a line is dropped with probability `drop_rate`, both in each direction (in
//! lockstep, of the host's lines only its commands and gains); the robot
//! reboots at the cycles `reset_at` (a fresh `HELLO` and seq 0) or goes silent at `hang_at`.

use std::io::{self, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

use super::codec::{HostFrame, Line, RobotFrame, number};
use super::transport::{LineLink, Received, Transport};
use crate::control::{Controller, FixedGains, Gains, PidController};
use crate::plant::cartpole::{DTHETA, DZ, THETA, Z};
use crate::plant::{AnyPlant, CartPoleModel, Rk4};
use crate::sim::file_plant::{FileMetrics, FileRig, FileSituation};
use crate::sim::{BalanceMetrics, BalanceSituation, Failure, Rig};

/// The `ERR` code of a plant failure (the text says which).
pub const ERR_PLANT_FAILED: u32 = 2;
/// The `ERR` code of a `RESET` the robot cannot apply.
pub const ERR_BAD_RESET: u32 = 3;

/// Faults the emulator injects, for tests.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Probability that a frame (either direction) has one byte corrupted.
    pub corrupt_rate: f64,
    /// Probability that a line (either direction) is lost.
    pub drop_rate: f64,
    /// Reboot at these cycles (counted over the robot's life; any order).
    pub reset_at: Vec<u64>,
    /// Go silent at this cycle.
    pub hang_at: Option<u64>,
    /// Seed of the fault stream.
    pub seed: u64,
}

/// The plant a robot's firmware drives: a balancing plant (the cart-pole in either form, the
/// wheeled robot) in its situation, sending `θ, θ̇, z, ż`; or a plant read from a file in one of
/// its situations, sending its measured error (output − set-point).
#[derive(Debug, Clone)]
pub enum RobotPlant {
    Balance { situation: Box<BalanceSituation>, model: CartPoleModel },
    File(Box<FileSituation>),
}

impl RobotPlant {
    /// The control period (s).
    pub fn ts(&self) -> f64 {
        match self {
            RobotPlant::Balance { situation, .. } => situation.ts,
            RobotPlant::File(s) => s.ts,
        }
    }

    /// The situation's name.
    pub fn situation_name(&self) -> &str {
        match self {
            RobotPlant::Balance { situation, .. } => &situation.name,
            RobotPlant::File(s) => &s.name,
        }
    }

    fn u_max(&self) -> f64 {
        match self {
            RobotPlant::Balance { situation, .. } => situation.plant.u_max(),
            RobotPlant::File(s) => s.u_max(),
        }
    }

    fn check(&self) -> Result<(), crate::sim::situation::SituationError> {
        match self {
            RobotPlant::Balance { situation, .. } => situation.check(),
            // Checked when it was read, and by every `set`.
            RobotPlant::File(_) => Ok(()),
        }
    }

    /// `KEY=VALUE` on the situation (a `RESET` parameter).
    fn set(&mut self, assignment: &str) -> Result<(), String> {
        match self {
            RobotPlant::Balance { situation, .. } => situation.set(assignment),
            RobotPlant::File(s) => s.set(assignment),
        }
        .map_err(|e| e.to_string())
    }

    fn sensors(&self) -> usize {
        match self {
            RobotPlant::Balance { .. } => 4,
            RobotPlant::File(_) => 1,
        }
    }

    /// The per-cycle log's columns.
    pub fn log_columns(&self) -> String {
        match self {
            RobotPlant::Balance { .. } => LOG_COLUMNS.to_string(),
            RobotPlant::File(s) => {
                let states: Vec<&str> = s.model().states.iter().map(|x| x.name.as_str()).collect();
                format!("session,episode,seq,t,{},y_error,sent,u,source", states.join(","))
            }
        }
    }
}

/// An episode's metrics, measured on the true plant: the balancing plants' or a file plant's.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum EpisodeMetrics {
    Balance(BalanceMetrics),
    File(FileMetrics),
}

/// A plant in its situation, stepped a sample at a time by the emulator.
trait Bench {
    fn sample(&self) -> usize;
    fn time(&self) -> f64;
    /// This sample's measurement (call once per sample).
    fn measure(&mut self) -> Vec<f64>;
    fn saturate(&mut self, u: f64) -> f64;
    /// Holds `u` over the sample; the failure's text when the run ended in it.
    fn step(&mut self, u: f64) -> Option<&'static str>;
    /// The true state as the log writes it.
    fn state_row(&self) -> Vec<f64>;
    /// The episode's metrics; the robot does not know the host's controller, so its entropy
    /// production is NaN (null in JSON): the host reports it.
    fn metrics(&self) -> EpisodeMetrics;
}

impl<I: crate::plant::Integrator> Bench for Rig<'_, I> {
    fn sample(&self) -> usize {
        Rig::sample(self)
    }
    fn time(&self) -> f64 {
        Rig::time(self)
    }
    fn measure(&mut self) -> Vec<f64> {
        Rig::measure(self).to_vec()
    }
    fn saturate(&mut self, u: f64) -> f64 {
        Rig::saturate(self, u)
    }
    fn step(&mut self, u: f64) -> Option<&'static str> {
        Rig::step(self, u).map(|f| match f {
            Failure::PoleFell => "pole_fell",
            Failure::Diverged => "diverged",
        })
    }
    fn state_row(&self) -> Vec<f64> {
        let x = self.state();
        vec![x[THETA], x[DTHETA], x[Z], x[DZ]]
    }
    fn metrics(&self) -> EpisodeMetrics {
        let mut m = self.finish().0;
        m.entropy_controller = f64::NAN;
        EpisodeMetrics::Balance(m)
    }
}

impl Bench for FileRig<'_> {
    fn sample(&self) -> usize {
        FileRig::sample(self)
    }
    fn time(&self) -> f64 {
        FileRig::time(self)
    }
    fn measure(&mut self) -> Vec<f64> {
        vec![FileRig::measure(self)]
    }
    fn saturate(&mut self, u: f64) -> f64 {
        FileRig::saturate(self, u)
    }
    fn step(&mut self, u: f64) -> Option<&'static str> {
        FileRig::step(self, u).map(|f| match f {
            crate::sim::file_plant::Failure::Condition => "failed",
            crate::sim::file_plant::Failure::Diverged => "diverged",
            crate::sim::file_plant::Failure::Fmu => "fmu error",
        })
    }
    fn state_row(&self) -> Vec<f64> {
        let n = self.state().len() - self.situation().model().entropy.len();
        self.state()[..n].to_vec()
    }
    fn metrics(&self) -> EpisodeMetrics {
        let mut m = self.finish().0;
        m.entropy_controller = f64::NAN;
        EpisodeMetrics::File(m)
    }
}

/// How the emulator runs.
#[derive(Debug, Clone)]
pub struct RobotOptions {
    pub name: String,
    pub plant: RobotPlant,
    /// Seed of the disturbance and sensor noise (a `RESET seed=N` changes it).
    pub seed: u64,
    pub fast: bool,
    pub wire_baud: Option<u32>,
    /// In `fast` mode, how long to wait for a sample's command (a dead host's bound; a lost
    /// frame is not waited for).
    pub reply_timeout: Duration,
    /// Periods a missing command is held before the watchdog applies 0 N.
    pub watchdog: u32,
    /// Exit after this many sessions (`None`: run until the port goes away).
    pub sessions: Option<u64>,
    pub faults: Faults,
    /// Set (Ctrl-C, SIGTERM), the emulator stops within a wait and returns what it counted.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// The PID core of the robot's own PID, which `K` frames set the gains of (DESIGN §4.2).
    pub pid: crate::control::PidCore,
}

/// What the emulator counted.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RobotStats {
    pub seed: u64,
    pub fault_seed: u64,
    pub sessions: u64,
    pub episodes: u64,
    /// Control cycles over the robot's life.
    pub cycles: u64,
    pub frames_sent: u64,
    /// Frames that could not be written because nobody read the port.
    pub frames_unread: u64,
    pub corrupted_sent: u64,
    pub dropped_sent: u64,
    pub lines_received: u64,
    /// Received lines that failed to decode (checksum or fields).
    pub bad_frames: u64,
    pub corrupted_received: u64,
    pub dropped_received: u64,
    /// Commands for an earlier sample, ignored.
    pub stale_commands: u64,
    /// Samples with a fresh command, with the last one held, and zeroed by the watchdog.
    pub commands_applied: u64,
    pub commands_held: u64,
    pub watchdog_zero: u64,
    pub resets: u64,
    pub reboots: u64,
    pub stops: u64,
    pub plant_failures: u64,
    /// After a hang: time from the first missed frame's due time to the host's `STOP` (ms).
    pub stop_after_silence_ms: Option<f64>,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    /// The last episode's metrics, measured on the true plant state (DESIGN §3).
    pub metrics: Option<EpisodeMetrics>,
    /// Stopped by its interrupt, not by the host or the session count.
    pub interrupted: bool,
}

/// The per-cycle log columns.
pub const LOG_COLUMNS: &str = "session,episode,seq,t,theta,dtheta,z,dz,y_theta,y_dtheta,y_z,y_dz,sent,u,source";

/// How a session ended.
enum SessionEnd {
    Stopped,
    /// The host said `HELLO` again: a new session.
    Hello,
}

/// What ended an episode.
enum EpisodeEnd {
    Session(SessionEnd),
    /// `RESET` with its parameters, or a reboot (none): a new episode.
    Restart(Vec<(String, String)>),
}

/// What arrived while the robot waited for a sample's command.
enum Heard {
    Nothing,
    Force(u32, f64),
    Gains(u32, Gains),
    Stop,
    Reset(Vec<(String, String)>),
    Hello,
}

struct Emulator<'o, T: Transport> {
    link: LineLink<T>,
    o: &'o RobotOptions,
    rng: StdRng,
    stats: RobotStats,
    log: Option<&'o mut dyn Write>,
    session: u64,
    /// The episode count when this session began.
    session_first_episode: u64,
    hung: bool,
    /// The cycle of the last injected reboot.
    rebooted_at: Option<u64>,
}

/// Why the emulator stopped short.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Situation(#[from] crate::sim::situation::SituationError),
    #[error("ts: the link counts time in whole milliseconds; {0} s is not")]
    Period(f64),
    #[error("log: {0}")]
    Log(io::Error),
    #[error("port closed: {0}")]
    Closed(io::Error),
}

/// Runs the emulator on `port` until the sessions are done or the port goes away (which ends
/// it without an error when no session limit was set). `log` gets one CSV row per cycle.
pub fn run_robot<'o, T: Transport>(
    port: T,
    o: &'o RobotOptions,
    log: Option<&'o mut dyn Write>,
) -> Result<RobotStats, RobotError> {
    o.plant.check()?;
    let ts = o.plant.ts();
    let period_ms = ts * 1000.0;
    if (period_ms - period_ms.round()).abs() > 1e-9 || period_ms.round() < 1.0 {
        return Err(RobotError::Period(ts));
    }
    let mut link = LineLink::new(port);
    // A frame nobody takes within two periods is lost, as on a wire with no one listening.
    link.set_write_timeout(Duration::from_secs_f64((2.0 * ts).max(0.01)));
    let mut e = Emulator {
        link,
        o,
        rng: StdRng::seed_from_u64(o.faults.seed),
        stats: RobotStats { seed: o.seed, fault_seed: o.faults.seed, ..RobotStats::default() },
        log,
        session: 0,
        session_first_episode: 0,
        hung: false,
        rebooted_at: None,
    };
    if let Some(w) = e.log.as_mut() {
        writeln!(w, "{}", o.plant.log_columns()).map_err(RobotError::Log)?;
    }
    let outcome = e.serve();
    e.stats.bytes_sent = e.link.bytes_out;
    e.stats.bytes_received = e.link.bytes_in;
    match outcome {
        Ok(()) => Ok(e.stats),
        Err(_) if e.stats.interrupted => Ok(e.stats),
        // The host side went away for good: a device just stops.
        Err(_) if o.sessions.is_none() => Ok(e.stats),
        Err(err) => Err(RobotError::Closed(err)),
    }
}

impl<T: Transport> Emulator<'_, T> {
    fn hello(&self) -> RobotFrame {
        RobotFrame::Hello {
            name: self.o.name.clone(),
            version: env!("CARGO_PKG_VERSION").into(),
            sensors: self.o.plant.sensors(),
            actuators: 1,
            period_ms: (self.o.plant.ts() * 1000.0).round() as u32,
        }
    }

    /// Sessions until the limit.
    fn serve(&mut self) -> io::Result<()> {
        let mut greeted = false;
        loop {
            if !greeted {
                self.wait_for_hello()?;
            }
            self.session += 1;
            self.stats.sessions += 1;
            self.send_frame(&self.hello(), false)?;
            self.session_first_episode = self.stats.episodes;
            greeted = matches!(self.run_session()?, SessionEnd::Hello);
            if !greeted && self.o.sessions.is_some_and(|n| self.stats.sessions >= n) {
                return Ok(());
            }
        }
    }

    fn wait_for_hello(&mut self) -> io::Result<()> {
        loop {
            match self.receive(Instant::now() + Duration::from_millis(500))? {
                Some(Heard::Hello) => return Ok(()),
                _ => continue,
            }
        }
    }

    /// Episodes until `STOP` or a new `HELLO`.
    fn run_session(&mut self) -> io::Result<SessionEnd> {
        let mut situation = self.o.plant.clone();
        let mut seed = self.o.seed;
        loop {
            let params = match self.run_episode(&situation, seed)? {
                EpisodeEnd::Session(end) => return Ok(end),
                EpisodeEnd::Restart(params) => params,
            };
            // Every RESET starts from the robot's own situation, changed by its parameters.
            situation = self.o.plant.clone();
            seed = self.o.seed;
            for (k, v) in params {
                let applied = if k == "seed" {
                    v.parse().map(|s| seed = s).map_err(|_| format!("seed={v}: expected a whole number"))
                } else {
                    situation.set(&format!("{k}={v}"))
                };
                if let Err(err) = applied {
                    self.send_frame(
                        &RobotFrame::Error { code: ERR_BAD_RESET, text: format!("bad RESET: {err}") },
                        false,
                    )?;
                    situation = self.o.plant.clone();
                    seed = self.o.seed;
                    break;
                }
            }
        }
    }

    /// One episode: the plant from its initial state, sample after sample. Every episode but a
    /// session's first (whose HELLO answered the host's) starts with a HELLO: after `RESET` it
    /// is the acknowledgement, after a reboot the boot banner; the host knows seq 0 follows.
    fn run_episode(&mut self, p: &RobotPlant, seed: u64) -> io::Result<EpisodeEnd> {
        if self.stats.episodes > self.session_first_episode {
            self.send_frame(&self.hello(), false)?;
        }
        self.stats.episodes += 1;
        // The faults of an episode follow from the fault seed, the episode's seed and its place
        // in the session: two sessions asked for the same thing meet the same faults, whatever
        // ran on this robot before and however long the host took to say RESET.
        self.rng = StdRng::seed_from_u64(episode_fault_seed(
            self.o.faults.seed,
            seed,
            self.stats.episodes - self.session_first_episode,
        ));
        match p {
            RobotPlant::Balance { situation: s, model } => {
                let plant = AnyPlant::new(&s.plant, *model);
                let mut rk4 = Rk4::new(6);
                let mut rig = Rig::new(&plant, &mut rk4, s, seed);
                self.episode(&mut rig, s.ts, s.plant.u_max())
            }
            RobotPlant::File(s) => {
                let mut rig = FileRig::new(s, seed);
                self.episode(&mut rig, s.ts, p.u_max())
            }
        }
    }

    /// An episode's samples on `rig` (period `ts`, command limit `u_max`).
    fn episode(&mut self, rig: &mut dyn Bench, ts: f64, u_max: f64) -> io::Result<EpisodeEnd> {
        let episode = self.stats.episodes;
        let zero = FixedGains(Gains { kp: 0.0, kd: 0.0, ki: 0.0 });
        let mut onboard = PidController::with_core(zero, ts, u_max, &self.o.pid);
        let period = Duration::from_secs_f64(ts);
        let period_ms = (ts * 1000.0).round() as u64;
        let start = Instant::now();
        let (mut held, mut missing) = (0.0f64, 0u32);
        let mut uo = [0.0f64];
        loop {
            let seq = rig.sample() as u64;
            let cycle = self.stats.cycles;
            let due = if self.o.fast { Instant::now() } else { start + period.mul_f64(seq as f64) };
            if self.o.faults.hang_at == Some(cycle) && !self.hung {
                self.hung = true;
                self.stats.metrics = Some(rig.metrics());
                return self.hang(due);
            }
            // (The rebooted robot's first sample is at the same cycle: once per cycle.)
            if self.o.faults.reset_at.contains(&cycle) && self.rebooted_at != Some(cycle) {
                // A reboot: a fresh episode (no RESET parameters), announced by the boot banner.
                self.rebooted_at = Some(cycle);
                self.stats.reboots += 1;
                self.stats.metrics = Some(rig.metrics());
                return Ok(EpisodeEnd::Restart(Vec::new()));
            }
            let y = rig.measure();
            let frame = RobotFrame::Sensors { seq: seq as u32, t_ms: seq * period_ms, y: y.to_vec() };
            let sent = self.send_frame(&frame, true)?;
            let deadline = if self.o.fast {
                Instant::now() + self.o.reply_timeout
            } else {
                start + period.mul_f64((seq + 1) as f64)
            };
            // In lockstep a frame the emulator dropped or corrupted itself gets no answer, and
            // it knows so: it does not wait for one (waiting would make the run depend on time).
            let heard =
                if self.o.fast && sent != 0 { Heard::Nothing } else { self.wait_command(seq as u32, deadline)? };
            let t = rig.time();
            let fresh = match heard {
                Heard::Force(_, u) => Some(u),
                Heard::Gains(_, g) => {
                    onboard.schedule.0 = g;
                    None
                }
                Heard::Stop | Heard::Reset(_) | Heard::Hello => {
                    self.stats.metrics = Some(rig.metrics());
                    return Ok(match heard {
                        Heard::Stop => {
                            self.stats.stops += 1;
                            EpisodeEnd::Session(SessionEnd::Stopped)
                        }
                        Heard::Reset(p) => {
                            self.stats.resets += 1;
                            EpisodeEnd::Restart(p)
                        }
                        _ => EpisodeEnd::Session(SessionEnd::Hello),
                    });
                }
                Heard::Nothing => None,
            };
            // The onboard PID follows every sample, so that K frames find its filter and
            // integral where the host's are.
            onboard.control(t, &y, &mut uo);
            let (u, source) = match (fresh, &heard) {
                (Some(u), _) => (u, 0),
                (None, Heard::Gains(..)) => (uo[0], 0),
                _ => {
                    missing += 1;
                    if missing <= self.o.watchdog { (held, 1) } else { (0.0, 2) }
                }
            };
            match source {
                0 => {
                    missing = 0;
                    held = u;
                    self.stats.commands_applied += 1;
                }
                1 => self.stats.commands_held += 1,
                _ => self.stats.watchdog_zero += 1,
            }
            let x = rig.state_row();
            let applied = rig.saturate(u);
            let failure = rig.step(applied);
            self.stats.cycles += 1;
            if let Some(w) = self.log.as_mut() {
                let row = x.iter().chain(&y).map(|&v| number(v)).collect::<Vec<_>>().join(",");
                writeln!(
                    w,
                    "{},{episode},{seq},{},{row},{sent},{},{source}",
                    self.session,
                    number(t),
                    number(applied)
                )?;
            }
            if let Some(text) = failure {
                self.stats.plant_failures += 1;
                self.stats.metrics = Some(rig.metrics());
                self.send_frame(&RobotFrame::Error { code: ERR_PLANT_FAILED, text: text.into() }, false)?;
                return self.wait_after_failure();
            }
            if !self.o.fast {
                self.pause_until(start + period.mul_f64((seq + 1) as f64))?;
            }
        }
    }

    /// Waits for this sample's command (or a session/episode command) until `deadline`.
    fn wait_command(&mut self, seq: u32, deadline: Instant) -> io::Result<Heard> {
        loop {
            match self.receive(deadline)? {
                None => return Ok(Heard::Nothing),
                Some(Heard::Force(s, u)) if s == seq => return Ok(Heard::Force(s, u)),
                Some(Heard::Gains(s, g)) if s == seq => return Ok(Heard::Gains(s, g)),
                Some(Heard::Force(..) | Heard::Gains(..)) => self.stats.stale_commands += 1,
                // In lockstep the one line the host sends per frame is its answer: lost on the
                // way (dropped, corrupted), it is not coming.
                Some(Heard::Nothing) if self.o.fast => return Ok(Heard::Nothing),
                Some(Heard::Nothing) => {}
                Some(h) => return Ok(h),
            }
        }
    }

    /// After a plant failure: 0 N, no frames, until `RESET`, `STOP` or `HELLO`.
    fn wait_after_failure(&mut self) -> io::Result<EpisodeEnd> {
        loop {
            match self.receive(Instant::now() + Duration::from_millis(500))? {
                Some(Heard::Stop) => {
                    self.stats.stops += 1;
                    return Ok(EpisodeEnd::Session(SessionEnd::Stopped));
                }
                Some(Heard::Reset(p)) => {
                    self.stats.resets += 1;
                    return Ok(EpisodeEnd::Restart(p));
                }
                Some(Heard::Hello) => return Ok(EpisodeEnd::Session(SessionEnd::Hello)),
                _ => {}
            }
        }
    }

    /// Silent from `silence` on; records when the host's `STOP` comes (10 s at most).
    fn hang(&mut self, silence: Instant) -> io::Result<EpisodeEnd> {
        let give_up = Instant::now() + Duration::from_secs(10);
        while Instant::now() < give_up {
            if let Some(Heard::Stop) = self.receive(give_up)? {
                self.stats.stops += 1;
                self.stats.stop_after_silence_ms = Some(silence.elapsed().as_secs_f64() * 1000.0);
                break;
            }
        }
        Ok(EpisodeEnd::Session(SessionEnd::Stopped))
    }

    /// One line (faults applied), decoded: `None` at the deadline.
    fn receive(&mut self, deadline: Instant) -> io::Result<Option<Heard>> {
        if self.o.interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
            self.stats.interrupted = true;
            return Err(io::Error::other("interrupted"));
        }
        let line = match self.link.next_line(deadline)? {
            Received::Timeout => return Ok(None),
            Received::Line(Line::Overlong) => {
                self.stats.lines_received += 1;
                self.stats.bad_frames += 1;
                return Ok(Some(Heard::Nothing));
            }
            Received::Line(Line::Text(t)) => t,
        };
        self.stats.lines_received += 1;
        if let Some(baud) = self.o.wire_baud {
            self.pause_until(Instant::now() + wire_time(line.len() + 1, baud))?;
        }
        let f = &self.o.faults;
        // In lockstep the faults hit the data (the host's commands and gains), not the frames
        // that open and close episodes and sessions: a lost STOP or RESET would make the
        // session's course depend on the host's retry timing.
        let faulty = !self.o.fast || line.starts_with(['U', 'K']);
        if faulty && f.drop_rate > 0.0 && self.rng.random::<f64>() < f.drop_rate {
            self.stats.dropped_received += 1;
            return Ok(Some(Heard::Nothing));
        }
        let mut line = line.into_bytes();
        if faulty && f.corrupt_rate > 0.0 && self.rng.random::<f64>() < f.corrupt_rate {
            corrupt(&mut line, &mut self.rng);
            self.stats.corrupted_received += 1;
        }
        let line = String::from_utf8_lossy(&line);
        Ok(Some(match HostFrame::decode(&line) {
            Err(_) => {
                self.stats.bad_frames += 1;
                Heard::Nothing
            }
            Ok(HostFrame::Command { seq, u }) if u.len() == 1 => Heard::Force(seq, u[0]),
            Ok(HostFrame::Command { .. }) => {
                // This robot has one actuator.
                self.stats.bad_frames += 1;
                Heard::Nothing
            }
            Ok(HostFrame::Gains { seq, kp, kd, ki }) => Heard::Gains(seq, Gains { kp, kd, ki }),
            Ok(HostFrame::Stop) => Heard::Stop,
            Ok(HostFrame::Reset { params }) => Heard::Reset(params),
            Ok(HostFrame::Hello { .. }) => Heard::Hello,
        }))
    }

    /// Sends a frame; sensor frames (`faulty`) may be dropped or corrupted. Returns 0 (sent),
    /// 1 (dropped) or 2 (sent corrupted).
    fn send_frame(&mut self, frame: &RobotFrame, faulty: bool) -> io::Result<u8> {
        let mut bytes = frame.encode().into_bytes();
        let mut what = 0;
        if faulty {
            let f = &self.o.faults;
            if f.drop_rate > 0.0 && self.rng.random::<f64>() < f.drop_rate {
                self.stats.dropped_sent += 1;
                return Ok(1);
            }
            if f.corrupt_rate > 0.0 && self.rng.random::<f64>() < f.corrupt_rate {
                let n = bytes.len() - 1;
                corrupt(&mut bytes[..n], &mut self.rng);
                self.stats.corrupted_sent += 1;
                what = 2;
            }
        }
        let t0 = Instant::now();
        match self.link.send_bytes(&bytes) {
            Ok(()) => self.stats.frames_sent += 1,
            // Nobody reads the port (no host, or a host that died): a UART's bytes would be
            // lost on the wire; so are these, and the robot goes on.
            Err(e) if e.kind() == io::ErrorKind::TimedOut => {
                self.stats.frames_unread += 1;
                return Ok(what);
            }
            Err(e) => return Err(e),
        }
        if let Some(baud) = self.o.wire_baud {
            self.pause_until(t0 + wire_time(bytes.len(), baud))?;
        }
        Ok(what)
    }

    /// Sleeps until `t` in slices of at most [`PAUSE_SLICE`], so that the interrupt (Ctrl-C,
    /// SIGTERM) is honoured within a slice however long a frame's wire time is; interrupted,
    /// it stops as a wait for a frame does.
    fn pause_until(&mut self, t: Instant) -> io::Result<()> {
        loop {
            if self.o.interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
                self.stats.interrupted = true;
                return Err(io::Error::other("interrupted"));
            }
            let now = Instant::now();
            if now >= t {
                return Ok(());
            }
            std::thread::sleep((t - now).min(PAUSE_SLICE));
        }
    }
}

/// The longest sleep between two looks at the interrupt.
const PAUSE_SLICE: Duration = Duration::from_millis(20);

/// The slowest and fastest line speeds the emulator and the serial ports take (baud): 50 is
/// the slowest standard UART speed (a 512-byte line takes 102 s), 4,000,000 the fastest common
/// USB-serial one.
pub const BAUD_RANGE: std::ops::RangeInclusive<u32> = 50..=4_000_000;

/// The time `bytes` take on an 8N1 wire (10 bits each).
pub fn wire_time(bytes: usize, baud: u32) -> Duration {
    Duration::from_secs_f64(bytes as f64 * 10.0 / baud as f64)
}

/// Flips one bit of one byte so that it stays a byte of the same line (never `\n` or `\r`).
/// The seed of an episode's fault stream: the fault seed, the episode's seed (a `RESET
/// seed=N` sets it) and the episode's number in its session (1, 2, …), mixed (SplitMix64).
fn episode_fault_seed(faults: u64, seed: u64, in_session: u64) -> u64 {
    use crate::hash::{GOLDEN, splitmix64};
    splitmix64((faults ^ seed.rotate_left(21) ^ in_session.rotate_left(42)).wrapping_add(GOLDEN))
}

fn corrupt(line: &mut [u8], rng: &mut StdRng) {
    if line.is_empty() {
        return;
    }
    let i = rng.random_range(0..line.len());
    loop {
        let b = line[i] ^ (1u8 << rng.random_range(0..7u32));
        if b != b'\n' && b != b'\r' {
            line[i] = b;
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::codec::RobotFrame;

    #[test]
    fn every_injected_corruption_is_caught_by_the_checksum() {
        let mut rng = StdRng::seed_from_u64(5);
        let frame = RobotFrame::Sensors { seq: 12, t_ms: 60, y: vec![0.1745, -0.1, 0.0, 2.5e-7] }.encode();
        for _ in 0..20_000 {
            let mut b = frame.trim_end().as_bytes().to_vec();
            corrupt(&mut b, &mut rng);
            assert!(RobotFrame::decode(&String::from_utf8_lossy(&b)).is_err());
        }
    }
}
