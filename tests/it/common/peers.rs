//! The programs and data outside the repository that some tests compare qfi with (its peers),
//! and how a test finds out whether one is installed. `scripts/test-deps.sh` installs them all.
//!
//! The tests that need a peer live in the `peers` test binary, whose harness reports a test
//! whose peer is missing as ignored, with the reason, in the summary `cargo test` prints; with
//! `CI` set the same test fails instead.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Where Debian's `fuzzylite` package installs its example engines with their `.fld` outputs.
pub const DEBIAN_EXAMPLES: &str = "/usr/share/doc/fuzzylite/examples";

/// Where `scripts/test-deps.sh` puts the virtual environment with pyfuzzylite, unless
/// `QFI_PEERS` names another.
pub const DEFAULT_VENV: &str = "/opt/qfi-peers";

/// One peer a test may need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Peer {
    /// Debian's `fuzzylite` command: the reference engine as an oracle.
    FuzzyliteCli,
    /// Debian's `fuzzylite` examples with their reference outputs.
    FuzzyliteExamples,
    /// The examples in pyfuzzylite's wheel (fuzzylite 8), with their `.fld` outputs.
    PyfuzzyliteExamples,
    /// GNU Octave with its fuzzy-logic-toolkit.
    Octave,
    /// Slurm's daemons and `sbatch`, with munge.
    Slurm,
    /// FMPy (PyPI `fmpy`, in `$QFI_PEERS/fmpy`): FMI validation and simulation.
    Fmpy,
    /// python-control (PyPI `control`, in `$QFI_PEERS/control`): state space, `c2d`, `dlqr`.
    PythonControl,
}

impl Peer {
    /// What it is and how to install it, for a skip or a failure.
    pub fn describe(self) -> &'static str {
        match self {
            Peer::FuzzyliteCli => "the fuzzylite command (apt-get install fuzzylite)",
            Peer::FuzzyliteExamples => "Debian's fuzzylite examples (apt-get install fuzzylite)",
            Peer::PyfuzzyliteExamples => {
                "pyfuzzylite's examples (pip install pyfuzzylite into $QFI_PEERS, default /opt/qfi-peers)"
            }
            Peer::Octave => {
                "GNU Octave with its fuzzy-logic-toolkit (apt-get install octave octave-fuzzy-logic-toolkit)"
            }
            Peer::Slurm => "Slurm (apt-get install slurm-wlm munge)",
            Peer::Fmpy => "FMPy (pip install fmpy into $QFI_PEERS/fmpy, default /opt/qfi-peers/fmpy)",
            Peer::PythonControl => {
                "python-control (pip install control into $QFI_PEERS/control, default /opt/qfi-peers/control)"
            }
        }
    }

    /// Whether it is installed here (looked up once per process).
    pub fn available(self) -> bool {
        static FOUND: [OnceLock<bool>; 7] = [const { OnceLock::new() }; 7];
        *FOUND[self as usize].get_or_init(|| match self {
            Peer::FuzzyliteCli => find_program("fuzzylite").is_some(),
            Peer::FuzzyliteExamples => !fll_with_fld(Path::new(DEBIAN_EXAMPLES)).is_empty(),
            Peer::PyfuzzyliteExamples => pyfuzzylite_examples().is_some(),
            Peer::Octave => Command::new("octave")
                .args(["--no-gui", "--quiet", "--eval", "pkg load fuzzy-logic-toolkit"])
                .output()
                .is_ok_and(|o| o.status.success()),
            Peer::Slurm => ["munged", "slurmctld", "slurmd", "sbatch"].iter().all(|p| find_program(p).is_some()),
            Peer::Fmpy => fmpy_headers().is_some(),
            Peer::PythonControl => Command::new(control_venv().join("bin/python"))
                .args(["-c", "import control"])
                .output()
                .is_ok_and(|o| o.status.success()),
        })
    }
}

/// A program on `PATH` (or in the system's sbin folders, where Debian puts daemons), if it is
/// a regular file.
pub fn find_program(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/usr/bin", "/sbin"].map(PathBuf::from))
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// The `examples` folder of the pyfuzzylite installed in `$QFI_PEERS` (default
/// `/opt/qfi-peers`), if it holds engines with reference outputs.
pub fn pyfuzzylite_examples() -> Option<PathBuf> {
    static DIR: OnceLock<Option<PathBuf>> = OnceLock::new();
    DIR.get_or_init(|| {
        let venv = std::env::var_os("QFI_PEERS").map_or_else(|| PathBuf::from(DEFAULT_VENV), PathBuf::from);
        let o = Command::new(venv.join("bin/python"))
            .args(["-c", "import fuzzylite, pathlib; print(pathlib.Path(fuzzylite.__file__).parent / 'examples')"])
            .output()
            .ok()?;
        let dir = PathBuf::from(String::from_utf8(o.stdout).ok()?.trim());
        (o.status.success() && !fll_with_fld(&dir).is_empty()).then_some(dir)
    })
    .clone()
}

/// FMPy's virtual environment: `$QFI_PEERS/fmpy` (default `/opt/qfi-peers/fmpy`).
pub fn fmpy_venv() -> PathBuf {
    std::env::var_os("QFI_PEERS").map_or_else(|| PathBuf::from(DEFAULT_VENV), PathBuf::from).join("fmpy")
}

/// python-control's virtual environment: `$QFI_PEERS/control` (default
/// `/opt/qfi-peers/control`).
pub fn control_venv() -> PathBuf {
    std::env::var_os("QFI_PEERS").map_or_else(|| PathBuf::from(DEFAULT_VENV), PathBuf::from).join("control")
}

/// The FMI headers FMPy ships (its `c-code` folder), if FMPy is installed.
pub fn fmpy_headers() -> Option<PathBuf> {
    static DIR: OnceLock<Option<PathBuf>> = OnceLock::new();
    DIR.get_or_init(|| {
        let o = Command::new(fmpy_venv().join("bin/python"))
            .args(["-c", "import fmpy, pathlib; print(pathlib.Path(fmpy.__file__).parent / 'c-code')"])
            .output()
            .ok()?;
        let dir = PathBuf::from(String::from_utf8(o.stdout).ok()?.trim());
        (o.status.success() && dir.join("fmi2Functions.h").is_file()).then_some(dir)
    })
    .clone()
}

/// Every `.fll` under `dir` (recursively) that has a `.fld` beside it, sorted.
pub fn fll_with_fld(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "fll") && p.with_extension("fld").exists() {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Has the `fuzzylite` command evaluate the `.fll` engine at `fll` on the rows of the `.fld`
/// inputs at `inputs`, writing a `.fld` of inputs and outputs (9 decimals) to `out`; panics
/// with fuzzylite's own words when it fails.
pub fn fuzzylite_eval(fll: &Path, inputs: &Path, out: &Path) {
    let o = Command::new("fuzzylite")
        .args(["-i", fll.to_str().unwrap(), "-if", "fll", "-o", out.to_str().unwrap()])
        .args(["-of", "fld", "-d", inputs.to_str().unwrap(), "-decimals", "9"])
        .output()
        .unwrap();
    assert!(o.status.success(), "fuzzylite on {}: {}", fll.display(), String::from_utf8_lossy(&o.stderr));
}
