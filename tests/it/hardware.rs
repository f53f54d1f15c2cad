//! The link against a real robot (or any device speaking the protocol) on a serial port:
//! `QFI_ROBOT_PORT=/dev/ttyUSB0 [QFI_ROBOT_BAUD=115200] [QFI_ROBOT_CONTROLLER=SPEC]
//! cargo test --release --features hardware-tests --test it hardware::`. The default controller is
//! `pid:0,0,0` (no force at all): the test checks the link, not the robot's balance.
use crate::common;

use common::{qfi, stderr, stdout};

#[test]
fn a_session_with_the_robot_on_the_serial_port() {
    let port = std::env::var("QFI_ROBOT_PORT").expect("set QFI_ROBOT_PORT to the robot's serial port");
    let baud = std::env::var("QFI_ROBOT_BAUD").unwrap_or_else(|_| "115200".into());
    let spec = std::env::var("QFI_ROBOT_CONTROLLER").unwrap_or_else(|_| "pid:0,0,0".into());
    let o = qfi(&["remote", "--port", &port, "--baud", &baud, "--controller", &spec, "--cycles", "400", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["cycles"], 400);
    assert_eq!(v["timeouts"], 0);
    // A healthy cable loses or garbles (almost) nothing.
    assert!(v["bad_frames"].as_u64().unwrap() + v["missed"].as_u64().unwrap() <= 4, "{v}");
    eprintln!(
        "robot {} v{} ({} ms): host work p99 {} µs, latency p99 {} µs",
        v["robot"]["name"], v["robot"]["version"], v["robot"]["period_ms"], v["work_us_p99"], v["latency_us_p99"]
    );
}
