//! FMUs as plants (`--plant NAME.fmu[:me|:cs|:cs-sample]`, or a plant file naming one): the
//! project's cart-pole FMU (examples/fmu/cartpole, built here by `qfi fmu build`) against the
//! built-in cart-pole, through every interface; a plant file mapping a third FMU's variables;
//! broken FMUs and mappings refused on one line; an FMU that fails during a run.

use std::path::{Path, PathBuf};

use crate::common::{assert_refused, qfi, stderr};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs qfi and returns its stdout, asserting success.
fn ok(args: &[&str]) -> String {
    let o = qfi(args);
    assert!(o.status.success(), "qfi {}: {}", args.join(" "), stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

/// The header and rows of a record.
fn trace(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect())
}

/// The cart-pole FMU built from `examples/fmu/cartpole` into `dir`, or that directory copied
/// with `edit` applied to its C first.
fn cartpole_fmu(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let src = dir.join(format!("{name}-src"));
    for sub in ["sources", "resources"] {
        std::fs::create_dir_all(src.join(sub)).unwrap();
    }
    let from = root().join("examples/fmu/cartpole");
    std::fs::copy(from.join("modelDescription.xml"), src.join("modelDescription.xml")).unwrap();
    std::fs::copy(from.join("resources/qfi-plant.json"), src.join("resources/qfi-plant.json")).unwrap();
    let c = std::fs::read_to_string(from.join("sources/cartpole.c")).unwrap();
    std::fs::write(src.join("sources/cartpole.c"), edit(c)).unwrap();
    let out = dir.join(format!("{name}.fmu"));
    ok(&["fmu", "build", src.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    out
}

#[test]
fn the_cartpole_fmu_is_the_built_in_cartpole_through_every_interface() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = cartpole_fmu(dir.path(), "cartpole", |c| c);
    let fmu = fmu.to_str().unwrap();
    let specs = ["pid:kb/cartpole/pid-s1.json", "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json"];
    let mut compared = 0;
    // S1 over its whole 20 s; S3 with every kind of noise, on seeds where an ulp of sine
    // would have shown (the gate's discrete choices amplify one); S4 other parameters and θ0;
    // and a parameter set from the command line.
    let cases: [(&str, &str, &[&str]); 5] = [
        ("S1", "1", &[]),
        ("S3", "100018", &[]),
        ("S3", "100035", &[]),
        ("S4", "7", &[]),
        ("S2", "3", &["--set", "plant.l=0.45"]),
    ];
    for spec in specs {
        for (situation, seed, extra) in cases {
            let run = |plant: &str, name: &str| {
                let out = dir.path().join(name);
                let mut args = vec![
                    "simulate",
                    "--plant",
                    plant,
                    "--situation",
                    situation,
                    "--controller",
                    spec,
                    "--seed",
                    seed,
                    "--json",
                    "--out",
                    out.to_str().unwrap(),
                ];
                args.extend_from_slice(extra);
                let v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
                (v["metrics"].clone(), trace(&out))
            };
            let (mb, (cb, rb)) = run("cartpole", "b.csv");
            for plant in [fmu.to_string(), format!("{fmu}:me"), format!("{fmu}:cs"), format!("{fmu}:cs-sample")] {
                let (mf, (cf, rf)) = run(&plant, "f.csv");
                let what = format!("{plant} {spec} {situation} seed {seed}");
                assert_eq!(rb.len(), rf.len(), "{what}: samples");
                for c in ["t", "theta", "dtheta", "z", "dz", "u", "kp", "kd", "ki"] {
                    let j = cb.iter().position(|x| x == c).unwrap();
                    let k = cf.iter().position(|x| x == c).unwrap_or_else(|| panic!("no column {c} in {cf:?}"));
                    let worst = rb.iter().zip(&rf).map(|(a, b)| (a[j] - b[k]).abs()).fold(0.0, f64::max);
                    assert!(worst <= 1e-9, "{what} {c}: differs by {worst:e}");
                    compared += rb.len();
                }
                assert_eq!(mb["failed"], mf["failed"], "{what}");
                // The metrics integrate at dt (Model Exchange, Co-Simulation at dt); stepped
                // once per sample, the FMU is seen at the samples only. Under Co-Simulation the
                // entropy rates are integrated by the trapezoid rule, not with the states.
                let keys: &[&str] = if plant.ends_with("cs-sample") && mb["failed"] == true {
                    // A fall is seen at the next sample, not the next dt.
                    let (a, b) = (mb["t_end"].as_f64().unwrap(), mf["t_end"].as_f64().unwrap());
                    assert!(b >= a && b - a <= 0.005 + 1e-12, "{what} t_end: {a} vs {b}");
                    &[]
                } else if plant.ends_with("cs-sample") {
                    &["control_effort", "entropy_controller", "t_end"]
                } else if plant.ends_with(":cs") {
                    &["ise", "iae", "control_effort", "entropy_controller", "t_end"]
                } else {
                    &["ise", "iae", "control_effort", "entropy_plant", "entropy_controller", "t_end"]
                };
                if plant.ends_with(":cs") {
                    // The trapezoid rule at dt against RK4's integral.
                    let (a, b) = (mb["entropy_plant"].as_f64().unwrap(), mf["entropy_plant"].as_f64().unwrap());
                    assert!((a - b).abs() <= 1e-3 * a.abs(), "{what} entropy_plant: {a} vs {b}");
                }
                for key in keys {
                    let (a, b) = (mb[key].as_f64().unwrap(), mf[key].as_f64().unwrap());
                    assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{what} {key}: {a} vs {b}");
                }
            }
        }
    }
    assert!(compared > 500_000, "{compared} values compared");
}

#[test]
fn a_plant_file_maps_an_fmus_variables_and_runs_in_simulate_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = cartpole_fmu(dir.path(), "pole", |c| c);
    // A mapping of the plant file's own: the FMU by its path, its Co-Simulation interface,
    // no disturbance input, a situation of its own with a parameter of the FMU's.
    let mapping = dir.path().join("pole-plant.json");
    std::fs::write(
        &mapping,
        serde_json::json!({
            "format": "qfi-plant", "version": 1, "name": "pole",
            "fmu": {"file": fmu.file_name().unwrap().to_str().unwrap(), "interface": "co-simulation"},
            "parameters": {"u_max": 5.0, "fail_theta": std::f64::consts::FRAC_PI_4},
            "input": {"name": "u", "limit": "u_max", "unit": "N"},
            "output": {"signal": "theta", "set_point": 0, "unit": "rad", "settle_band": 0.017453292519943295},
            "failure": "gt(abs(theta), fail_theta)",
            "situations": [
                {"name": "heavy", "role": "contingency", "plant": {"m": 0.3}, "init": {"theta": 0.1},
                 "duration": 5, "dt": 0.001, "ts": 0.005}
            ]
        })
        .to_string(),
    )
    .unwrap();
    let m = mapping.to_str().unwrap();
    let shown = ok(&["plant", "check", m]);
    assert!(shown.contains("10 parameters, 4 states"), "{shown}");
    let out = ok(&["simulate", "--plant", m, "--situation", "heavy", "--controller", "pid:kb/cartpole/pid-s1.json"]);
    assert!(out.contains("ran 5.000 s"), "{out}");
    // The same run on the built-in plant with the same parameter and start.
    let b = ok(&[
        "simulate",
        "--situation",
        "S0",
        "--set",
        "plant.m=0.3",
        "--set",
        "init.theta0_deg=5.729577951308232",
        "--set",
        "duration=5",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
        "--json",
    ]);
    let f = ok(&[
        "simulate",
        "--plant",
        m,
        "--situation",
        "heavy",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
        "--json",
    ]);
    let (b, f): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&b).unwrap(), serde_json::from_str(&f).unwrap());
    let (ib, iff) = (b["metrics"]["ise"].as_f64().unwrap(), f["metrics"]["ise"].as_f64().unwrap());
    assert!((ib - iff).abs() <= 1e-6 * ib, "ISE {ib} (built-in) vs {iff} (FMU)");
    let table = dir.path().join("r.md");
    ok(&[
        "report",
        "--plant",
        m,
        "--situations",
        "heavy",
        "--controllers",
        "pid:kb/cartpole/pid-s1.json",
        "--seeds",
        "6",
        "--out",
        table.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&table).unwrap();
    assert!(text.contains("| heavy | pid:kb/cartpole/pid-s1.json | 0/6 |"), "{text}");
}

#[test]
fn broken_fmus_and_mappings_are_refused_on_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = cartpole_fmu(d, "good", |c| c);
    let bytes = std::fs::read(&good).unwrap();
    let write_zip = |name: &str, entries: &[(&str, &[u8])]| -> String {
        let path = d.join(name);
        let entries: Vec<qfi::fmi::archive::Entry> = entries
            .iter()
            .map(|(p, b)| qfi::fmi::archive::Entry { path: p.to_string(), bytes: b.to_vec(), executable: false })
            .collect();
        std::fs::write(&path, qfi::fmi::archive::write(&entries).unwrap()).unwrap();
        path.display().to_string()
    };
    let entry = |name: &str| -> Vec<u8> {
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes.clone())).unwrap();
        let mut e = z.by_name(name).unwrap();
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut e, &mut v).unwrap();
        v
    };
    let md = entry("modelDescription.xml");
    let so = entry("binaries/linux64/cartpole.so");
    let plant_json = entry("resources/qfi-plant.json");
    std::fs::write(d.join("not-a-zip.fmu"), b"this is not an archive").unwrap();
    let not_zip = d.join("not-a-zip.fmu").display().to_string();
    let no_md = write_zip("no-md.fmu", &[("binaries/linux64/cartpole.so", &so)]);
    let bad_xml = write_zip(
        "bad-xml.fmu",
        &[("modelDescription.xml", b"<fmiModelDescription fmiVersion=\"2.0\""), ("binaries/linux64/cartpole.so", &so)],
    );
    let fmi3 = write_zip(
        "fmi3.fmu",
        &[(
            "modelDescription.xml",
            String::from_utf8_lossy(&md).replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\"").as_bytes(),
        )],
    );
    let no_binary =
        write_zip("no-binary.fmu", &[("modelDescription.xml", &md), ("resources/qfi-plant.json", &plant_json)]);
    // A library without the FMI functions: the C runtime's own bytes would not even load, so
    // a real shared library with another symbol.
    let empty_src = d.join("empty.c");
    std::fs::write(&empty_src, "int not_fmi(void) { return 0; }\n").unwrap();
    let empty_so = d.join("empty.so");
    let cc = std::process::Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-shared", "-fPIC", "-o"])
        .arg(&empty_so)
        .arg(&empty_src)
        .output()
        .unwrap();
    assert!(cc.status.success());
    let no_symbols = write_zip(
        "no-symbols.fmu",
        &[("modelDescription.xml", &md), ("binaries/linux64/cartpole.so", &std::fs::read(&empty_so).unwrap())],
    );
    let wrong_input = write_zip(
        "wrong-input.fmu",
        &[
            ("modelDescription.xml", &md),
            ("binaries/linux64/cartpole.so", &so),
            (
                "resources/qfi-plant.json",
                String::from_utf8_lossy(&plant_json).replace("\"name\": \"u\"", "\"name\": \"F\"").as_bytes(),
            ),
        ],
    );
    let step_fails = cartpole_fmu(d, "step-fails", |c| {
        c.replace(
            "    if (n != 4) return fail(m, \"fmi2GetDerivatives: the cart-pole has 4 states\");",
            "    if (n != 4 || m->r[VR_L] > 0.0) return fail(m, \"fmi2GetDerivatives: broken on purpose\");",
        )
    });
    let cases: [(&str, &str); 8] = [
        (&not_zip, "not an FMU (an FMU is a zip archive)"),
        (&no_md, "no modelDescription.xml"),
        (&bad_xml, "modelDescription.xml:1: not XML"),
        (&fmi3, "qfi reads FMI 2.0 FMUs"),
        (&no_binary, "no binaries/linux64/cartpole.so"),
        (&no_symbols, "the library has no fmi2"),
        (&wrong_input, "the FMU has no input `F` (its real inputs: u, xi)"),
        (step_fails.to_str().unwrap(), "broken on purpose"),
    ];
    for (fmu, expected) in cases {
        let simulate = ["simulate", "--plant", fmu, "--controller", "pid:kb/cartpole/pid-s1.json"];
        for command in [&simulate[..], &["plant", "check", fmu][..]] {
            let o = qfi(command);
            assert_refused(&o, expected);
        }
    }
    assert_refused(&qfi(&["fmu", "show", &not_zip]), "not an FMU");
    let odd = format!("{}:xx", good.display());
    assert_refused(&qfi(&["simulate", "--plant", &odd, "--controller", "pid:kb/cartpole/pid-s1.json"]), "--plant");
}

#[test]
fn an_fmu_that_fails_during_a_run_ends_that_run_with_its_message() {
    let dir = tempfile::tempdir().unwrap();
    // Its derivatives fail once t > 0.5 s, and its step from t = 0.5 s on; a second FMU's
    // step then returns fmi2Fatal (the standard's "the FMU cannot go on").
    let fatal = cartpole_fmu(dir.path(), "fatal", |c| {
        c.replace(
            "    n = (long)ceil(h / m->r[VR_SOLVER_STEP] - 1e-9);",
            "    if (t >= 0.5) {\n        report(m, fmi2Fatal, \"fmi2DoStep: the model is beyond repair at t >= 0.5\");\n        return fmi2Fatal;\n    }\n    n = (long)ceil(h / m->r[VR_SOLVER_STEP] - 1e-9);",
        )
    });
    let fmu = cartpole_fmu(dir.path(), "fails", |c| {
        c.replace(
            "    update(m);\n    memcpy(dx, &m->r[VR_DER_THETA], 4 * sizeof dx[0]);",
            "    if (m->time > 0.5) return fail(m, \"fmi2GetDerivatives: the model broke at t > 0.5\");\n    update(m);\n    memcpy(dx, &m->r[VR_DER_THETA], 4 * sizeof dx[0]);",
        )
        .replace(
            "    n = (long)ceil(h / m->r[VR_SOLVER_STEP] - 1e-9);",
            "    if (t >= 0.5) return fail(m, \"fmi2DoStep: the model broke at t >= 0.5\");\n    n = (long)ceil(h / m->r[VR_SOLVER_STEP] - 1e-9);",
        )
    });
    for (plant, message) in [
        (
            fmu.display().to_string(),
            "fmi2GetDerivatives returned fmi2Error: fmi2GetDerivatives: the model broke at t > 0.5",
        ),
        (format!("{}:cs", fmu.display()), "fmi2DoStep returned fmi2Error: fmi2DoStep: the model broke at t >= 0.5"),
        (
            format!("{}:cs", fatal.display()),
            "fmi2DoStep returned fmi2Fatal: fmi2DoStep: the model is beyond repair at t >= 0.5",
        ),
    ] {
        let o = qfi(&[
            "simulate",
            "--plant",
            &plant,
            "--situation",
            "S1",
            "--controller",
            "pid:kb/cartpole/pid-s1.json",
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let m = &v["metrics"];
        assert_eq!(m["failed"], true, "{m}");
        assert_eq!(m["failure"], "fmu", "{m}");
        assert!(m["fmu_error"].as_str().unwrap().contains(message), "{m}");
        let t = m["t_end"].as_f64().unwrap();
        assert!((0.49..=0.51).contains(&t), "the run ended at {t}");
        // A report counts the run as failed and goes on.
        let o = qfi(&[
            "report",
            "--plant",
            &plant,
            "--situations",
            "S1",
            "--controllers",
            "pid:kb/cartpole/pid-s1.json",
            "--seeds",
            "2",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("| 2/2 |"), "{}", String::from_utf8_lossy(&o.stdout));
    }
}

#[test]
fn an_fmu_that_crashes_ends_qfi_with_one_line_not_a_bare_signal() {
    let dir = tempfile::tempdir().unwrap();
    // A bad memory access in its derivatives once t > 0.5 s.
    let fmu = cartpole_fmu(dir.path(), "crashes", |c| {
        c.replace(
            "    update(m);\n    memcpy(dx, &m->r[VR_DER_THETA], 4 * sizeof dx[0]);",
            "    if (m->time > 0.5) {\n        volatile double *nowhere = NULL;\n        *nowhere = 1.0;\n    }\n    update(m);\n    memcpy(dx, &m->r[VR_DER_THETA], 4 * sizeof dx[0]);",
        )
    });
    let plant = fmu.display().to_string();
    for args in [
        &["simulate", "--plant", &plant, "--situation", "S1", "--controller", "pid:kb/cartpole/pid-s1.json"][..],
        &[
            "report",
            "--plant",
            &plant,
            "--situations",
            "S1",
            "--controllers",
            "pid:kb/cartpole/pid-s1.json",
            "--seeds",
            "4",
            "--quiet",
        ][..],
    ] {
        assert_refused(&qfi(args), "the FMU's code crashed (SIGSEGV, a bad memory access)");
    }
    // A fault outside any FMU's code is still the process's own (the handler passes it on):
    // the same FMU's runs that end before 0.5 s are fine.
    let o = qfi(&[
        "simulate",
        "--plant",
        &plant,
        "--situation",
        "S1",
        "--duration",
        "0.4",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn an_fmu_without_a_mapping_gets_one_from_its_variables() {
    let dir = tempfile::tempdir().unwrap();
    let from = root().join("examples/fmu/cartpole");
    let build = |name: &str, edit: &dyn Fn(String) -> String| -> String {
        let src = dir.path().join(name);
        std::fs::create_dir_all(src.join("sources")).unwrap();
        let md = std::fs::read_to_string(from.join("modelDescription.xml")).unwrap();
        std::fs::write(src.join("modelDescription.xml"), edit(md)).unwrap();
        std::fs::copy(from.join("sources/cartpole.c"), src.join("sources/cartpole.c")).unwrap();
        let out = dir.path().join(format!("{name}.fmu"));
        ok(&["fmu", "build", src.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        out.display().to_string()
    };
    // No limit anywhere: qfi asks for a mapping.
    let bare = build("bare", &|md| md);
    let o = qfi(&["simulate", "--plant", &bare, "--controller", "pid:kb/cartpole/pid-s1.json"]);
    assert_refused(
        &o,
        "the input `u` has no limit (no max attribute, no parameter u_max): name the FMU in a plant file",
    );
    // The command's range declared: u the input, xi the disturbance, θ (the first output that
    // is a state) the output, one nominal situation over the default experiment: the
    // built-in cart-pole's S0.
    let ranged = build("ranged", &|md| {
        md.replace(
            "<Real unit=\"N\" start=\"0.0\"/>\n    </ScalarVariable>\n    <!-- index 10 -->",
            "<Real unit=\"N\" start=\"0.0\" min=\"-5.0\" max=\"5.0\"/>\n    </ScalarVariable>\n    <!-- index 10 -->",
        )
    });
    let shown = ok(&["plant", "show", &ranged]);
    for expected in ["input: u (N), |u| <= 5", "disturbance: xi", "nominal"] {
        assert!(shown.contains(expected), "no `{expected}` in:\n{shown}");
    }
    let (b, f) = (dir.path().join("b.csv"), dir.path().join("f.csv"));
    ok(&["simulate", "--situation", "S0", "--controller", "pid:kb/cartpole/pid-s1.json", "--out", b.to_str().unwrap()]);
    ok(&["simulate", "--plant", &ranged, "--controller", "pid:kb/cartpole/pid-s1.json", "--out", f.to_str().unwrap()]);
    let ((cb, rb), (cf, rf)) = (trace(&b), trace(&f));
    assert_eq!(rb.len(), rf.len());
    for c in ["t", "theta", "dtheta", "z", "dz", "u"] {
        let (j, k) = (cb.iter().position(|x| x == c).unwrap(), cf.iter().position(|x| x == c).unwrap());
        let worst = rb.iter().zip(&rf).map(|(a, b)| (a[j] - b[k]).abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-9, "{c}: {worst:e}");
    }
}
