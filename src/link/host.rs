//! The host side of the link: handshake, the on-line control loop (sensor frame in, inference
//! or QFI, command frame out), counters and latencies, `STOP` on silence, and `RESET` for
//! per-episode evaluations.

use std::io;
use std::time::{Duration, Instant};

use super::codec::{HostFrame, Line, RobotFrame, command_into, gains_into};
use super::robot::ERR_PLANT_FAILED;
use super::transport::{LineLink, Received, Transport};
use crate::control::Controller;
use crate::fuzzy::format::Cause;
use crate::sim::{BalanceMetrics, Failure};

/// What the robot said about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotInfo {
    pub name: String,
    pub version: String,
    pub sensors: usize,
    pub actuators: usize,
    pub period_ms: u32,
}

/// What the host sends each cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sending {
    /// `U seq u`: the force.
    #[default]
    Force,
    /// `K seq kp kd ki`: the gains, for the robot's own PID.
    Gains,
}

impl std::str::FromStr for Sending {
    type Err = crate::choice::UnknownName;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::choice::pick(s, &[("force", Sending::Force), ("gains", Sending::Gains)])
    }
}

/// Host settings.
#[derive(Debug, Clone)]
pub struct HostOptions {
    /// Silence after which the host sends `STOP` (default [`default_silence`]).
    pub silence: Option<Duration>,
    /// How long to wait for the robot's `HELLO`.
    pub handshake: Duration,
    pub send: Sending,
    /// Busy-poll the port during sessions ([`LineLink::set_spin`]).
    pub spin: bool,
    /// While waiting for a frame, repeat the last cycle's work on a shadow controller this
    /// often ([`Host::session_warm`]).
    pub keep_warm: Option<Duration>,
}

impl Default for HostOptions {
    fn default() -> Self {
        HostOptions {
            silence: None,
            handshake: Duration::from_secs(3),
            send: Sending::Force,
            spin: false,
            keep_warm: None,
        }
    }
}

/// Sensor frames the host may miss in a row (an episode's first frame is seq 0; a frame
/// further on belongs to no plausible gap and is refused as a bad frame).
pub const MAX_SEQ_GAP: u32 = 10_000;

/// How much later than its seq allows a sensor frame's time may be (ms): the robot's clock may
/// stall or jitter, not leap.
pub const CLOCK_SLACK_MS: u64 = 1000;

/// The silence limit unless told otherwise: ten robot periods, and at least 50 ms — a few lost
/// frames and a loaded host's scheduling hiccup are not a hung robot, which this still catches
/// within a twentieth of a second at the usual periods.
pub fn default_silence(period_ms: u32) -> Duration {
    Duration::from_millis((10 * u64::from(period_ms)).max(50))
}

/// Times a `RESET` is sent before the host gives up on its acknowledgement.
const RESET_TRIES: u32 = 5;

/// Why a session could not go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// `RESET` parameters that cannot go on the wire ([`check_reset_params`]).
    #[error("--reset: {0}")]
    BadReset(super::codec::FrameError),
    /// A `HELLO` the host cannot work with.
    #[error(
        "handshake failed: the robot announced period_ms {period_ms}, {sensors} sensors and {actuators} actuators (expected 1..={} ms and 1..={} of each)",
        crate::limits::MAX_PERIOD_MS,
        crate::limits::MAX_CHANNELS
    )]
    BadHello { period_ms: u32, sensors: usize, actuators: usize },
    /// No valid `HELLO` from the robot within the handshake time.
    #[error("handshake failed: no HELLO from the robot within {:.1} s ({last})", within.as_secs_f64())]
    NoHello { within: Duration, last: Unanswered },
    /// Nothing for longer than the silence limit; `STOP` was sent.
    #[error(
        "the robot went silent after cycle {cycle} (nothing for {silence_ms:.1} ms, over the {limit_ms:.0}-ms limit); sent STOP"
    )]
    Silent { cycle: u64, silence_ms: f64, limit_ms: f64 },
    /// The port went away.
    #[error("the port closed after cycle {cycle}: {cause}")]
    Closed { cycle: u64, cause: Cause<io::Error> },
    /// The robot reported an error other than a plant failure.
    #[error("the robot reported ERR {code}: {text}")]
    Robot { code: u32, text: String },
    /// The controllers here drive one actuator.
    #[error("the robot `{robot}` has {actuators} actuators; these controllers drive one")]
    Actuators { robot: String, actuators: usize },
    #[error("the robot `{robot}` announced no sensors")]
    NoSensors { robot: String },
    /// Sending gains ([`Sending::Gains`]) with a controller that has none.
    #[error("sending gains needs a controller with a PID (pid, fc, schedule or qfi)")]
    NoGainsToSend,
    /// Another robot's `HELLO` in the middle of a session.
    #[error("a different robot answered mid-session (`{name}`, {sensors} sensors, {actuators} actuators)")]
    OtherRobot { name: String, sensors: usize, actuators: usize },
    /// The controller could not be made for this robot's period.
    #[error(transparent)]
    Controller(#[from] crate::control::ControllerError),
    /// Ctrl-C.
    #[error("interrupted after cycle {cycle}; sent STOP")]
    Interrupted { cycle: u64 },
    /// A robot that reports `A` frames runs its own controller: commands from here are not
    /// applied.
    #[error("the robot `{robot}` runs its controller on board (it reports A frames); supervise it with --onboard")]
    ControllerOnBoard { robot: String },
    /// Supervising a robot that sends sensor frames but no `A` frames.
    #[error(
        "the robot `{robot}` reports no A frames after its sensor frames: it runs no controller on board (drive it with --controller)"
    )]
    NothingOnBoard { robot: String },
}

/// What the robot last sent while the host waited for its `HELLO`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unanswered {
    #[error("no answer")]
    Nothing,
    #[error("bad frame `{frame}`: {error}")]
    BadFrame { frame: String, error: super::codec::FrameError },
    #[error("an overlong line")]
    Overlong,
}

/// Counters over the host's life.
#[derive(Debug, Clone, Default)]
pub struct HostStats {
    /// Control cycles (sensor frames answered).
    pub cycles: u64,
    /// Lines that failed to decode (checksum, fields, overlong).
    pub bad_frames: u64,
    /// Silences longer than the limit.
    pub timeouts: u64,
    /// Sensor frames never seen (gaps in seq).
    pub missed: u64,
    /// `HELLO` banners in mid-session: robot reboots.
    pub robot_resets: u64,
    /// Sensor frames refused for their time: not after the last one's, or further on than
    /// their seq allows ([`CLOCK_SLACK_MS`]).
    pub bad_times: u64,
    /// Host-side work per cycle: decode, control and encode (ns).
    pub work_ns: Vec<u64>,
    /// The same and the write into the port (ns).
    pub latency_ns: Vec<u64>,
    /// The longest wait for a line within a session (ns).
    pub max_gap_ns: u64,
}

impl HostStats {
    /// The `q`-quantile of the per-cycle latency, write included (µs), nearest rank.
    pub fn latency_us(&self, q: f64) -> f64 {
        quantile_us(&self.latency_ns, q)
    }

    /// The `q`-quantile of the per-cycle work, write excluded (µs), nearest rank.
    pub fn work_us(&self, q: f64) -> f64 {
        quantile_us(&self.work_ns, q)
    }
}

fn quantile_us(ns: &[u64], q: f64) -> f64 {
    if ns.is_empty() {
        return f64::NAN;
    }
    let mut v = ns.to_vec();
    v.sort_unstable();
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i] as f64 / 1000.0
}

/// One answered sensor frame.
#[derive(Debug, Clone)]
pub struct Cycle<'a> {
    /// The episode of the session it belongs to (0, then 1 after the first reboot or RESET, …):
    /// its seq and time start again.
    pub episode: u32,
    pub seq: u32,
    /// The robot's time (s).
    pub t: f64,
    pub y: &'a [f64],
    /// The command sent (the force, or the robot PID's force for these gains as far as the
    /// host can compute it).
    pub u: f64,
}

/// What a robot with its controller on board reported at its last sample (`A` frames). A
/// [`Controller`] only so that its sessions are recorded like the host's own ([`Record`],
/// [`SessionMetrics`]): it computes nothing, and its `control` repeats the reported force.
#[derive(Debug, Clone, Copy, Default)]
pub struct OnBoard {
    pub u: f64,
    pub kp: f64,
    pub kd: f64,
    pub ki: f64,
}

impl Controller for OnBoard {
    fn control(&mut self, _t: f64, _y: &[f64], u: &mut [f64]) {
        u.fill(self.u);
    }

    fn reset(&mut self) {
        *self = OnBoard::default();
    }

    fn signal_names(&self) -> Vec<String> {
        ["kp", "kd", "ki"].map(String::from).to_vec()
    }

    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend([self.kp, self.kd, self.ki]);
    }
}

/// Sensor frames in a row without their `A` after which a supervised robot is taken to run no
/// controller on board (a lost or corrupted line or two is not that).
const MAX_UNANSWERED: u32 = 3;

/// How a session ended without a link error.
#[derive(Debug, Clone, PartialEq)]
pub enum SessionEnd {
    /// The requested number of cycles ran.
    Done,
    /// The robot reported a plant failure (`pole_fell`, `diverged`).
    PlantFailed(String),
}

/// The host end of a link.
pub struct Host<T: Transport> {
    link: LineLink<T>,
    pub info: RobotInfo,
    opts: HostOptions,
    pub stats: HostStats,
    /// The next sensor frame's seq.
    expected: u32,
    /// The episode (a count of mid-session `HELLO`s), and its last accepted frame's seq and time.
    episode: u32,
    last_frame: Option<(u32, u64)>,
    /// The episode's first accepted `t_ms`: the controller's time is the robot's clock from it,
    /// in whole milliseconds modulo 2⁶⁴ (so a clock that starts anywhere, or wraps, reads alike).
    origin_ms: Option<u64>,
    /// The `RESET` awaiting its acknowledgement, and how often it was sent: until the robot's
    /// acknowledging `HELLO`, sensor frames are leftovers of the old episode.
    pending_reset: Option<(Vec<(String, String)>, u32)>,
    interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// The outgoing line, reused.
    out: String,
}

impl<T: Transport> Host<T> {
    /// Says `HELLO` (again every 250 ms) until the robot answers with its own.
    pub fn connect(mut port: T, opts: HostOptions) -> Result<Self, LinkError> {
        // Frames queued for an earlier host (even a HELLO acknowledging its RESET) are not ours.
        port.discard_input().map_err(|e| LinkError::Closed { cycle: 0, cause: e.into() })?;
        let mut link = LineLink::new(port);
        let hello = HostFrame::Hello { version: env!("CARGO_PKG_VERSION").into() }.encode();
        let give_up = Instant::now() + opts.handshake;
        let closed = |e: io::Error| LinkError::Closed { cycle: 0, cause: e.into() };
        let mut last = Unanswered::Nothing;
        while Instant::now() < give_up {
            link.send(&hello).map_err(closed)?;
            let retry = (Instant::now() + Duration::from_millis(250)).min(give_up);
            loop {
                match link.next_line(retry).map_err(closed)? {
                    Received::Timeout => break,
                    Received::Line(Line::Text(t)) => match RobotFrame::decode(&t) {
                        Ok(RobotFrame::Hello { name, version, sensors, actuators, period_ms }) => {
                            let channels = 1..=crate::limits::MAX_CHANNELS;
                            if !(1..=crate::limits::MAX_PERIOD_MS).contains(&period_ms)
                                || !channels.contains(&sensors)
                                || !channels.contains(&actuators)
                            {
                                return Err(LinkError::BadHello { period_ms, sensors, actuators });
                            }
                            let info = RobotInfo { name, version, sensors, actuators, period_ms };
                            link.set_spin(opts.spin);
                            return Ok(Host {
                                link,
                                info,
                                opts,
                                stats: HostStats::default(),
                                expected: 0,
                                episode: 0,
                                last_frame: None,
                                origin_ms: None,
                                pending_reset: None,
                                interrupt: None,
                                out: String::with_capacity(64),
                            });
                        }
                        Ok(_) => {}
                        Err(error) => last = Unanswered::BadFrame { frame: t, error },
                    },
                    Received::Line(Line::Overlong) => last = Unanswered::Overlong,
                }
            }
        }
        Err(LinkError::NoHello { within: opts.handshake, last })
    }

    /// Ctrl-C: the flag the loop checks every cycle.
    pub fn set_interrupt(&mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) {
        self.interrupt = Some(flag);
    }

    /// The robot's control period (s).
    pub fn period(&self) -> f64 {
        self.info.period_ms as f64 / 1000.0
    }

    fn silence(&self) -> Duration {
        self.opts.silence.unwrap_or(default_silence(self.info.period_ms))
    }

    /// Sends `STOP` (best effort: the port may be gone).
    ///
    /// Sent three times: a line can be lost or corrupted on the wire like any other, and a
    /// robot that missed its `STOP` would go on serving a host that has left (it only zeroes
    /// its actuator by watchdog). A robot ends its session at the first and ignores the rest.
    pub fn stop(&mut self) {
        let stop = HostFrame::Stop.encode();
        for _ in 0..3 {
            let _ = self.link.send(&stop);
        }
    }

    /// Sends `RESET key=value …`: the robot acknowledges with `HELLO` and starts a new episode
    /// at seq 0.
    pub fn reset(&mut self, params: &[(String, String)]) -> Result<(), LinkError> {
        let cycle = self.stats.cycles;
        check_reset_params(params).map_err(LinkError::BadReset)?;
        self.link
            .send(&HostFrame::Reset { params: params.to_vec() }.encode())
            .map_err(|e| LinkError::Closed { cycle, cause: e.into() })?;
        self.expected = 0;
        self.pending_reset = Some((params.to_vec(), 1));
        Ok(())
    }

    /// Runs `cycles` control cycles with `controller` (reset at the start and whenever the
    /// robot reboots); `on_cycle` sees each one with the controller after it.
    pub fn session(
        &mut self,
        controller: &mut dyn Controller,
        cycles: u64,
        on_cycle: &mut dyn FnMut(&Cycle, &dyn Controller),
    ) -> Result<SessionEnd, LinkError> {
        self.session_warm(controller, None, cycles, on_cycle)
    }

    /// [`Host::session`] keeping the working set warm: with `shadow` (a second controller of
    /// the same spec, sharing its KBs) and [`HostOptions::keep_warm`] set, the host repeats the
    /// last cycle's decode, control and encode on the shadow while it waits for the next frame,
    /// so that frame finds code and data in cache instead of paying for an idle machine's cold
    /// caches. The shadow's outputs go nowhere; the real controller is untouched.
    pub fn session_warm(
        &mut self,
        controller: &mut dyn Controller,
        mut shadow: Option<&mut dyn Controller>,
        cycles: u64,
        on_cycle: &mut dyn FnMut(&Cycle, &dyn Controller),
    ) -> Result<SessionEnd, LinkError> {
        if self.info.actuators != 1 {
            return Err(LinkError::Actuators { robot: self.info.name.clone(), actuators: self.info.actuators });
        }
        if self.info.sensors < 1 {
            return Err(LinkError::NoSensors { robot: self.info.name.clone() });
        }
        if self.opts.send == Sending::Gains && controller.pid_state().is_none() {
            return Err(LinkError::NoGainsToSend);
        }
        controller.reset();
        let mut last_rx = Instant::now();
        // Silence is counted from the last frame that moved the session on: a robot that
        // sends nothing but garbage, stale frames or a clock gone wrong is as stuck as one
        // that sends nothing.
        let mut last_good = last_rx;
        let mut u = [0.0f64];
        let mut done = 0u64;
        let every = self.opts.keep_warm;
        let (mut last_text, mut shadow_u, mut shadow_out) = (String::new(), [0.0f64], String::new());
        while done < cycles {
            let cycle = self.stats.cycles;
            if self.interrupt.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst)) {
                self.stop();
                return Err(LinkError::Interrupted { cycle });
            }
            let deadline = last_good + self.silence();
            let origin = self.origin_ms;
            let received = match (every, shadow.as_deref_mut()) {
                (Some(every), Some(sh)) if !last_text.is_empty() => {
                    let mut warm = || {
                        if let Ok(RobotFrame::Sensors { seq, t_ms, y }) = RobotFrame::decode(&last_text) {
                            sh.control(origin.map_or(0.0, |o| seconds(t_ms, o)), &y, &mut shadow_u);
                            command_into(&mut shadow_out, seq, &shadow_u);
                        }
                    };
                    self.link.next_line_idle(deadline, Some((every, &mut warm)))
                }
                _ => self.link.next_line(deadline),
            };
            let Some(text) = self.line_or_timeout(received, cycle, &mut last_rx, &mut last_good)? else {
                continue;
            };
            let t0 = last_rx;
            match RobotFrame::decode(&text) {
                Err(_) => self.stats.bad_frames += 1,
                Ok(RobotFrame::Sensors { seq, t_ms, y }) => {
                    if !self.accept_sensors(seq, t_ms, &y) {
                        continue;
                    }
                    last_good = t0;
                    let t = self.time_s(t_ms);
                    controller.control(t, &y, &mut u);
                    match (self.opts.send, controller.pid_state()) {
                        (Sending::Gains, Some((g, _))) => gains_into(&mut self.out, seq, g.kp, g.kd, g.ki),
                        // Gains without a PID were refused before the loop.
                        _ => command_into(&mut self.out, seq, &u),
                    }
                    self.stats.work_ns.push(t0.elapsed().as_nanos() as u64);
                    self.link.send(&self.out).map_err(|e| LinkError::Closed { cycle, cause: e.into() })?;
                    self.stats.latency_ns.push(t0.elapsed().as_nanos() as u64);
                    self.stats.cycles += 1;
                    done += 1;
                    on_cycle(&Cycle { episode: self.episode, seq, t, y: &y, u: u[0] }, controller);
                    if let Some(sh) = shadow.as_deref_mut() {
                        // The shadow starts every wait from rest, so its integrators stay bounded.
                        sh.reset();
                        last_text = text;
                    }
                }
                Ok(RobotFrame::Hello { name, sensors, actuators, .. }) => {
                    self.new_episode(name, sensors, actuators)?;
                    last_good = t0;
                    controller.reset();
                }
                Ok(RobotFrame::Applied { .. }) => {
                    self.stop();
                    return Err(LinkError::ControllerOnBoard { robot: self.info.name.clone() });
                }
                Ok(RobotFrame::Error { code, text }) => return robot_error(code, text),
            }
        }
        Ok(SessionEnd::Done)
    }

    /// Supervises a robot that runs its controller on board (`fw_config.onboard` of the
    /// reference firmware): sends nothing but takes its reports — each sample's `S` and then
    /// its `A` — for `cycles` reported samples; `on_cycle` sees each one with what the board
    /// said it applied. `STOP`, `RESET` ([`Host::reset`]) and `K` ([`Host::send_gains`]) are
    /// the host's part. The checks on the sensor frames, the silence limit, reboots and
    /// plant failures are [`Host::session`]'s.
    pub fn supervise(
        &mut self,
        cycles: u64,
        on_cycle: &mut dyn FnMut(&Cycle, &OnBoard),
    ) -> Result<SessionEnd, LinkError> {
        if self.info.actuators != 1 {
            return Err(LinkError::Actuators { robot: self.info.name.clone(), actuators: self.info.actuators });
        }
        let mut board = OnBoard::default();
        let (mut last_rx, mut done, mut unanswered) = (Instant::now(), 0u64, 0u32);
        let mut last_good = last_rx;
        // The last accepted sensor frame, awaiting its A.
        let mut sample: Option<(u32, u64, Vec<f64>)> = None;
        while done < cycles {
            let cycle = self.stats.cycles;
            if self.interrupt.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst)) {
                self.stop();
                return Err(LinkError::Interrupted { cycle });
            }
            let received = self.link.next_line(last_good + self.silence());
            let Some(text) = self.line_or_timeout(received, cycle, &mut last_rx, &mut last_good)? else {
                continue;
            };
            match RobotFrame::decode(&text) {
                Err(_) => self.stats.bad_frames += 1,
                Ok(RobotFrame::Sensors { seq, t_ms, y }) => {
                    if !self.accept_sensors(seq, t_ms, &y) {
                        continue;
                    }
                    last_good = last_rx;
                    if sample.replace((seq, t_ms, y)).is_some() {
                        unanswered += 1;
                        if unanswered >= MAX_UNANSWERED {
                            self.stop();
                            return Err(LinkError::NothingOnBoard { robot: self.info.name.clone() });
                        }
                    }
                }
                Ok(RobotFrame::Applied { seq, u, kp, kd, ki }) => {
                    // An A whose sensor frame was lost or refused has nothing to pair with.
                    let Some((_, t_ms, y)) = sample.take_if(|s| s.0 == seq) else {
                        continue;
                    };
                    unanswered = 0;
                    board = OnBoard { u, kp, kd, ki };
                    self.stats.cycles += 1;
                    done += 1;
                    let t = self.time_s(t_ms);
                    on_cycle(&Cycle { episode: self.episode, seq, t, y: &y, u }, &board);
                }
                Ok(RobotFrame::Hello { name, sensors, actuators, .. }) => {
                    self.new_episode(name, sensors, actuators)?;
                    last_good = last_rx;
                    sample = None;
                    board.reset();
                }
                Ok(RobotFrame::Error { code, text }) => return robot_error(code, text),
            }
        }
        Ok(SessionEnd::Done)
    }

    /// Sends `K seq kp kd ki`: to a robot with its controller on board, "run your own PID at
    /// these gains from your next sample on" (until the next session's `HELLO`).
    pub fn send_gains(&mut self, seq: u32, kp: f64, kd: f64, ki: f64) -> Result<(), LinkError> {
        gains_into(&mut self.out, seq, kp, kd, ki);
        let cycle = self.stats.cycles;
        self.link.send(&self.out).map_err(|e| LinkError::Closed { cycle, cause: e.into() })
    }

    /// [`Host::stop`], then reads on until the robot has been quiet for `quiet` (at most
    /// `limit`): a robot that runs on its own may be blocked writing its reports into a full
    /// line and read the `STOP` only once they are taken.
    pub fn stop_and_drain(&mut self, quiet: Duration, limit: Duration) {
        self.stop();
        let end = Instant::now() + limit;
        while let Ok(Received::Line(_)) = self.link.next_line((Instant::now() + quiet).min(end)) {
            if Instant::now() >= end {
                break;
            }
        }
    }

    /// A received line as text, or `None` for one to skip (overlong, counted) or after
    /// saying a lost `RESET` again; the silence limit ends the session.
    fn line_or_timeout(
        &mut self,
        received: io::Result<Received>,
        cycle: u64,
        last_rx: &mut Instant,
        last_good: &mut Instant,
    ) -> Result<Option<String>, LinkError> {
        let line = match received {
            Ok(Received::Line(l)) => l,
            Ok(Received::Timeout) if self.pending_reset.as_ref().is_some_and(|(_, n)| *n < RESET_TRIES) => {
                // The RESET (or its acknowledgement) was lost: say it again.
                let (params, n) = self.pending_reset.take().unwrap_or_default();
                self.link
                    .send(&HostFrame::Reset { params: params.clone() }.encode())
                    .map_err(|e| LinkError::Closed { cycle, cause: e.into() })?;
                self.pending_reset = Some((params, n + 1));
                *last_good = Instant::now();
                return Ok(None);
            }
            Ok(Received::Timeout) => {
                self.stats.timeouts += 1;
                self.stop();
                return Err(LinkError::Silent {
                    cycle,
                    silence_ms: last_rx.elapsed().as_secs_f64() * 1000.0,
                    limit_ms: self.silence().as_secs_f64() * 1000.0,
                });
            }
            Err(e) => return Err(LinkError::Closed { cycle, cause: e.into() }),
        };
        let t0 = Instant::now();
        self.stats.max_gap_ns = self.stats.max_gap_ns.max((t0 - *last_rx).as_nanos() as u64);
        *last_rx = t0;
        match line {
            Line::Text(t) => Ok(Some(t)),
            Line::Overlong => {
                self.stats.bad_frames += 1;
                Ok(None)
            }
        }
    }

    /// The controller's time (s) of an accepted frame's `t_ms`: from the episode's first frame.
    fn time_s(&self, t_ms: u64) -> f64 {
        seconds(t_ms, self.origin_ms.unwrap_or(t_ms))
    }

    /// Whether a sensor frame moves the session on (counting why not); if so, the session
    /// expects the next seq.
    fn accept_sensors(&mut self, seq: u32, t_ms: u64, y: &[f64]) -> bool {
        if self.pending_reset.is_some() {
            // Frames of the old episode, sent before the robot read the RESET.
            return false;
        }
        if y.len() != self.info.sensors {
            self.stats.bad_frames += 1;
            return false;
        }
        // Seq counts on modulo 2³²; a frame before the expected one is old, and one further on
        // than MAX_SEQ_GAP comes from no plausible gap.
        let gap = seq.wrapping_sub(self.expected);
        if gap > MAX_SEQ_GAP {
            self.stats.bad_frames += 1;
            return false;
        }
        // The robot's time runs forwards, by about a period per seq.
        if let Some((s0, t0)) = self.last_frame {
            let steps = u64::from(seq.wrapping_sub(s0));
            let most = steps.saturating_mul(self.info.period_ms as u64).saturating_add(CLOCK_SLACK_MS);
            // Modulo 2⁶⁴, as seq is modulo 2³²: a clock that wraps runs on; one that runs back
            // gives a difference near 2⁶⁴, far past `most`.
            let dt = t_ms.wrapping_sub(t0);
            if dt == 0 || dt > most {
                self.stats.bad_times += 1;
                return false;
            }
        }
        self.last_frame = Some((seq, t_ms));
        self.origin_ms.get_or_insert(t_ms);
        self.stats.missed += u64::from(gap);
        self.expected = seq.wrapping_add(1);
        true
    }

    /// A `HELLO` mid-session: a new episode from seq 0 — the acknowledgement of our `RESET`, or
    /// a reboot — unless another robot answered.
    fn new_episode(&mut self, name: String, sensors: usize, actuators: usize) -> Result<(), LinkError> {
        if name != self.info.name || sensors != self.info.sensors || actuators != self.info.actuators {
            return Err(LinkError::OtherRobot { name, sensors, actuators });
        }
        if self.pending_reset.take().is_none() {
            self.stats.robot_resets += 1;
        }
        self.expected = 0;
        self.last_frame = None;
        self.origin_ms = None;
        self.episode += 1;
        Ok(())
    }

    /// Bytes read and written.
    pub fn bytes(&self) -> (u64, u64) {
        (self.link.bytes_in, self.link.bytes_out)
    }
}

/// An `ERR` from the robot: a plant failure ends the session, anything else is an error.
fn robot_error(code: u32, text: String) -> Result<SessionEnd, LinkError> {
    if code == ERR_PLANT_FAILED { Ok(SessionEnd::PlantFailed(text)) } else { Err(LinkError::Robot { code, text }) }
}

/// The DESIGN §3 metrics of a session, from what the host sees: the sensor frames (θ, θ̇ the
/// first two sensors) and the commands it sent, by the trapezoid rule between samples and the
/// zero-order hold for the effort. The host does not know the plant, so `entropy_plant` is
/// NaN (null in JSON); the emulator's own summary has it, from the true state.
#[derive(Debug, Clone, Default)]
pub struct SessionMetrics {
    prev: Option<(f64, f64, f64, f64)>,
    abs_theta: Vec<(f64, f64)>,
    m: Option<BalanceMetrics>,
    /// The episode the metrics are of, and how many the session had.
    episode: u32,
    episodes: u32,
}

impl SessionMetrics {
    /// Adds a cycle. The metrics are those of one episode, the last: a reboot or `RESET`
    /// starts them again (its time starts again at 0, and another initial state is another run).
    pub fn push(&mut self, c: &Cycle, controller: &dyn Controller) {
        if self.episodes == 0 || c.episode != self.episode {
            *self = SessionMetrics { episode: c.episode, episodes: self.episodes + 1, ..SessionMetrics::default() };
        }
        let m = self.m.get_or_insert(BalanceMetrics { entropy_plant: f64::NAN, ..BalanceMetrics::default() });
        let th = c.y[0];
        let dth = c.y.get(1).copied().unwrap_or(0.0);
        if let Some((t0, th0, dth0, u0)) = self.prev {
            let h = c.t - t0;
            m.ise += 0.5 * h * (th0 * th0 + th * th);
            m.iae += 0.5 * h * (th0.abs() + th.abs());
            m.ise_dtheta += 0.5 * h * (dth0 * dth0 + dth * dth);
            m.iae_dtheta += 0.5 * h * (dth0.abs() + dth.abs());
            m.control_effort += h * u0 * u0;
            if let Some((kd, de)) = controller.kd_and_de() {
                let rate = kd * de * de;
                if rate.is_finite() {
                    m.entropy_controller += rate * h;
                }
            }
        }
        if !c.u.is_finite() {
            m.nan_commands += 1;
        }
        m.max_abs_theta_deg = m.max_abs_theta_deg.max(th.abs().to_degrees());
        m.final_abs_theta_deg = th.abs().to_degrees();
        m.t_end = c.t;
        self.abs_theta.push((c.t, th.abs().to_degrees()));
        self.prev = Some((c.t, th, dth, c.u));
    }

    /// How many episodes the cycles came in; the metrics are of the last.
    pub fn episodes(&self) -> u32 {
        self.episodes
    }

    /// The metrics; `failure` is the robot's report, if any.
    pub fn finish(&self, failure: Option<&str>) -> Option<BalanceMetrics> {
        let mut m = self.m.clone()?;
        m.failed = failure.is_some();
        m.failure = match failure {
            Some("pole_fell") => Some(Failure::PoleFell),
            Some("diverged") => Some(Failure::Diverged),
            _ => None,
        };
        let t0 = self.abs_theta.first().map_or(0.0, |p| p.0);
        let from = t0 + 0.8 * (m.t_end - t0);
        m.settled = !m.failed && self.abs_theta.iter().filter(|p| p.0 >= from - 1e-12).all(|p| p.1 <= 1.0);
        Some(m)
    }
}

/// The per-cycle record of a session (`qfi remote --out`): time, sequence number, the robot's
/// sensors (named for a 4-sensor cart-pole), the command, and what the controller says it did
/// (its signals, and the PID's `e, de, ie` when it does not name them itself).
pub struct Record {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    errors: bool,
    signals: Vec<f64>,
}

impl Record {
    /// The columns for a robot of `sensors` sensors named `robot`, under `controller`.
    pub fn new(sensors: usize, robot: &str, controller: &dyn Controller) -> Self {
        let mut columns: Vec<String> = vec!["t".into(), "episode".into(), "seq".into()];
        if sensors == 4 && robot.starts_with("cartpole") {
            columns.extend(["theta", "dtheta", "z", "dz"].map(String::from));
        } else {
            columns.extend((1..=sensors).map(|i| format!("y{i}")));
        }
        columns.push("u".into());
        let names = controller.signal_names();
        let errors = controller.pid_state().is_some() && !names.iter().any(|n| n == "e");
        columns.extend(names);
        if errors {
            columns.extend(["e", "de", "ie"].map(String::from));
        }
        Record { columns, rows: Vec::new(), errors, signals: Vec::new() }
    }

    /// Appends one cycle.
    pub fn push(&mut self, c: &Cycle, controller: &dyn Controller) {
        let mut row = vec![c.t, f64::from(c.episode), f64::from(c.seq)];
        row.extend_from_slice(c.y);
        row.push(c.u);
        controller.signals(&mut self.signals);
        row.extend_from_slice(&self.signals);
        if self.errors
            && let Some((_, e)) = controller.pid_state()
        {
            row.extend(e);
        }
        self.rows.push(row);
    }

    /// The record as CSV (shortest round-trip numbers).
    pub fn csv(&self) -> String {
        crate::fuzzy::format::dataset::to_csv(&self.columns, &self.rows)
    }
}
/// The longest key of a `RESET` parameter.
pub const MAX_RESET_KEY: usize = 32;
/// The longest value of a `RESET` parameter.
pub const MAX_RESET_VALUE: usize = 64;

/// Checks `RESET` parameters before they go on the wire: each key a name (a letter or `_`,
/// then letters, digits, `_`, `.`; at most [`MAX_RESET_KEY`] bytes), each value printable
/// ASCII without a space, `=` or `*` (at most [`MAX_RESET_VALUE`] bytes), and the whole
/// frame within a line ([`super::transport::MAX_LINE`]). A newline in a value would put a
/// frame of its own on the wire, with a valid checksum.
pub fn check_reset_params(params: &[(String, String)]) -> Result<(), super::codec::FrameError> {
    let bad = |what: String| Err(super::codec::FrameError::Field { kind: "RESET", what });
    let shown = |s: &str| s.escape_debug().take(40).collect::<String>();
    for (k, v) in params {
        let name = k.bytes().next().is_some_and(|b| b.is_ascii_alphabetic() || b == b'_')
            && k.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'.');
        if !name || k.len() > MAX_RESET_KEY {
            return bad(format!(
                "key `{}`: expected a name of letters, digits, `_` and `.` (at most {MAX_RESET_KEY} bytes)",
                shown(k)
            ));
        }
        let printable = v.bytes().all(|b| b.is_ascii_graphic() && !matches!(b, b'=' | b'*'));
        if v.is_empty() || !printable || v.len() > MAX_RESET_VALUE {
            return bad(format!(
                "{k}: value `{}` ({} bytes): expected 1..={MAX_RESET_VALUE} printable ASCII characters without spaces, `=` or `*`",
                shown(v),
                v.len()
            ));
        }
    }
    let frame = super::codec::HostFrame::Reset { params: params.to_vec() }.encode();
    if frame.len() > super::transport::MAX_LINE {
        return bad(format!("{} bytes on the wire, over a line's {}", frame.len(), super::transport::MAX_LINE));
    }
    Ok(())
}

/// Seconds from `origin_ms` to `t_ms` on a clock of whole milliseconds modulo 2⁶⁴.
fn seconds(t_ms: u64, origin_ms: u64) -> f64 {
    t_ms.wrapping_sub(origin_ms) as f64 / 1000.0
}
