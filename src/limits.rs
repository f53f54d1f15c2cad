//! The documented maxima of what qfi reads or is asked to do. Each is checked before anything
//! is allocated or run, and a value over it is refused with one line naming the limit (exit 2
//! on the command line) — never a stack overflow, an abort on allocation or a run of hours.
//! They sit far above anything the paper's controllers or fuzzylite's examples need.

/// Samples an integral defuzzifier takes (fuzzylite's default is 100; a million cost 8 MB and
/// a few milliseconds per evaluation).
pub const MAX_RESOLUTION: usize = 1_000_000;

/// Propositions in one rule's antecedent (the paper's rules have three; a tree of this depth
/// evaluates and drops well within a thread's stack).
pub const MAX_PROPOSITIONS: usize = 256;

/// Depth of parentheses in a rule or a `Function` formula.
pub const MAX_NESTING: usize = 64;

/// Tokens (numbers, names, operators, parentheses) in a `Function` formula.
pub const MAX_FORMULA_TOKENS: usize = 1024;

/// Control samples in one simulated run (`duration / ts`; a run's trace holds one row each:
/// 2·10⁶ rows are under 0.5 GB).
pub const MAX_SAMPLES: usize = 2_000_000;

/// Integration steps in one simulated run (`duration / dt`: a few seconds of computing).
pub const MAX_STEPS: usize = 100_000_000;

/// Samples the QFI gate keeps per FC output (its `window`, and its lag `dt / ts`).
pub const MAX_GATE_HISTORY: usize = 100_000;

/// Quantisation levels of a gain in `sco train` (the paper's chain uses a few dozen).
pub const MAX_LEVELS: usize = 1000;

/// Rows of an input grid (`kb eval --values`, as fuzzylite's `-values`).
pub const MAX_GRID_ROWS: usize = 10_000_000;

/// Grover iterations (the success-probability curve holds one value per iteration).
pub const MAX_GROVER_ITERATIONS: usize = 10_000_000;

/// Sensors or actuators a robot may announce in its `HELLO`.
pub const MAX_CHANNELS: usize = 64;

/// The longest sample period a controller, gate or generated C module is given (s): an hour;
/// a longer one is a unit mistake, not a control loop.
pub const MAX_SAMPLE_PERIOD_S: f64 = 3600.0;

/// The longest control period a robot may announce (ms).
pub const MAX_PERIOD_MS: u32 = 60_000;

/// Most closed-loop runs one report or map holds (every run's metrics stay in memory until the
/// table is made, about 250 bytes each, and a merge holds the parts' text as well): past it,
/// a cluster's shares are the way, and the merge of so many runs would not fit either.
pub const MAX_RUNS: usize = 10_000_000;

/// Candidates in one GA generation (every candidate's genome and fitness stay in memory; the
/// paper's designs use a few dozen).
pub const MAX_POPULATION: usize = 100_000;

/// Genes times candidates in one GA generation (10⁷ values are 80 MB).
pub const MAX_POPULATION_GENES: usize = 10_000_000;

/// Worker threads `RAYON_NUM_THREADS` may ask for (0 or unset: one per core).
pub const MAX_THREADS: usize = 1024;

/// The largest knowledge base, gate config, situation, family, controller spec or gains file
/// read (any format): 64 MiB. A larger file, or a device, is refused at this size.
pub const MAX_DOCUMENT_BYTES: u64 = 64 << 20;

/// The largest data file read: an input table (`kb eval --input`, `.fld`), a teaching signal,
/// a force replay: 1 GiB.
pub const MAX_DATA_BYTES: u64 = 1 << 30;

/// The largest part file of a sharded run `merge` reads: 1 GiB (about four million runs; a run
/// of more is cut into more shares).
pub const MAX_PART_BYTES: u64 = 1 << 30;

/// The largest GA checkpoint read back: 1 GiB (a population of 10⁷ genes in text).
pub const MAX_CHECKPOINT_BYTES: u64 = 1 << 30;

/// The largest evaluation log `qfi remote --log` reads back: 1 GiB.
pub const MAX_LOG_BYTES: u64 = 1 << 30;

/// The memory this process may still allocate, in bytes, as far as the system says: the least
/// of the machine's available memory (`MemAvailable` in `/proc/meminfo`), the address-space limit
/// (`ulimit -v`, less what is mapped already) and the control group's limit (`memory.max` less
/// `memory.current`, cgroup v2). `None` where none of them can be read.
pub fn available_memory() -> Option<u64> {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let mut limits: Vec<u64> = Vec::new();
    if let Some(m) = read("/proc/meminfo")
        && let Some(kb) = m.lines().find_map(|l| l.strip_prefix("MemAvailable:"))
        && let Some(kb) = kb.split_whitespace().next().and_then(|k| k.parse::<u64>().ok())
    {
        limits.push(kb.saturating_mul(1024));
    }
    let mut rl = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit writes the struct it is given.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut rl) } == 0 && rl.rlim_cur != libc::RLIM_INFINITY {
        let mapped = read("/proc/self/status")
            .and_then(|s| s.lines().find_map(|l| l.strip_prefix("VmSize:")).map(str::to_string))
            .and_then(|v| v.split_whitespace().next().and_then(|k| k.parse::<u64>().ok()))
            .map_or(0, |kb| kb.saturating_mul(1024));
        limits.push(rl.rlim_cur.saturating_sub(mapped));
    }
    if let (Some(max), Some(current)) = (read("/sys/fs/cgroup/memory.max"), read("/sys/fs/cgroup/memory.current"))
        && let (Ok(max), Ok(current)) = (max.trim().parse::<u64>(), current.trim().parse::<u64>())
    {
        limits.push(max.saturating_sub(current));
    }
    limits.into_iter().min()
}
