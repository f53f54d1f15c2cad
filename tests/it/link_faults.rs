//! A robot that lies (#15): the host against a scripted robot in this process (an in-memory
//! pipe). Time that runs backwards or leaps, seq from nowhere and a HELLO that asks for the
//! impossible give refused frames and counters, never wrong metrics or a host that grows.

use std::thread;
use std::time::{Duration, Instant};

use qfi::control::{FixedGains, Gains, PidController};
use qfi::link::codec::{Line, RobotFrame};
use qfi::link::host::{Host, HostOptions, LinkError, SessionMetrics};
use qfi::link::transport::{LineLink, MemPipe, Received, mem_pair};

const PERIOD_MS: u32 = 5;

/// The robot's side: answers the host's HELLO with `hello`, then sends `frames` (seq, t_ms,
/// θ), reading whatever the host says meanwhile.
fn scripted(end: MemPipe, hello: RobotFrame, frames: Vec<(u32, u64, f64)>) -> thread::JoinHandle<()> {
    thread::spawn(move || {
        let mut link = LineLink::new(end);
        let give_up = Instant::now() + Duration::from_secs(5);
        loop {
            match link.next_line(give_up) {
                Ok(Received::Line(Line::Text(t))) if t.starts_with("HELLO") => break,
                Ok(Received::Line(_)) => {}
                _ => return,
            }
        }
        if link.send(&hello.encode()).is_err() {
            return;
        }
        for (seq, t_ms, theta) in frames {
            let frame = RobotFrame::Sensors { seq, t_ms, y: vec![theta, 0.0, 0.0, 0.0] };
            if link.send(&frame.encode()).is_err() {
                return;
            }
            // Take the answer if there is one (the host answers good frames only).
            let _ = link.next_line(Instant::now() + Duration::from_millis(20));
        }
        // Stay until the host has gone, so that it sees the end as silence, not a closed port.
        let _ = link.next_line(Instant::now() + Duration::from_millis(500));
    })
}

fn hello(sensors: usize, actuators: usize, period_ms: u32) -> RobotFrame {
    RobotFrame::Hello { name: "cartpole".into(), version: "1".into(), sensors, actuators, period_ms }
}

/// The cycles a session saw (episode, seq, t), its metrics and the host with its counters.
type Outcome = (Vec<(u32, u32, f64)>, Option<qfi::sim::BalanceMetrics>, Host<MemPipe>);

/// Runs a session of `cycles` against the script; the cycles seen (episode, seq, t), the
/// metrics and the host's counters.
fn session(frames: Vec<(u32, u64, f64)>, cycles: u64) -> Outcome {
    let (host_end, robot_end) = mem_pair();
    let robot = scripted(robot_end, hello(4, 1, PERIOD_MS), frames);
    let opts = HostOptions { silence: Some(Duration::from_millis(300)), ..HostOptions::default() };
    let mut host = Host::connect(host_end, opts).unwrap();
    let mut pid = PidController::new(FixedGains(Gains { kp: 10.0, kd: 1.0, ki: 0.0 }), 0.005, 10.0);
    let (mut seen, mut metrics) = (Vec::new(), SessionMetrics::default());
    let end = host.session(&mut pid, cycles, &mut |c, ctl| {
        seen.push((c.episode, c.seq, c.t));
        metrics.push(c, ctl);
    });
    assert!(end.is_ok(), "{end:?}");
    host.stop();
    drop(robot);
    (seen, metrics.finish(None), host)
}

fn steady(seqs: std::ops::Range<u32>) -> Vec<(u32, u64, f64)> {
    seqs.map(|s| (s, u64::from(s) * u64::from(PERIOD_MS), 0.1)).collect()
}

#[test]
fn time_that_runs_backwards_or_leaps_is_refused_and_the_metrics_stay_true() {
    // θ = 0.1 rad throughout: over 0.1 s of good frames the ISE is 0.01 · 0.1 = 0.001.
    let mut frames = steady(0..11);
    frames.push((11, 0, 0.1)); // backwards
    frames.push((12, 1_000_000_000_000_000, 0.1)); // a leap of 10¹⁵ ms
    frames.push((13, 50, 0.1)); // before seq 10's time (50 ms): not after the last frame
    frames.extend(steady(14..21));
    let (seen, m, host) = session(frames, 18);
    assert_eq!(host.stats.bad_times, 3, "{:?}", host.stats);
    assert!(seen.windows(2).all(|w| w[1].2 > w[0].2), "times not increasing: {seen:?}");
    let m = m.unwrap();
    assert!((m.ise - 0.01 * 0.1).abs() < 1e-12, "ISE {}", m.ise);
    assert_eq!(host.stats.missed, 3, "seq 11..=13 never reached the controller");
}

#[test]
fn a_seq_from_nowhere_is_not_four_billion_missed_frames() {
    let mut frames = vec![(4_294_967_290, 0, 0.1)];
    frames.extend(steady(0..10));
    let (seen, _, host) = session(frames, 10);
    assert_eq!(host.stats.missed, 0);
    assert_eq!(host.stats.bad_frames, 1);
    assert_eq!(seen.iter().map(|c| c.1).collect::<Vec<_>>(), (0..10).collect::<Vec<_>>());
}

#[test]
fn a_robot_that_only_sends_garbage_is_silent_not_a_hang() {
    let (host_end, robot_end) = mem_pair();
    // Old frames (seq before the expected one) forever after the first ten: lines arrive, but
    // none moves the session on.
    let mut frames = steady(0..10);
    frames.extend((0..2000).map(|_| (3, 15, 0.1)));
    let robot = scripted(robot_end, hello(4, 1, PERIOD_MS), frames);
    let opts = HostOptions { silence: Some(Duration::from_millis(200)), ..HostOptions::default() };
    let mut host = Host::connect(host_end, opts).unwrap();
    let mut pid = PidController::new(FixedGains(Gains { kp: 10.0, kd: 1.0, ki: 0.0 }), 0.005, 10.0);
    let started = Instant::now();
    let end = host.session(&mut pid, 1000, &mut |_, _| {});
    assert!(matches!(end, Err(LinkError::Silent { cycle: 10, .. })), "{end:?}");
    assert!(started.elapsed() < Duration::from_secs(5));
    drop(robot);
}

#[test]
fn a_hello_that_asks_for_the_impossible_is_refused_at_once() {
    for (sensors, actuators, period) in [(1_000_000_000, 1, 5), (4, 0, 5), (0, 1, 5), (4, 1, 0), (4, 1, 4_000_000_000)]
    {
        let (host_end, robot_end) = mem_pair();
        let robot = scripted(robot_end, hello(sensors, actuators, period), Vec::new());
        let started = Instant::now();
        let e = Host::connect(host_end, HostOptions::default()).err().expect("refused");
        assert!(matches!(e, LinkError::BadHello { .. }), "{e}");
        assert!(e.to_string().contains("expected 1..=60000 ms and 1..=64 of each"), "{e}");
        assert!(started.elapsed() < Duration::from_secs(2));
        drop(robot);
    }
}

/// #35 item 12: a robot whose clock started near 2⁶⁴ gave ISE 0.0400 where the same frames from 0
/// gave 0.01495. The controller's time is the robot's clock from the episode's first frame, in
/// whole milliseconds modulo 2⁶⁴ (the wrap-around rule of the seq numbers): a clock that starts
/// anywhere, or wraps during the run, gives the same cycles and metrics, bit for bit.
#[test]
fn a_robot_clock_near_two_to_the_64_reads_as_one_from_zero() {
    let theta = |s: u32| 0.2 * (f64::from(s) * 0.3).sin();
    let from = |start: u64| -> Vec<(u32, u64, f64)> {
        (0..40).map(|s| (s, start.wrapping_add(u64::from(s) * u64::from(PERIOD_MS)), theta(s))).collect()
    };
    let (seen0, m0, h0) = session(from(0), 40);
    for start in [u64::MAX - 60, u64::MAX, 1 << 63, 123_456_789] {
        let (seen, m, h) = session(from(start), 40);
        assert_eq!(h.stats.bad_times, 0, "start {start}: {:?}", h.stats);
        assert_eq!(seen, seen0, "start {start}");
        let (a, b) = (m.as_ref().unwrap(), m0.as_ref().unwrap());
        assert_eq!(a.ise.to_bits(), b.ise.to_bits(), "start {start}: ISE {} against {}", a.ise, b.ise);
    }
    assert_eq!(h0.stats.bad_times, 0);
    assert!((seen0[39].2 - 0.195).abs() < 1e-12, "{:?}", seen0[39]);
}
