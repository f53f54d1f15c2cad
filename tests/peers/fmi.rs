//! FMPy, an independent FMI implementation, on the FMUs qfi writes and builds: it validates
//! them; it runs the exported controllers on qfi's records and gets qfi's numbers; as the
//! master of a closed loop of qfi's QFI controller FMU and the project's cart-pole FMU it gets
//! `qfi simulate`'s trajectory; and the FMUs' C compiles against the standard's own headers.
//! The scripts FMPy runs are in `tests/peers/fmi/`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::peers::{fmpy_headers, fmpy_venv};
use crate::common::{qfi, stderr};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn kb(name: &str) -> String {
    root().join("kb/cartpole").join(name).display().to_string()
}

fn ok(args: &[&str]) {
    let o = qfi(args);
    assert!(o.status.success(), "qfi {}: {}", args.join(" "), stderr(&o));
}

/// The FMUs qfi writes: the FC alone in both arithmetics, the fuzzy PID, the QFI controller
/// in both arithmetics, and the cart-pole FMU it builds.
fn fmus(dir: &Path) -> Vec<PathBuf> {
    let out = |n: &str| dir.join(n).display().to_string();
    let kbs = format!("{},{}", kb("kb1.json"), kb("kb2.json"));
    ok(&["kb", "export-fmu", &kb("kb1.json"), "--out", &out("fc1.fmu")]);
    ok(&["kb", "export-fmu", &kb("kb2.json"), "--real", "float", "--out", &out("fc2_float.fmu")]);
    ok(&["kb", "export-fmu", &kb("kb2.json"), "--controller", "--out", &out("fpid.fmu")]);
    ok(&["gate", "export-fmu", &kb("qfi.json"), "--kbs", &kbs, "--units", "rad,N", "--out", &out("qfi_cartpole.fmu")]);
    ok(&["gate", "export-fmu", &kb("qfi.json"), "--kbs", &kbs, "--real", "float", "--out", &out("qfi_float.fmu")]);
    let src = root().join("examples/fmu/cartpole").display().to_string();
    ok(&["fmu", "build", &src, "--out", &out("cartpole.fmu")]);
    ["fc1", "fc2_float", "fpid", "qfi_cartpole", "qfi_float", "cartpole"]
        .iter()
        .map(|n| dir.join(format!("{n}.fmu")))
        .collect()
}

/// Runs a script of `tests/peers/fmi/` with FMPy's Python; its stdout.
fn fmpy_script(script: &str, args: &[&str]) -> String {
    let o = Command::new(fmpy_venv().join("bin/python"))
        .arg(root().join("tests/peers/fmi").join(script))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{script} {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

pub fn fmpy_validates_every_fmu_qfi_writes() {
    let dir = tempfile::tempdir().unwrap();
    for fmu in fmus(dir.path()) {
        let o = Command::new(fmpy_venv().join("bin/fmpy")).arg("validate").arg(&fmu).output().unwrap();
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success() && said.contains("No problems found"),
            "fmpy validate {}: {said}{}",
            fmu.display(),
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

pub fn fmpy_runs_the_exported_controllers_as_qfi_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fmus(d);
    let path = |n: &str| d.join(n).display().to_string();
    // The QFI controller over S1's 20 s, the fuzzy PID over S2's: every output FMPy records.
    let qfi_spec = format!("qfi:{},{}@{}", kb("kb1.json"), kb("kb2.json"), kb("qfi.json"));
    let fc_spec = format!("fc:{}", kb("kb2.json"));
    let cases: [(&str, &str, &str, &[&str]); 2] = [
        (
            "qfi_cartpole.fmu",
            "S1",
            &qfi_spec,
            &[
                "u=u",
                "kp=kp",
                "kd=kd",
                "ki=ki",
                "fc1_kp=kp1",
                "fc1_kd=kd1",
                "fc1_ki=ki1",
                "fc2_kp=kp2",
                "fc2_kd=kd2",
                "fc2_ki=ki2",
            ],
        ),
        ("fpid.fmu", "S2", &fc_spec, &["u=u", "kp=kp", "kd=kd", "ki=ki"]),
    ];
    for (fmu, situation, spec, pairs) in cases {
        let record = path(&format!("{situation}.csv"));
        ok(&["simulate", "--situation", situation, "--controller", spec, "--out", &record]);
        let mut args = vec!["controller", &path(fmu) as &str, &record, "0.005"]
            .into_iter()
            .map(str::to_string)
            .collect::<Vec<_>>();
        args.extend(pairs.iter().map(|p| p.to_string()));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let v: serde_json::Value = serde_json::from_str(&fmpy_script("replay.py", &refs)).unwrap();
        eprintln!("{fmu} in FMPy over {situation}: {v}");
        assert_eq!(v["rows"], 4000, "{v}");
        for p in pairs {
            let var = p.split('=').next().unwrap();
            let w = v[var].as_f64().unwrap();
            assert!(w <= 1e-12, "{fmu} {var}: FMPy's run differs from qfi simulate by {w:e}");
        }
        assert_eq!(v["state_roundtrip"].as_f64(), Some(0.0), "{fmu}: a restored FMU state steps otherwise: {v}");
    }
    // The QFI controller rebuilt from the C it carries by FMPy (`fmpy compile`: CMake and the
    // host's compiler), as a user on another platform would, gives the same numbers.
    let rebuilt = path("rebuilt.fmu");
    std::fs::copy(path("qfi_cartpole.fmu"), &rebuilt).unwrap();
    let venv_bin = fmpy_venv().join("bin");
    let search = format!("{}:{}", venv_bin.display(), std::env::var("PATH").unwrap_or_default());
    let o = Command::new(venv_bin.join("fmpy")).args(["compile", &rebuilt]).env("PATH", search).output().unwrap();
    assert!(
        o.status.success(),
        "fmpy compile: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let record = path("S1.csv");
    let v: serde_json::Value =
        serde_json::from_str(&fmpy_script("replay.py", &["controller", &rebuilt, &record, "0.005", "u=u", "kp=kp"]))
            .unwrap();
    eprintln!("qfi_cartpole.fmu rebuilt by fmpy compile: {v}");
    for var in ["u", "kp"] {
        assert!(v[var].as_f64().unwrap() <= 1e-12, "the rebuilt FMU's {var} differs: {v}");
    }
    // The FC alone against kb eval on a grid.
    let fld = path("grid.fld");
    ok(&["kb", "eval", &kb("kb1.json"), "--values", "4096", "--decimals", "17", "--out", &fld]);
    let v: serde_json::Value =
        serde_json::from_str(&fmpy_script("replay.py", &["fc", &path("fc1.fmu"), &fld])).unwrap();
    eprintln!("fc1.fmu in FMPy: {v}");
    assert!(v["rows"].as_u64().unwrap() > 3000, "{v}");
    assert!(v["relative"].as_f64().unwrap() <= 1e-12, "{v}");
}

/// The largest difference of columns `cols` between two CSV files, row for row (`rows` of
/// each at least).
fn largest_difference(a: &str, b: &str, cols: &[&str], rows: usize) -> f64 {
    let read = |p: &str| -> (Vec<String>, Vec<Vec<f64>>) {
        let text = std::fs::read_to_string(p).unwrap();
        let mut l = text.lines();
        let h = l.next().unwrap().split(',').map(str::to_string).collect();
        (h, l.map(|r| r.split(',').map(|x| x.parse().unwrap()).collect()).collect())
    };
    let ((ha, ra), (hb, rb)) = (read(a), read(b));
    assert!(ra.len() >= rows && rb.len() >= rows, "{a}: {} rows, {b}: {} rows", ra.len(), rb.len());
    let mut worst = 0.0f64;
    for c in cols {
        let (i, j) = (ha.iter().position(|h| h == c).unwrap(), hb.iter().position(|h| h == c).unwrap());
        for (x, y) in ra.iter().zip(&rb).take(rows) {
            worst = worst.max((x[i] - y[j]).abs());
        }
    }
    worst
}

pub fn fmpy_closes_the_loop_of_qfis_controller_and_cartpole_fmus_as_qfi_simulate_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fmus(d);
    let path = |n: &str| d.join(n).display().to_string();
    // S0: no disturbance, delay or noise, so that a master outside qfi has every input.
    let record = path("s0.csv");
    let spec = format!("qfi:{},{}@{}", kb("kb1.json"), kb("kb2.json"), kb("qfi.json"));
    ok(&["simulate", "--situation", "S0", "--controller", &spec, "--out", &record]);
    let looped = path("loop.csv");
    fmpy_script(
        "closed_loop.py",
        &["loop", &path("cartpole.fmu"), &path("qfi_cartpole.fmu"), "20", "0.005", "0.001", &looped],
    );
    let w = largest_difference(&record, &looped, &["t", "theta", "dtheta", "z", "dz", "u"], 4000);
    eprintln!("FMPy's closed loop against qfi simulate over 20 s: largest difference {w:e}");
    assert!(w <= 1e-9, "FMPy's closed loop differs from qfi simulate by {w:e}");
    // The cart-pole FMU alone in FMPy under the forces qfi applied.
    let forced = path("forces.csv");
    fmpy_script("closed_loop.py", &["forces", &path("cartpole.fmu"), &record, "0.005", &forced]);
    let w = largest_difference(&record, &forced, &["t", "theta", "dtheta", "z", "dz"], 4001);
    eprintln!("the cart-pole FMU in FMPy under qfi's forces: largest difference {w:e}");
    assert!(w <= 1e-9, "the cart-pole FMU in FMPy differs from qfi simulate by {w:e}");
}

pub fn the_fmus_c_compiles_against_the_standards_own_headers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let headers = fmpy_headers().expect("FMPy's headers");
    fmus(d);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    for fmu in ["qfi_cartpole.fmu", "fc1.fmu", "cartpole.fmu"] {
        let bytes = std::fs::read(d.join(fmu)).unwrap();
        let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        let src = d.join(format!("{fmu}-sources"));
        std::fs::create_dir_all(&src).unwrap();
        let mut c_files = Vec::new();
        for i in 0..zip.len() {
            let mut e = zip.by_index(i).unwrap();
            let name = e.name().unwrap().to_string();
            if let Some(file) = name.strip_prefix("sources/") {
                let mut text = Vec::new();
                std::io::Read::read_to_end(&mut e, &mut text).unwrap();
                std::fs::write(src.join(file), text).unwrap();
                if file.ends_with(".c") {
                    c_files.push(src.join(file));
                }
            }
        }
        for file in &c_files {
            let o = Command::new(&cc)
                .args([
                    "-std=c99",
                    "-Wall",
                    "-Wextra",
                    "-Werror",
                    "-pedantic",
                    "-DQFI_FMI2_STANDARD_HEADERS",
                    "-c",
                    "-o",
                ])
                .arg(d.join("x.o"))
                .arg("-I")
                .arg(&headers)
                .arg("-I")
                .arg(&src)
                .arg(file)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{} against FMPy's headers:\n{}",
                file.display(),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        assert!(!c_files.is_empty(), "{fmu} ships no C");
    }
}
