//! Hostile input, round two (issue #35), items 1–4 and the output cases of "Smaller": files
//! nobody can hijack. Every write goes to an exclusive temporary beside its target and is
//! renamed onto it; links are followed to their final target; special files, inputs and names
//! too long are refused before the run ([`qfi::fsio`]'s rule).

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::Command;

use super::common::{assert_refused, qfi_in, stderr};

fn kb1() -> String {
    format!("{}/kb/cartpole/kb1.json", env!("CARGO_MANIFEST_DIR"))
}

/// A copy of the shipped demo inputs in `dir` (columns e, de, ie).
fn inputs_in(dir: &Path) -> PathBuf {
    let p = dir.join("in.csv");
    std::fs::copy(format!("{}/kb/demo/samples.csv", env!("CARGO_MANIFEST_DIR")), &p).unwrap();
    p
}

fn eval_to(dir: &Path, out: &str) -> std::process::Output {
    qfi_in(dir, &["kb", "eval", &kb1(), "--input", "in.csv", "--out", out])
}

/// Item 1: temporary and probe files once had names guessable from the PID and were opened
/// following links, so planted links made a run truncate one file and write into another.
#[test]
fn planted_links_at_the_old_temporary_names_are_never_followed() {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("shared");
    std::fs::create_dir(&work).unwrap();
    std::fs::write(dir.path().join("v1"), "victim one").unwrap();
    std::fs::write(dir.path().join("v2"), "victim two").unwrap();
    inputs_in(&work);
    // The shell's PID is the command's (exec), as an attacker who can see the process list knows.
    let script = format!(
        "ln -s ../v1 .qfi-probe-$$; ln -s ../v2 .out.fld.tmp$$; exec {} kb eval {} --input in.csv --out out.fld",
        env!("CARGO_BIN_EXE_qfi"),
        kb1()
    );
    let o = Command::new("sh").arg("-c").arg(&script).current_dir(&work).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(dir.path().join("v1")).unwrap(), "victim one");
    assert_eq!(std::fs::read_to_string(dir.path().join("v2")).unwrap(), "victim two");
    let out = std::fs::symlink_metadata(work.join("out.fld")).unwrap();
    assert!(out.file_type().is_file(), "out.fld is not a regular file");
    assert!(std::fs::read_to_string(work.join("out.fld")).unwrap().starts_with("e de ie kp kd ki"));
    // Nothing but the input, the result and the two planted links is left in the folder.
    let mut names: Vec<String> =
        std::fs::read_dir(&work).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names.len(), 4, "{names:?}");
}

/// Item 2: a chain `l1 → l2 → file` replaced `l2`, and an output onto a FIFO replaced it with a
/// regular file. The rule: links are followed to the final target, which is replaced; a target
/// that is not a regular file is refused before the run.
#[test]
fn links_are_written_through_and_special_files_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    inputs_in(d);
    std::fs::write(d.join("file"), "old").unwrap();
    std::os::unix::fs::symlink("l2", d.join("l1")).unwrap();
    std::os::unix::fs::symlink("file", d.join("l2")).unwrap();
    let o = eval_to(d, "l1");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(d.join("file")).unwrap().starts_with("e de ie kp kd ki"));
    for l in ["l1", "l2"] {
        assert!(std::fs::symlink_metadata(d.join(l)).unwrap().file_type().is_symlink(), "{l} is no longer a link");
    }
    // A dangling link makes its target.
    std::os::unix::fs::symlink("made.fld", d.join("dangling")).unwrap();
    assert!(eval_to(d, "dangling").status.success());
    assert!(std::fs::metadata(d.join("made.fld")).unwrap().is_file());
    // A FIFO, directly and through a link; a directory; a loop of links.
    assert!(Command::new("mkfifo").arg(d.join("fifo")).status().unwrap().success());
    std::os::unix::fs::symlink("fifo", d.join("to-fifo")).unwrap();
    std::fs::create_dir(d.join("folder")).unwrap();
    std::os::unix::fs::symlink("b", d.join("a")).unwrap();
    std::os::unix::fs::symlink("a", d.join("b")).unwrap();
    for (out, expected) in [
        ("fifo", "is a FIFO, not a regular file"),
        ("to-fifo", "is a FIFO"),
        ("folder", "directory"),
        ("a", "symbolic links"),
    ] {
        assert_refused(&eval_to(d, out), expected);
    }
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(d.join("fifo")).unwrap().file_type().is_fifo());
}

/// Item 3: the same file as input and output overwrote the input, exit 0 — by its name, a
/// symbolic link or a hard link, in every command with inputs and an output.
#[test]
fn an_output_that_is_an_input_is_refused_through_links_and_hard_links() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = inputs_in(d);
    let before = std::fs::read(&input).unwrap();
    std::fs::hard_link(&input, d.join("hard.csv")).unwrap();
    std::os::unix::fs::symlink("in.csv", d.join("soft.csv")).unwrap();
    for out in ["in.csv", "hard.csv", "soft.csv"] {
        assert_refused(&eval_to(d, out), "is the file --input in.csv names");
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);

    // sco train --ts ts.csv --out ts.csv (through a hard link).
    let ts = d.join("ts.csv");
    super::common::short_teaching_signal(&ts);
    std::fs::hard_link(&ts, d.join("ts-link.csv")).unwrap();
    let ts_before = std::fs::read(&ts).unwrap();
    let o = qfi_in(d, &["sco", "train", "--ts", "ts.csv", "--out", "ts-link.csv"]);
    assert_refused(&o, "is the file --signal ts.csv names");
    assert_eq!(std::fs::read(&ts).unwrap(), ts_before);

    // report merge p0.json p1.json --out p0.json (through a symbolic link).
    let root = env!("CARGO_MANIFEST_DIR");
    for k in 0..2 {
        let part = d.join(format!("p{k}.json"));
        let o = Command::new(env!("CARGO_BIN_EXE_qfi"))
            .args(["report", "--situations", "S1", "--seeds", "2", "--controllers", "pid:40,10,1", "--quiet"])
            .args(["--shard", &format!("{k}/2"), "--out", part.to_str().unwrap()])
            .current_dir(root)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    std::os::unix::fs::symlink("p0.json", d.join("merged.json")).unwrap();
    let part_before = std::fs::read(d.join("p0.json")).unwrap();
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    let o = Command::new(env!("CARGO_BIN_EXE_qfi"))
        .args(["report", "merge", &p("p0.json"), &p("p1.json"), "--out", &p("merged.json")])
        .current_dir(root)
        .output()
        .unwrap();
    assert_refused(&o, "is the file PARTS");
    assert_eq!(std::fs::read(d.join("p0.json")).unwrap(), part_before);

    // Two outputs of one command on one file, existing or not.
    for existing in [false, true] {
        if existing {
            std::fs::write(d.join("a.svg"), "").unwrap();
        }
        let args =
            ["simulate", "--situation", "S1", "--controller", "pid:40,10,1", "--out", "a.svg", "--plot", "a.svg"];
        assert_refused(&qfi_in(d, &args), "give each output its own file");
    }
}

/// Item 4: a name of 246–255 bytes passed the check and failed after the run (the temporary's
/// name was longer than 255 bytes); now the temporary's name is short whatever the target's, and
/// a name the file system cannot hold is refused before the run.
#[test]
fn output_names_up_to_the_file_system_limit_are_written_and_longer_ones_refused_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    inputs_in(d);
    let name = format!("{}.fld", "n".repeat(251));
    assert_eq!(name.len(), 255);
    let o = eval_to(d, &name);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join(&name).is_file());
    let longer = format!("{}.fld", "n".repeat(252));
    assert_refused(&eval_to(d, &longer), "file name of 256 bytes");
}

/// The finished file has the mode of the file it replaces, else 0666 less the umask — never
/// the temporary's 0600.
#[test]
fn a_replaced_output_keeps_its_mode() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    inputs_in(d);
    std::fs::write(d.join("out.fld"), "old").unwrap();
    std::fs::set_permissions(d.join("out.fld"), std::fs::Permissions::from_mode(0o664)).unwrap();
    assert!(eval_to(d, "out.fld").status.success());
    assert_eq!(std::fs::metadata(d.join("out.fld")).unwrap().mode() & 0o777, 0o664);
}

/// Smaller: `kb export-c --out a/b/c` was refused though the help says the folder is made, and
/// `--out existing-file` said "File exists (os error 17)" with exit 1.
#[test]
fn export_c_makes_nested_folders_and_refuses_a_file_in_the_way() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = qfi_in(d, &["kb", "export-c", &kb1(), "--out", "a/b/c"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("a/b/c").read_dir().unwrap().count() >= 2);
    std::fs::write(d.join("existing-file"), "keep").unwrap();
    assert_refused(&qfi_in(d, &["kb", "export-c", &kb1(), "--out", "existing-file"]), "is not a directory");
    assert_eq!(std::fs::read_to_string(d.join("existing-file")).unwrap(), "keep");
}
