//! FMI: the controllers `kb export-fmu` and `gate export-fmu` write, run through qfi's own FMU
//! loader against `qfi simulate` and `qfi kb eval` (FMPy, the independent implementation,
//! checks them in the `peers` binary); the FMUs' contents; what is refused.

use std::path::{Path, PathBuf};

use crate::common::{assert_refused, qfi, stderr};
use qfi::fmi::import::{Fmu, Instance, Kind};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("fmi-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn kb(name: &str) -> String {
    root().join("kb/cartpole").join(name).display().to_string()
}

/// A CSV's header and rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect()).collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// Drives the sampled controller FMU at `fmu` with the error of each row of `simulate`'s
/// record and returns the largest difference of each output named (FMU variable, column).
fn replay(fmu: &Path, record: &Path, pairs: &[(&str, &str)]) -> Vec<f64> {
    let (header, rows) = read_csv(record);
    let fmu = Fmu::open(fmu, Some(Kind::CoSimulation)).unwrap();
    let vr = |n: &str| fmu.real(n).unwrap_or_else(|| panic!("no variable {n}"));
    let e = vr("e");
    let outs: Vec<u32> = pairs.iter().map(|(v, _)| vr(v)).collect();
    let cols: Vec<usize> = pairs.iter().map(|(_, c)| column(&header, c)).collect();
    let (t_col, theta) = (column(&header, "t"), column(&header, "theta"));
    let mut inst = Instance::new(&fmu, "replay").unwrap();
    inst.initialize(0.0, &[], &[]).unwrap();
    let mut worst = vec![0.0f64; pairs.len()];
    let mut got = vec![0.0; outs.len()];
    // The last row is the run's end, where no sample is taken.
    for row in &rows[..rows.len() - 1] {
        inst.set_real(&[e], &[0.0 - row[theta]]).unwrap();
        inst.do_step(row[t_col], 0.005).unwrap();
        inst.get_real(&outs, &mut got).unwrap();
        for (k, (&c, &g)) in cols.iter().zip(&got).enumerate() {
            worst[k] = worst[k].max((g - row[c]).abs());
        }
    }
    worst
}

#[test]
fn an_exported_qfi_controller_gives_simulates_commands_and_gains() {
    let dir = scratch("qfi");
    let fmu = dir.join("qfi_cartpole.fmu");
    let o = qfi(&[
        "gate",
        "export-fmu",
        &kb("qfi.json"),
        "--kbs",
        &format!("{},{}", kb("kb1.json"), kb("kb2.json")),
        "--out",
        fmu.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let record = dir.join("s1.csv");
    // S1 over its whole 20 s: no delay or sensor noise, so the record's θ is what the
    // controller measured.
    let spec = format!("qfi:{},{}@{}", kb("kb1.json"), kb("kb2.json"), kb("qfi.json"));
    let o = qfi(&["simulate", "--situation", "S1", "--controller", &spec, "--out", record.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pairs = [
        ("u", "u"),
        ("kp", "kp"),
        ("kd", "kd"),
        ("ki", "ki"),
        ("fc1_kp", "kp1"),
        ("fc1_kd", "kd1"),
        ("fc1_ki", "ki1"),
        ("fc2_kp", "kp2"),
        ("fc2_kd", "kd2"),
        ("fc2_ki", "ki2"),
    ];
    let worst = replay(&fmu, &record, &pairs);
    for ((v, _), w) in pairs.iter().zip(&worst) {
        eprintln!("{v}: largest difference {w:e}");
        assert!(*w <= 1e-12, "{v}: the FMU differs from simulate by {w:e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_exported_fuzzy_pid_gives_simulates_commands_and_gains() {
    let dir = scratch("fpid");
    let fmu = dir.join("fpid.fmu");
    let o = qfi(&["kb", "export-fmu", &kb("kb2.json"), "--controller", "--out", fmu.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let record = dir.join("s2.csv");
    let o = qfi(&[
        "simulate",
        "--situation",
        "S2",
        "--controller",
        &format!("fc:{}", kb("kb2.json")),
        "--out",
        record.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pairs = [("u", "u"), ("kp", "kp"), ("kd", "kd"), ("ki", "ki")];
    let worst = replay(&fmu, &record, &pairs);
    for ((v, _), w) in pairs.iter().zip(&worst) {
        eprintln!("{v}: largest difference {w:e}");
        assert!(*w <= 1e-12, "{v}: the FMU differs from simulate by {w:e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_exported_fc_gives_kb_evals_outputs_at_once() {
    let dir = scratch("fc");
    let fmu_path = dir.join("fc1.fmu");
    let o = qfi(&["kb", "export-fmu", &kb("kb1.json"), "--out", fmu_path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fld = dir.join("grid.fld");
    let o =
        qfi(&["kb", "eval", &kb("kb1.json"), "--values", "4096", "--decimals", "17", "--out", fld.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&fld).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    let fmu = Fmu::open(&fmu_path, None).unwrap();
    assert_eq!(fmu.kind, Kind::CoSimulation);
    let vrs: Vec<u32> = header.iter().map(|n| fmu.real(n).unwrap()).collect();
    let mut inst = Instance::new(&fmu, "fc").unwrap();
    inst.initialize(0.0, &[], &[]).unwrap();
    let (mut worst, mut rows) = (0.0f64, 0);
    for line in lines {
        let row: Vec<f64> = line.split_whitespace().map(|x| x.parse().unwrap()).collect();
        inst.set_real(&vrs[..3], &row[..3]).unwrap();
        // The outputs follow the inputs before any step (a static map).
        let mut got = [0.0; 3];
        inst.get_real(&vrs[3..], &mut got).unwrap();
        for (g, want) in got.iter().zip(&row[3..]) {
            let scale = want.abs().max(1.0);
            worst = worst.max((g - want).abs() / scale);
        }
        rows += 1;
    }
    assert!(rows >= 3000, "{rows} rows");
    eprintln!("{rows} rows: largest relative difference {worst:e}");
    assert!(worst <= 1e-12, "the FC's FMU differs from kb eval by {worst:e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_exported_fmu_is_the_same_bytes_twice_and_holds_its_description_binary_and_sources() {
    let dir = scratch("bytes");
    let (a, b) = (dir.join("a/ctl.fmu"), dir.join("b/ctl.fmu"));
    for p in [&a, &b] {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        let o = qfi(&[
            "gate",
            "export-fmu",
            &kb("qfi.json"),
            "--kbs",
            &format!("{},{}", kb("kb1.json"), kb("kb2.json")),
            "--u-max",
            "4",
            "--out",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes, std::fs::read(&b).unwrap(), "two exports of one controller differ");
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let names: Vec<String> = (0..zip.len()).map(|i| zip.by_index(i).unwrap().name().unwrap().to_string()).collect();
    assert_eq!(
        names,
        [
            "modelDescription.xml",
            "binaries/linux64/ctl.so",
            "sources/ctl.c",
            "sources/ctl.h",
            "sources/qfi_fmu_model.h",
            "sources/qfi_fmi2_cs.c",
            "sources/qfi_fmi2.h"
        ]
    );
    let md = qfi::fmi::import::read_description(&a).unwrap();
    assert_eq!(md.co_simulation.as_ref().unwrap().model_identifier, "ctl");
    assert!(md.model_exchange.is_none());
    assert!(md.co_simulation.as_ref().unwrap().can_get_and_set_state);
    assert_eq!(md.default_experiment.step_size, Some(0.005));
    let mut vrs: Vec<u32> = md.variables.iter().map(|v| v.value_reference).collect();
    vrs.sort_unstable();
    vrs.dedup();
    assert_eq!(vrs.len(), md.variables.len(), "value references repeat");
    let u_max = &md.variables[md.variable("u_max").unwrap()];
    assert_eq!(u_max.real_start(), Some(4.0));
    let outputs: Vec<&str> = md.outputs.iter().map(|&i| md.variables[i].name.as_str()).collect();
    assert_eq!(outputs, ["u", "kp", "kd", "ki", "fc1_kp", "fc1_kd", "fc1_ki", "fc2_kp", "fc2_kd", "fc2_ki"]);
    let unit = |md: &qfi::fmi::description::ModelDescription, n: &str| {
        md.variables[md.variable(n).unwrap()].unit().map(str::to_string)
    };
    assert_eq!(unit(&md, "ts").as_deref(), Some("s"));
    assert_eq!(unit(&md, "e"), None, "no unit was given");
    // With the error's and the command's units, every variable's follows.
    let c = dir.join("c.fmu");
    let o =
        qfi(&["kb", "export-fmu", &kb("kb1.json"), "--controller", "--units", "rad,N", "--out", c.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = qfi::fmi::import::read_description(&c).unwrap();
    for (n, u) in [
        ("e", "rad"),
        ("u", "N"),
        ("u_max", "N"),
        ("kp", "N/rad"),
        ("kd", "N.s/rad"),
        ("ki", "N/(rad.s)"),
        ("de", "rad/s"),
        ("ie", "rad.s"),
        ("ts", "s"),
    ] {
        assert_eq!(unit(&md, n).as_deref(), Some(u), "{n}");
    }
    assert_refused(
        &qfi(&["kb", "export-fmu", &kb("kb1.json"), "--controller", "--units", "rad", "--out", c.to_str().unwrap()]),
        "--units",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_command_is_clipped_to_the_tunable_limit_and_bad_limits_are_refused_by_the_fmu() {
    let dir = scratch("limit");
    let fmu_path = dir.join("fpid.fmu");
    let o = qfi(&["kb", "export-fmu", &kb("kb1.json"), "--controller", "--out", fmu_path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fmu = Fmu::open(&fmu_path, None).unwrap();
    let (e, u, u_max) = (fmu.real("e").unwrap(), fmu.real("u").unwrap(), fmu.real("u_max").unwrap());
    let mut inst = Instance::new(&fmu, "limit").unwrap();
    inst.initialize(0.0, &[u_max], &[2.5]).unwrap();
    // A large error saturates: the command is the limit set.
    inst.set_real(&[e], &[-0.5]).unwrap();
    inst.do_step(0.0, 0.005).unwrap();
    let mut got = [0.0];
    inst.get_real(&[u], &mut got).unwrap();
    assert_eq!(got[0].abs(), 2.5, "the command {} is not clipped to 2.5", got[0]);
    // Tunable while stepping; a limit of no size is the FMU's error, with its message.
    inst.set_real(&[u_max], &[1.0]).unwrap();
    inst.do_step(0.005, 0.005).unwrap();
    inst.get_real(&[u], &mut got).unwrap();
    assert_eq!(got[0].abs(), 1.0);
    let err = inst.set_real(&[u_max], &[-1.0]).unwrap_err().to_string();
    assert!(err.contains("fmi2SetReal returned fmi2Error") && err.contains("positive finite limit"), "{err}");
    // The output is not settable; a step from another time is refused.
    let err = inst.set_real(&[u], &[0.0]).unwrap_err().to_string();
    assert!(err.contains("not an input or a parameter"), "{err}");
    let err = inst.do_step(1.0, 0.005).unwrap_err().to_string();
    assert!(err.contains("is not the FMU's time"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn what_an_fmu_cannot_be_exported_as_is_refused_on_one_line() {
    let dir = scratch("refused");
    let out = |n: &str| dir.join(n).display().to_string();
    assert_refused(&qfi(&["kb", "export-fmu", &kb("kb1.json"), "--out", &out("x.zip")]), "ending in .fmu");
    assert_refused(&qfi(&["kb", "export-fmu", &kb("kb1.json"), "--out", &out("9x.fmu")]), "model identifier");
    assert_refused(
        &qfi(&["kb", "export-fmu", &kb("kb1.json"), "--out", &out("ok.fmu"), "--name", "double"]),
        "model identifier",
    );
    assert_refused(
        &qfi(&["kb", "export-fmu", &kb("kb1.json"), "--controller", "--ts", "0", "--out", &out("ok.fmu")]),
        "positive sample period",
    );
    // The KB itself cannot be the output.
    let copy = dir.join("kb1.fmu");
    std::fs::copy(kb("kb1.json"), &copy).unwrap();
    let o = qfi(&["kb", "export-fmu", copy.to_str().unwrap(), "--out", copy.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!dir.join("ok.fmu").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_exported_fuzzy_pid_with_a_pid_core_gives_simulates_commands_and_gains() {
    // The KB stating its PID core (DESIGN §4.2), run by simulate at a limit it meets, and the
    // FMU built from it with that limit as u_max's start: the anti-windup acts where the FMU
    // clips to its parameter.
    let dir = scratch("fpid-core");
    let text = std::fs::read_to_string(kb("kb2.json")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["pid"] = serde_json::json!({"anti_windup": "conditional"});
    let stated = dir.join("kb2-core.json");
    std::fs::write(&stated, doc.to_string()).unwrap();
    let fmu = dir.join("fpid_core.fmu");
    let o = qfi(&[
        "kb",
        "export-fmu",
        stated.to_str().unwrap(),
        "--controller",
        "--u-max",
        "3.5",
        "--out",
        fmu.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut saturated = Vec::new();
    for (tag, kb_file) in [("core", stated.to_str().unwrap().to_string()), ("default", kb("kb2.json"))] {
        let record = dir.join(format!("s2-{tag}.csv"));
        let o = qfi(&[
            "simulate",
            "--situation",
            "S2",
            "--set",
            "plant.u_max=3.5",
            "--controller",
            &format!("fc:{kb_file}"),
            "--out",
            record.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let (header, rows) = read_csv(&record);
        let u = column(&header, "u");
        saturated.push(rows.iter().map(|r| r[u]).collect::<Vec<f64>>());
        if tag == "core" {
            let pairs = [("u", "u"), ("kp", "kp"), ("kd", "kd"), ("ki", "ki")];
            let worst = replay(&fmu, &record, &pairs);
            for ((v, _), w) in pairs.iter().zip(&worst) {
                eprintln!("{v}: largest difference {w:e}");
                assert!(*w <= 1e-12, "{v}: the FMU differs from simulate by {w:e}");
            }
        }
    }
    // The core changed the run: the FMU's agreement is not the default chain's.
    let differ = saturated[0].iter().zip(&saturated[1]).filter(|(a, b)| a != b).count();
    assert!(differ > 1000, "only {differ} commands differ between the stated core and the default");
    std::fs::remove_dir_all(&dir).ok();
}
