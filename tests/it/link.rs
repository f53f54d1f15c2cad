//! The serial link end to end: `qfi robot --pty` and `qfi remote` as two processes over a
//! pseudo-terminal pair.

use crate::common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::{qfi, stderr, stdout};
use serde_json::Value;

/// The link tests measure time; they run one at a time so that they do not load each other.
static SERIAL: Mutex<()> = Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running emulator.
struct Robot {
    child: Child,
    port: String,
    out: BufReader<std::process::ChildStdout>,
}

/// A test that fails must not leave its device process running (it would hold the test
/// harness's pipes open).
impl Drop for Robot {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Robot {
    /// One session, then a JSON summary.
    fn start(args: &[&str]) -> Robot {
        let mut a = vec!["--sessions", "1"];
        a.extend_from_slice(args);
        Robot::serve(&a)
    }

    fn serve(args: &[&str]) -> Robot {
        let mut child = Command::new(env!("CARGO_BIN_EXE_qfi"))
            .args(["robot", "--pty", "--json"])
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut port = String::new();
        out.read_line(&mut port).unwrap();
        let port = port.trim().to_string();
        assert!(port.starts_with("/dev/"), "robot printed `{port}` instead of its port");
        Robot { child, port, out }
    }

    /// Waits for the exit; the summary JSON.
    fn finish(mut self) -> Value {
        let status = self.child.wait().unwrap();
        let mut rest = String::new();
        self.out.read_to_string(&mut rest).unwrap();
        let mut err = String::new();
        self.child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
        assert!(status.success(), "robot failed: {err}");
        serde_json::from_str(rest.trim()).unwrap_or_else(|e| panic!("robot summary `{rest}`: {e}"))
    }
}

fn remote(port: &str, args: &[&str]) -> std::process::Output {
    let mut a = vec!["remote", "--port", port];
    a.extend_from_slice(args);
    qfi(&a)
}

fn json(o: &std::process::Output) -> Value {
    serde_json::from_str(stdout(o).trim()).unwrap_or_else(|e| panic!("{e}: {}{}", stdout(o), stderr(o)))
}

/// Rows of a CSV as maps column → value.
fn csv_rows(path: &Path) -> Vec<HashMap<String, f64>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| head.iter().cloned().zip(rec.unwrap().iter().map(|v| v.parse::<f64>().unwrap())).collect())
        .collect()
}

#[test]
fn a_lockstep_session_reproduces_the_simulator_bit_for_bit() {
    let _g = lock();
    // Generous timeouts: this test is about the numbers, not the clock. The last two cases keep
    // the working set warm on a shadow controller (FC and QFI, whose gate has memory): the
    // real controller must not notice.
    let qfi_spec = "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json";
    for (spec, send, warm) in [
        ("fc:kb/cartpole/kb1.json", "force", false),
        ("fc:kb/cartpole/kb1.json", "gains", false),
        ("fc:kb/cartpole/kb1.json", "force", true),
        (qfi_spec, "force", true),
    ] {
        let sim = qfi(&["simulate", "--situation", "S1", "--controller", spec, "--json"]);
        let sim = json(&sim)["metrics"].clone();
        let robot = Robot::start(&["--situation", "S1", "--fast", "--reply-timeout-ms", "2000"]);
        let mut args = vec!["--controller", spec, "--cycles", "4000", "--timeout-ms", "3000", "--send", send, "--json"];
        if warm {
            args.extend(["--keep-warm-us", "50"]);
        }
        let host = remote(&robot.port, &args);
        assert!(host.status.success(), "{}", stderr(&host));
        let h = json(&host);
        let r = robot.finish();
        assert_eq!(h["cycles"], 4000);
        assert_eq!(h["bad_frames"], 0);
        assert_eq!(r["commands_applied"], 4000, "{send}");
        // The robot's plant saw exactly the commands the simulator's controller computed.
        for key in ["ise", "iae", "ise_dtheta", "control_effort", "entropy_plant", "max_abs_theta_deg", "t_end"] {
            assert_eq!(r["metrics"][key], sim[key], "{spec} {send} warm {warm}: {key}");
        }
        // The host's own estimate from the sensor frames (5-ms trapezoids) is close to it.
        let (hi, si) = (h["metrics"]["ise"].as_f64().unwrap(), sim["ise"].as_f64().unwrap());
        assert!((hi - si).abs() < 1e-3 * si, "host ISE {hi} vs {si}");
        assert!(h["metrics"]["entropy_plant"].is_null());
    }
}

#[test]
fn the_emulated_robots_own_pid_runs_the_core_it_is_given() {
    let _g = lock();
    // FC1 stating conditional integration (DESIGN §4.2), its gains sent in K frames: the robot's
    // PID with that core is the simulator's fuzzy PID, bit for bit; with the default it is not.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/cartpole/kb1.json")).unwrap();
    let mut doc: Value = serde_json::from_str(&text).unwrap();
    doc["pid"] = serde_json::json!({"anti_windup": "conditional"});
    let kb = dir.path().join("kb1-conditional.json");
    std::fs::write(&kb, doc.to_string()).unwrap();
    let spec = format!("fc:{}", kb.display());
    let sim = json(&qfi(&["simulate", "--situation", "S1", "--controller", &spec, "--json"]))["metrics"].clone();
    let mut ise = Vec::new();
    for core in ["anti_windup=conditional", "tf=0.05"] {
        let robot = Robot::start(&["--situation", "S1", "--fast", "--reply-timeout-ms", "2000", "--pid", core]);
        let host = remote(
            &robot.port,
            &["--controller", &spec, "--cycles", "4000", "--timeout-ms", "3000", "--send", "gains", "--json"],
        );
        assert!(host.status.success(), "{}", stderr(&host));
        let r = robot.finish();
        assert_eq!(r["commands_applied"], 4000, "{core}");
        ise.push(r["metrics"]["ise"].clone());
    }
    assert_eq!(ise[0], sim["ise"]);
    assert_ne!(ise[1], sim["ise"]);
}

#[test]
fn ten_thousand_cycles_with_corrupted_and_dropped_frames() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let (rlog, hout) = (dir.path().join("robot.csv"), dir.path().join("host.csv"));
    let robot = Robot::start(&[
        "--situation",
        "S1",
        "--fast",
        "--corrupt-rate",
        "0.05",
        "--drop-rate",
        "0.02",
        "--fault-seed",
        "7",
        "--log",
        rlog.to_str().unwrap(),
    ]);
    let host = remote(
        &robot.port,
        &[
            "--controller",
            "fc:kb/cartpole/kb1.json",
            "--cycles",
            "10000",
            "--timeout-ms",
            "2000",
            "--out",
            hout.to_str().unwrap(),
            "--json",
        ],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    let h = json(&host);
    let r = robot.finish();
    assert_eq!(h["cycles"], 10000);
    assert_eq!(h["metrics"]["failed"], false);

    let robot_rows = csv_rows(&rlog);
    let host_rows = csv_rows(&hout);
    assert_eq!(host_rows.len(), 10000);
    let last = host_rows.last().unwrap()["seq"];
    let before_last = robot_rows.iter().filter(|r| r["seq"] < last);
    let (corrupted, dropped) =
        before_last.fold((0u64, 0u64), |(c, d), r| (c + u64::from(r["sent"] == 2.0), d + u64::from(r["sent"] == 1.0)));
    // Each corrupted sensor frame the host read was rejected and counted; lost and rejected
    // ones are the gaps in seq.
    assert!(corrupted > 300 && dropped > 100, "faults injected: {corrupted} corrupted, {dropped} dropped");
    assert_eq!(h["bad_frames"], corrupted);
    assert_eq!(h["missed"], dropped + corrupted);
    // The robot rejected every corrupted command, and nothing else.
    assert!(r["corrupted_received"].as_u64().unwrap() > 300);
    assert_eq!(r["bad_frames"], r["corrupted_received"]);
    // None applied: the host computed on exactly what the robot measured, and every command
    // the robot applied as fresh is exactly the one the host sent for that sample.
    let by_seq: HashMap<u64, &HashMap<String, f64>> = host_rows.iter().map(|r| (r["seq"] as u64, r)).collect();
    let mut fresh = 0;
    for rr in &robot_rows {
        let Some(hr) = by_seq.get(&(rr["seq"] as u64)) else {
            assert_ne!(rr["source"], 0.0, "seq {} applied a command the host never sent", rr["seq"]);
            continue;
        };
        for (y, col) in [("y_theta", "theta"), ("y_dtheta", "dtheta"), ("y_z", "z"), ("y_dz", "dz")] {
            assert_eq!(rr[y], hr[col], "seq {}: {col}", rr["seq"]);
        }
        if rr["source"] == 0.0 {
            assert_eq!(rr["u"], hr["u"], "seq {}", rr["seq"]);
            fresh += 1;
        }
    }
    assert!(fresh > 8000, "{fresh} fresh commands");
    // The record is a teaching signal: `sco train` reads its t,e,de,ie,kp,kd,ki.
    let ts = qfi::sco::teach::TeachingSignal::read(&hout, 100).unwrap();
    assert_eq!(ts.rows.len(), 10000);
}

#[test]
fn a_silent_robot_gets_stop_within_the_silence_limit_and_the_host_fails() {
    let _g = lock();
    // Real-time pacing with 50-ms periods and a 100-ms silence limit (two periods, so that a
    // loaded machine's scheduling hiccups stay far below it): the robot stops sending at cycle 20. The pole rests
    // upright with no disturbance and no force, so nothing but the hang ends the session.
    let robot = Robot::start(&[
        "--situation",
        "S0",
        "--set",
        "ts=0.05",
        "--set",
        "init.theta0_deg=0",
        "--set",
        "init.dtheta0=0",
        "--hang-at",
        "20",
    ]);
    let host = remote(&robot.port, &["--controller", "pid:0,0,0", "--cycles", "1000", "--timeout-ms", "100"]);
    let r = robot.finish();
    assert_eq!(host.status.code(), Some(1));
    let err = stderr(&host);
    assert!(err.contains("went silent after cycle 20 ") && err.contains("sent STOP"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let after = r["stop_after_silence_ms"].as_f64().expect("the robot saw STOP");
    assert!(after <= 100.0, "STOP came {after} ms after the first missing frame (two periods: 100 ms)");
}

#[test]
fn a_port_that_closes_mid_run_ends_the_host_with_a_clear_message() {
    let _g = lock();
    let mut robot = Robot::start(&["--situation", "S0", "--fast"]);
    let port = robot.port.clone();
    let host = std::thread::spawn(move || {
        remote(&port, &["--controller", "fc:kb/cartpole/kb1.json", "--cycles", "100000000", "--timeout-ms", "5000"])
    });
    std::thread::sleep(Duration::from_millis(700));
    let t0 = Instant::now();
    robot.child.kill().unwrap();
    let _ = robot.child.wait();
    let host = host.join().unwrap();
    assert!(t0.elapsed() < Duration::from_secs(3), "the host noticed after {:?}", t0.elapsed());
    assert_eq!(host.status.code(), Some(1));
    let err = stderr(&host);
    assert!(err.contains("port closed after cycle"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn a_robot_that_reboots_mid_session_is_picked_up_again() {
    let _g = lock();
    let robot = Robot::start(&["--situation", "S1", "--fast", "--reset-at", "1000", "--reply-timeout-ms", "1000"]);
    let host = remote(
        &robot.port,
        &["--controller", "pid:kb/cartpole/pid-s1.json", "--cycles", "3000", "--timeout-ms", "2000", "--json"],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    let (h, r) = (json(&host), robot.finish());
    assert_eq!(h["robot_resets"], 1);
    assert_eq!(r["reboots"], 1);
    assert_eq!(r["episodes"], 2);
    assert_eq!(h["cycles"], 3000);
    assert_eq!(r["commands_applied"], 3000);
}

/// A robot is a server: it is stopped with Ctrl-C or SIGTERM, and its log is then whole (it
/// was left as `log.csv.partial`).
#[test]
fn a_robot_stopped_by_a_signal_leaves_its_whole_log() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    for signal in ["-TERM", "-INT"] {
        let log = dir.path().join(format!("log{signal}.csv"));
        let robot = Robot::serve(&["--situation", "S1", "--fast", "--log", log.to_str().unwrap()]);
        for cycles in ["300", "200"] {
            let host = remote(&robot.port, &["--controller", "pid:kb/cartpole/pid-s1.json", "--cycles", cycles]);
            assert!(host.status.success(), "{}", stderr(&host));
        }
        let killed = Command::new("kill").args([signal, &robot.child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let r = robot.finish();
        assert_eq!(r["interrupted"], true);
        assert_eq!(r["sessions"], 2);
        let rows = data_lines(&log);
        assert_eq!(rows.len(), 500, "{signal}: the log holds {} of the 500 cycles", rows.len());
    }
    let names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 2, "left beside the logs: {names:?}");
}

#[test]
fn reset_starts_an_episode_with_new_parameters() {
    let _g = lock();
    let sim = qfi(&[
        "simulate",
        "--situation",
        "S1",
        "--seed",
        "9",
        "--set",
        "init.theta0_deg=5",
        "--duration",
        "5",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
        "--json",
    ]);
    let robot = Robot::start(&["--situation", "S1", "--fast", "--reply-timeout-ms", "2000"]);
    let host = remote(
        &robot.port,
        &[
            "--controller",
            "pid:kb/cartpole/pid-s1.json",
            "--cycles",
            "1000",
            "--timeout-ms",
            "3000",
            "--reset",
            "seed=9",
            "--reset",
            "init.theta0_deg=5",
        ],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    let r = robot.finish();
    assert_eq!(r["resets"], 1);
    assert_eq!(r["metrics"]["ise"], json(&sim)["metrics"]["ise"]);
}

#[test]
fn bad_link_input_is_one_line_and_exit_2() {
    let o = qfi(&["remote", "--port", "/dev/does-not-exist", "--controller", "pid:1,1,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/dev/does-not-exist"), "{}", stderr(&o));
    let o = qfi(&["robot", "--pty", "--corrupt-rate", "1.5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--corrupt-rate"));
    let o = qfi(&["remote", "--port", "/dev/null", "--controller", "pid:1,1,1", "--send", "volts"]);
    assert_eq!(o.status.code(), Some(2));
    // #15: `remote --log F` without --optimize wrote nothing and said nothing.
    for flag in [&["--log", "x.csv"][..], &["--best", "b.json"], &["--checkpoint", "ck"], &["--episodes"]] {
        let mut args = vec!["remote", "--port", "/dev/null", "--controller", "pid:1,1,1"];
        args.extend_from_slice(flag);
        let o = qfi(&args);
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(stderr(&o).trim(), format!("qfi: {}: only with --optimize", flag[0]));
    }
    let o = qfi(&["remote", "--port", "/dev/null", "--controller", "pid:1,1,1", "--reset", "seed"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("KEY=VALUE"));
}

fn data_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).map(|t| t.lines().skip(1).map(String::from).collect()).unwrap_or_default()
}

#[test]
fn a_killed_remote_optimisation_resumes_without_losing_a_candidate() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let args = |ck: &str, best: &str| {
        let mut v: Vec<String> = [
            "--controller",
            "fc:kb/cartpole/kb2.json",
            "--optimize",
            "kb",
            "--episodes",
            "--reset",
            "seed=3",
            "--cycles",
            "200",
            "--population",
            "6",
            "--generations",
            "4",
            "--timeout-ms",
            "3000",
            "--json",
        ]
        .map(String::from)
        .to_vec();
        v.extend(["--checkpoint".into(), ck.into(), "--best".into(), best.into()]);
        v
    };
    let mut robot = Robot::serve(&["--situation", "S1", "--fast"]);
    let run = |a: &[String]| {
        let mut v = vec!["remote".to_string(), "--port".into(), robot.port.clone()];
        v.extend_from_slice(a);
        let mut c = Command::new(env!("CARGO_BIN_EXE_qfi"));
        c.args(&v).current_dir(env!("CARGO_MANIFEST_DIR"));
        c
    };
    // Uninterrupted, twice, the first with a log of its generations.
    let a = run(&args(&d("ck-a"), &d("best-a.json"))).args(["--log", &d("ga.csv")]).output().unwrap();
    assert!(a.status.success(), "{}", stderr(&a));
    let a = json(&a);
    let generations = csv_rows(&dir.path().join("ga.csv"));
    assert_eq!(generations.iter().map(|g| g["generation"]).collect::<Vec<_>>(), [0.0, 1.0, 2.0, 3.0, 4.0]);
    let best_of_log = generations.iter().map(|g| g["best"]).fold(f64::INFINITY, f64::min);
    assert_eq!(best_of_log, a["best_fitness"].as_f64().unwrap());
    let c = run(&args(&d("ck-c"), &d("best-c.json"))).output().unwrap();
    assert!(c.status.success(), "{}", stderr(&c));
    assert_eq!(
        std::fs::read(d("best-c.json")).unwrap(),
        std::fs::read(d("best-a.json")).unwrap(),
        "two identical lockstep optimisations wrote different best KBs"
    );
    // Killed (SIGKILL: no chance to clean up) once 9 candidates are in its log, then resumed.
    let log_b = dir.path().join("ck-b").join("remote-evaluations.jsonl");
    let mut b = run(&args(&d("ck-b"), &d("best-b.json"))).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while data_lines(&log_b).len() < 9 {
        assert!(t0.elapsed() < Duration::from_secs(60), "the optimisation made no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    b.kill().unwrap();
    b.wait().unwrap();
    let before = data_lines(&log_b).len();
    assert!(before >= 9 && before < a["judged_on_robot"].as_u64().unwrap() as usize, "killed after {before}");
    let r = run(&args(&d("ck-b"), &d("best-b.json"))).output().unwrap();
    assert!(r.status.success(), "{}", stderr(&r));
    let r = json(&r);
    let _ = robot.child.kill();
    let _ = robot.child.wait();
    // Ends as the uninterrupted run did, to the bit and the byte.
    assert_eq!(r["best_fitness"], a["best_fitness"]);
    assert_eq!(r["best"], a["best"]);
    let (fa, fb) =
        (std::fs::read_to_string(d("best-a.json")).unwrap(), std::fs::read_to_string(d("best-b.json")).unwrap());
    let diff = fa.lines().zip(fb.lines()).find(|(x, y)| x != y);
    assert!(fa == fb, "the best KBs differ: {diff:?}");
    // And it is a KB the tools read.
    let show = qfi(&["kb", "show", &d("best-a.json")]);
    assert!(show.status.success(), "{}", stderr(&show));
    // No judged candidate was lost or judged twice: the logs hold the same candidates, and the
    // resumed run asked the robot only about the rest.
    let (mut la, mut lb) = (data_lines(&dir.path().join("ck-a").join("remote-evaluations.jsonl")), data_lines(&log_b));
    la.sort();
    lb.sort();
    assert_eq!(la, lb);
    assert_eq!(r["judged_on_robot"].as_u64().unwrap() as usize + before, la.len());
}

#[test]
fn a_qfi_scale_optimisation_runs_while_the_robot_keeps_running() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let best = dir.path().join("qfi-best.json");
    let robot = Robot::start(&["--situation", "S1", "--fast", "--reply-timeout-ms", "2000"]);
    let spec = "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json";
    let host = remote(
        &robot.port,
        &[
            "--controller",
            spec,
            "--optimize",
            "qfi-scale",
            "--cycles",
            "300",
            "--population",
            "4",
            "--generations",
            "2",
            "--timeout-ms",
            "3000",
            "--best",
            best.to_str().unwrap(),
            "--json",
        ],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    let (h, r) = (json(&host), robot.finish());
    assert_eq!(h["optimize"], "qfi-scale");
    assert!(h["judged_on_robot"].as_u64().unwrap() >= 4);
    // The file holds the best genome's scaling factors, nothing else changed.
    let written: Value = serde_json::from_str(&std::fs::read_to_string(&best).unwrap()).unwrap();
    assert_eq!(written["q"], h["best"]);
    let given: Value = serde_json::from_str(&std::fs::read_to_string("kb/cartpole/qfi.json").unwrap()).unwrap();
    for key in ["correlation", "decoding", "encoding", "dt", "ranges"] {
        assert_eq!(written[key], given[key], "{key}");
    }
    // Continuous: the robot was never reset except after a fall.
    assert_eq!(r["resets"], r["plant_failures"]);
    assert_eq!(r["episodes"].as_u64().unwrap(), 1 + r["plant_failures"].as_u64().unwrap());
    // The written config is a valid @CONFIG for the QFI controller.
    let c = format!("qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@{}", best.display());
    let sim = qfi(&["simulate", "--situation", "S1", "--duration", "2", "--controller", &c, "--json"]);
    assert!(sim.status.success(), "{}", stderr(&sim));
}

#[test]
fn the_inverted_pendulum_robot_runs_behind_the_link_as_in_the_simulator() {
    let _g = lock();
    let c = "pid:3,0.3,0.5";
    for s in ["R1", "R3"] {
        let sim = qfi(&["simulate", "--plant", "wip", "--situation", s, "--controller", c, "--json"]);
        let sim = json(&sim)["metrics"].clone();
        let robot = Robot::start(&["--plant", "wip", "--situation", s, "--fast", "--reply-timeout-ms", "2000"]);
        let host = remote(&robot.port, &["--controller", c, "--cycles", "2000", "--timeout-ms", "3000", "--json"]);
        assert!(host.status.success(), "{}", stderr(&host));
        let (h, r) = (json(&host), robot.finish());
        assert_eq!(h["robot"]["name"], "wip");
        assert_eq!(r["situation"], s);
        for key in ["ise", "iae", "failed", "t_end", "entropy_plant"] {
            assert_eq!(r["metrics"][key], sim[key], "{s}: {key}");
        }
        // R3's 0.035-s delay: the robot reports the fall and the host says so.
        assert_eq!(h["metrics"]["failed"], sim["failed"], "{s}");
    }
}

#[test]
fn a_plant_read_from_a_file_runs_behind_the_link_as_in_the_simulator() {
    let _g = lock();
    // The ball and beam in a design and a test situation: the robot sends its measured error,
    // one sensor; the host's PID closes the loop; the robot's plant sees what the simulator's
    // does, to the bit.
    let (p, c) = ("examples/plants/ballbeam.json", "pid:examples/plants/ballbeam/pid-b1.json");
    for s in ["B1", "T2"] {
        let sim = qfi(&["simulate", "--plant", p, "--situation", s, "--controller", c, "--json"]);
        let sim = json(&sim)["metrics"].clone();
        let log = tempfile::NamedTempFile::new().unwrap();
        let log = log.path().to_str().unwrap().to_string();
        let robot =
            Robot::start(&["--plant", p, "--situation", s, "--fast", "--reply-timeout-ms", "2000", "--log", &log]);
        // The host does not know this plant's servo limit: it is told.
        let args = ["--controller", c, "--u-max", "0.35", "--cycles", "1000", "--timeout-ms", "3000", "--json"];
        let host = remote(&robot.port, &args);
        assert!(host.status.success(), "{}", stderr(&host));
        let (h, r) = (json(&host), robot.finish());
        assert_eq!(
            (&h["robot"]["name"], &h["robot"]["sensors"]),
            (&serde_json::json!("ballbeam"), &serde_json::json!(1))
        );
        assert_eq!(r["situation"], s);
        for key in ["ise", "iae", "control_effort", "max_abs_error", "failed", "t_end", "entropy_plant"] {
            assert_eq!(r["metrics"][key], sim[key], "{s}: {key}");
        }
        let rows = csv_rows(Path::new(&log));
        assert_eq!(rows.len(), 1000);
        assert!(["r", "dr", "alpha", "y_error", "u"].iter().all(|k| rows[0].contains_key(*k)), "{:?}", rows[0].keys());
    }
}

#[test]
fn a_teaching_signal_found_on_the_robot_trains_a_kb() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts-robot.csv");
    let robot = Robot::start(&["--plant", "wip", "--situation", "R1", "--fast", "--reply-timeout-ms", "2000"]);
    let host = remote(
        &robot.port,
        &[
            "--controller",
            "pid:3,0.3,0.5",
            "--optimize",
            "teach",
            "--episodes",
            "--reset",
            "seed=2",
            "--cycles",
            "600",
            "--segments",
            "3",
            "--max-gains",
            "30,3,30",
            "--population",
            "6",
            "--generations",
            "2",
            "--timeout-ms",
            "3000",
            "--best",
            ts.to_str().unwrap(),
            "--json",
        ],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    let (h, r) = (json(&host), robot.finish());
    assert_eq!(h["optimize"], "teach");
    // Every candidate and the recording run started with RESET.
    assert_eq!(r["resets"].as_u64().unwrap(), h["judged_on_robot"].as_u64().unwrap() + 1);
    let text = std::fs::read_to_string(&ts).unwrap();
    assert!(text.contains("# source: control object: robot `wip`") && text.contains("# schedule: ["), "{text}");
    let signal = qfi::sco::teach::TeachingSignal::read(&ts, 100).unwrap();
    assert_eq!(signal.rows.len(), 600);
    // The schedule replays, and the chain trains a KB from the robot's signal.
    let kb = dir.path().join("kb.json");
    let train = qfi(&["sco", "train", "--ts", ts.to_str().unwrap(), "--out", kb.to_str().unwrap(), "--quiet"]);
    assert!(train.status.success(), "{}", stderr(&train));
    for c in [format!("schedule:{}", ts.display()), format!("fc:{}", kb.display())] {
        let o =
            qfi(&["simulate", "--plant", "wip", "--situation", "R1", "--duration", "3", "--controller", &c, "--json"]);
        assert!(o.status.success(), "{c}: {}", stderr(&o));
    }
}

#[test]
fn a_robot_whose_host_died_keeps_serving_the_next_one() {
    let _g = lock();
    // A short reply timeout, so that the robot goes on sending while nobody answers (the
    // default waits a second for a host that may only be slow).
    let mut robot = Robot::serve(&["--situation", "S1", "--fast", "--reply-timeout-ms", "5", "--sessions", "2"]);
    let port = robot.port.clone();
    let mut first = Command::new(env!("CARGO_BIN_EXE_qfi"))
        .args(["remote", "--port", &port, "--controller", "pid:kb/cartpole/pid-s1.json", "--cycles", "100000000"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    first.kill().unwrap();
    first.wait().unwrap();
    // Nobody reads the port: the robot goes on. (Whether its frames also overflow the
    // pseudo-terminal's queue in this time depends on what the killed host left unread: on
    // one run in two they did not, so `frames_unread > 0` is no claim this test can make; the
    // write that finds nobody reading is tested in `link::transport`.)
    std::thread::sleep(Duration::from_millis(2500));
    let host = remote(
        &port,
        &["--controller", "pid:kb/cartpole/pid-s1.json", "--cycles", "500", "--timeout-ms", "2000", "--json"],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    assert_eq!(json(&host)["cycles"], 500);
    let status = robot.child.wait().unwrap();
    assert!(status.success());
    let mut rest = String::new();
    robot.out.read_to_string(&mut rest).unwrap();
    let r: Value = serde_json::from_str(rest.trim()).unwrap();
    assert_eq!(r["sessions"], 2);
    assert_eq!(r["stops"], 1, "{r}");
}

/// #15: a reboot mid-session made the host integrate across the restart of the robot's time
/// (ISE −0.026, exit 0). The metrics are now the last episode's, and the record says which
/// episode each row is of, its time increasing within each.
#[test]
fn a_reboot_gives_the_metrics_of_one_episode_never_negative_ones() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("host.csv");
    let robot = Robot::start(&["--situation", "S1", "--fast", "--reset-at", "500"]);
    let host = remote(
        &robot.port,
        &["--controller", "pid:120,12,30", "--cycles", "2000", "--json", "--out", out.to_str().unwrap()],
    );
    assert!(host.status.success(), "{}", stderr(&host));
    let h = json(&host);
    robot.finish();
    assert_eq!((h["episodes"].as_u64(), h["robot_resets"].as_u64()), (Some(2), Some(1)), "{h}");
    let m = &h["metrics"];
    for k in ["ise", "iae", "ise_dtheta", "iae_dtheta", "control_effort", "t_end"] {
        let v = m[k].as_f64().unwrap();
        assert!(v.is_finite() && v >= 0.0, "{k} = {v}");
    }
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 2000);
    let last: Vec<_> = rows.iter().filter(|r| r["episode"] == 1.0).collect();
    assert!(last.len() >= 1400, "{} rows in the second episode", last.len());
    assert!((m["t_end"].as_f64().unwrap() - last.last().unwrap()["t"]).abs() < 1e-9);
    for w in rows.windows(2) {
        if w[0]["episode"] == w[1]["episode"] {
            assert!(w[1]["t"] > w[0]["t"], "time not increasing within an episode");
        }
    }
}

/// #15: lockstep sessions differed from run to run (stale commands, 6 ISEs of 8). Two identical
/// sessions under heavy faults and three reboots now give the same bytes, and every metric of
/// the (last) episode is finite and non-negative.
#[test]
fn lockstep_sessions_under_faults_and_reboots_are_the_same_bytes() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = dir.path().join(name);
        let robot = Robot::start(&[
            "--situation",
            "S1",
            "--fast",
            "--corrupt-rate",
            "0.3",
            "--drop-rate",
            "0.2",
            "--reset-at",
            "4000,9000,15000",
        ]);
        let host = remote(
            &robot.port,
            &[
                "--controller",
                "pid:kb/cartpole/pid-s1.json",
                "--cycles",
                "20000",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(host.status.success(), "{}", stderr(&host));
        let r = robot.finish();
        assert_eq!(r["reboots"], 3, "{r}");
        (json(&host), std::fs::read(&out).unwrap())
    };
    let (h1, a) = run("a.csv");
    let (h2, b) = run("b.csv");
    assert!(a == b, "two identical lockstep sessions wrote different records");
    assert_eq!(h1["metrics"], h2["metrics"]);
    assert_eq!(h1["episodes"], 4);
    for k in ["ise", "iae", "ise_dtheta", "iae_dtheta", "control_effort"] {
        let v = h1["metrics"][k].as_f64().unwrap();
        assert!(v.is_finite() && v >= 0.0, "{k} = {v}");
    }
    assert!(h1["bad_frames"].as_u64().unwrap() > 1000, "{h1}");
}

/// #15: paced sessions died at the README's own fault rates (a silence of two periods was
/// the limit). The default limit has margin for lost frames and scheduling hiccups.
#[test]
fn a_paced_session_at_the_readme_fault_rates_completes() {
    let _g = lock();
    let robot = Robot::start(&["--situation", "S1", "--corrupt-rate", "0.05", "--drop-rate", "0.02"]);
    let host = remote(&robot.port, &["--controller", "pid:kb/cartpole/pid-s1.json", "--cycles", "2000", "--json"]);
    assert!(host.status.success(), "{}", stderr(&host));
    assert_eq!(json(&host)["cycles"], 2000);
    robot.finish();
}

/// #35 item 15: `robot --pty --fast --wire --baud 1` ignored SIGTERM while it slept through a
/// frame's wire time. The line speed is at least 50 baud, and the emulator looks at its
/// interrupt every 20 ms of any wait: at 50 baud a 400-byte line's 80 s of wire time ends on
/// SIGTERM at once.
#[test]
fn sigterm_ends_the_emulator_within_a_frame_at_any_baud() {
    let _g = lock();
    let o = qfi(&["robot", "--pty", "--fast", "--wire", "--baud", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--baud: expected a line speed of 50..=4000000 baud, found 1"), "{}", stderr(&o));
    let mut robot = Robot::serve(&["--wire", "--baud", "50"]);
    let mut port = std::fs::OpenOptions::new().write(true).open(&robot.port).unwrap();
    use std::io::Write;
    writeln!(port, "{}", "x".repeat(400)).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let sent = Instant::now();
    // SAFETY: kill sends a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(robot.child.id() as i32, libc::SIGTERM) }, 0);
    let deadline = sent + Duration::from_secs(3);
    let status = loop {
        if let Some(s) = robot.child.try_wait().unwrap() {
            break Some(s);
        }
        if Instant::now() > deadline {
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(status.is_some(), "the robot was still running 3 s after SIGTERM");
}

/// #35 item 14: `remote --reset $'seed=1d\nSTOP'` put a newline on the wire (its checksum valid,
/// so the robot received an injected `STOP`), and a 5,000-digit seed gave "robot went silent".
/// Keys and values that go into a frame are checked first: one line, exit 2, nothing sent.
#[test]
fn reset_parameters_that_cannot_go_on_the_wire_are_refused_before_anything_is_sent() {
    let long = format!("seed={}", "9".repeat(5000));
    for (reset, expected) in [
        ("seed=1d\nSTOP", "seed: value `1d\\nSTOP`"),
        ("seed=1\r", "seed: value `1\\r`"),
        ("seed=\u{202e}1", "printable ASCII"),
        ("seed=1*FF", "without spaces, `=` or `*`"),
        (long.as_str(), "(5000 bytes)"),
        ("se ed=1", "key `se ed`"),
        ("=1", "key ``"),
        ("seed", "expected KEY=VALUE"),
    ] {
        let o = remote("/nonexistent/port", &["--controller", "pid:1,1,1", "--reset", reset]);
        assert_eq!(o.status.code(), Some(2), "{reset:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(expected) && err.trim_end().lines().count() == 1, "{reset:?}: {err}");
    }
    // Many good parameters whose frame would not fit a line.
    let many: Vec<String> = (0..20).map(|k| format!("--reset=key{k}={}", "7".repeat(30))).collect();
    let mut args = vec!["remote", "--port", "/nonexistent/port", "--controller", "pid:1,1,1"];
    args.extend(many.iter().map(String::as_str));
    let o = qfi(&args);
    assert!(stderr(&o).contains("over a line's 512"), "{}", stderr(&o));
}
