//! The reference firmware (`examples/firmware`, portable C) built for the host with `cc` and run
//! against `qfi remote` over a pseudo-terminal: the two sides of the protocol tested together,
//! with the host in the loop and with the QFI controller `qfi gate export-c` generates on board.

use crate::common;

use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use common::{qfi, stderr, stdout};
use qfi::link::codec::{HostFrame, Line, RobotFrame};
use qfi::link::transport::{LineLink, Received, open};
use serde_json::Value;

static SERIAL: Mutex<()> = Mutex::new(());

/// The shipped QFI controller, as `qfi simulate --controller` names it.
const QFI: &str = "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json";

/// Builds the firmware (warnings are errors: it must stay clean C99) as `out`, with `extra`
/// arguments to the compiler.
fn build(out: &str, extra: &[&str]) -> PathBuf {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/firmware");
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(out);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let o = Command::new(&cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-o"])
        .arg(&out)
        .args(["qfi_link.c", "firmware.c", "host_main.c"])
        .args(extra)
        .arg("-lm")
        .current_dir(&src)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
    assert!(o.status.success(), "the firmware does not build:\n{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The firmware with the host in the loop, built once per test run.
fn firmware() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| build("firmware-host", &[]))
}

/// The firmware with the shipped QFI controller on board in `real` arithmetic: the README's
/// commands, `qfi gate export-c` then `cc -DQFI_ONBOARD=qfi_controller`.
fn build_onboard(real: &str) -> PathBuf {
    let generated = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("onboard-qfi-{real}"));
    let o = qfi(&[
        "gate",
        "export-c",
        "kb/cartpole/qfi.json",
        "--kbs",
        "kb/cartpole/kb1.json,kb/cartpole/kb2.json",
        "--real",
        real,
        "--out",
        generated.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let include = format!("-I{}", generated.display());
    let module = generated.join("qfi_controller.c");
    build(&format!("firmware-host-qfi-{real}"), &["-DQFI_ONBOARD=qfi_controller", &include, module.to_str().unwrap()])
}

/// [`build_onboard`] in double, once per test run.
fn firmware_qfi() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| build_onboard("double"))
}

struct Firmware {
    child: Child,
    port: String,
    out: BufReader<std::process::ChildStdout>,
}

/// A test that fails must not leave its device process running (it would hold the test
/// harness's pipes open).
impl Drop for Firmware {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Firmware {
    fn start(args: &[&str]) -> Firmware {
        Firmware::start_built(firmware(), args)
    }

    fn start_built(bin: &PathBuf, args: &[&str]) -> Firmware {
        let mut child = Command::new(bin).arg("--once").args(args).stdout(Stdio::piped()).spawn().unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut port = String::new();
        out.read_line(&mut port).unwrap();
        Firmware { child, port: port.trim().to_string(), out }
    }

    fn finish(mut self) -> Value {
        assert!(self.child.wait().unwrap().success());
        let mut rest = String::new();
        self.out.read_to_string(&mut rest).unwrap();
        serde_json::from_str(rest.trim()).unwrap_or_else(|e| panic!("firmware summary `{rest}`: {e}"))
    }
}

fn remote(port: &str, args: &[&str]) -> Value {
    let mut a = vec!["remote", "--port", port, "--timeout-ms", "3000", "--json"];
    a.extend_from_slice(args);
    let o = qfi(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(stdout(&o).trim()).unwrap()
}

#[test]
fn the_c_firmware_and_qfi_remote_control_the_cart_pole_together() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sim = qfi(&["simulate", "--situation", "S0", "--controller", "fc:kb/cartpole/kb1.json", "--json"]);
    let sim: Value = serde_json::from_str(stdout(&sim).trim()).unwrap();
    let sim_ise = sim["metrics"]["ise"].as_f64().unwrap();
    let mut ise = Vec::new();
    for send in ["force", "gains"] {
        let fw = Firmware::start(&["--fast", "--reply-timeout-ms", "2000"]);
        let h = remote(&fw.port, &["--controller", "fc:kb/cartpole/kb1.json", "--cycles", "4000", "--send", send]);
        let f = fw.finish();
        assert_eq!(h["robot"]["name"], "cartpole-fw");
        assert_eq!(h["cycles"], 4000);
        assert_eq!(h["bad_frames"], 0);
        assert_eq!(h["missed"], 0);
        assert_eq!(f["applied"], 4000, "{send}: {f}");
        assert_eq!(f["bad_frames"], 0);
        assert_eq!(h["metrics"]["failed"], false);
        let v = h["metrics"]["ise"].as_f64().unwrap();
        // The C plant is the paper's cart-pole too: the same run as the simulator's, up to the
        // host's 5-ms sampling of the ISE.
        assert!((v - sim_ise).abs() < 1e-3 * sim_ise, "{send}: ISE {v} vs simulator {sim_ise}");
        ise.push(v);
    }
    // K frames: the firmware's own PID computes exactly what the host's would have.
    assert_eq!(ise[0], ise[1]);
}

#[test]
fn the_boards_own_pid_runs_the_core_it_is_built_with() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // FC1 stating conditional integration (DESIGN §4.2): the host's fuzzy PID when it sends the
    // force, the board's PID at the gains it sends otherwise.
    let dir = tempfile_dir("fw-core");
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string("kb/cartpole/kb1.json").unwrap()).unwrap();
    doc["pid"] = serde_json::json!({"anti_windup": "conditional"});
    let kb = dir.join("kb1-conditional.json");
    std::fs::write(&kb, doc.to_string()).unwrap();
    let spec = format!("fc:{}", kb.display());
    let session = |board: &[&str], send: &str| {
        let mut args = vec!["--fast", "--reply-timeout-ms", "2000"];
        args.extend_from_slice(board);
        let fw = Firmware::start(&args);
        let h = remote(&fw.port, &["--controller", &spec, "--cycles", "4000", "--send", send]);
        let f = fw.finish();
        assert_eq!(f["applied"], 4000, "{board:?} {send}: {f}");
        h["metrics"]["ise"].as_f64().unwrap()
    };
    let host = session(&[], "force");
    let board = session(&["--pid-anti-windup", "conditional"], "gains");
    let default_board = session(&[], "gains");
    assert_eq!(board, host, "the board's conditional integration is the host's");
    assert_ne!(default_board, host, "the default core's board is another loop");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_c_firmware_rejects_bad_frames_and_its_watchdog_zeroes_the_actuator() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // 100-ms periods: the test answers well inside a period even on a loaded machine (the pole,
    // upright at the start, has not fallen by the end).
    let fw = Firmware::start(&["--period-ms", "100", "--theta0-deg", "0"]);
    let mut link = LineLink::new(open(&fw.port, 115_200).unwrap());
    let soon = || Instant::now() + Duration::from_secs(2);
    let next = |link: &mut LineLink<_>| match link.next_line(soon()).unwrap() {
        Received::Line(Line::Text(t)) => RobotFrame::decode(&t).unwrap(),
        other => panic!("expected a frame, got {other:?}"),
    };
    link.send(&HostFrame::Hello { version: "test".into() }.encode()).unwrap();
    assert!(matches!(next(&mut link), RobotFrame::Hello { sensors: 4, actuators: 1, period_ms: 100, .. }));
    // Sample 0: a command with one flipped character, then garbage, an overlong line, a valid
    // command for the wrong sample: all refused; the firmware holds (0 N) and goes on.
    assert!(matches!(next(&mut link), RobotFrame::Sensors { seq: 0, .. }));
    let mut bad = HostFrame::Command { seq: 0, u: vec![4.0] }.encode().into_bytes();
    bad[3] ^= 0x01;
    link.send_bytes(&bad).unwrap();
    link.send("hello there\n").unwrap();
    link.send(&format!("U 0 {}*00\n", "1".repeat(400))).unwrap();
    link.send(&HostFrame::Command { seq: 7, u: vec![4.0] }.encode()).unwrap();
    // Samples 1-3 get no command at all: with sample 0, held twice, then the watchdog's zero
    // twice; sample 4's command is applied.
    for k in 1..=4 {
        assert!(matches!(next(&mut link), RobotFrame::Sensors { seq, .. } if seq == k));
    }
    link.send(&HostFrame::Command { seq: 4, u: vec![1.0] }.encode()).unwrap();
    assert!(matches!(next(&mut link), RobotFrame::Sensors { seq: 5, .. }));
    link.send(&HostFrame::Stop.encode()).unwrap();
    let f = fw.finish();
    assert_eq!(f["bad_frames"], 3, "{f}");
    assert_eq!(f["stale"], 1, "{f}");
    assert_eq!(f["applied"], 1, "{f}");
    assert_eq!(f["held"], 2, "{f}");
    assert_eq!(f["watchdog_zero"], 2, "{f}");
    assert_eq!(f["cycles"], 5, "{f}");
    assert_eq!(f["stops"], 1);
}

/// A `qfi simulate` run in S0 with its trace: the metrics and the rows.
fn simulate(controller: &str, trace: &std::path::Path) -> (Value, Vec<Vec<f64>>, Vec<String>) {
    let o =
        qfi(&["simulate", "--situation", "S0", "--controller", controller, "--json", "--out", trace.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    let (columns, rows) = read_csv(trace);
    (v, rows, columns)
}

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let columns: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    (columns, rows)
}

fn column(columns: &[String], name: &str) -> usize {
    columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column `{name}` in {columns:?}"))
}

/// The plant's metrics in the firmware's summary against `qfi simulate`'s, relative to
/// max(1, |x|): every DESIGN §3 metric the plant can see.
fn assert_plant_metrics(fw: &Value, sim: &Value, what: &str) {
    let plant = &fw["plant"];
    assert_eq!(plant["window_complete"], true, "{what}: {fw}");
    let (a, b) = (&plant["metrics"], &sim["metrics"]);
    for key in [
        "ise",
        "iae",
        "ise_dtheta",
        "iae_dtheta",
        "control_effort",
        "entropy_plant",
        "max_abs_theta_deg",
        "final_abs_theta_deg",
        "t_end",
    ] {
        let (x, y) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{what}: {key} {x} on the firmware, {y} in qfi simulate");
    }
    for key in ["failed", "failure", "settled"] {
        assert_eq!(a[key], b[key], "{what}: {key}");
    }
}

#[test]
fn the_generated_qfi_controller_runs_on_board_and_gives_qfi_simulates_metrics() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile_dir("onboard");
    let (sim, trace, tcols) = simulate(QFI, &dir.join("sim.csv"));
    // 4,001 reported samples: the 4,000 of a 20-s run and the one after its last period.
    let fw = Firmware::start_built(firmware_qfi(), &["--fast"]);
    let rec = dir.join("record.csv");
    let h = remote(&fw.port, &["--onboard", "--cycles", "4001", "--out", rec.to_str().unwrap()]);
    let f = fw.finish();
    assert_eq!(f["onboard"], "qfi_controller");
    assert_eq!(h["onboard"], true);
    assert_eq!(h["controller"], "onboard");
    assert_eq!(h["cycles"], 4001);
    assert_eq!(h["bad_frames"], 0);
    assert_eq!(h["missed"], 0);
    // The host only supervised: HELLO and STOP went out, not one command.
    assert_eq!(f["applied"], 0, "{f}");
    assert_eq!(f["stale"], 0, "{f}");
    assert!(f["onboard_samples"].as_u64().unwrap() >= 4001, "{f}");
    assert_eq!(f["onboard_pid_samples"], 0);
    assert_plant_metrics(&f, &sim, "QFI on board");
    // Sample by sample, what the board reported is the simulator's run: the state at every
    // sample, and the force and fused gains of every one of the 4,000 control samples.
    let (rcols, record) = read_csv(&rec);
    assert_eq!(record.len(), trace.len());
    for (name, rows) in [
        ("theta", trace.len()),
        ("dtheta", trace.len()),
        ("z", trace.len()),
        ("dz", trace.len()),
        ("u", 4000),
        ("kp", 4000),
        ("kd", 4000),
        ("ki", 4000),
    ] {
        let (i, j) = (column(&rcols, name), column(&tcols, name));
        for k in 0..rows {
            let (a, b) = (record[k][i], trace[k][j]);
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{name} at sample {k}: {a} on board, {b} in qfi simulate"
            );
        }
    }
    // The host's own account, from the samples alone, is the same run up to its 5-ms grid.
    let (x, y) = (h["metrics"]["ise"].as_f64().unwrap(), sim["metrics"]["ise"].as_f64().unwrap());
    assert!((x - y).abs() < 1e-3 * y, "host ISE {x} vs {y}");
    assert!(h["metrics"]["entropy_controller"].is_null());

    // K: the board's own PID at the QFI's mean gains, an episode from RESET on — the
    // mean-gains baseline on the same board, equal to `qfi simulate`'s fixed PID.
    let g = &sim["metrics"]["gain_mean"];
    let gains: Vec<f64> = ["kp", "kd", "ki"].iter().map(|k| g[*k].as_f64().unwrap()).collect();
    let spec = format!("pid:{},{},{}", gains[0], gains[1], gains[2]);
    let (sim_pid, _, _) = simulate(&spec, &dir.join("sim-pid.csv"));
    let fw = Firmware::start_built(firmware_qfi(), &["--fast"]);
    let rec = dir.join("record-pid.csv");
    let pid = format!("{},{},{}", gains[0], gains[1], gains[2]);
    let h = remote(&fw.port, &["--onboard", "--onboard-pid", &pid, "--cycles", "4001", "--out", rec.to_str().unwrap()]);
    let f = fw.finish();
    assert_eq!(h["controller"], format!("onboard-pid:{pid}"));
    assert_eq!(f["resets"], 1, "{f}");
    assert_plant_metrics(&f, &sim_pid, "the board's PID after K");
    let (rcols, record) = read_csv(&rec);
    assert_eq!(record.len(), 4001);
    for (k, name) in ["kp", "kd", "ki"].iter().enumerate() {
        let i = column(&rcols, name);
        assert!(record.iter().all(|r| r[i] == gains[k]), "{name} on board after K");
    }
    // The baselines differ: these are two controllers, not one run twice.
    assert_ne!(sim_pid["metrics"]["ise"], sim["metrics"]["ise"]);

    // In float the gate marks another state at a few samples (the gains jump there), but the
    // run is the same to within 1 % in ISE and IAE (measured: 0.02 %, 0.07 %; the README).
    let fw = Firmware::start_built(&build_onboard("float"), &["--fast"]);
    remote(&fw.port, &["--onboard", "--cycles", "4001"]);
    let f = fw.finish();
    let m = &f["plant"]["metrics"];
    assert_eq!(m["failed"], false);
    assert_eq!(m["settled"], true);
    for key in ["ise", "iae"] {
        let (x, y) = (m[key].as_f64().unwrap(), sim["metrics"][key].as_f64().unwrap());
        assert!((x - y).abs() < 0.01 * y, "float on board: {key} {x} vs {y}");
        assert_ne!(x, y, "float on board: {key} equal to double's");
    }
}

#[test]
fn an_onboard_board_in_real_time_logs_every_nth_sample_and_refuses_host_commands() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // On its own 5-ms clock, reporting every 4th sample (a 115200-baud line carries about one
    // S+A pair per 13 ms): 50 reports cover 197 samples, the 147 between them unreported.
    let fw = Firmware::start_built(firmware_qfi(), &["--log-every", "4"]);
    let h = remote(&fw.port, &["--onboard", "--cycles", "50"]);
    let f = fw.finish();
    assert_eq!(h["cycles"], 50);
    assert_eq!(h["missed"], 147, "{h}");
    assert_eq!(h["bad_frames"], 0);
    assert_eq!(h["metrics"]["failed"], false);
    assert!(f["onboard_samples"].as_u64().unwrap() >= 197, "{f}");
    // A host that tries to drive it is told the robot drives itself, and so is one that
    // supervises a robot without a controller on board; both exit 1 with one line.
    let fw = Firmware::start_built(firmware_qfi(), &["--fast"]);
    let o = qfi(&["remote", "--port", &fw.port, "--controller", "pid:100,10,1", "--cycles", "100"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("runs its controller on board"), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim().lines().count(), 1);
    drop(fw);
    let fw = Firmware::start(&[]);
    let o = qfi(&["remote", "--port", &fw.port, "--onboard", "--cycles", "100"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("reports no A frames"), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim().lines().count(), 1);
    // What only a host-side controller uses is refused before any port is opened: exit 2, one
    // line naming the flag.
    for (flags, named) in [
        (&["--send", "gains"][..], "--send"),
        (&["--u-max", "5"][..], "--u-max"),
        (&["--keep-warm-us", "100"][..], "--keep-warm-us"),
        (&["--onboard-pid", "1,2"][..], "--onboard-pid"),
        (&["--optimize", "kb"][..], "--optimize"),
        (&["--controller", "pid:1,0,0"][..], "--controller"),
    ] {
        let mut args = vec!["remote", "--port", "/nonexistent/port", "--onboard"];
        args.extend_from_slice(flags);
        let o = qfi(&args);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(named), "{flags:?}: {}", stderr(&o));
    }
    // A firmware generated for one period refuses another.
    let o = Command::new(firmware_qfi()).args(["--period-ms", "10"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("generated for 5 ms"));
}

/// A fresh directory under the test target's scratch space.
fn tempfile_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("firmware-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
