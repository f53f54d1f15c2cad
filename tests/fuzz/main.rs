//! Mutation fuzzing of every reader (#15). Valid inputs of each kind — knowledge bases in the
//! three formats, `.fld` and CSV rows, situations, gate configs and gate inputs, gains, chains,
//! the arm's FC and QFI files, ρ and H, teaching signals, force replays, GA checkpoints, report
//! and map part files (these and checkpoints also with their digest recomputed), evaluation
//! logs, and the link's frames in both directions — are mutated by a seeded RNG, and each
//! mutation is read by the `qfi` binary in a child process under a memory limit and a CPU
//! limit (the evaluation logs by the library, in this process). A last pass gives every command
//! that writes a file a FIFO, a loop of links, a directory, a name too long and a chain of
//! links as its output.
//!
//! A run fails when the child is killed by a signal (an abort: a failed allocation, a stack
//! overflow; the CPU limit), exits with a code other than 0, 1 or 2 (101: a panic), outlives
//! the wall-clock limit, or says more (or less) than one `qfi: …` line on failure; a link
//! session that exits 0 must report finite, non-negative metrics.
//!
//! Its own test binary: it keeps every core busy, which the timing-sensitive link tests should
//! not share. `QFI_FUZZ_SEED` replaces the seed, `QFI_FUZZ_SCALE` multiplies the number of
//! mutations (the default gives more than 10,000); a failure names the seed, the target and the
//! mutation's index and keeps its input under `target/fuzz-failures/`.

#[path = "../it/common/mod.rs"]
mod common;

use std::ffi::OsString;
use std::fs::File;
use std::io::Read;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use qfi::fuzzy::format::{EngineFormat, ReadOptions, engine_to_string, read_engine};
use qfi::fuzzy::gallery::{RandomModel, random_engine, random_term};
use qfi::fuzzy::{Engine, ShapeKind};
use qfi::link::codec::{HostFrame, RobotFrame, seal};
use qfi::link::transport::{LineLink, Received, open, port_path, pty_pair};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const SEED: u64 = 0x0f22_2026_1217;
/// Address space of a child: far above what any bounded input needs, far below the machine.
const MEMORY: u64 = 2 << 30;
const CPU_SECONDS: u64 = 20;
const WALL: Duration = Duration::from_secs(30);

/// Numbers a tester tries first.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "4294967296",
    "18446744073709551615",
    "99999999999999999999999",
    "1e9",
    "1e6",
    "0.0000001",
    "-5e-324",
];

/// Tokens that break structure.
const TOKENS: &[&str] = &[
    "\"\"", "[]", "{}", "null", "true", "\"nan\"", ",", ":", ";", "(", ")", "[", "]", "{", "}", "\n", "\r\n", "\"",
    "\\", "\u{feff}", "é", "\u{0}", "\t", " and ", " or ", " not ", " is ", " then ", " very ", "*", "=", "#", "%",
];

/// Mutates `valid` by one to four edits: flipped bits, bytes replaced, spans deleted or
/// repeated, tokens and extreme numbers put in, lines swapped or repeated, the file cut short,
/// and long runs of one opener (nesting).
fn mutate(valid: &[u8], rng: &mut StdRng) -> Vec<u8> {
    let mut b = valid.to_vec();
    for _ in 0..rng.random_range(1..=4u32) {
        let n = b.len();
        let at = if n == 0 { 0 } else { rng.random_range(0..n) };
        match rng.random_range(0..10u32) {
            0 if n > 0 => b[at] ^= 1 << rng.random_range(0..8u32),
            1 if n > 0 => b[at] = rng.random(),
            2 => {
                let end = (at + rng.random_range(1..64usize)).min(n);
                b.drain(at..end);
            }
            3 => {
                let end = (at + rng.random_range(1..256usize)).min(n);
                let times = if rng.random_bool(0.1) { rng.random_range(2..2000usize) } else { 1 };
                let copy = b[at..end].repeat(times);
                b.splice(at..at, copy);
            }
            4 => {
                let t = TOKENS[rng.random_range(0..TOKENS.len())];
                b.splice(at..at, t.bytes());
            }
            5 | 6 => {
                // A number near `at` replaced by an extreme one.
                let Some(start) = (at..n).chain(0..at).find(|&i| b[i].is_ascii_digit()) else { continue };
                let mut s = start;
                while s > 0 && (b[s - 1].is_ascii_digit() || b[s - 1] == b'.' || b[s - 1] == b'-') {
                    s -= 1;
                }
                let mut e = start;
                while e < n && (b[e].is_ascii_digit() || b"eE.+-".contains(&b[e])) {
                    e += 1;
                }
                let x = NUMBERS[rng.random_range(0..NUMBERS.len())];
                b.splice(s..e, x.bytes());
            }
            7 => b.truncate(at),
            8 => {
                let mut lines: Vec<Vec<u8>> = b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                if lines.len() < 2 {
                    continue;
                }
                let (i, j) = (rng.random_range(0..lines.len()), rng.random_range(0..lines.len()));
                if rng.random_bool(0.5) {
                    lines.swap(i, j);
                } else {
                    let times = if rng.random_bool(0.2) { 1000 } else { 1 };
                    let line = lines[i].clone();
                    lines.splice(j..j, std::iter::repeat_n(line, times));
                }
                b = lines.join(&b'\n');
            }
            _ => {
                let opener = ["(", "[", "{", "-", "not ", "0"][rng.random_range(0..6usize)];
                let times = [10, 1000, 100_000][rng.random_range(0..3usize)];
                b.splice(at..at, opener.repeat(times).into_bytes());
            }
        }
    }
    b
}

/// What one child did.
struct Ran {
    status: Option<ExitStatus>,
    stdout: String,
    stderr: String,
}

fn limited(args: &[OsString], dir: &Path, stdout: Stdio) -> std::io::Result<Child> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_qfi"));
    cmd.args(args).current_dir(env!("CARGO_MANIFEST_DIR")).stdin(Stdio::null()).stdout(stdout);
    cmd.stderr(File::create(dir.join("stderr"))?);
    // SAFETY: setrlimit is async-signal-safe and touches nothing the parent shares.
    unsafe {
        cmd.pre_exec(|| {
            for (what, n) in [(libc::RLIMIT_AS, MEMORY), (libc::RLIMIT_CPU, CPU_SECONDS), (libc::RLIMIT_CORE, 0)] {
                let l = libc::rlimit { rlim_cur: n as libc::rlim_t, rlim_max: n as libc::rlim_t };
                if libc::setrlimit(what, &l) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
            }
            Ok(())
        });
    }
    cmd.spawn()
}

/// Waits for `child` at most [`WALL`] (then kills it: `status` None).
fn reap(mut child: Child, dir: &Path) -> Ran {
    let start = Instant::now();
    let mut nap = Duration::from_micros(200);
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) if start.elapsed() > WALL => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => {
                std::thread::sleep(nap);
                nap = (nap * 2).min(Duration::from_millis(10));
            }
            Err(_) => break None,
        }
    };
    let mut stdout = String::new();
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut stdout);
    } else if let Ok(t) = std::fs::read(dir.join("stdout")) {
        stdout = String::from_utf8_lossy(&t).into_owned();
    }
    let stderr =
        std::fs::read(dir.join("stderr")).map(|t| String::from_utf8_lossy(&t).into_owned()).unwrap_or_default();
    Ran { status, stdout, stderr }
}

fn run(args: &[OsString], dir: &Path) -> Ran {
    let out = match File::create(dir.join("stdout")) {
        Ok(f) => f,
        Err(e) => return Ran { status: None, stdout: String::new(), stderr: format!("harness: {e}") },
    };
    match limited(args, dir, Stdio::from(out)) {
        Ok(child) => reap(child, dir),
        Err(e) => Ran { status: None, stdout: String::new(), stderr: format!("harness: cannot start qfi: {e}") },
    }
}

/// Why a run is a failure, if it is.
fn judge(r: &Ran) -> Option<String> {
    let Some(status) = r.status else { return Some(format!("over {WALL:?} (killed)")) };
    if let Some(sig) = status.signal() {
        return Some(format!("killed by signal {sig}; stderr: {}", tail(&r.stderr)));
    }
    if let Some(at) = r.stderr.find("panicked") {
        let panic: Vec<&str> = r.stderr[at..].lines().take(2).collect();
        return Some(format!("a panic: {}", panic.join(" ⏎ ")));
    }
    match status.code() {
        Some(0) => None,
        Some(1 | 2) => {
            let lines: Vec<&str> = r.stderr.lines().collect();
            match lines.as_slice() {
                [one] if one.starts_with("qfi: ") && one.len() > 5 => None,
                _ => Some(format!("exit {status}, not one `qfi: …` line: {}", tail(&r.stderr))),
            }
        }
        _ => Some(format!("exit {status}: {}", tail(&r.stderr))),
    }
}

fn tail(s: &str) -> String {
    let s = s.trim();
    let cut = s.char_indices().rev().nth(400).map_or(0, |(i, _)| i);
    s[cut..].replace('\n', " ⏎ ")
}

/// The command line that reads `(input, run directory, mutation index)`.
type Args = dyn Fn(&str, &str, usize) -> Vec<String> + Sync;

/// A kind of input: its valid seeds and the command that reads a mutation of one (placed at
/// `input` in the run's own directory `dir`).
struct Target {
    name: &'static str,
    seeds: Vec<(String, Vec<u8>)>,
    runs: usize,
    /// The input's file name in the run's directory, when the reader needs one (a checkpoint).
    file_name: Option<String>,
    args: Box<Args>,
}

fn os(v: Vec<String>) -> Vec<OsString> {
    v.into_iter().map(OsString::from).collect()
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn read(p: impl AsRef<Path>) -> Vec<u8> {
    std::fs::read(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

fn seed_of(path: impl AsRef<Path>) -> (String, Vec<u8>) {
    let p = path.as_ref();
    (p.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(), read(p))
}

/// Runs `qfi` to make a valid seed input.
fn make<S: AsRef<str>>(args: &[S]) {
    let args: Vec<&str> = args.iter().map(AsRef::as_ref).collect();
    let o = common::qfi(&args);
    assert!(o.status.success(), "qfi {}: {}", args.join(" "), common::stderr(&o));
}

fn per_run_rng(seed: u64, target: &str, i: usize) -> StdRng {
    let mut h = qfi::hash::Fnv1a64::default();
    h.write(target.as_bytes());
    StdRng::seed_from_u64(qfi::hash::splitmix64(seed ^ h.finish() ^ (i as u64).wrapping_mul(qfi::hash::GOLDEN)))
}

fn scale() -> f64 {
    std::env::var("QFI_FUZZ_SCALE").ok().and_then(|s| s.parse().ok()).filter(|s: &f64| *s > 0.0).unwrap_or(1.0)
}

fn the_seed() -> u64 {
    std::env::var("QFI_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(SEED)
}

/// The checkpoint `sco pid` keeps in its `--checkpoint` directory.
const PID_CHECKPOINT: &str = "sco-pid.json";

/// A small GA-PID checkpointed in `dir` (which also receives its gains).
fn short_pid(generations: &str, dir: &str) -> Vec<String> {
    strings(&[
        "sco",
        "pid",
        "--situation",
        "S1",
        "--population",
        "4",
        "--generations",
        generations,
        "--checkpoint",
        dir,
        "--out",
        &format!("{dir}/pid.json"),
        "--quiet",
    ])
}

/// A short SCO chain on a teaching signal.
fn short_train(ts: &str, out: &str) -> Vec<String> {
    strings(&[
        "sco",
        "train",
        "--ts",
        ts,
        "--out",
        out,
        "--stage-generations",
        "1,1,1",
        "--population",
        "4",
        "--bp-epochs",
        "1",
        "--quiet",
    ])
}

/// Engines written under `corpus` as `.fll` and, where a `.fis` holds them, `.fis`: twelve
/// random ones (Mamdani and Takagi–Sugeno alternately), `all-terms` (every membership shape
/// on one input) and the shipped cart-pole KBs.
fn own_engines(corpus: &Path) -> Vec<PathBuf> {
    let mut rng = StdRng::seed_from_u64(15);
    let mut list: Vec<(String, Engine)> = (0..12)
        .map(|i| {
            let model = if i % 2 == 0 { RandomModel::Mamdani } else { RandomModel::TakagiSugeno };
            (format!("random{i}"), random_engine(&mut rng, model, i))
        })
        .collect();
    // A Mamdani frame whose first input holds one term of each shape (its rules name terms by
    // index, and there are more now than before).
    let mut all = random_engine(&mut rng, RandomModel::Mamdani, 12);
    let (lo, hi) = (all.inputs[0].min, all.inputs[0].max);
    let kinds = ShapeKind::ALL
        .into_iter()
        .filter(|k| !matches!(k, ShapeKind::Constant | ShapeKind::Linear | ShapeKind::Function));
    let mut terms = Vec::new();
    for kind in kinds {
        let term = (0..10_000)
            .map(|_| random_term(&mut rng, format!("T{}", terms.len()), lo, hi))
            .find(|t| t.kind() == kind)
            .unwrap_or_else(|| panic!("no {kind:?} drawn"));
        terms.push(term);
    }
    assert!(terms.len() >= all.inputs[0].terms.len());
    all.inputs[0].terms = terms;
    all.name = "all_terms".into();
    all.validate().unwrap();
    list.push(("all-terms".into(), all));
    for kb in ["kb/cartpole/kb1.json", "kb/cartpole/kb2.json"] {
        let e = read_engine(Path::new(kb), ReadOptions::default()).unwrap();
        list.push((Path::new(kb).file_stem().unwrap().to_string_lossy().into_owned(), e));
    }
    let mut paths = Vec::new();
    for (name, engine) in &list {
        for format in [EngineFormat::Fll, EngineFormat::Fis] {
            let text = engine_to_string(engine, format);
            if text.contains("not expressible") {
                continue;
            }
            let path = corpus.join(format!("{name}.{}", if format == EngineFormat::Fll { "fll" } else { "fis" }));
            std::fs::write(&path, text).unwrap();
            paths.push(path);
        }
    }
    assert!(paths.len() >= 20, "{} engine files", paths.len());
    paths
}

/// The file targets, their seeds made or found under `corpus`.
fn file_targets(corpus: &Path) -> Vec<Target> {
    let c = |name: &str| corpus.join(name).to_str().unwrap().to_string();
    // Engines of the project's own making in the two foreign formats: random engines of both
    // models, one with a term of every shape, and the shipped grid KBs.
    let engines = own_engines(corpus);
    // Small native KBs: one trained here from a short teaching signal, and all-terms converted.
    common::short_teaching_signal(&corpus.join("ts.csv"));
    make(&short_train(&c("ts.csv"), &c("small.json")));
    let all_terms = c("all-terms.fll");
    make(&["kb", "convert", &all_terms, &c("all-terms.json")]);
    make(&["kb", "eval", &all_terms, "--values", "8", "--out", &c("all-terms.fld")]);
    make(&["kb", "eval", &c("small.json"), "--values", "27", "--out", &c("small.fld")]);
    // A teaching signal of 200 rows (the header comments kept).
    let ts = String::from_utf8(read(corpus.join("ts.csv"))).unwrap();
    let short: Vec<&str> = ts.lines().take(211).collect();
    std::fs::write(corpus.join("ts-short.csv"), short.join("\n") + "\n").unwrap();
    make(&[
        "simulate",
        "--situation",
        "S1",
        "--duration",
        "0.1",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
        "--out",
        &c("run.csv"),
    ]);
    std::fs::create_dir(corpus.join("ck")).unwrap();
    make(&short_pid("1", &c("ck")));
    // Part files of a sharded report (a PID, an FC and QFI, two situations) and map.
    make(&[
        "report",
        "--situations",
        "S1,S3",
        "--seeds",
        "3",
        "--set",
        "duration=0.5",
        "--controllers",
        "pid:kb/cartpole/pid-s1.json",
        "fc:kb/cartpole/kb1.json",
        "qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@kb/cartpole/qfi.json",
        "--shard",
        "0/1",
        "--out",
        &c("report-part.json"),
        "--quiet",
    ]);
    make(&[
        "map",
        "--situation",
        "S1",
        "--x",
        "delay=0:0.02:0.01",
        "--y",
        "sensor_noise=0:0.01:0.01",
        "--controller",
        "pid:40,10,1",
        "--seeds",
        "2",
        "--set",
        "duration=0.5",
        "--shard",
        "0/1",
        "--out",
        &c("map-part.json"),
        "--quiet",
    ]);
    let situations: Vec<(String, Vec<u8>)> = ["S1", "S3", "R1", "nominal"]
        .iter()
        .map(|s| {
            let o = common::qfi(&["situation", "show", s]);
            let text = common::stdout(&o);
            ("json".into(), text.split_once('\n').unwrap().1.as_bytes().to_vec())
        })
        .collect();
    let mut gate_rows = String::from("t,kp1,kd1,ki1,kp2,kd2,ki2\n");
    for k in 0..60 {
        let x = k as f64 * 0.1;
        gate_rows += &format!(
            "{},{},{},{},{},{},{}\n",
            k as f64 * 0.005,
            300.0 + 50.0 * x.sin(),
            30.0 + 5.0 * x.cos(),
            20.0 + x,
            250.0 - 40.0 * x.cos(),
            25.0 + 3.0 * x.sin(),
            15.0 + 0.5 * x
        );
    }
    std::fs::write(corpus.join("g.csv"), &gate_rows).unwrap();
    let link = |m: f64| format!(r#"{{"length": 0.5, "mass": {m}, "friction": 0.5, "torque_max": 500}}"#);
    let chain =
        format!(r#"{{"links": [{}]}}"#, (0..7).map(|k| link(0.5 + 0.1 * k as f64)).collect::<Vec<_>>().join(", "));
    let hamiltonian = r#"{"initial": [[1, 0], [0, -1]], "final": [[0, [0, -1]], [[0, 1], 0]]}"#;
    std::fs::write(corpus.join("h.json"), hamiltonian).unwrap();
    std::fs::write(corpus.join("rho.json"), r#"{"rho": [[0.7, 0], [0, 0.3]]}"#).unwrap();
    let checkpoint = corpus.join("ck").join(PID_CHECKPOINT);

    let mut kb_seeds: Vec<(String, Vec<u8>)> = engines.iter().map(seed_of).collect();
    kb_seeds.push(seed_of(corpus.join("small.json")));
    kb_seeds.push(seed_of(corpus.join("all-terms.json")));
    kb_seeds.push(seed_of("kb/cartpole/kb2.json"));
    let (small, h, rho, g) = (c("small.json"), c("h.json"), c("rho.json"), c("g.csv"));
    let sim = |controller: String| {
        strings(&["simulate", "--situation", "S1", "--duration", "0.1", "--json", "--controller"])
            .into_iter()
            .chain([controller])
            .collect::<Vec<_>>()
    };
    vec![
        Target {
            name: "kb",
            seeds: kb_seeds,
            runs: 3600,
            file_name: None,
            args: Box::new(|m, dir, i| match i % 4 {
                0 | 1 => strings(&["kb", "eval", m, "--values", "5"]),
                2 => strings(&["kb", "show", m]),
                _ => {
                    let to = ["json", "fll", "fis"][i / 4 % 3];
                    vec!["kb".into(), "convert".into(), m.into(), format!("{dir}/out.{to}")]
                }
            }),
        },
        Target {
            name: "fld",
            seeds: vec![seed_of(corpus.join("all-terms.fld"))],
            runs: 600,
            file_name: None,
            args: Box::new(move |m, _, _| strings(&["kb", "check", &all_terms, "--against", m])),
        },
        Target {
            name: "fld-small",
            seeds: vec![seed_of(corpus.join("small.fld")), seed_of("kb/demo/samples.csv")],
            runs: 600,
            file_name: None,
            args: Box::new(move |m, _, i| {
                if i % 2 == 0 {
                    strings(&["kb", "eval", &small, "--input", m])
                } else {
                    strings(&["kb", "check", &small, "--against", m])
                }
            }),
        },
        Target {
            name: "situation",
            seeds: situations,
            runs: 1000,
            file_name: None,
            args: Box::new(|m, _, i| {
                let controller = if i % 8 == 7 { "pid:kb/manipulator/arm-pid.json" } else { "pid:300,30,20" };
                let plant = if i % 8 == 7 { "manipulator" } else { "cartpole" };
                strings(&[
                    "simulate",
                    "--plant",
                    plant,
                    "--situation",
                    m,
                    "--duration",
                    "0.1",
                    "--controller",
                    controller,
                    "--json",
                ])
            }),
        },
        Target {
            name: "gate-config",
            seeds: vec![seed_of("kb/cartpole/qfi.json")],
            runs: 700,
            file_name: None,
            args: Box::new(move |m, _, i| {
                if i % 2 == 0 {
                    strings(&["gate", "--config", m, "--input", &g])
                } else {
                    sim(format!("qfi:kb/cartpole/kb1.json,kb/cartpole/kb2.json@{m}"))
                }
            }),
        },
        Target {
            name: "gate-input",
            seeds: vec![seed_of(corpus.join("g.csv"))],
            runs: 500,
            file_name: None,
            args: Box::new(|m, _, i| {
                if i % 2 == 0 {
                    strings(&["gate", "--input", m])
                } else {
                    strings(&["gate", "--input", m, "--config", "kb/cartpole/qfi.json", "--trace"])
                }
            }),
        },
        Target {
            name: "gains",
            seeds: vec![seed_of("kb/cartpole/pid-s1.json"), seed_of("kb/cartpole/pid-hand.json")],
            runs: 500,
            file_name: None,
            args: Box::new(move |m, _, i| {
                if i % 3 == 2 {
                    strings(&[
                        "report",
                        "--situations",
                        "S1",
                        "--controllers",
                        &format!("mean-gains:pid:{m}"),
                        "--seeds",
                        "1",
                    ])
                } else {
                    sim(format!("pid:{m}"))
                }
            }),
        },
        Target {
            name: "chain",
            seeds: vec![("json".into(), chain.into_bytes())],
            runs: 500,
            file_name: None,
            args: Box::new(|m, _, _| {
                strings(&[
                    "simulate",
                    "--plant",
                    "manipulator",
                    "--chain",
                    m,
                    "--duration",
                    "0.05",
                    "--controller",
                    "pid:kb/manipulator/arm-pid.json",
                    "--json",
                ])
            }),
        },
        Target {
            name: "arm-files",
            seeds: vec![seed_of("kb/manipulator/arm-qfi.json"), seed_of("kb/manipulator/arm-pid.json")],
            runs: 500,
            file_name: None,
            args: Box::new(|m, _, i| {
                let controller =
                    if i % 2 == 0 { format!("qfi:kb/manipulator/arm-fc.json@{m}") } else { format!("pid:{m}") };
                strings(&[
                    "simulate",
                    "--plant",
                    "manipulator",
                    "--duration",
                    "0.05",
                    "--controller",
                    &controller,
                    "--json",
                ])
            }),
        },
        Target {
            name: "quantum",
            seeds: vec![seed_of(corpus.join("h.json")), seed_of(corpus.join("rho.json"))],
            runs: 800,
            file_name: None,
            args: Box::new(move |m, _, i| {
                if i % 2 == 0 {
                    strings(&["quantum", "work", "--hamiltonian", m, "--state", &rho, "--json"])
                } else {
                    strings(&["quantum", "work", "--hamiltonian", &h, "--state", m, "--json"])
                }
            }),
        },
        Target {
            name: "teaching-signal",
            seeds: vec![seed_of(corpus.join("ts-short.csv"))],
            runs: 500,
            file_name: None,
            args: Box::new(|m, dir, i| {
                if i % 3 == 2 {
                    let mut v =
                        strings(&["simulate", "--situation", "S1", "--duration", "0.1", "--json", "--controller"]);
                    v.push(format!("schedule:{m}"));
                    v
                } else {
                    short_train(m, &format!("{dir}/kb.json"))
                }
            }),
        },
        Target {
            name: "replay",
            seeds: vec![seed_of(corpus.join("run.csv"))],
            runs: 300,
            file_name: None,
            args: Box::new(|m, _, _| {
                let mut v = strings(&["simulate", "--situation", "S1", "--duration", "0.1", "--json", "--controller"]);
                v.push(format!("replay:{m}"));
                v
            }),
        },
        Target {
            name: "checkpoint",
            seeds: vec![seed_of(&checkpoint)],
            runs: 400,
            file_name: Some(PID_CHECKPOINT.into()),
            args: Box::new(|_, dir, _| short_pid("2", dir)),
        },
        // The same mutations with the digest made right again (REDIGESTED): what the state's own
        // checks see when a forger recomputes it.
        Target {
            name: "checkpoint-redigested",
            seeds: vec![seed_of(&checkpoint)],
            runs: 300,
            file_name: Some(PID_CHECKPOINT.into()),
            args: Box::new(|_, dir, _| short_pid("2", dir)),
        },
        Target {
            name: "report-part",
            seeds: vec![seed_of(corpus.join("report-part.json"))],
            runs: 300,
            file_name: None,
            args: Box::new(|m, _, _| strings(&["report", "merge", m])),
        },
        Target {
            name: "report-part-redigested",
            seeds: vec![seed_of(corpus.join("report-part.json"))],
            runs: 400,
            file_name: None,
            args: Box::new(|m, _, _| strings(&["report", "merge", m, "--json"])),
        },
        Target {
            name: "map-part-redigested",
            seeds: vec![seed_of(corpus.join("map-part.json"))],
            runs: 300,
            file_name: None,
            args: Box::new(|m, _, _| strings(&["map", "merge", m])),
        },
    ]
}

/// The targets whose mutations, when still JSON objects, get their `digest` recomputed as qfi
/// computes it (FNV-1a 64 of the JSON without the field), so that the checks behind the digest
/// are fuzzed too.
const REDIGESTED: &[&str] = &["checkpoint-redigested", "report-part-redigested", "map-part-redigested"];

fn redigest(input: Vec<u8>) -> Vec<u8> {
    let Ok(mut v) = serde_json::from_slice::<serde_json::Value>(&input) else { return input };
    if !v.is_object() {
        return input;
    }
    v["digest"] = qfi::hash::json_digest_without(&v, "digest").into();
    v.to_string().into_bytes()
}

/// Exit codes seen per target: 0, 1, 2 (what a mutation led to; printed with `--nocapture`).
type Tally = Mutex<std::collections::BTreeMap<&'static str, [usize; 3]>>;

fn count(tally: &Tally, target: &'static str, r: &Ran) {
    if let Some(c @ 0..=2) = r.status.and_then(|s| s.code()) {
        tally.lock().unwrap().entry(target).or_default()[c as usize] += 1;
    }
}

fn tally_text(tally: Tally) -> String {
    tally
        .into_inner()
        .unwrap()
        .iter()
        .map(|(t, [a, b, c])| format!("  {t}: {a} exit 0, {b} exit 1, {c} exit 2\n"))
        .collect()
}

/// A failure, for the report.
struct Failure {
    target: &'static str,
    index: usize,
    why: String,
    kept: Option<PathBuf>,
}

fn keep(target: &str, index: usize, ext: &str, input: &[u8]) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
    std::fs::create_dir_all(&dir).ok()?;
    let p = dir.join(format!("{target}-{index}.{ext}"));
    std::fs::write(&p, input).ok()?;
    Some(p)
}

/// Runs jobs `0..n` on every core; `job(i)` gives a failure or None.
fn on_every_core(n: usize, job: &(dyn Fn(usize) -> Option<Failure> + Sync)) -> Vec<Failure> {
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(4);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= n {
                        break;
                    }
                    if let Some(f) = job(i) {
                        failures.lock().unwrap().push(f);
                    }
                }
            });
        }
    });
    let mut f = failures.into_inner().unwrap();
    f.sort_by_key(|f| (f.target, f.index));
    f
}

fn report(failures: &[Failure], seed: u64) -> String {
    let mut s = format!("{} failures (QFI_FUZZ_SEED={seed}):\n", failures.len());
    for f in failures.iter().take(25) {
        s += &format!(
            "  {} #{}: {}{}\n",
            f.target,
            f.index,
            f.why,
            f.kept.as_ref().map_or(String::new(), |p| format!(" [input: {}]", p.display()))
        );
    }
    s
}

#[test]
fn every_file_reader_survives_mutations() {
    let seed = the_seed();
    let tmp = tempfile::tempdir().unwrap();
    let corpus = tmp.path().join("corpus");
    std::fs::create_dir(&corpus).unwrap();
    let targets = file_targets(&corpus);
    let jobs: Vec<(usize, usize)> = targets
        .iter()
        .enumerate()
        .flat_map(|(t, target)| (0..(target.runs as f64 * scale()).ceil() as usize).map(move |i| (t, i)))
        .collect();
    let runs = tmp.path().join("runs");
    let tally = Tally::default();
    let failures = on_every_core(jobs.len(), &|j| {
        let (t, i) = jobs[j];
        let target = &targets[t];
        let mut rng = per_run_rng(seed, target.name, i);
        let (ext, valid) = &target.seeds[rng.random_range(0..target.seeds.len())];
        let input = mutate(valid, &mut rng);
        let input = if REDIGESTED.contains(&target.name) { redigest(input) } else { input };
        let dir = runs.join(format!("{}-{i}", target.name));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(target.file_name.clone().unwrap_or_else(|| format!("input.{ext}")));
        std::fs::write(&file, &input).unwrap();
        let args = (target.args)(file.to_str().unwrap(), dir.to_str().unwrap(), i);
        let ran = run(&os(args), &dir);
        count(&tally, target.name, &ran);
        let failure = judge(&ran).map(|why| Failure {
            target: target.name,
            index: i,
            why,
            kept: keep(target.name, i, ext, &input),
        });
        let _ = std::fs::remove_dir_all(&dir);
        failure
    });
    assert!(jobs.len() >= (10_000.0 * scale().min(1.0)) as usize, "only {} mutations", jobs.len());
    assert!(failures.is_empty(), "{}", report(&failures, seed));
    eprintln!("{} mutated files read, seed {seed}: no failure\n{}", jobs.len(), tally_text(tally));
}

/// Mutates a frame: mostly its body, sealed again with a correct checksum (so that the fields
/// are what is tested, not only the checksum); sometimes the whole line.
fn mutate_frame(line: &str, rng: &mut StdRng) -> Vec<u8> {
    match line.rsplit_once('*') {
        Some((body, _)) if rng.random_bool(0.8) => {
            let body = mutate(body.as_bytes(), rng);
            let body = String::from_utf8_lossy(&body).replace(['\n', '\r'], " ");
            seal(&body).into_bytes()
        }
        _ => mutate(line.as_bytes(), rng),
    }
}

/// A pseudo-terminal whose reader is gone takes 64 KiB and then blocks a writer for ever (a
/// mutated frame can be longer): the harness's writes give up instead (the link's write
/// timeout).
fn nonblocking(port: &impl std::os::fd::AsRawFd) {
    let fd = port.as_raw_fd();
    // SAFETY: fcntl on a descriptor this process owns.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK);
    }
}

const FRAMES: usize = 40;
const FRAME_FAULT: f64 = 0.3;

/// The host (`qfi remote`) against a robot, played here, whose HELLO and sensor frames are
/// mutated: it ends with one line or finite, non-negative metrics.
fn host_session(seed: u64, i: usize, dir: &Path, tally: &Tally) -> Option<String> {
    let mut rng = per_run_rng(seed, "robot-frames", i);
    let (master, slave) = pty_pair().map_err(|e| format!("harness: {e}")).ok()?;
    let path = port_path(&slave);
    let args = strings(&[
        "remote",
        "--port",
        &path,
        "--controller",
        "pid:10,1,0",
        "--cycles",
        "25",
        "--timeout-ms",
        "300",
        "--handshake-ms",
        "1000",
        "--json",
    ]);
    let child = match limited(&os(args), dir, Stdio::piped()) {
        Ok(c) => c,
        Err(e) => return Some(format!("harness: {e}")),
    };
    // Only the child holds the port: when it exits, writes here fail instead of filling a
    // queue nobody reads (a full pseudo-terminal blocks its writer). Until the child has
    // opened it, reads fail; they are tried again.
    drop(slave);
    nonblocking(&master);
    let mut link = LineLink::new(master);
    let give_up = Instant::now() + Duration::from_secs(5);
    let mut heard = false;
    while Instant::now() < give_up {
        match link.next_line(give_up) {
            Ok(Received::Line(qfi::link::codec::Line::Text(t))) if t.starts_with("HELLO") => {
                heard = true;
                break;
            }
            Ok(_) => {}
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    if heard {
        let hello =
            RobotFrame::Hello { name: "cartpole".into(), version: "1".into(), sensors: 4, actuators: 1, period_ms: 5 };
        let hello = hello.encode();
        let sent = if rng.random_bool(0.5) { mutate_frame(&hello, &mut rng) } else { hello.into_bytes() };
        let mut ok = link.send_bytes(&[sent.as_slice(), b"\n"].concat()).is_ok();
        for k in 0..FRAMES as u32 {
            if !ok {
                break;
            }
            let theta = 0.1 * (k as f64 * 0.2).cos();
            let frame = RobotFrame::Sensors { seq: k, t_ms: 5 * k as u64, y: vec![theta, 0.0, 0.0, 0.0] }.encode();
            let sent = if rng.random_bool(FRAME_FAULT) { mutate_frame(&frame, &mut rng) } else { frame.into_bytes() };
            ok = link.send_bytes(&[sent.as_slice(), b"\n"].concat()).is_ok();
            let _ = link.next_line(Instant::now() + Duration::from_millis(5));
        }
    }
    drop(link);
    let ran = reap(child, dir);
    count(tally, "robot-frames", &ran);
    judge(&ran).or_else(|| metrics_problem(&ran))
}

/// A session that exits 0 reports metrics that are finite and not negative.
fn metrics_problem(r: &Ran) -> Option<String> {
    if r.status.and_then(|s| s.code()) != Some(0) {
        return None;
    }
    let v: serde_json::Value = match serde_json::from_str(r.stdout.trim()) {
        Ok(v) => v,
        Err(e) => return Some(format!("exit 0 without a JSON summary ({e}): {}", tail(&r.stdout))),
    };
    let m = v["metrics"].as_object()?;
    for (k, x) in m {
        if let Some(x) = x.as_f64()
            && !(x.is_finite() && x >= 0.0)
        {
            return Some(format!("metric {k} = {x}: {}", tail(&r.stdout)));
        }
    }
    None
}

/// The robot (`qfi robot`) against a host, played here, whose HELLO, commands, gains and
/// RESETs are mutated.
fn robot_session(seed: u64, i: usize, dir: &Path, tally: &Tally) -> Option<String> {
    let mut rng = per_run_rng(seed, "host-frames", i);
    let args = strings(&[
        "robot",
        "--pty",
        "--fast",
        "--sessions",
        "1",
        "--situation",
        "S1",
        "--reply-timeout-ms",
        "20",
        "--json",
    ]);
    let mut child = match limited(&os(args), dir, Stdio::piped()) {
        Ok(c) => c,
        Err(e) => return Some(format!("harness: {e}")),
    };
    // The port's path is the first line on stdout.
    let mut out = child.stdout.take().unwrap();
    let mut path = Vec::new();
    let mut byte = [0u8];
    while out.read(&mut byte).is_ok_and(|n| n == 1) && byte[0] != b'\n' {
        path.push(byte[0]);
    }
    let path = String::from_utf8_lossy(&path).into_owned();
    if let Ok(port) = open(&path, 115_200) {
        nonblocking(&port);
        let mut link = LineLink::new(port);
        let send = |frame: String, rng: &mut StdRng, link: &mut LineLink<_>| {
            let bytes = if rng.random_bool(FRAME_FAULT) { mutate_frame(&frame, rng) } else { frame.into_bytes() };
            link.send_bytes(&[bytes.as_slice(), b"\n"].concat()).is_ok()
        };
        let mut ok = send(HostFrame::Hello { version: "1".into() }.encode(), &mut rng, &mut link);
        let mut seq = 0u32;
        for k in 0..FRAMES {
            if !ok {
                break;
            }
            if let Ok(Received::Line(qfi::link::codec::Line::Text(t))) =
                link.next_line(Instant::now() + Duration::from_millis(30))
                && let Ok(RobotFrame::Sensors { seq: s, .. }) = RobotFrame::decode(&t)
            {
                seq = s;
            }
            let frame = match k % 20 {
                7 => HostFrame::Gains { seq, kp: 300.0, kd: 30.0, ki: 20.0 },
                13 => HostFrame::Reset { params: vec![("seed".into(), "3".into()), ("delay".into(), "0.01".into())] },
                _ => HostFrame::Command { seq, u: vec![0.5] },
            };
            ok = send(frame.encode(), &mut rng, &mut link);
        }
        // A device waits for its next host: a clean HELLO and STOP end the one session it
        // serves, whatever state the mutations left it in.
        let _ = link.send_bytes(format!("{}\n", HostFrame::Hello { version: "1".into() }.encode()).as_bytes());
        let answer = Instant::now() + Duration::from_secs(2);
        while let Ok(Received::Line(l)) = link.next_line(answer) {
            if matches!(l, qfi::link::codec::Line::Text(t) if t.starts_with("HELLO")) {
                break;
            }
        }
        let _ = link.send_bytes(format!("{}\n", HostFrame::Stop.encode()).as_bytes());
        let _ = link.next_line(Instant::now() + Duration::from_millis(20));
    }
    child.stdout = Some(out);
    let ran = reap(child, dir);
    count(tally, "host-frames", &ran);
    judge(&ran)
}

#[test]
fn both_ends_of_the_link_survive_mutated_frames() {
    let seed = the_seed();
    let tmp = tempfile::tempdir().unwrap();
    let sessions = (150.0 * scale()).ceil() as usize;
    let tally = Tally::default();
    let failures = on_every_core(2 * sessions, &|j| {
        let (name, i) = if j % 2 == 0 { ("robot-frames", j / 2) } else { ("host-frames", j / 2) };
        let dir = tmp.path().join(format!("{name}-{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let why = if j % 2 == 0 { host_session(seed, i, &dir, &tally) } else { robot_session(seed, i, &dir, &tally) };
        let _ = std::fs::remove_dir_all(&dir);
        why.map(|why| Failure { target: name, index: i, why, kept: None })
    });
    assert!(failures.is_empty(), "{}", report(&failures, seed));
    eprintln!(
        "{} link sessions, about {} mutated frames, seed {seed}: no failure\n{}",
        2 * sessions,
        (2.0 * sessions as f64 * FRAMES as f64 * FRAME_FAULT) as usize,
        tally_text(tally)
    );
}

/// The evaluation log `qfi remote --optimize --log` resumes from (`qfi::link::tune::EvalLog`),
/// in this process: every mutation of a valid log is opened as a resumed log, which must give
/// a log or an error, never a panic, and keeps only candidates with a genome and a fitness.
#[test]
fn the_evaluation_log_reader_survives_mutations() {
    use qfi::link::tune::EvalLog;
    let seed = the_seed();
    let dir = tempfile::tempdir().unwrap();
    let valid = dir.path().join("valid.jsonl");
    {
        let mut log = EvalLog::open(Some(&valid), "fuzz-problem").unwrap();
        for k in 0..12 {
            let x = [k as f64 * 0.1, 1.0 - k as f64 * 0.05, 2.5];
            log.append(&x, 0.01 * k as f64, serde_json::json!({"cycles": 400, "ise": 0.01 * k as f64})).unwrap();
        }
    }
    let text = std::fs::read(&valid).unwrap();
    let runs = (2000.0 * scale()).ceil() as usize;
    let mut opened = 0;
    for i in 0..runs {
        let mut rng = per_run_rng(seed, "evaluation-log", i);
        let input = mutate(&text, &mut rng);
        let file = dir.path().join(format!("log-{i}.jsonl"));
        std::fs::write(&file, &input).unwrap();
        let result = std::panic::catch_unwind(|| EvalLog::open(Some(&file), "fuzz-problem").map(|l| l.len()));
        match result {
            Err(_) => panic!("evaluation log mutation {i} (seed {seed}) panicked; input kept at {}", file.display()),
            Ok(Ok(n)) => {
                opened += 1;
                assert!(n <= input.iter().filter(|&&b| b == b'\n').count(), "mutation {i}: {n} candidates");
            }
            Ok(Err(e)) => assert!(!e.to_string().is_empty()),
        }
        let _ = std::fs::remove_file(&file);
    }
    eprintln!("{runs} mutated evaluation logs, seed {seed}: {opened} opened, the rest refused, no panic");
}

/// Every command that writes a file, with its output a FIFO, a link to a FIFO, a loop of links,
/// a directory and a name of 256 bytes: each is refused before any work with one line and exit
/// 2, and the FIFO is still a FIFO; and with its output a chain of links to a file, the file at
/// the end of the chain is written and the links stay links.
#[test]
fn every_command_that_writes_a_file_keeps_to_the_output_rule() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let c = |name: &str| d.join(name).to_str().unwrap().to_string();
    common::short_teaching_signal(&d.join("ts.csv"));
    let kbs = "kb/cartpole/kb1.json,kb/cartpole/kb2.json";
    let quick_ga = ["--population", "4", "--generations", "1", "--quiet"];
    // (the command with OUT where the output goes, whether it is cheap enough to run through).
    let commands: Vec<(Vec<String>, bool)> = vec![
        (strings(&["kb", "eval", "kb/cartpole/kb1.json", "--values", "3", "--out", "OUT"]), true),
        (strings(&["kb", "convert", "kb/cartpole/kb1.json", "OUT.fll"]), true),
        (strings(&["gate", "--input", &c("g.csv"), "--out", "OUT"]), true),
        (
            strings(&[
                "simulate",
                "--situation",
                "S1",
                "--duration",
                "0.2",
                "--controller",
                "pid:40,10,1",
                "--out",
                "OUT",
            ]),
            true,
        ),
        (
            strings(&[
                "simulate",
                "--situation",
                "S1",
                "--duration",
                "0.2",
                "--controller",
                "pid:40,10,1",
                "--plot",
                "OUT.svg",
            ]),
            true,
        ),
        (
            strings(&[
                "report",
                "--situations",
                "S1",
                "--seeds",
                "2",
                "--set",
                "duration=0.2",
                "--controllers",
                "pid:40,10,1",
                "--quiet",
                "--out",
                "OUT",
            ]),
            true,
        ),
        (
            strings(&[
                "report",
                "--situations",
                "S1",
                "--seeds",
                "2",
                "--set",
                "duration=0.2",
                "--controllers",
                "pid:40,10,1",
                "--quiet",
                "--figure",
                "OUT.svg",
            ]),
            false,
        ),
        (
            strings(&[
                "report",
                "--situations",
                "S1",
                "--seeds",
                "2",
                "--set",
                "duration=0.2",
                "--controllers",
                "pid:40,10,1",
                "--quiet",
                "--shard",
                "0/1",
                "--out",
                "OUT",
            ]),
            true,
        ),
        (strings(&["report", "merge", &c("part.json"), "--out", "OUT"]), true),
        (
            strings(&[
                "map",
                "--situation",
                "S1",
                "--x",
                "delay=0:0.01:0.01",
                "--y",
                "sensor_noise=0:0.01:0.01",
                "--controller",
                "pid:40,10,1",
                "--seeds",
                "1",
                "--set",
                "duration=0.2",
                "--quiet",
                "--out",
                "OUT",
            ]),
            true,
        ),
        (
            strings(&[
                "map",
                "--situation",
                "S1",
                "--x",
                "delay=0:0.01:0.01",
                "--y",
                "sensor_noise=0:0.01:0.01",
                "--controller",
                "pid:40,10,1",
                "--seeds",
                "1",
                "--set",
                "duration=0.2",
                "--quiet",
                "--plot",
                "OUT.svg",
            ]),
            false,
        ),
        (
            strings(&[
                "margins",
                "--situation",
                "S1",
                "--controllers",
                "pid:40,10,1",
                "--field",
                "sensor_noise",
                "--seeds",
                "2",
                "--set",
                "duration=0.2",
                "--out",
                "OUT",
            ]),
            false,
        ),
        (
            [
                strings(&["sco", "pid", "--situation", "S1", "--set", "duration=0.2", "--out", "OUT"]),
                strings(&quick_ga),
            ]
            .concat(),
            true,
        ),
        (
            [
                strings(&["sco", "pid", "--situation", "S1", "--set", "duration=0.2", "--log", "OUT"]),
                strings(&quick_ga),
            ]
            .concat(),
            false,
        ),
        (
            [
                strings(&[
                    "sco",
                    "teach",
                    "--situation",
                    "S1",
                    "--set",
                    "duration=0.2",
                    "--segments",
                    "2",
                    "--out",
                    "OUT",
                ]),
                strings(&quick_ga),
            ]
            .concat(),
            false,
        ),
        (strings(&["sco", "train", "--signal", &c("ts.csv"), "--out", "OUT"]), false),
        (
            [strings(&["sco", "qfi", "--kbs", kbs, "--set", "duration=0.2", "--out", "OUT"]), strings(&quick_ga)]
                .concat(),
            false,
        ),
        (strings(&["quantum", "grover", "--qubits", "3", "--marked", "1", "--plot", "OUT.svg"]), true),
        (strings(&["robot", "--pty", "--sessions", "0", "--log", "OUT"]), false),
        (strings(&["remote", "--port", "/nonexistent", "--controller", "pid:1,1,1", "--out", "OUT"]), false),
    ];
    std::fs::write(d.join("g.csv"), "kp1,kd1,ki1,kp2,kd2,ki2\n1,2,3,4,5,6\n2,3,4,5,6,7\n").unwrap();
    make(&[
        "report",
        "--situations",
        "S1",
        "--seeds",
        "2",
        "--set",
        "duration=0.2",
        "--controllers",
        "pid:40,10,1",
        "--quiet",
        "--shard",
        "0/1",
        "--out",
        &c("part.json"),
    ]);
    // The special files, for each extension an output may need ("", ".fll", ".svg").
    for ext in ["", ".fll", ".svg"] {
        let p = |base: &str| d.join(format!("{base}{ext}"));
        assert!(Command::new("mkfifo").arg(p("fifo")).status().unwrap().success());
        std::os::unix::fs::symlink(p("fifo"), p("to-fifo")).unwrap();
        std::os::unix::fs::symlink(p("loop-b"), p("loop-a")).unwrap();
        std::os::unix::fs::symlink(p("loop-a"), p("loop-b")).unwrap();
        std::fs::create_dir(p("folder")).unwrap();
    }
    for (args, cheap) in &commands {
        let at = args.iter().position(|a| a.starts_with("OUT")).unwrap();
        let ext = args[at]["OUT".len()..].to_string();
        let with_out = |base: &str| -> Vec<String> {
            let mut v = args.clone();
            v[at] = format!("{}{ext}", c(base));
            v
        };
        let long = "n".repeat(256 - ext.len());
        for (base, expected) in [
            ("fifo", "is a FIFO"),
            ("to-fifo", "is a FIFO"),
            ("loop-a", "symbolic links"),
            ("folder", "directory"),
            (long.as_str(), "file name of 256 bytes"),
        ] {
            let full = with_out(base);
            let r = run(&os(full.clone()), d);
            assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{full:?}: {}", r.stderr);
            assert!(r.stderr.contains(expected) && r.stderr.trim_end().lines().count() == 1, "{full:?}: {}", r.stderr);
        }
        let fifo = d.join(format!("fifo{ext}"));
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "{args:?} replaced the FIFO");
        if *cheap {
            // l1 → l2 → end: end is written, the links stay links.
            let (l1, l2, end) = (d.join(format!("l1{ext}")), d.join(format!("l2{ext}")), d.join(format!("end{ext}")));
            for p in [&l1, &l2, &end] {
                let _ = std::fs::remove_file(p);
            }
            std::os::unix::fs::symlink(&end, &l2).unwrap();
            std::os::unix::fs::symlink(&l2, &l1).unwrap();
            let full = with_out("l1");
            let r = run(&os(full.clone()), d);
            assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{full:?}: {}", r.stderr);
            assert!(std::fs::metadata(&end).is_ok_and(|m| m.is_file() && m.len() > 0), "{full:?}: not written");
            for l in [&l1, &l2] {
                assert!(std::fs::symlink_metadata(l).unwrap().file_type().is_symlink(), "{full:?}: {}", l.display());
            }
        }
    }
}
