//! The reference firmware (`examples/firmware`, portable C) built for the host with `cc` and run
//! against `qfi remote` over a pseudo-terminal: the two sides of the protocol tested together.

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

/// Builds the firmware once per test run (warnings are errors: it must stay clean C99).
fn firmware() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/firmware");
        let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("firmware-host");
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
        let o = Command::new(&cc)
            .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-o"])
            .arg(&out)
            .args(["qfi_link.c", "firmware.c", "host_main.c", "-lm"])
            .current_dir(&src)
            .output()
            .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
        assert!(o.status.success(), "the firmware does not build:\n{}", String::from_utf8_lossy(&o.stderr));
        out
    })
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
        let mut child = Command::new(firmware()).arg("--once").args(args).stdout(Stdio::piped()).spawn().unwrap();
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
