//! Sharded Monte Carlo for a cluster: a command's runs are numbered; share K of N runs every
//! N-th and writes them, exactly, to a part file; a merge checks that the parts are one
//! command's, each share once, and joins the runs in order. `qfi report` and `qfi map` use it.

use std::path::{Path, PathBuf};

use clap::Args;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::{CliError, emit};

/// `--shard` and `--out`, as `report` and `map` take them.
#[derive(Debug, Args)]
pub struct ShardFlags {
    /// Run only share K of N (K = 0, …, N−1, as a Slurm array index): every N-th of the
    /// (situation, controller, seed) runs, written to --out as a part file that `merge` joins
    /// with the other shares into exactly the unsharded output.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Write the table (with --json the JSON; with --shard the part file) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What every `merge` takes.
#[derive(Debug, Args)]
pub struct MergeFlags {
    /// The part files, one per share, in any order.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write to this file instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The most shares a command may be cut into.
pub const MAX_SHARDS: usize = 1_000_000;

/// `K/N` with 0 ≤ K < N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::bad(format!("--shard: expected K/N with 0 <= K < N <= {MAX_SHARDS}, found `{s}`"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n) = (k.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
    if n == 0 || k >= n || n > MAX_SHARDS {
        return Err(bad());
    }
    Ok((k, n))
}

/// Refuses a command of more than [`qfi::limits::MAX_RUNS`] runs (`what` lists its factors).
pub fn check_runs(total: Option<usize>, what: &str) -> Result<usize, CliError> {
    match total {
        Some(t) if t <= qfi::limits::MAX_RUNS => Ok(t),
        _ => Err(CliError::bad(format!(
            "{what}: more than {} runs in one report (a merge holds them all; use fewer seeds or cells)",
            qfi::limits::MAX_RUNS
        ))),
    }
}

/// The jobs of share `k` of `n` among `total`.
pub fn share(k: usize, n: usize, total: usize) -> Vec<usize> {
    (k..total).step_by(n).collect()
}

/// A part file: what was run (`work`: the command's flags but the output ones, and a
/// fingerprint of everything they loaded), the files the share read (each path as given, its
/// size and digest), which share, its runs, each as `JOB v₁ v₂ …` (the job's number, then the
/// scenario's record of the run, [`qfi::sim::scenario::Catalogue::to_record`], in Rust's
/// shortest exact notation), and a digest over all of it.
///
/// The digest finds a part edited by hand or damaged in transit; it is no signature (whoever
/// edits a part can recompute it), so a merge also checks every run against what a run can be
/// ([`qfi::sim::scenario::Catalogue::record_problem`]) and opens only the files the part lists,
/// each checked against its digest before it is parsed ([`qfi::fsio::only_files`]): a forged
/// part cannot make a merge read a file its shards did not.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part<W> {
    pub format: String,
    pub version: u32,
    pub work: W,
    pub fingerprint: String,
    pub files: Vec<PartFile>,
    pub shard: usize,
    pub shards: usize,
    pub jobs: usize,
    pub runs: Vec<String>,
    pub digest: String,
}

/// A file a share read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartFile {
    pub path: PathBuf,
    pub bytes: u64,
    pub digest: String,
}

/// Version 2 added the files read and the digest.
pub const PART_VERSION: u32 = 2;

/// A digest of what the runs depend on.
pub fn fingerprint(text: &str) -> String {
    let mut h = qfi::hash::Fnv1a64::default();
    h.write(text.as_bytes());
    h.hex()
}

/// Writes share `k`/`n` of `total` jobs, whose runs' records are `records` (in the share's
/// order), to `out`.
#[allow(clippy::too_many_arguments)]
pub fn write_part<W: Serialize>(
    out: &Path,
    format: &str,
    work: W,
    fingerprint: String,
    (k, n): (usize, usize),
    total: usize,
    jobs: &[usize],
    records: impl Iterator<Item = Vec<f64>>,
) -> Result<(), CliError> {
    let runs = jobs
        .iter()
        .zip(records)
        .map(|(j, r)| {
            let values: Vec<String> = r.iter().map(|x| format!("{x:?}")).collect();
            format!("{j} {}", values.join(" "))
        })
        .collect();
    let mut files: Vec<PartFile> = qfi::fsio::read_files()
        .into_iter()
        .map(|f| PartFile { path: f.path, bytes: f.bytes, digest: f.digest })
        .collect();
    files.sort_by(|a, b| a.path.cmp(&b.path));
    files.dedup_by(|a, b| a.path == b.path);
    let part = Part {
        format: format.into(),
        version: PART_VERSION,
        work,
        fingerprint,
        files,
        shard: k,
        shards: n,
        jobs: total,
        runs,
        digest: String::new(),
    };
    let mut value = serde_json::to_value(&part).map_err(|e| CliError::failed(e.to_string()))?;
    value["digest"] = qfi::hash::json_digest_without(&value, "digest").into();
    let text = format!("{value}\n");
    emit(Some(out), &text)?;
    eprintln!("qfi: shard {k}/{n}: {} of {total} runs written to {}", jobs.len(), out.display());
    Ok(())
}

/// Reads the parts and checks that they are the shares of one command (same work, files,
/// fingerprint and share count), each exactly once, each whole (its digest). Returns them with
/// their paths. From then on, only the files the parts list can be read
/// ([`qfi::fsio::only_files`]): reloading the work cannot open anything else.
pub fn read_parts<W: DeserializeOwned + PartialEq>(
    paths: &[PathBuf],
    format: &'static str,
) -> Result<Vec<(PathBuf, Part<W>)>, CliError> {
    let mut parts: Vec<(PathBuf, Part<W>)> = Vec::new();
    for p in paths {
        let text = qfi::fuzzy::format::read_text_capped(p, qfi::limits::MAX_PART_BYTES)?;
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| CliError::bad(format!("{}:{}: invalid JSON: {e}", p.display(), e.line())))?;
        qfi::fuzzy::format::json::check_header(&value, format, u64::from(PART_VERSION))
            .map_err(|e| CliError::bad(format!("{}: {e}", p.display())))?;
        let digest = qfi::hash::json_digest_without(&value, "digest");
        let part: Part<W> =
            serde_json::from_value(value).map_err(|e| CliError::bad(format!("{}: {e}", p.display())))?;
        if part.digest != digest {
            return Err(CliError::bad(format!(
                "{}: digest: the part's contents do not match its digest (edited or damaged since its share wrote it)",
                p.display()
            )));
        }
        parts.push((p.clone(), part));
    }
    let Some((first_path, first)) = parts.first() else {
        return Err(CliError::bad("expected at least one part file"));
    };
    let n = first.shards;
    if n == 0 || n > MAX_SHARDS {
        return Err(CliError::bad(format!(
            "{}: shards {n}: expected a share count 1..={MAX_SHARDS}",
            first_path.display()
        )));
    }
    let mut seen: Vec<Option<&PathBuf>> = vec![None; n.min(MAX_SHARDS)];
    for (p, part) in &parts {
        if part.fingerprint != first.fingerprint
            || part.work != first.work
            || part.files != first.files
            || part.shards != n
            || part.jobs != first.jobs
        {
            return Err(CliError::bad(format!(
                "{}: a part of another run than {} (its flags, files or share count differ)",
                p.display(),
                first_path.display()
            )));
        }
        match seen.get_mut(part.shard) {
            None => return Err(CliError::bad(format!("{}: shard {} of {n} does not exist", p.display(), part.shard))),
            Some(Some(other)) => {
                return Err(CliError::bad(format!(
                    "{}: shard {}/{n} is given twice ({} too)",
                    p.display(),
                    part.shard,
                    other.display()
                )));
            }
            Some(slot) => *slot = Some(p),
        }
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        let missing = seen.iter().filter(|s| s.is_none()).count();
        return Err(CliError::bad(format!("shard {k}/{n} is missing ({missing} of {n} shares not given)")));
    }
    qfi::fsio::only_files(Some(first.files.iter().map(|f| (f.path.clone(), f.digest.clone())).collect()));
    Ok(parts)
}

/// The runs of all parts in job order, after checking that they are what `fingerprint` (of the
/// work reloaded now) and `jobs` say: `cells` lists of `per_cell` runs each, each read back
/// with `from_record` and checked by `problem` (given the run's cell).
pub fn join_runs<W, M>(
    parts: &[(PathBuf, Part<W>)],
    fingerprint: &str,
    cells: usize,
    per_cell: usize,
    from_record: impl Fn(&[f64]) -> Option<M>,
    problem: impl Fn(usize, &M) -> Option<String>,
) -> Result<Vec<Vec<M>>, CliError> {
    let (first_path, first) = &parts[0];
    if fingerprint != first.fingerprint {
        return Err(CliError::bad(format!(
            "{}: the situations' or controllers' files changed since the shards ran (or the merge runs in another directory)",
            first_path.display()
        )));
    }
    let total = first.jobs;
    if cells * per_cell != total {
        return Err(CliError::bad(format!(
            "{}: {total} jobs, but the run has {}",
            first_path.display(),
            cells * per_cell
        )));
    }
    let n = first.shards;
    let mut runs: Vec<Option<M>> = std::iter::repeat_with(|| None).take(total).collect();
    for (p, part) in parts {
        let count = (part.shard..total).step_by(n).count();
        if part.runs.len() != count {
            return Err(CliError::bad(format!(
                "{}: {} runs, but shard {}/{n} has {count}",
                p.display(),
                part.runs.len(),
                part.shard
            )));
        }
        for (r, line) in part.runs.iter().enumerate() {
            let bad = || CliError::bad(format!("{}: runs[{r}]: expected `JOB` then the run's numbers", p.display()));
            let mut words = line.split(' ');
            let j = words.next().and_then(|w| w.parse::<usize>().ok()).ok_or_else(bad)?;
            let values: Vec<f64> = words.map(|w| w.parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
            if j >= total || j % n != part.shard || runs[j].is_some() {
                return Err(CliError::bad(format!(
                    "{}: runs[{r}]: job {j} is not one of shard {}/{n}'s",
                    p.display(),
                    part.shard
                )));
            }
            let m = from_record(&values).ok_or_else(bad)?;
            if let Some(why) = problem(j / per_cell, &m) {
                return Err(CliError::bad(format!(
                    "{}: runs[{r}] (job {j}): {why}: not a run qfi can produce",
                    p.display()
                )));
            }
            runs[j] = Some(m);
        }
    }
    // Every share has its count of runs, each a job of its own once: every job is filled.
    let mut runs = runs.into_iter().flatten();
    Ok((0..cells).map(|_| runs.by_ref().take(per_cell).collect()).collect())
}
