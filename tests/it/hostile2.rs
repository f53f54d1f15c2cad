//! Hostile input, round two (issue #35): each case as the issue reports it, refused with one
//! line and exit 2 where it once aborted, panicked, hung or said the wrong thing.

use std::process::Command;

use super::common::{assert_refused, qfi, stderr};

/// Item 7: `--population 100000000` aborted allocating 3 GB in `sco pid`, `sco train`, `sco qfi`;
/// the limit is checked before anything is allocated, and so is population × genes.
#[test]
fn a_population_past_the_limit_is_refused_before_it_is_allocated() {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.csv");
    super::common::short_teaching_signal(&ts);
    let kbs = "kb/cartpole/kb1.json,kb/cartpole/kb2.json";
    let out = dir.path().join("out.json");
    let out = out.to_str().unwrap();
    for args in [
        vec!["sco", "pid", "--situation", "S1", "--population", "100000000", "--quiet"],
        vec!["sco", "train", "--signal", ts.to_str().unwrap(), "--population", "100000000", "--out", out],
        vec!["sco", "qfi", "--kbs", kbs, "--population", "100000000", "--quiet"],
        vec!["sco", "teach", "--situation", "S1", "--population", "100000000", "--out", out, "--quiet"],
    ] {
        let o = qfi(&args);
        assert_refused(&o, "population");
        assert!(stderr(&o).contains("100000"), "{}", stderr(&o));
    }
    // Within the population limit but past population × genes: a 60-segment schedule (180 genes)
    // with 100,000 candidates.
    let o = qfi(&["sco", "teach", "--situation", "S1", "--segments", "60", "--population", "100000", "--out", out]);
    assert_refused(&o, "population × genes");
    assert!(!std::path::Path::new(out).exists());
}

/// Smaller: `--population 2` said "tournament: expected 1..=2, found 3" (a default the user never
/// set); the default tournament now fits a small population.
#[test]
fn a_population_of_two_runs_with_the_default_tournament() {
    let o =
        qfi(&["sco", "pid", "--situation", "S1", "--population", "2", "--generations", "1", "--set", "duration=0.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = qfi(&["sco", "pid", "--situation", "S1", "--population", "1", "--generations", "1"]);
    assert_refused(&o, "population: expected 2..=");
}

/// Item 8: `RAYON_NUM_THREADS=10000` panicked (exit 101) and `=99999999999` hung; the variable is
/// read by qfi itself: a whole number up to the documented limit, else one line and exit 2.
#[test]
fn rayon_num_threads_is_checked_before_any_thread_starts() {
    let run = |value: &str| {
        Command::new(env!("CARGO_BIN_EXE_qfi"))
            .args(["report", "--situations", "S1", "--seeds", "2", "--quiet"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env("RAYON_NUM_THREADS", value)
            .output()
            .unwrap()
    };
    for bad in ["10000", "99999999999", "-1", "two", "1e3"] {
        let o = run(bad);
        assert_refused(&o, "RAYON_NUM_THREADS");
        assert!(stderr(&o).contains(bad), "{}", stderr(&o));
    }
    // The same report from 1 thread, 3 threads and one per core (0, empty) gives the same bytes.
    let reference = run("1");
    assert!(reference.status.success(), "{}", stderr(&reference));
    for ok in ["3", "0", "", " 2 "] {
        let o = run(ok);
        assert!(o.status.success(), "RAYON_NUM_THREADS={ok:?}: {}", stderr(&o));
        assert_eq!(o.stdout, reference.stdout, "RAYON_NUM_THREADS={ok:?}");
    }
}

/// Item 11: `0*ise` and `1e-400*ise` (0 after underflow) were accepted and "optimised" to fitness
/// 0, `-1*ise` maximised the ISE; a weight must be a positive normal number, in every design step
/// and inside a tail criterion too.
#[test]
fn criterion_weights_that_are_zero_negative_or_subnormal_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.csv");
    let ts = ts.to_str().unwrap();
    for criterion in ["0*ise", "1e-400*ise", "-1*ise", "ise+0*iae", "ise+-2*iae", "5e-324*ise", "cvar(0.2, -1*ise)"] {
        for step in [vec!["sco", "pid", "--situation", "S1"], vec!["sco", "teach", "--situation", "S1", "--out", ts]] {
            let flag = format!("--criterion={criterion}");
            let mut args = step.clone();
            args.extend([flag.as_str(), "--generations", "1", "--quiet"]);
            let o = qfi(&args);
            assert_refused(&o, "must be a positive normal number");
            assert!(!std::path::Path::new(ts).exists());
        }
    }
    // A small but normal weight is a weight.
    let args = ["sco", "pid", "--situation", "S1", "--criterion", "1e-300*ise+0.5*ise_dtheta"];
    let o =
        qfi(&[&args[..], &["--population", "4", "--generations", "1", "--set", "duration=0.5", "--quiet"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Item 10: readers had no size cap — `/dev/zero` as a part grew to 2.1 GB before failing, the
/// same for `kb show` and `simulate --controller fc:`, and a sparse 3 GiB part took 13 s and
/// 3.1 GB to be refused. Each reader now reads at most its documented size (`limits.rs`) and a
/// NUL byte ends a text file's read where it is met.
#[test]
fn readers_stop_at_their_documented_size() {
    let dir = tempfile::tempdir().unwrap();
    let o = qfi(&["report", "merge", "/dev/zero", "--json"]);
    assert_refused(&o, "/dev/zero");
    assert!(stderr(&o).contains("NUL byte at byte 1"), "{}", stderr(&o));
    let zero = dir.path().join("zero.fll");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let zero = zero.to_str().unwrap();
    assert_refused(&qfi(&["kb", "show", zero]), "not a text file");
    let fc = format!("fc:{zero}");
    assert_refused(&qfi(&["simulate", "--situation", "S1", "--controller", &fc]), "not a text file");
    assert_refused(&qfi(&["map", "merge", "/dev/zero"]), "not a text file");
    // A sparse part of 3 GiB is refused from its size, before a byte of it is read.
    let sparse = dir.path().join("sparse.json");
    std::fs::File::create(&sparse).unwrap().set_len(3 << 30).unwrap();
    let o = qfi(&["report", "merge", sparse.to_str().unwrap()]);
    assert_refused(&o, "larger than the 1 GiB qfi reads from such a file");
    // A KB past its 64 MiB: a real file of spaces, refused from its size too.
    let big = dir.path().join("big.fll");
    std::fs::File::create(&big).unwrap().set_len(65 << 20).unwrap();
    assert_refused(&qfi(&["kb", "show", big.to_str().unwrap()]), "larger than the 64 MiB");
}

/// Item 6: a GA checkpoint edited to `best_fitness: -1` resumed and wrote those gains. With its
/// digest recomputed (what a forger can do), the resumed run evaluates the best genome again and
/// refuses the claim; without, the digest refuses it.
#[test]
fn an_edited_checkpoint_does_not_resume() {
    let dir = tempfile::tempdir().unwrap();
    let ck_dir = dir.path().join("ck");
    let out = dir.path().join("pid.json");
    let run = |generations: &str| {
        qfi(&[
            "sco",
            "pid",
            "--situation",
            "S1",
            "--set",
            "duration=0.5",
            "--noise-seeds",
            "1",
            "--population",
            "4",
            "--generations",
            generations,
            "--checkpoint",
            ck_dir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
    };
    assert!(run("1").status.success());
    let files: Vec<_> = std::fs::read_dir(&ck_dir).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let ck = &files[0];
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(ck).unwrap()).unwrap();
    v["state"]["best_fitness"] = serde_json::json!(-1.0);
    std::fs::write(ck, v.to_string()).unwrap();
    assert_refused(&run("2"), "do not match its digest");
    v["digest"] = qfi::hash::json_digest_without(&v, "digest").into();
    std::fs::write(ck, v.to_string()).unwrap();
    assert_refused(&run("2"), "the best fitness -1 is not its genome's");
}

/// Item 16: `scripts/slurm/submit.sh --shards 010` was read as octal (tasks 0–7 of ten shares),
/// `--shards 08` failed in bash after the previous parts were deleted, and `--qfi
/// /nonexistent/qfi` submitted `QFI=/qfi`. Every argument is checked before anything is
/// touched; a count is decimal. Run against a stub `sbatch` that records what it was given (the
/// real cluster runs in the peers' Slurm test).
#[test]
fn slurm_submit_checks_every_argument_before_touching_anything() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = dir.path().join("sbatch.log");
    let stub = bin.join("sbatch");
    std::fs::write(
        &stub,
        format!("#!/bin/sh\necho \"QFI_SHARDS=$QFI_SHARDS QFI=$QFI $*\" >> {}\necho 4242\n", log.display()),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&stub, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let previous = out.join("part-0.json");
    let submit = |shards: &str, qfi: &str| {
        std::fs::write(&previous, "previous").unwrap();
        let _ = std::fs::remove_file(&log);
        let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
        Command::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm/submit.sh"))
            .args(["--out", out.to_str().unwrap(), "--shards", shards, "--qfi", qfi, "--", "report", "--seeds", "2"])
            .env("PATH", path)
            .output()
            .unwrap()
    };
    let qfi_bin = env!("CARGO_BIN_EXE_qfi");
    for (shards, array, n) in [("010", "--array=0-9", "10"), ("08", "--array=0-7", "8"), ("1", "--array=0-0", "1")] {
        let o = submit(shards, qfi_bin);
        assert!(o.status.success(), "{shards}: {}", stderr(&o));
        let said = std::fs::read_to_string(&log).unwrap();
        let array_call = said.lines().next().unwrap();
        assert!(
            array_call.contains(array) && array_call.starts_with(&format!("QFI_SHARDS={n} QFI={qfi_bin} ")),
            "{said}"
        );
        assert!(!previous.exists(), "a successful submission starts from no parts");
    }
    for (shards, qfi, expected) in [
        ("1", "/nonexistent/qfi", "--qfi: /nonexistent/qfi is not an executable file"),
        ("abc", qfi_bin, "--shards: expected a whole number"),
        ("0", qfi_bin, "--shards: expected a whole number"),
        ("000", qfi_bin, "found '0'"),
        ("1000001", qfi_bin, "1..=1000000"),
        ("99999999999999999999999", qfi_bin, "1..=1000000"),
        ("-3", qfi_bin, "--shards"),
    ] {
        let o = submit(shards, qfi);
        assert_eq!(o.status.code(), Some(2), "{shards} {qfi}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{shards} {qfi}: {}", stderr(&o));
        assert_eq!(
            std::fs::read_to_string(&previous).unwrap(),
            "previous",
            "{shards}: the previous parts were deleted"
        );
        assert!(!log.exists(), "{shards}: sbatch was called");
    }
}

/// Item 9: `quantum grover --qubits 28 --method full` aborted allocating 4 GiB. The memory the
/// state vector needs is checked against what the process may allocate (here an address-space
/// limit of about 2 GB, so that the test allocates nothing large on any machine) and refused with
/// both numbers; the reduced method runs the same register.
#[test]
fn a_full_grover_register_the_memory_cannot_hold_is_refused_with_the_numbers() {
    let run = |method: &str| {
        let script = format!(
            "ulimit -v 2000000; exec {} quantum grover --qubits 28 --marked 3 --iterations 2 --method {method}",
            env!("CARGO_BIN_EXE_qfi")
        );
        Command::new("sh").arg("-c").arg(script).output().unwrap()
    };
    let o = run("full");
    assert_refused(&o, "28 qubits on the full state vector need 4.0 GiB");
    assert!(stderr(&o).contains("--method reduced"), "{}", stderr(&o));
    let o = run("reduced");
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Item 13 and "Smaller": sweep and map values were rounded to an absolute 1e-12 (`--x
/// sensor_noise=0:1e-12:1e-13` gave 11 columns of 2 distinct values), a step `inf` was reported
/// as NaN, a grid whose points collide ran; the gate's Δt under half a sample silently ran as
/// Δt = 0 (`gate --ts 1e8 --correlation temporal`) and `gate export-c --ts 1e300` was accepted.
#[test]
fn grids_keep_their_points_apart_and_sample_periods_are_bounded() {
    let map = |x: &str| {
        qfi(&[
            "map",
            "--situation",
            "S1",
            "--x",
            x,
            "--y",
            "plant.l=0.5:0.6:0.1",
            "--controller",
            "pid:40,10,1",
            "--seeds",
            "1",
            "--set",
            "duration=0.2",
            "--json",
            "--quiet",
        ])
    };
    let o = map("sensor_noise=0:1e-12:1e-13");
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&super::common::stdout(&o)).unwrap();
    let mut xs: Vec<f64> = v["cells"].as_array().unwrap().iter().map(|c| c["x"].as_f64().unwrap()).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    assert_eq!(xs.len(), 11, "{xs:?}");
    assert_eq!(xs[7], 7e-13);
    assert_refused(&map("sensor_noise=1e16:1.00000000000004e16:1"), "points 0 and 1 are both");
    assert_refused(&map("sensor_noise=0:1:inf"), "with STEP > 0");
    let report = qfi(&["report", "--situations", "S1", "--sweep", "delay=0:1:inf", "--seeds", "1", "--quiet"]);
    assert_refused(&report, "with STEP > 0");

    let dir = tempfile::tempdir().unwrap();
    let fc = dir.path().join("fc.csv");
    std::fs::write(&fc, "kp1,kd1,ki1,kp2,kd2,ki2\n1,2,3,4,5,6\n2,3,4,5,6,7\n").unwrap();
    let fc = fc.to_str().unwrap();
    let gate = |ts: &str, correlation: &str| qfi(&["gate", "--input", fc, "--ts", ts, "--correlation", correlation]);
    assert_refused(&gate("1e8", "temporal"), "ts: expected a sample period in (0, 3600] s, found 100000000.0");
    assert_refused(&gate("1", "temporal"), "under half the sample period (1 s), so the temporal correlation");
    assert!(gate("1", "spatial").status.success());
    assert!(gate("0.01", "temporal").status.success());
    let out = dir.path().join("c");
    let o = qfi(&[
        "gate",
        "export-c",
        "kb/cartpole/qfi.json",
        "--kbs",
        "kb/cartpole/kb1.json,kb/cartpole/kb2.json",
        "--ts",
        "1e300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, "found 1e300");
}

/// "Smaller": a controller path holding `|` or a newline broke the Markdown table; a dangling
/// link at `kb/cartpole/kb1.json` silently selected the built-in KB; `--seeds 1 --seed
/// 18446744073709551615` was refused though it is one run.
#[test]
fn names_paths_and_seeds_at_their_edges() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let kb1 = concat!(env!("CARGO_MANIFEST_DIR"), "/kb/cartpole/kb1.json");
    let mut specs = Vec::new();
    for name in ["a|b.json", "a\nb.json"] {
        std::fs::copy(kb1, d.join(name)).unwrap();
        specs.push(format!("fc:{}", d.join(name).display()));
    }
    let mut args =
        vec!["report", "--situations", "S1", "--seeds", "2", "--set", "duration=1", "--quiet", "--controllers"];
    args.extend(specs.iter().map(String::as_str));
    let o = qfi(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = super::common::stdout(&o);
    let table: Vec<&str> = out.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(table.len(), 4, "a header, a rule and two rows: {out}");
    let bars = |l: &str| l.replace("\\|", "").matches('|').count();
    assert!(table.iter().all(|l| bars(l) == bars(table[0])), "{out}");
    assert!(out.contains("a\\|b.json") && out.contains("a\\nb.json"), "{out}");

    // A dangling link where a shipped KB would be is an error about that link, not the built-in.
    std::fs::create_dir_all(d.join("kb/cartpole")).unwrap();
    let spec = ["simulate", "--situation", "S1", "--set", "duration=0.2", "--controller", "fc:kb/cartpole/kb1.json"];
    assert!(super::common::qfi_in(d, &spec).status.success(), "the built-in KB where nothing is on disk");
    std::os::unix::fs::symlink("nowhere.json", d.join("kb/cartpole/kb1.json")).unwrap();
    assert_refused(&super::common::qfi_in(d, &spec), "kb/cartpole/kb1.json");

    let o = qfi(&[
        "report",
        "--situations",
        "S1",
        "--seeds",
        "1",
        "--seed",
        "18446744073709551615",
        "--controllers",
        "pid:40,10,1",
        "--set",
        "duration=0.2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(super::common::stdout(&o).contains("seeds 18446744073709551615–18446744073709551615"));
    let o = qfi(&["report", "--situations", "S1", "--seeds", "2", "--seed", "18446744073709551615", "--quiet"]);
    assert_refused(&o, "run past 2^64 − 1");
}
