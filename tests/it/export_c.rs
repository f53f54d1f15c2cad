//! `qfi kb export-c`: the generated C, compiled as strict C99 (`-Wall -Wextra -Werror
//! -pedantic`), evaluates every input as `qfi kb eval` does: the shipped KBs and fuzzylite's
//! examples (in the `peers` binary) on 10⁴ inputs each, to 1e-12 in double. What it cannot express it refuses on one
//! line naming the feature, with exit code 2.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::c::{max_difference, tempfile_dir};
use common::{qfi, stderr};
use rand::SeedableRng;
use rand::rngs::StdRng;

#[test]
fn the_shipped_kbs_in_c_are_kb_eval_to_1e_12() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut kbs: Vec<PathBuf> =
        ["kb/cartpole/kb1.json", "kb/cartpole/kb2.json", "kb/demo/gain-schedule.json"].map(|k| root.join(k)).to_vec();
    // The manipulator's seven FCs, each a KB document of `kb/manipulator/arm-fc.json`.
    let arm: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("kb/manipulator/arm-fc.json")).unwrap()).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-c-arm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let joints = arm["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 7);
    for (j, doc) in joints.iter().enumerate() {
        let path = dir.join(format!("arm_joint{}.json", j + 1));
        std::fs::write(&path, doc.to_string()).unwrap();
        kbs.push(path);
    }
    for kb in &kbs {
        let d = max_difference(kb, "double", 10_000);
        eprintln!("{}: largest relative difference {d:e}", kb.display());
        assert!(d <= 1e-12, "{}: the C module differs from kb eval by {d:e}", kb.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_float_module_stays_near_the_double_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = max_difference(&root.join("kb/cartpole/kb2.json"), "float", 10_000);
    eprintln!("kb2 in float: largest relative difference {d:e}");
    // Single precision: relative error some 1e-7 per operation; the gains are sums of ~8 terms.
    assert!(d > 0.0 && d < 1e-4, "kb2 in float: largest difference {d:e}");
}

#[test]
fn what_c_cannot_express_is_refused_on_one_line() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-c-refusals-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let kb2 = Path::new(env!("CARGO_MANIFEST_DIR")).join("kb/cartpole/kb2.json");
    let text = std::fs::read_to_string(&kb2).unwrap();
    let cases = [
        (
            "hold.json",
            text.replacen("\"no_rule_fired\": 185.4055913567909", "\"no_rule_fired\": \"hold-previous\"", 1),
            None,
        ),
        ("kb2.json", text.clone(), Some("9bad")),
        ("kb2.json", text.clone(), Some("double")),
    ];
    for (file, body, name) in cases {
        let path = dir.join(file);
        std::fs::write(&path, body).unwrap();
        let mut args = vec!["kb", "export-c", path.to_str().unwrap(), "--out", dir.to_str().unwrap()];
        if let Some(n) = name {
            args.extend(["--name", n]);
        }
        let o = qfi(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file} {name:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        let expected = if name.is_some() { "is not a name the module can take" } else { "output `kp`: lock-previous" };
        assert!(err.contains(expected), "{err}");
        assert!(!dir.join("9bad.c").exists() && !dir.join("double.c").exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Writes `engine` as native JSON into the test's scratch directory.
fn write_kb(engine: &qfi::fuzzy::Engine, file: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-c-kbs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(file);
    let text = qfi::fuzzy::format::engine_to_string(engine, qfi::fuzzy::format::EngineFormat::Json);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn grid_kbs_take_the_tables_and_fall_back_to_the_rules() {
    use qfi::fuzzy::{Shape, TNorm};
    // The 729-rule grid (the engine's three-input path), under both semantics; with the minimum
    // as conjunction one NaN input leaves the others' degrees standing.
    let mut grid = qfi::fuzzy::gallery::grid_kb(9);
    let path = write_kb(&grid, "grid729.json");
    let d = max_difference(&path, "double", 10_000);
    assert!(d <= 1e-12, "grid729: {d:e}");
    grid.blocks[0].conjunction = Some(TNorm::Minimum);
    let d = max_difference(&write_kb(&grid, "grid729min.json"), "double", 10_000);
    assert!(d <= 1e-12, "grid729 with minimum: {d:e}");
    let matlab = grid.with_semantics(qfi::fuzzy::Semantics::Matlab);
    let d = max_difference(&write_kb(&matlab, "grid729matlab.json"), "double", 10_000);
    assert!(d <= 1e-12, "grid729 under MATLAB's semantics: {d:e}");
    // Terms so wide that five cover every input: more than the tables' path takes, so the
    // module scans the rules, as the engine's general path does.
    let mut wide = qfi::fuzzy::gallery::grid_kb(5);
    for v in &mut wide.inputs {
        for (k, t) in v.terms.iter_mut().enumerate() {
            let a = -1.5 + 0.01 * k as f64;
            t.shape = Shape::Triangle { a, b: a + 1.5, c: a + 3.0 };
        }
    }
    let path = write_kb(&wide, "wide.json");
    assert!(wide.evaluator().uses_fast3(), "the wide grid is a three-input grid");
    let d = max_difference(&path, "double", 10_000);
    assert!(d <= 1e-12, "wide grid: {d:e}");
}

#[test]
fn random_engines_in_c_are_kb_eval_or_refused_by_name() {
    use qfi::fuzzy::gallery::{RandomModel, random_engine};
    let mut rng = StdRng::seed_from_u64(1919);
    let (mut exported, mut refused) = (0, 0);
    for k in 0..150 {
        let model = if k % 5 < 2 { RandomModel::Mamdani } else { RandomModel::TakagiSugeno };
        let mut engine = random_engine(&mut rng, model, k);
        if k % 3 == 0 {
            engine = engine.with_semantics(qfi::fuzzy::Semantics::Matlab);
        }
        if k % 2 == 0 {
            // Half of them without what the generator refuses, so that more of the shapes,
            // norms, hedges and activations are compiled.
            for o in &mut engine.outputs {
                if let qfi::fuzzy::NoRuleFired::HoldPrevious(v) = o.no_rule_fired {
                    o.no_rule_fired = qfi::fuzzy::NoRuleFired::Value(v);
                }
            }
        }
        let path = write_kb(&engine, &format!("random{k}.json"));
        let dir = tempfile_dir(&path, "probe");
        let o = qfi(&["kb", "export-c", path.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--name", "kb"]);
        std::fs::remove_dir_all(&dir).ok();
        if o.status.success() {
            let d = max_difference(&path, "double", 1_000);
            assert!(d <= 1e-12, "random engine {k}: {d:e}");
            exported += 1;
        } else {
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "random engine {k}: {err}");
            assert!(err.contains(": lock-previous") || err.contains("Automatic weighted"), "random engine {k}: {err}");
            refused += 1;
        }
    }
    eprintln!("random engines: {exported} exported, {refused} refused");
    assert!(exported >= 100, "only {exported} of 150 random engines exported");
}

/// A driver for a generated QFI controller: one measurement per line in, `u kp kd ki` out.
fn controller_driver(name: &str) -> String {
    format!(
        r#"#include <stdio.h>
#include <stdlib.h>
#include "{name}.h"
int main(void) {{
    {name}_state s;
    char word[64];
    {name}_init(&s);
    while (scanf("%63s", word) == 1) {{
        double u = {name}_step(&s, strtod(word, NULL));
        printf("%.17g %.17g %.17g %.17g\n", u, s.kp, s.kd, s.ki);
    }}
    return 0;
}}
"#
    )
}

/// The generated controller and the library's on the same measurements: u and the fused
/// gains of every sample, as (u, kp, kd, ki) rows of each.
fn controller_outputs(config: &Path, ys: &[f64], tag: &str) -> (Vec<[f64; 4]>, Vec<[f64; 4]>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (kb1, kb2) = (root.join("kb/cartpole/kb1.json"), root.join("kb/cartpole/kb2.json"));
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-c-gate-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let kbs = format!("{},{}", kb1.display(), kb2.display());
    let o = qfi(&[
        "gate",
        "export-c",
        config.to_str().unwrap(),
        "--kbs",
        &kbs,
        "--out",
        dir.to_str().unwrap(),
        "--name",
        "qfic",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(dir.join("driver.c"), controller_driver("qfic")).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let o = Command::new(&cc)
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-o",
            "driver",
            "driver.c",
            "qfic.c",
            "-lm",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "qfic.c does not build:\n{}", String::from_utf8_lossy(&o.stderr));
    let input = dir.join("ys.txt");
    std::fs::write(&input, ys.iter().map(|y| format!("{y:?}\n")).collect::<String>()).unwrap();
    let out = Command::new(dir.join("driver")).stdin(std::fs::File::open(&input).unwrap()).output().unwrap();
    assert!(out.status.success());
    let c: Vec<[f64; 4]> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|w| w.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    std::fs::remove_dir_all(&dir).ok();
    let spec = qfi::control::ControllerSpec::load(
        &format!("qfi:{},{}@{}", kb1.display(), kb2.display(), config.display()),
        qfi::control::Drives::Loop,
    )
    .unwrap();
    let mut ctl = spec.instantiate(0.005, 5.0).unwrap();
    let mut signals = Vec::new();
    let rust: Vec<[f64; 4]> = ys
        .iter()
        .enumerate()
        .map(|(k, &y)| {
            let mut u = [0.0];
            ctl.control(k as f64 * 0.005, &[y, 0.0, 0.0, 0.0], &mut u);
            ctl.signals(&mut signals);
            [u[0], signals[0], signals[1], signals[2]]
        })
        .collect();
    (c, rust)
}

#[test]
fn the_generated_qfi_controller_steps_as_the_librarys() {
    use rand_distr::{Distribution, Normal};
    // A decaying swing with sensor noise and a few kicks that saturate the force.
    let mut rng = StdRng::seed_from_u64(1919);
    let noise = Normal::new(0.0, 0.015).unwrap();
    let ys: Vec<f64> = (0..4000)
        .map(|k| {
            let t = k as f64 * 0.005;
            let kick = if k % 900 == 450 { 0.6 } else { 0.0 };
            0.17 * (-t / 4.0).exp() * (3.0 * t).cos() + noise.sample(&mut rng) + kick
        })
        .collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shipped = root.join("kb/cartpole/qfi.json");
    let mut configs = vec![("shipped".to_string(), shipped.clone())];
    // The other encodings, correlations and decodings on the same FCs.
    let text = std::fs::read_to_string(&shipped).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-c-configs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base: serde_json::Value = serde_json::from_str(&text).unwrap();
    // And the PID cores (DESIGN §4.2): another filter, each anti-windup.
    let conditional = serde_json::json!({"anti_windup": "conditional"});
    let back = serde_json::json!({"anti_windup": "back-calculation", "tt": 0.03});
    let derivative = serde_json::json!({"tf": 0.1, "derivative": "measurement"});
    for (tag, correlation, encoding, decoding, filter, pid) in [
        ("temporal-histogram-classical", "temporal", "histogram", "classical", 0.0, None),
        ("spatial-histogram-pmax", "spatial", "histogram", "pmax", 0.0, None),
        ("spacetime4-ecdf-amplified", "spacetime4", "ecdf", "amplified", 0.0, None),
        ("spacetime-direct-pmax-after-diffusion", "spacetime", "direct", "pmax", 0.0, None),
        ("temporal-direct-pmax-gain-filter", "temporal", "direct", "pmax", 0.05, None),
        ("shipped-conditional-integration", "temporal", "histogram", "pmax", 0.1, Some(&conditional)),
        ("shipped-back-calculation", "temporal", "histogram", "pmax", 0.1, Some(&back)),
        ("spatial-derivative-of-the-measurement", "spatial", "direct", "pmax", 0.0, Some(&derivative)),
    ] {
        let mut v = base.clone();
        v["correlation"] = correlation.into();
        v["encoding"] = encoding.into();
        v["decoding"] = decoding.into();
        v["gain_filter_s"] = filter.into();
        if let Some(pid) = pid {
            v["pid"] = pid.clone();
        }
        let p = dir.join(format!("{tag}.json"));
        std::fs::write(&p, v.to_string()).unwrap();
        configs.push((tag.to_string(), p));
    }
    // The anchor (qfi's extension): the gains held to a band around a fixed PID's, a NaN to it.
    let mut v = base.clone();
    v["anchor"] = serde_json::json!({"gains": [150.0, 20.0, 5.0], "delta_max": [0.3, 0.1, 0.5]});
    let p = dir.join("shipped-anchored.json");
    std::fs::write(&p, v.to_string()).unwrap();
    configs.push(("shipped-anchored".to_string(), p));
    let mut outputs = std::collections::BTreeMap::new();
    for (tag, config) in &configs {
        let (c, rust) = controller_outputs(config, &ys, tag);
        assert_eq!(c.len(), rust.len(), "{tag}");
        let mut saturated = 0;
        for (k, (a, b)) in c.iter().zip(&rust).enumerate() {
            for (j, (x, y)) in a.iter().zip(b).enumerate() {
                let d = (x - y).abs() / y.abs().max(1.0);
                assert!(d <= 1e-12, "{tag}: sample {k}, value {j} (u, kp, kd, ki): C {x}, qfi {y}");
            }
            saturated += usize::from(b[0].abs() == 5.0);
        }
        assert!(saturated > 0 && saturated < ys.len(), "{tag}: {saturated} saturated samples");
        outputs.insert(tag.clone(), rust);
    }
    // The anti-windups act: the commands leave the shipped controller's where it saturated.
    for tag in ["shipped-conditional-integration", "shipped-back-calculation", "shipped-anchored"] {
        let differ = outputs[tag].iter().zip(&outputs["shipped"]).filter(|(a, b)| a[0] != b[0]).count();
        assert!(differ > 100, "{tag}: {differ} samples differ from the shipped controller's");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped KB1 with its engine name, first term name and first output's name replaced
/// (the rules follow the renamed output), written as native JSON in `dir`.
fn renamed_kb1(dir: &Path, file: &str, engine: &str, output: &str) -> PathBuf {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/kb/cartpole/kb1.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["engine"]["name"] = engine.into();
    v["engine"]["outputs"][0]["name"] = output.into();
    for rule in v["engine"]["blocks"][0]["rules"].as_array_mut().unwrap() {
        let words: Vec<String> = rule
            .as_str()
            .unwrap()
            .split(' ')
            .map(|w| if w == "kp" { output.to_string() } else { w.to_string() })
            .collect();
        *rule = words.join(" ").into();
    }
    let p = dir.join(file);
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

/// Compiles `sources` (with a `main` that includes `headers`) under C99's strictest warnings.
fn compiles_strictly(dir: &Path, headers: &[&str], sources: &[&str]) {
    let includes: String = headers.iter().map(|h| format!("#include \"{h}\"\n")).collect();
    std::fs::write(dir.join("main.c"), format!("{includes}int main(void) {{ return 0; }}\n")).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let o = Command::new(&cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", "main", "main.c"])
        .args(sources)
        .arg("-lm")
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "does not build:\n{}", String::from_utf8_lossy(&o.stderr));
}

/// #35 item 17: the generated C failed `cc -std=c99 -Wall -Wextra -Werror -pedantic` for an
/// engine named `dimmer /* v2` (a nested comment), for bidirectional controls in a name (and put
/// a Trojan-Source vector into the comments), for a 5,000-character variable name (a string
/// longer than C99's 4,095), for `--name ctl` and `--name CTL` in one program (one header
/// guard), for `--name _math` (glibc's `_MATH_H`); `gate export-c` wrote `#define …_U_MAX 5`
/// (so `U_MAX / 2` was 2 in C) and, for `--u-max 1e300`, a 301-digit integer.
#[test]
fn names_and_constants_reach_c_escaped_guarded_and_as_doubles() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let hostile = "dimmer /* v2 \u{202e}\u{202a}\u{2067} */ int x; /*";
    let kb = renamed_kb1(d, "hostile.json", hostile, "kp");
    for name in ["ctl", "CTL"] {
        let o = qfi(&["kb", "export-c", kb.to_str().unwrap(), "--name", name, "--out", d.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let header = std::fs::read_to_string(d.join("ctl.h")).unwrap();
    let source = std::fs::read_to_string(d.join("ctl.c")).unwrap();
    assert!(header.is_ascii() && source.is_ascii(), "non-ASCII characters in the generated C");
    assert!(header.contains("dimmer / * v2 <U+202E><U+202A><U+2067> * / int x; / *"), "{header:.400}");
    assert!(header.contains("#ifndef QFI_ctl_H"), "{header:.600}");
    compiles_strictly(d, &["ctl.h", "CTL.h"], &["ctl.c", "CTL.c"]);

    // A 5,000-byte name is refused by name, with the limit; `_math` and 32 characters by the rule.
    let long = renamed_kb1(d, "long.json", "kb1", &"v".repeat(5000));
    let o = qfi(&["kb", "export-c", long.to_str().unwrap(), "--out", d.join("long").to_str().unwrap()]);
    common::assert_refused(&o, "a name of 5000 bytes (a generated module holds names up to 512 bytes)");
    let kb1 = concat!(env!("CARGO_MANIFEST_DIR"), "/kb/cartpole/kb1.json");
    for name in ["_math".to_string(), "n".repeat(32)] {
        let o = qfi(&["kb", "export-c", kb1, "--name", &name, "--out", d.join("x").to_str().unwrap()]);
        common::assert_refused(&o, "a C identifier of at most 31 characters");
    }

    // The gate's constants are double literals.
    let root = env!("CARGO_MANIFEST_DIR");
    for (u_max, literal) in [("5", "5.0"), ("1e300", "1e300")] {
        let out = d.join(format!("gate-{u_max}"));
        let o = Command::new(env!("CARGO_BIN_EXE_qfi"))
            .args(["gate", "export-c", "kb/cartpole/qfi.json", "--kbs", "kb/cartpole/kb1.json,kb/cartpole/kb2.json"])
            .args(["--name", "ctl", "--u-max", u_max, "--out", out.to_str().unwrap()])
            .current_dir(root)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let h = std::fs::read_to_string(out.join("ctl.h")).unwrap();
        assert!(h.contains(&format!("#define ctl_U_MAX {literal}\n")), "{h:.800}");
        assert!(h.contains("#define ctl_TS 0.005\n"), "{h:.800}");
    }
    let gate = d.join("gate-5");
    std::fs::write(gate.join("half.c"), "#include \"ctl.h\"\ndouble ctl_half(void) { return ctl_U_MAX / 2; }\n")
        .unwrap();
    compiles_strictly(&gate, &["ctl.h"], &["ctl.c", "half.c"]);
}
