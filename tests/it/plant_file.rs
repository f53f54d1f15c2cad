//! Plants defined in a file (`--plant FILE.json`): the shipped cart-poles equal the built-in
//! ones sample for sample, broken files are refused with a line per problem, a state that
//! blows up ends its run as a failure, and a file plant reaches every command.

use super::common::{qfi, stderr, stdout};

fn ok(args: &[&str]) -> String {
    let o = qfi(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stdout(&o)
}

/// A trace's rows by column name.
fn trace(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let columns: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    (columns, rows)
}

#[test]
fn the_shipped_file_cartpoles_are_the_built_in_ones_sample_for_sample() {
    let dir = tempfile::tempdir().unwrap();
    let specs = [
        "pid:kb/cartpole/pid-s1.json",
        "fc:kb/cartpole/kb1.json",
        "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json",
    ];
    let mut compared = 0;
    for (builtin, file) in
        [("cartpole", "examples/plants/cartpole.json"), ("cartpole-physical", "examples/plants/cartpole-physical.json")]
    {
        for spec in specs {
            // S1: the whole 20 s (no controller loses the pole); S3 has every kind of noise
            // (force, delay, sensor); S4 other parameters and θ0.
            for situation in ["S1", "S3", "S4"] {
                let run = |plant: &str, name: &str| {
                    let out = dir.path().join(name);
                    let json = ok(&[
                        "simulate",
                        "--plant",
                        plant,
                        "--situation",
                        situation,
                        "--controller",
                        spec,
                        "--seed",
                        "11",
                        "--json",
                        "--out",
                        out.to_str().unwrap(),
                    ]);
                    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
                    (v["metrics"].clone(), trace(&out))
                };
                let (mb, (cb, rb)) = run(builtin, "b.csv");
                let (mf, (cf, rf)) = run(file, "f.csv");
                assert_eq!(rb.len(), rf.len(), "{builtin} {spec} {situation}: samples");
                // Every column the built-in trace has (t, θ, θ̇, z, ż, u, the controller's
                // signals, the diagnostics) is in the file plant's, to 1e-12.
                for (j, c) in cb.iter().enumerate() {
                    let k = cf.iter().position(|x| x == c).unwrap_or_else(|| panic!("no column {c} in {cf:?}"));
                    for (a, b) in rb.iter().zip(&rf) {
                        assert!((a[j] - b[k]).abs() <= 1e-12, "{builtin} {spec} {situation} {c}: {} vs {}", a[j], b[k]);
                    }
                    compared += rb.len();
                }
                for key in ["ise", "iae", "control_effort", "entropy_plant", "entropy_controller", "t_end"] {
                    let (a, b) = (mb[key].as_f64().unwrap(), mf[key].as_f64().unwrap());
                    assert!(
                        (a - b).abs() <= 1e-12 * a.abs().max(1.0),
                        "{builtin} {spec} {situation} {key}: {a} vs {b}"
                    );
                }
                assert_eq!(mb["failed"], mf["failed"]);
                assert_eq!(mb["gain_mean"], mf["gain_mean"]);
                assert_eq!(mb["no_rule_fraction"], mf["no_rule_fraction"]);
            }
        }
    }
    assert!(compared > 200_000, "{compared} values compared");
}

/// A plant file with `broken` replacing `good` in a valid pendulum.
fn pendulum(replace: &[(&str, &str)]) -> String {
    let mut text = PENDULUM.to_string();
    for (good, broken) in replace {
        assert!(text.contains(good), "{good}");
        text = text.replacen(good, broken, 1);
    }
    text
}

/// A pendulum balanced upright by a torque: the plant the every-command test designs for.
const PENDULUM: &str = r#"{
  "format": "qfi-plant",
  "version": 1,
  "name": "file-pendulum",
  "description": "a rigid pole on a pivot, balanced upright by a torque",
  "parameters": {
    "m": {"value": 1.0, "unit": "kg", "min": 0},
    "l": {"value": 0.5, "unit": "m", "min": 0.01},
    "b": {"value": 0.05, "unit": "N·m·s/rad", "min": 0},
    "g": 9.81,
    "u_max": {"value": 20, "unit": "N·m", "min": 0},
    "fail": {"value": 1.0, "unit": "rad"}
  },
  "states": {"theta": {"initial": 0.0873, "unit": "rad"}, "omega": {"initial": 0, "unit": "rad/s"}},
  "input": {"name": "u", "limit": "u_max", "unit": "N·m"},
  "disturbance": {"name": "w", "unit": "N·m"},
  "define": {"inertia": "m*l*l"},
  "derivatives": {"theta": "omega", "omega": "(m*g*l*sin(theta) - b*omega + u + w)/inertia"},
  "output": {"signal": "theta", "set_point": 0, "unit": "rad", "settle_band": 0.02},
  "failure": "gt(abs(theta), fail)",
  "entropy": {"friction": "b*omega*omega"},
  "situations": [
    {"name": "D1", "role": "design", "description": "design: torque noise 0.2 N m", "disturbance": {"kind": "gaussian", "sigma": 0.2}, "sensor_noise": 0.002, "duration": 4, "dt": 0.001, "ts": 0.01},
    {"name": "T1", "role": "contingency", "description": "test: a heavier pole, a delay", "plant": {"m": 1.4}, "init": {"theta": 0.2}, "disturbance": {"kind": "gaussian", "sigma": 0.2}, "delay": 0.02, "sensor_noise": 0.005, "duration": 4, "dt": 0.001, "ts": 0.01}
  ]
}
"#;

/// Writes `text` as `name` in `dir`.
fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn broken_plant_files_are_refused_with_a_line_per_problem_at_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.json", PENDULUM);
    let check = ok(&["plant", "check", &good]);
    assert!(
        check.contains(
            "plant `file-pendulum`: 6 parameters, 2 states, 1 definitions, 1 entropy terms, 2 situations; no problem"
        ),
        "{check}"
    );
    // Each problem alone, with the line it is on and its field.
    let cases: Vec<(Vec<(&str, &str)>, &str)> = vec![
        (
            vec![("\"omega\": \"(m*g*l", "\"omega\": \"(m*gg*l")],
            "good.json:18: derivatives.omega: unknown symbol `gg` (did you mean `g`?)",
        ),
        (
            vec![("sin(theta)", "sin(theta, 2)")],
            "good.json:18: derivatives.omega: function `sin` takes 1 argument(s), found 2",
        ),
        (
            vec![("\"theta\": \"omega\", ", "\"theta\": \"omega\", \"phi\": \"1\", ")],
            "good.json:18: derivatives.phi: a derivative for `phi`, which is no declared state",
        ),
        (vec![("\"theta\": \"omega\", ", "")], "good.json:18: derivatives: no derivative for state `theta`"),
        (
            vec![("\"g\": 9.81,", "\"g\": 9.81, \"m\": 2,")],
            "good.json:10: parameters.m: `m` is declared twice (first as a parameter at line 7)",
        ),
        (
            vec![("\"inertia\": \"m*l*l\"", "\"inertia\": \"m*l*l - m*l*l\"")],
            "good.json:18: derivatives.omega: is inf at the initial state",
        ),
        (
            vec![("\"inertia\": \"m*l*l\"", "\"omega\": \"1\"")],
            "good.json:17: define.omega: `omega` is declared twice (first as a state at line 14)",
        ),
        (
            vec![("\"failure\": \"gt(abs(theta), fail)\"", "\"failure\": \"gt(abs(theta), fail) + u\"")],
            "good.json:20: failure: reads the control input `u`",
        ),
        (
            vec![("\"plant\": {\"m\": 1.4}", "\"plant\": {\"mass\": 1.4}")],
            "good.json:24: situations[2].plant.mass: `mass` is no parameter of the plant (its parameters: m, l, b, g, u_max, fail)",
        ),
        (
            vec![("\"plant\": {\"m\": 1.4}", "\"plant\": {\"m\": -1}")],
            "good.json:24: situations[2].plant.m: -1 is below its minimum 0",
        ),
        (vec![("\"version\": 1", "\"version\": 2")], "good.json:3: version: expected 1, found 2"),
        (
            vec![("\"ts\": 0.01}\n  ]", "\"ts\": 0.0125}\n  ]")],
            "good.json:24: situations[2].ts: ts: 0.0125 s is not a whole number of integration steps dt = 0.001 s",
        ),
    ];
    for (edit, expected) in &cases {
        let path = write(dir.path(), "good.json", &pendulum(edit));
        let o = qfi(&["plant", "check", &path]);
        assert_eq!(o.status.code(), Some(2), "{expected}");
        let e = stderr(&o);
        assert!(e.contains(expected), "expected `{expected}` in:\n{e}");
        assert!(e.lines().all(|l| l.starts_with("qfi: ")), "{e}");
        // The same lines when a command is given the file.
        let run = qfi(&["simulate", "--plant", &path, "--controller", "pid:40,4,5"]);
        assert_eq!((run.status.code(), stderr(&run)), (Some(2), e.clone()));
    }
    // Every problem at once, in the file's order, one line each.
    let all = write(
        dir.path(),
        "all.json",
        &pendulum(&[
            ("\"g\": 9.81,", "\"g\": 9.81, \"m\": 2,"),
            ("\"omega\": \"(m*g*l", "\"omega\": \"(m*gg*l"),
            ("\"theta\": \"omega\", ", "\"phi\": \"1\", "),
            ("\"failure\": \"gt(abs(theta), fail)\"", "\"failure\": \"gt(abs(theta, 1), fail)\""),
        ]),
    );
    let o = qfi(&["plant", "check", &all]);
    let e = stderr(&o);
    let lines: Vec<&str> = e.lines().collect();
    assert_eq!(lines.len(), 5, "{e}");
    for (line, part) in lines.iter().zip([
        "all.json:10: parameters.m: `m` is declared twice",
        "all.json:18: derivatives.phi: a derivative for `phi`",
        "all.json:18: derivatives: no derivative for state `theta`",
        "all.json:18: derivatives.omega: unknown symbol `gg`",
        "all.json:20: failure: function `abs` takes 1 argument(s), found 2",
    ]) {
        assert!(line.contains(part), "{line} / {part}");
    }
    // Not JSON; not a plant file; not there.
    let o = qfi(&["plant", "check", &write(dir.path(), "cut.json", &PENDULUM[..200])]);
    assert!(stderr(&o).contains("cut.json:7: not JSON: EOF while parsing"), "{}", stderr(&o));
    let o = qfi(&[
        "simulate",
        "--plant",
        &write(dir.path(), "kb.json", "{\"format\": \"qfi-gains\"}"),
        "--controller",
        "pid:1,0,0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("kb.json:1: format: expected \"qfi-plant\", found \"qfi-gains\""), "{}", stderr(&o));
    let o = qfi(&["plant", "show", "no/such/plant.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such/plant.json"), "{}", stderr(&o));
}

#[test]
fn a_state_that_blows_up_ends_the_run_as_a_failure_with_its_time() {
    // ẋ = x² from x = 1 leaves every bound at t = 1.
    let dir = tempfile::tempdir().unwrap();
    let text = r#"{"format": "qfi-plant", "version": 1, "name": "blow-up",
      "states": {"x": 1}, "input": {"name": "u", "limit": 1},
      "derivatives": {"x": "x*x + 0*u"}, "output": {"signal": "x"},
      "situations": [{"name": "A", "role": "nominal", "duration": 3, "dt": 0.001, "ts": 0.01}]}"#;
    let path = write(dir.path(), "blow.json", text);
    let json = ok(&["simulate", "--plant", &path, "--controller", "pid:0,0,0", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(
        (&v["metrics"]["failed"], &v["metrics"]["failure"]),
        (&serde_json::json!(true), &serde_json::json!("diverged"))
    );
    let t = v["metrics"]["t_end"].as_f64().unwrap();
    assert!((0.99..=1.01).contains(&t), "{t}");
    let summary = ok(&["simulate", "--plant", &path, "--controller", "pid:0,0,0"]);
    assert!(summary.contains("FAILED (diverged) at t = 1.00"), "{summary}");
}

#[test]
fn a_file_plant_reaches_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let plant = write(dir.path(), "pendulum.json", PENDULUM);
    let listed = ok(&["situation", "list", "--plant", &plant, "--json"]);
    assert!(
        listed.contains(r#""name":"D1","role":"design""#) && listed.contains(r#""name":"T1","role":"contingency""#),
        "{listed}"
    );
    let shown = ok(&["situation", "show", "T1", "--plant", &plant, "--json"]);
    let shown: serde_json::Value = serde_json::from_str(&shown).unwrap();
    assert_eq!(
        shown["plant"],
        serde_json::json!({"m": 1.4, "l": 0.5, "b": 0.05, "g": 9.81, "u_max": 20.0, "fail": 1.0})
    );

    // A weak PID cannot hold the pole (m·g·l ≈ 4.9 N·m/rad against kp = 2); a designed one can.
    let weak = ok(&["simulate", "--plant", &plant, "--controller", "pid:2,0.2,0", "--json"]);
    let weak: serde_json::Value = serde_json::from_str(&weak).unwrap();
    assert_eq!(
        (&weak["metrics"]["failed"], &weak["metrics"]["failure"]),
        (&serde_json::json!(true), &serde_json::json!("condition"))
    );
    let gains = path("pid.json");
    let designed = ok(&[
        "sco",
        "pid",
        "--plant",
        &plant,
        "--max-gains",
        "100,20,20",
        "--population",
        "8",
        "--generations",
        "3",
        "--quiet",
        "--out",
        &gains,
        "--json",
    ]);
    let designed: serde_json::Value = serde_json::from_str(&designed).unwrap();
    assert_eq!(designed["provenance"]["situations"], serde_json::json!(["D1"]));
    let spec = format!("pid:{gains}");
    let run = ok(&["simulate", "--plant", &plant, "--controller", &spec, "--json", "--out", &path("run.csv")]);
    let run: serde_json::Value = serde_json::from_str(&run).unwrap();
    assert_eq!(run["metrics"]["failed"], false);
    assert!(std::fs::read_to_string(path("run.csv")).unwrap().contains("t,theta,omega,output,set_point,u,kp,kd,ki"));
    // A situation's parameter set from the command line, checked against the file's range.
    let heavy = ok(&["simulate", "--plant", &plant, "--controller", &spec, "--set", "plant.m=3", "--json"]);
    assert_ne!(heavy, ok(&["simulate", "--plant", &plant, "--controller", &spec, "--json"]));
    let o = qfi(&["simulate", "--plant", &plant, "--controller", &spec, "--set", "plant.m=-3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("plant.m: -3 is below its minimum 0"), "{}", stderr(&o));

    // The report over the file's situations, its shards merged back to the same bytes.
    let mean = format!("mean-gains:{spec}");
    let work = [
        "report",
        "--plant",
        &plant,
        "--controllers",
        &spec,
        "pid:2,0.2,0",
        &mean,
        "--reference",
        "pid:2,0.2,0",
        "--seeds",
        "12",
        "--quiet",
    ];
    let md = ok(&work);
    assert!(md.contains("| T1 | mean-gains:") && md.contains("failures: better (p < 0.001)"), "{md}");
    assert!(md.contains("ISE (rad²·s) [95 % CI]"), "{md}");
    let parts: Vec<String> = (0..2)
        .map(|k| {
            let p = path(&format!("part{k}.json"));
            ok(&[&work[..], &["--shard", &format!("{k}/2"), "--out", &p]].concat());
            p
        })
        .collect();
    assert_eq!(ok(&["report", "merge", &parts[1], &parts[0]]), md);

    // The map over two of its parameters.
    let map = ok(&[
        "map",
        "--plant",
        &plant,
        "--situation",
        "D1",
        "--controller",
        &spec,
        "--x",
        "disturbance.sigma=0:0.4:0.2",
        "--y",
        "plant.m=1:2:1",
        "--seeds",
        "4",
        "--quiet",
    ]);
    assert!(map.contains("| plant.m \\ disturbance.sigma | 0 | 0.2 | 0.4 |"), "{map}");

    // The fuzzy design: a teaching signal, a KB from it, the KB driving the plant, QFI over it.
    let ts = path("ts.csv");
    ok(&[
        "sco",
        "teach",
        "--plant",
        &plant,
        "--segments",
        "4",
        "--population",
        "6",
        "--generations",
        "2",
        "--quiet",
        "--out",
        &ts,
    ]);
    let kb = path("kb.json");
    ok(&[
        "sco",
        "train",
        "--signal",
        &ts,
        "--stage-generations",
        "2,2,2",
        "--population",
        "6",
        "--bp-epochs",
        "5",
        "--quiet",
        "--out",
        &kb,
    ]);
    let fc = ok(&["simulate", "--plant", &plant, "--controller", &format!("fc:{kb}"), "--json"]);
    let fc: serde_json::Value = serde_json::from_str(&fc).unwrap();
    assert_eq!(fc["metrics"]["failed"], false, "{fc}");
    let config = path("qfi.json");
    let kbs = format!("{kb},{kb}");
    let designed = ok(&[
        "sco",
        "qfi",
        "--plant",
        &plant,
        "--kbs",
        &kbs,
        "--correlation",
        "spatial",
        "--population",
        "4",
        "--generations",
        "1",
        "--noise-seeds",
        "1",
        "--quiet",
        "--out",
        &config,
        "--json",
    ]);
    let designed: serde_json::Value = serde_json::from_str(&designed).unwrap();
    let run =
        ok(&["simulate", "--plant", &plant, "--controller", &format!("qfi:{kbs}@{config}"), "--seed", "1", "--json"]);
    let run: serde_json::Value = serde_json::from_str(&run).unwrap();
    assert_eq!(run["metrics"]["ise"].as_f64().unwrap(), designed["fitness"].as_f64().unwrap());
    // What a file plant cannot do is one line.
    let o = qfi(&["simulate", "--plant", &plant, "--controller", &spec, "--integrator", "rk45"]);
    assert!(stderr(&o).contains("the file plant runs with the rk4 integrator only"), "{}", stderr(&o));
    let o = qfi(&["simulate", "--plant", &plant, "--controller", &spec, "--chain", "kb/manipulator/arm7.json"]);
    assert!(stderr(&o).contains("--chain: only for --plant manipulator"), "{}", stderr(&o));
}

/// A plant reading every function and operator of the grammar, bounded so that it runs.
const EVERY_FUNCTION: &str = r#"{"format": "qfi-plant", "version": 1, "name": "every-function",
  "parameters": {"a": 0.3, "u_max": 2},
  "states": {"x": 0.2, "v": 0.1},
  "input": {"name": "u", "limit": "u_max"},
  "disturbance": {"name": "w"},
  "define": {
    "s": "abs(x) + fabs(v) + acos(tanh(x)) + asin(tanh(v)) + atan(x) + ceil(x) + cos(x) + cosh(tanh(v)) + exp(tanh(x))",
    "q": "floor(v) + log(1 + x*x) + log10(2 + v*v) + log1p(x*x) + expm1(tanh(v)) + round(3*x) + sin(v) + sinh(tanh(x)) + sqrt(1 + v*v)",
    "p": "tan(tanh(x)) + acosh(1 + x*x) + asinh(v) + atanh(tanh(x)/2) + sign(v) + atan2(x, v) + pow(1 + x*x, a) + fmod(v, 0.7)",
    "c": "min(x, v) + max(x, v) + gt(x, v) + ge(x, v) + eq(x, v) + neq(x, v) + le(x, v) + lt(x, v) + (gt(x, 0) and lt(v, 0)) + (x or v) + !x + x % 0.3 + (1 + x*x)^a - -v"
  },
  "derivatives": {"x": "v", "v": "-4*x - v + 0.01*(s + q + p + c) + u + w + 0*t"},
  "output": {"signal": "x"},
  "failure": "gt(abs(x), 5)",
  "entropy": {"all": "v*v"},
  "situations": [{"name": "A", "role": "nominal", "disturbance": {"kind": "uniform", "low": -1, "high": 1}, "sensor_noise": 0.01, "duration": 5, "dt": 0.001, "ts": 0.01}]}"#;

#[test]
fn native_code_and_the_interpreter_give_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [("every.json", EVERY_FUNCTION), ("pendulum.json", PENDULUM)] {
        let plant = write(dir.path(), name, text);
        let run = |native: &str, out: &str| {
            let out = dir.path().join(out);
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_qfi"))
                .args(["simulate", "--plant", &plant, "--controller", "pid:20,2,1", "--json", "--out"])
                .arg(&out)
                .env("QFI_NATIVE", native)
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            (stdout(&o), std::fs::read_to_string(out).unwrap())
        };
        let (native, interpreted) = (run("1", "n.csv"), run("0", "i.csv"));
        assert!(native.1.lines().count() > 400, "{name}: {}", native.1.lines().count());
        assert_eq!(native, interpreted, "{name}");
    }
    // When the host has a C compiler, the model runs as native code, and says so.
    let has_cc = std::process::Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let shown = ok(&["plant", "show", &write(dir.path(), "every.json", EVERY_FUNCTION)]);
    if has_cc {
        assert!(shown.contains("runs as native code"), "{shown}");
    } else {
        assert!(shown.contains("interpreted ("), "{shown}");
    }
}

#[test]
fn the_ball_and_beams_design_gives_the_readmes_test_rows() {
    // README "A whole design on a plant of your own": T1 over the 200 seeds from 100001.
    let d = "examples/plants/ballbeam";
    let q = format!("qfi:{d}/kb1.json,{d}/kb2.json@{d}/qfi.json");
    let (mean, pid) = (format!("mean-gains:{q}"), format!("pid:{d}/pid-b1b2.json"));
    let json = ok(&[
        "report",
        "--plant",
        "examples/plants/ballbeam.json",
        "--situations",
        "T1",
        "--controllers",
        &q,
        &mean,
        &pid,
        "--json",
        "--quiet",
    ]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let failures: Vec<u64> = rows.iter().map(|r| r["failures"].as_u64().unwrap()).collect();
    assert_eq!(failures, [60, 22, 200], "{json}");
    assert!(rows.iter().all(|r| r["seeds"] == 200));
}

#[test]
fn plant_files_past_the_limits_are_refused_with_one_line_not_a_long_wait() {
    let dir = tempfile::tempdir().unwrap();
    let plant = |parameters: String, define: String, derivative: &str| {
        format!(
            r#"{{"format": "qfi-plant", "version": 1, "name": "big", "parameters": {{{parameters}}},
              "states": {{"x": 0}}, "input": {{"name": "u", "limit": 1}}, "define": {{{define}}},
              "derivatives": {{"x": "{derivative}"}}, "output": {{"signal": "x"}},
              "situations": [{{"name": "A", "role": "nominal", "duration": 1, "dt": 0.01, "ts": 0.01}}]}}"#
        )
    };
    // 20,000 parameters: over the 10,000 a file may declare.
    let many: Vec<String> = (0..20_000).map(|i| format!("\"p{i}\": {i}")).collect();
    let path = write(dir.path(), "many.json", &plant(many.join(", "), String::new(), "-x + u"));
    let o = qfi(&["plant", "check", &path]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("20000 parameters, over the limit of 10000"), "{}", stderr(&o));
    // 200 definitions of 750 operations each (constants of their own, so that none is shared):
    // over the 100,000 operations a model may make.
    let long = |j: usize| (0..250).map(|i| format!("x*{j}.{i} + ")).collect::<String>() + "x";
    let defs: Vec<String> = (0..200).map(|j| format!("\"d{j}\": \"{}\"", long(j))).collect();
    let path = write(dir.path(), "long.json", &plant(String::new(), defs.join(", "), "d199 - x + u"));
    let o = qfi(&["plant", "check", &path]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("operations, over the limit"), "{}", stderr(&o));
    // 9,000 names, 500 of them misspelt in one expression: the problems stop at 100 lines.
    let names: Vec<String> = (0..9_000).map(|i| format!("\"name{i}\": 1")).collect();
    let wrong: String = (0..500).map(|i| format!("nome{i} + ")).collect::<String>() + "x";
    let path = write(dir.path(), "wrong.json", &plant(names.join(", "), String::new(), &wrong));
    let o = qfi(&["plant", "check", &path]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.lines().count() <= 101 && e.contains("unknown symbol `nome0` (did you mean `name0`?)"), "{e}");
}
